"""The Eulerian level-set engine: the vesicle on a grid between moving walls, its membrane
the zero set of a level set (docs/levelset.md).

Callers outside the engines use :func:`mcvesicle.simulate.run` or :func:`run_levelset`."""

from .run import run_levelset
from .timings import surface_force_timings

__all__ = ["run_levelset", "surface_force_timings"]
