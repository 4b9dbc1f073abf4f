"""run(config) -> Trajectory: the one entry point that picks the engine."""

from __future__ import annotations

from collections.abc import Callable

import xarray as xr

from .config import Config
from .errors import McvesicleError

Progress = Callable[[float], None]


class EngineUnavailable(McvesicleError):
    """The configured engine is not part of this version."""


def run(config: Config, progress: Progress | None = None) -> xr.Dataset:
    """Simulate ``config`` with the engine it names and return its Trajectory dataset."""
    if config.engine == "theory":
        from .engines.theory import run_theory

        return run_theory(config, progress=progress)
    raise EngineUnavailable(
        f"engine: '{config.engine}' is not available in this version (available: 'theory')"
    )
