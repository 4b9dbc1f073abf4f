"""Which runs of a sweep are still to do, and how they are grouped into tasks.

A run is done when its file reads as a complete trajectory (:func:`mcvesicle.io.is_complete`);
anything else (no file, a truncated or corrupt one, status ``failed: ...``) is pending.
Grid points with the same canonical configuration are one run. With ``batch = K > 1``,
pending boundary-integral runs that share their discretisation are advanced K at a time
through :func:`mcvesicle.engines.bim.run.run_bim_ensemble`; theory runs are never batched.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import Config
from ..io import is_complete
from ..simulate import CHECKPOINTED_ENGINES, ensemble_key
from .spec import SweepSpec
from .store import run_id, run_path
from .tasks import Task

__all__ = ["Plan", "make_plan", "make_tasks"]


@dataclass(frozen=True)
class Plan:
    """The distinct runs of a sweep (by id, in grid order) and those not yet complete."""

    runs: dict[str, Config]
    pending: tuple[str, ...]

    @property
    def done(self) -> int:
        return len(self.runs) - len(self.pending)


def make_plan(spec: SweepSpec, out_dir: str | os.PathLike[str]) -> Plan:
    """Look at the run files in ``out_dir`` and list the runs to do."""
    runs = {run_id(config): config for _, config in spec.points()}
    pending = tuple(rid for rid in runs if not is_complete(run_path(out_dir, rid)))
    return Plan(runs=runs, pending=pending)


def _batch_checkpoint(out_dir: Path, ids: list[str]) -> Path:
    digest = hashlib.sha256(" ".join(ids).encode()).hexdigest()[:16]
    return out_dir / "runs" / f"batch-{digest}.ckpt"


def make_tasks(plan: Plan, out_dir: str | os.PathLike[str], batch: int = 1) -> list[Task]:
    """One task per pending run, or per group of up to ``batch`` compatible BIM runs.

    Paths are absolute, so that workers on other hosts that share the folder find it.
    """
    root = Path(out_dir).resolve()
    groups: dict[Any, list[list[str]]] = {}
    singles: list[list[str]] = []
    for rid in plan.pending:
        key = ensemble_key(plan.runs[rid]) if batch > 1 else None
        if key is None:
            singles.append([rid])
            continue
        chunks = groups.setdefault(key, [[]])
        if len(chunks[-1]) == batch:
            chunks.append([])
        chunks[-1].append(rid)
    chunks = singles + [c for cs in groups.values() for c in cs]
    order = {rid: i for i, rid in enumerate(plan.pending)}
    chunks.sort(key=lambda c: order[c[0]])  # in grid order of their first members
    tasks = []
    for ids in chunks:
        resumable = plan.runs[ids[0]].engine in CHECKPOINTED_ENGINES
        if len(ids) > 1:
            ckpt: Path | None = _batch_checkpoint(root, ids)
        else:
            ckpt = run_path(root, ids[0]).with_suffix(".ckpt") if resumable else None
        tasks.append(Task(
            tomls=tuple(plan.runs[rid].to_toml() for rid in ids),
            paths=tuple(str(run_path(root, rid)) for rid in ids),
            checkpoint=None if ckpt is None else str(ckpt),
        ))
    return tasks
