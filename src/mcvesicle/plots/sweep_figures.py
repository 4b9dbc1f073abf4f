"""Figures over a sweep folder: angle histories against M (Fig. 6) and steady states against
eps (Fig. 2), with the theory's closed forms."""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from ..config import parse_config
from ..engines.theory import steady_deformation, steady_inclination
from ..io import read_trajectory
from .histories import plot_angle_histories, plot_steady_comparison
from .phase import SummaryError, load_summary, sweep_axes


def _runs_along(folder: str | os.PathLike[str], axis: str) -> dict[float, xr.Dataset]:
    """The complete runs of a sweep keyed by the value of ``axis`` (the only varying axis)."""
    summary = load_summary(folder)
    axes = sweep_axes(summary)
    if axis not in axes:
        raise SummaryError(f"--x: '{axis}' is not an axis of this sweep (axes: {', '.join(axes)})")
    for other in axes:
        if other != axis and np.unique(summary[other].values).size > 1:
            raise SummaryError(f"the sweep also varies '{other}'; plot it one value at a time")
    base = Path(folder) if Path(folder).is_dir() else Path(folder).parent
    runs = {}
    for value, status, name in zip(summary[axis].values, summary["status"].values,
                                   summary["file"].values, strict=True):
        if str(status) == "complete":
            runs[float(value)] = read_trajectory(base / str(name))
    if not runs:
        raise SummaryError("no complete run in this sweep")
    return runs


def plot_sweep_histories(folder: str | os.PathLike[str], axis: str = "paper.M") -> Figure:
    """Fig. 6 from a sweep over the material mode M."""
    runs = _runs_along(folder, axis)
    return plot_angle_histories({round(k): ds for k, ds in sorted(runs.items())},
                                title=f"inclination angle against strain, one line per {axis}")


def plot_sweep_steady(folder: str | os.PathLike[str], axis: str = "paper.eps") -> Figure:
    """Fig. 2 from a sweep over eps of a uniform membrane: final D and angle, theory lines."""
    runs = _runs_along(folder, axis)
    eps = np.array(sorted(runs))
    last = [runs[e].isel(time=-1) for e in eps]
    ra = np.array([float(d["reduced_area"]) for d in last])
    lam = parse_config(tomllib.loads(runs[eps[0]].attrs["config"])).physics.viscosity_ratio
    return plot_steady_comparison(
        eps,
        np.array([float(d["deformation"]) for d in last]),
        np.array([float(d["inclination_angle"]) for d in last]),
        np.array([steady_deformation(r) for r in ra]),
        np.array([steady_inclination(r, lam) for r in ra]),
        title=f"steady states against {axis} (lines: theory at each run's reduced area)",
    )
