"""run(config) -> Trajectory: the one entry point that picks the engine."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import xarray as xr

from .config import Config
from .errors import McvesicleError

Progress = Callable[[float], None]

#: Engines whose runs write checkpoints and can resume from them.
CHECKPOINTED_ENGINES = ("bim", "levelset")


class EngineUnavailable(McvesicleError):
    """The configured engine is not part of this version."""


def run(
    config: Config,
    progress: Progress | None = None,
    checkpoint: Path | None = None,
    resume: bool = False,
    notify: Callable[[str], None] | None = None,
) -> xr.Dataset:
    """Simulate ``config`` with the engine it names and return its Trajectory dataset.

    ``checkpoint`` (boundary-integral and level-set engines) is a file the run saves its
    state to as it goes; with ``resume`` a run continues from it. A checkpoint that cannot
    be read whole (a run killed while the disk filled, a file cut short) is reported to
    ``notify`` in one line and the run starts from t = 0; one that belongs to another
    configuration raises :class:`.io.CheckpointError`.
    """
    if resume and checkpoint is not None and checkpoint.is_file():
        from .io import CheckpointError, load_arrays

        try:
            load_arrays(checkpoint)
        except CheckpointError as err:
            if notify is not None:
                notify(f"{err}: starting from t = 0")
            resume = False
    if config.engine == "theory":
        from .engines.theory import run_theory

        return run_theory(config, progress=progress)
    if config.engine == "bim":
        from .engines.bim.run import run_bim

        return run_bim(config, progress=progress, checkpoint=checkpoint, resume=resume)
    if config.engine == "levelset":
        from .engines.levelset.run import run_levelset

        return run_levelset(config, progress=progress, checkpoint=checkpoint, resume=resume)
    raise EngineUnavailable(f"engine: '{config.engine}' is not available in this version")
