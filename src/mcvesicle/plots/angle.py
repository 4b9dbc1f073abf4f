"""Time series: the inclination angle, the deformation and the viscosity."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from .style import failure, plt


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
    """Inclination angle phi(t) of each trajectory (continuous, unwrapped), t in strain units.
    A failed run ends in a cross, and its legend entry says when it failed."""
    fig, ax = _axes(ax)
    labels = _labels(trajectories, labels)
    for i, (ds, label) in enumerate(zip(trajectories, labels, strict=True)):
        phi = ds["inclination_angle"].values / (np.pi if in_pi else 1.0)
        style = styles[i] if styles else "-"
        line, = ax.plot(ds["time"].values, phi, style, label=label, lw=1.4, ms=3)
        _mark_failure(ax, ds, phi, line.get_color())
    ax.set_xlabel(r"strain $\dot\gamma t = \tau$")
    ax.set_ylabel(r"inclination angle $\phi/\pi$" if in_pi else r"inclination angle $\phi$ (rad)")
    if any(labels):
        ax.legend(loc="best")
    return fig


def _labels(trajectories: Sequence[xr.Dataset], labels: Sequence[str] | None) -> list[str]:
    """The legend entries: the labels given (or the engines), a failed run's with when."""
    labels = labels or [ds.attrs.get("engine", "") for ds in trajectories]
    out = []
    for ds, label in zip(trajectories, labels, strict=True):
        note = failure(ds)
        out.append(label if note is None else f"{label} ({note})".lstrip())
    return out


def _mark_failure(ax: Axes, ds: xr.Dataset, values: np.ndarray, colour: Any) -> None:
    if failure(ds) is not None:
        ax.plot(ds["time"].values[-1], values[-1], "x", color=colour, ms=9, mew=2)


def plot_deformation(
    trajectories: Sequence[xr.Dataset],
    labels: Sequence[str] | None = None,
    *,
    ax: Axes | None = None,
) -> Figure:
    """Taylor deformation D(t) of each trajectory; a failed run ends in a cross."""
    fig, ax = _axes(ax)
    labels = _labels(trajectories, labels)
    for ds, label in zip(trajectories, labels, strict=True):
        d = ds["deformation"].values
        line, = ax.plot(ds["time"].values, d, label=label, lw=1.4)
        _mark_failure(ax, ds, d, line.get_color())
    ax.set_xlabel(r"strain $\dot\gamma t$")
    ax.set_ylabel("Taylor deformation $D$")
    if any(labels):
        ax.legend(loc="best")
    return fig


def plot_viscosity(ds: xr.Dataset, label: str | None = None, *, ax: Axes | None = None
                   ) -> Figure:
    """The run's viscosity against time: ``relative_viscosity`` (a Couette cell: the torque
    on the inner wall over the empty cell's) or ``intrinsic_viscosity`` (one vesicle in
    shear; of a suspension in shear each vesicle's, thin, and ``total_intrinsic_viscosity``,
    all vesicles' together)."""
    name = next((v for v in ("relative_viscosity", "intrinsic_viscosity") if v in ds), None)
    if name is None:
        raise ValueError("the trajectory has no viscosity: it is recorded in shear flow "
                         "(boundary-integral engine) and between walls")
    fig, ax = _axes(ax)
    values = np.atleast_2d(ds[name].values)
    total = "total_intrinsic_viscosity" in ds and name == "intrinsic_viscosity"
    for row in values:
        ax.plot(ds["time"].values, row, lw=0.6 if total else 1.2,
                color="0.6" if total else None, label=None if total else label)
    if total:
        ax.plot(ds["time"].values, ds["total_intrinsic_viscosity"].values, lw=1.6,
                label=label or "all vesicles together")
    ax.set_xlabel(r"strain $\dot\gamma t$")
    ax.set_ylabel({"relative_viscosity": r"relative viscosity $\eta_r$",
                   "intrinsic_viscosity": r"intrinsic viscosity $[\eta]$"}[name])
    if label or total:
        ax.legend(loc="best")
    return fig
