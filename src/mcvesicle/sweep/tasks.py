"""The work one sweep task does on a worker: run a configuration (or a batch) and store it.

A task receives canonical TOML text, not objects, so that it pickles small and runs on any
worker that has ``mcvesicle`` installed. It always ends by writing each run's file
atomically, so a task that is executed again (after its worker died) only replaces a file
with an equal one. A run that raises is stored as a failed run without frames; a batch that
raises is run again one member at a time, so that one bad member fails alone.
"""

from __future__ import annotations

import contextlib
import time
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import xarray as xr

from ..config import Config, parse_config
from .store import failed_trajectory, write_run

__all__ = ["Task", "one_line", "run_task"]


@dataclass(frozen=True)
class Task:
    """Runs to advance together: their canonical TOML, output files and a checkpoint.

    ``checkpoint`` (boundary-integral and level-set runs) lets a re-executed task resume where the
    killed one stopped; it is deleted once the runs are stored.
    """

    tomls: tuple[str, ...]
    paths: tuple[str, ...]
    checkpoint: str | None = None


def one_line(exc: BaseException) -> str:
    """``"ExceptionType: first line of its message"``."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def _simulate(configs: Sequence[Config], checkpoint: Path | None) -> list[xr.Dataset]:
    from ..simulate import CHECKPOINTED_ENGINES, run_ensemble

    if len(configs) == 1 and configs[0].engine not in CHECKPOINTED_ENGINES:
        checkpoint = None
    return run_ensemble(configs, checkpoint=checkpoint, resume=checkpoint is not None)


def _simulate_safely(config: Config, checkpoint: Path | None) -> tuple[xr.Dataset, float]:
    """One run and its wall time; an exception gives a failed run without frames."""
    start = time.perf_counter()
    try:
        ds = _simulate([config], checkpoint)[0]
    except Exception as exc:  # the run failed, not the sweep
        ds = failed_trajectory(config, one_line(exc))
    return ds, time.perf_counter() - start


def _discard(path: Path | None) -> None:
    if path is not None:
        with contextlib.suppress(OSError):
            path.unlink()


def run_task(task: Task) -> list[str]:
    """Run ``task``, write every run file, and return the runs' statuses."""
    configs = [parse_config(tomllib.loads(text)) for text in task.tomls]
    checkpoint = Path(task.checkpoint) if task.checkpoint else None
    if len(configs) == 1:
        alone = [_simulate_safely(configs[0], checkpoint)]
        batch = 1
    else:
        start = time.perf_counter()
        try:
            results = _simulate(configs, checkpoint)
            share = (time.perf_counter() - start) / len(configs)
            alone, batch = [(ds, share) for ds in results], len(configs)
        except Exception:  # find the member that fails: each one on its own
            _discard(checkpoint)
            alone, batch = [_simulate_safely(c, None) for c in configs], 1
    for (ds, seconds), path in zip(alone, task.paths, strict=True):
        write_run(ds, Path(path), seconds, batch=batch)
    _discard(checkpoint)
    return [str(ds.attrs["status"]) for ds, _ in alone]
