"""The loop every time-stepping engine runs (boundary integral, level set).

An engine gives a :class:`.loop.Stepper`: a fresh state, one accepted step, and the state
back from a checkpoint. :func:`.loop.drive` does the rest: it steps while the stepper says
the run goes on, writes the state as a dict of arrays every ``checkpoint_every`` steps
(:mod:`.state`, atomically), reports progress, and returns the final state. Below it:
:class:`.frames.Frames`, the saved frames, and :func:`.monitor.check`, which turns a
membrane's area, length and finiteness into a :class:`.monitor.Failure` or None.
"""

from .frames import Frames
from .loop import Stepper, drive
from .monitor import Failure, check
from .state import from_arrays, to_arrays

__all__ = ["Failure", "Frames", "Stepper", "check", "drive", "from_arrays", "to_arrays"]
