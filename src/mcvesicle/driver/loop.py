"""The time loop: step, checkpoint, report, until the stepper says the run is over."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Protocol, TypeVar

import numpy as np

from ..io import load_arrays, save_arrays_atomically

Progress = Callable[[float], None]


class Counted(Protocol):
    step: int  # steps accepted since t = 0


S = TypeVar("S", bound=Counted)


class Stepper(Protocol[S]):
    """What an engine gives :func:`drive`."""

    report_every: int  # progress is reported every this many steps

    def init(self) -> S:
        """The state at t = 0, its first frame saved."""
        ...

    def resume(self, arrays: Mapping[str, np.ndarray], path: Path) -> S:
        """The state written to ``path`` by :meth:`arrays`; :class:`..io.CheckpointError`
        if it belongs to another engine or configuration."""
        ...

    def running(self, state: S) -> bool:
        """Whether another step is due."""
        ...

    def step(self, state: S) -> None:
        """One accepted step, monitored, its frame saved when one is due."""
        ...

    def fraction(self, state: S) -> float:
        """How much of the run is done, in [0, 1]."""
        ...

    def arrays(self, state: S) -> dict[str, np.ndarray]:
        """The state as a dict of arrays, for a checkpoint."""
        ...


def drive(stepper: Stepper[S], checkpoint: Path | None = None, resume: bool = False,
          progress: Progress | None = None, checkpoint_every: int = 500) -> S:
    """Run ``stepper`` from t = 0, or from ``checkpoint`` with ``resume`` when it exists,
    to its end: after every ``checkpoint_every``-th step the whole state goes to
    ``checkpoint`` atomically, so that a killed run resumes from there and ends bitwise as
    an uninterrupted one. Returns the final state. A checkpoint that cannot be read whole
    raises :class:`..io.DamagedCheckpoint` before any step."""
    if resume and checkpoint is not None and checkpoint.is_file():
        state = stepper.resume(load_arrays(checkpoint), checkpoint)
    else:
        state = stepper.init()
    while stepper.running(state):
        stepper.step(state)
        if checkpoint is not None and state.step % checkpoint_every == 0:
            save_arrays_atomically(checkpoint, **stepper.arrays(state))
        if progress is not None and state.step % stepper.report_every == 0:
            progress(stepper.fraction(state))
    if progress is not None:
        progress(1.0)
    return state
