"""Inclination angle and deformation against time."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from .style import plt


def _axes(ax: Axes | None) -> tuple[Figure, Axes]:
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.0, 3.6))
        return fig, ax
    return ax.figure, ax  # type: ignore[return-value]


def plot_inclination(
    trajectories: Sequence[xr.Dataset],
    labels: Sequence[str] | None = None,
    *,
    ax: Axes | None = None,
    in_pi: bool = True,
    styles: Sequence[str] | None = None,
) -> Figure:
    """Inclination angle phi(t) of each trajectory (continuous, unwrapped), t in strain units."""
    fig, ax = _axes(ax)
    labels = labels or [ds.attrs.get("engine", "") for ds in trajectories]
    for i, (ds, label) in enumerate(zip(trajectories, labels, strict=True)):
        phi = ds["inclination_angle"].values / (np.pi if in_pi else 1.0)
        style = styles[i] if styles else "-"
        ax.plot(ds["time"].values, phi, style, label=label, lw=1.4, ms=3)
    ax.set_xlabel(r"strain $\dot\gamma t = \tau$")
    ax.set_ylabel(r"inclination angle $\phi/\pi$" if in_pi else r"inclination angle $\phi$ (rad)")
    if any(labels):
        ax.legend(loc="best")
    return fig


def plot_deformation(
    trajectories: Sequence[xr.Dataset],
    labels: Sequence[str] | None = None,
    *,
    ax: Axes | None = None,
) -> Figure:
    """Taylor deformation D(t) of each trajectory."""
    fig, ax = _axes(ax)
    labels = labels or [ds.attrs.get("engine", "") for ds in trajectories]
    for ds, label in zip(trajectories, labels, strict=True):
        ax.plot(ds["time"].values, ds["deformation"].values, label=label, lw=1.4)
    ax.set_xlabel(r"strain $\dot\gamma t$")
    ax.set_ylabel("Taylor deformation $D$")
    if any(labels):
        ax.legend(loc="best")
    return fig
