"""Shared matplotlib set-up: a non-interactive backend and a consistent look."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import xarray as xr

plt.rcParams.update(
    {
        "figure.dpi": 110,
        "savefig.dpi": 150,
        "savefig.bbox": "tight",
        "axes.grid": True,
        "grid.alpha": 0.3,
        "font.size": 10,
        "legend.fontsize": 9,
    }
)

__all__ = ["failure", "plt"]


def failure(ds: xr.Dataset) -> str | None:
    """"failed at t = T" for a failed run (T its last saved time), None for a complete one:
    every figure of a trajectory says so where the curve ends."""
    if str(ds.attrs.get("status", "complete")) == "complete":
        return None
    return f"failed at t = {float(ds['time'].values[-1]):.4g}"
