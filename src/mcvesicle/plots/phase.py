"""Phase diagrams over two sweep axes (the paper's Fig. 3b).

A sweep summary is an :class:`xarray.Dataset` with one row per run along the dimension ``run``:
one variable per swept configuration key, named by its dotted key (``"paper.eps"``,
``"paper.kappa_bar_over_C"``, ...), and the results of each run (``min_inclination_angle`` in
radians, ``regime`` as a string, ``status`` as ``"complete"`` or ``"failed: <reason>"``).
:func:`phase_grid` reshapes the runs into a 2-D grid over two of the axes and
:func:`plot_phase_diagram` draws it.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator
from numpy.typing import NDArray

from ..errors import McvesicleError
from .style import plt

__all__ = [
    "AXIS_LABELS",
    "PhaseGrid",
    "SummaryError",
    "axis_label",
    "load_summary",
    "phase_grid",
    "plot_phase_diagram",
    "plot_sweep_phase",
    "sweep_axes",
]

FloatArray = NDArray[np.float64]

SUMMARY_NAME = "summary.nc"
"""File name of the summary inside a sweep directory."""

AXIS_LABELS: dict[str, str] = {
    "paper.eps": r"$\epsilon$",
    "paper.kappa_bar_over_C": r"$\bar\kappa/\mathcal{C}$",
    "paper.kappa_bar": r"$\bar\kappa$",
    "paper.C": r"$\mathcal{C}$",
    "paper.Q": r"$Q$",
    "paper.lambda": r"viscosity ratio $\lambda$",
    "paper.M": r"mode $M$",
    "paper.zeta_bar": r"$\bar\zeta$",
    "paper.H0": r"$a\tilde H_0$",
    "physics.reduced_area": r"reduced area $R_A$",
    "physics.viscosity_ratio": r"viscosity ratio $\lambda$",
    "physics.capillary": r"capillary number $\mathrm{Ca}$",
    "min_inclination_angle": r"$\phi_{\min}/\pi$",
    "max_inclination_angle": r"$\phi_{\max}/\pi$",
    "mean_inclination_angle": r"$\langle\phi\rangle/\pi$",
    "period": r"period (strain)",
}
"""Axis and colour-bar labels in the paper's symbols, by summary variable name."""

_RESULT_VARIABLES = frozenset(
    {"min_inclination_angle", "max_inclination_angle", "mean_inclination_angle", "period",
     "amplitude", "regime", "status", "path", "file", "hash", "elapsed"}
)


class SummaryError(McvesicleError, ValueError):
    """A sweep summary is missing, unreadable, or lacks what a phase diagram needs."""


@dataclass(frozen=True)
class PhaseGrid:
    """Runs of a sweep on a rectangular grid.

    ``x`` (nx,) and ``y`` (ny,) are the sorted distinct axis values; ``value``, ``tumbling``
    and ``failed`` have shape (ny, nx), so ``value[j, i]`` belongs to ``(x[i], y[j])``.
    ``value`` is nan where no complete run exists; ``tumbling`` is 1.0 for a complete run whose
    regime is ``"tumbling"``, 0.0 for one with another known regime, nan otherwise (no run,
    failed, unclassified, unsettled, or no ``regime`` variable); ``failed`` marks grid points
    whose run did not complete.
    """

    x: FloatArray
    y: FloatArray
    value: FloatArray
    tumbling: FloatArray
    failed: NDArray[np.bool_]

    @property
    def is_full(self) -> bool:
        """True when every grid point holds a complete run."""
        return bool(np.all(np.isfinite(self.value)))


def axis_label(name: str) -> str:
    """The label for a summary variable: the paper's symbol when known, else the name."""
    return AXIS_LABELS.get(name, name)


def _is_angle(summary: xr.Dataset, name: str) -> bool:
    return name.endswith("inclination_angle") or summary[name].attrs.get("units") == "rad"


def sweep_axes(summary: xr.Dataset) -> list[str]:
    """The swept configuration keys of a summary, in sweep order.

    Taken from the attribute ``axes`` when present (a JSON list, as the sweep store writes it,
    or names separated by commas or spaces); otherwise every numeric variable or coordinate on
    ``(run,)`` whose name is a dotted key.
    """
    declared = summary.attrs.get("axes")
    if declared is not None:
        names: list[Any]
        if isinstance(declared, str):
            try:
                parsed = json.loads(declared)
            except json.JSONDecodeError:
                parsed = declared.replace(",", " ").split()
            names = [parsed] if isinstance(parsed, str) else list(parsed)
        else:
            names = list(np.atleast_1d(declared))
        return [str(n) for n in names if str(n) in summary.variables]
    return [
        str(name)
        for name, var in summary.variables.items()
        if var.dims == ("run",)
        and "." in str(name)
        and str(name) not in _RESULT_VARIABLES
        and np.issubdtype(var.dtype, np.number)
    ]


def load_summary(path: str | os.PathLike[str]) -> xr.Dataset:
    """Read a sweep summary from a ``.nc`` file or a sweep directory (its ``summary.nc``).

    Raises :class:`SummaryError` with a one-line message when the file is missing or unreadable
    or has no ``run`` dimension.
    """
    source = Path(path)
    if source.is_dir():
        source = source / SUMMARY_NAME
    if not source.is_file():
        raise SummaryError(f"sweep summary not found: {source}")
    try:
        summary = xr.load_dataset(source, engine="h5netcdf")
    except Exception as exc:
        first = (str(exc).strip().splitlines() or [""])[0]
        raise SummaryError(
            f"cannot read sweep summary {source}: {type(exc).__name__}: {first}"
        ) from None
    if "run" not in summary.dims:
        raise SummaryError(f"{source} is not a sweep summary (it has no 'run' dimension)")
    return summary


def _complete(summary: xr.Dataset) -> NDArray[np.bool_]:
    n = summary.sizes["run"]
    if "status" not in summary.variables:
        return np.ones(n, dtype=bool)
    return np.asarray(summary["status"].values).astype(str) == "complete"


def phase_grid(
    summary: xr.Dataset,
    x: str,
    y: str,
    value: str = "min_inclination_angle",
    *,
    select: Mapping[str, float] | None = None,
) -> PhaseGrid:
    """Reshape the ``run`` dimension of ``summary`` into a grid over the axes ``x`` and ``y``.

    ``select`` fixes other swept axes (runs whose value differs by more than 1e-9 relative are
    dropped); without it, two runs at the same ``(x, y)`` are an error. Missing grid points and
    runs that did not complete hold nan. Raises :class:`SummaryError` naming the problem.
    """
    if "run" not in summary.dims:
        raise SummaryError("not a sweep summary: it has no 'run' dimension")
    for name, role in ((x, "x"), (y, "y"), (value, "value")):
        if name not in summary.variables or summary[name].dims != ("run",):
            axes = ", ".join(sweep_axes(summary)) or "none"
            raise SummaryError(f"{role}: no variable {name!r} on (run,) (sweep axes: {axes})")
    if x == y:
        raise SummaryError(f"x and y must be different axes, got {x!r} twice")
    keep = np.ones(summary.sizes["run"], dtype=bool)
    for name, wanted in (select or {}).items():
        if name not in summary.variables:
            raise SummaryError(f"select: no variable {name!r}")
        vals = np.asarray(summary[name].values, dtype=np.float64)
        keep &= np.isclose(vals, wanted, rtol=1e-9, atol=1e-12)
    for name in (x, y):
        if not np.issubdtype(summary[name].dtype, np.number):
            raise SummaryError(f"axis {name!r} is not numeric ({summary[name].dtype})")
    xs = np.asarray(summary[x].values, dtype=np.float64)[keep]
    ys = np.asarray(summary[y].values, dtype=np.float64)[keep]
    if xs.size == 0:
        raise SummaryError("no runs to plot (the summary is empty or select matched none)")
    if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(ys))):
        raise SummaryError(f"axis values of {x!r} and {y!r} must be finite")
    vals = np.asarray(summary[value].values, dtype=np.float64)[keep]
    done = _complete(summary)[keep]
    if "regime" in summary.variables:
        regime = np.asarray(summary["regime"].values).astype(str)[keep]
        tumbles = regime == "tumbling"
        known = done & (regime != "") & (regime != "unclassified") & (regime != "unsettled")
    else:
        tumbles, known = np.zeros(xs.size, dtype=bool), np.zeros(xs.size, dtype=bool)

    gx, ix = np.unique(xs, return_inverse=True)
    gy, iy = np.unique(ys, return_inverse=True)
    flat = iy * gx.size + ix
    if np.unique(flat).size != flat.size:
        others = [a for a in sweep_axes(summary) if a not in (x, y)]
        hint = f"; fix {', '.join(others)} with select" if others else ""
        raise SummaryError(f"several runs share the same ({x}, {y}){hint}")
    shape = (gy.size, gx.size)
    value_grid = np.full(shape, np.nan)
    tumbling = np.full(shape, np.nan)
    failed = np.zeros(shape, dtype=bool)
    value_grid[iy, ix] = np.where(done, vals, np.nan)
    tumbling[iy, ix] = np.where(known, tumbles.astype(np.float64), np.nan)
    failed[iy, ix] = ~done
    return PhaseGrid(gx, gy, value_grid, tumbling, failed)


def _edges(centres: FloatArray) -> FloatArray:
    """Cell edges midway between sorted centres (a unit cell around a single centre)."""
    if centres.size == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    mid = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate(
        [[2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]]
    )


def _cell_boundary(ax: Axes, grid: PhaseGrid) -> None:
    """Hatch the tumbling cells and draw the boundary along the cell edges (grid with holes)."""
    ex, ey = _edges(grid.x), _edges(grid.y)
    t = grid.tumbling
    jj, ii = np.nonzero(t == 1.0)
    cells = np.stack(
        [
            np.stack([ex[ii], ey[jj]], -1),
            np.stack([ex[ii + 1], ey[jj]], -1),
            np.stack([ex[ii + 1], ey[jj + 1]], -1),
            np.stack([ex[ii], ey[jj + 1]], -1),
        ],
        axis=1,
    )
    ax.add_collection(PolyCollection(list(cells), facecolors="none", edgecolors="none", hatch="//"))
    # Edges between horizontal neighbours of different regime are vertical segments, and so on.
    jv, iv = np.nonzero(np.abs(np.diff(t, axis=1)) == 1.0)
    vertical = np.stack(
        [np.stack([ex[iv + 1], ey[jv]], -1), np.stack([ex[iv + 1], ey[jv + 1]], -1)], axis=1
    )
    jh, ih = np.nonzero(np.abs(np.diff(t, axis=0)) == 1.0)
    horizontal = np.stack(
        [np.stack([ex[ih], ey[jh + 1]], -1), np.stack([ex[ih + 1], ey[jh + 1]], -1)], axis=1
    )
    segments = np.concatenate([vertical, horizontal])
    ax.add_collection(LineCollection(list(segments), colors="k", linewidths=1.6))


def plot_phase_diagram(
    summary: xr.Dataset,
    x: str,
    y: str,
    value: str = "min_inclination_angle",
    ax: Axes | None = None,
    *,
    select: Mapping[str, float] | None = None,
    title: str | None = None,
) -> Figure:
    """Filled contours of ``value`` over the sweep axes ``x`` and ``y`` (the paper's Fig. 3b).

    Angles (``*inclination_angle``, or units ``rad``) are shown in units of pi, so the default
    colour bar reads phi_min/pi. A full grid is drawn with filled contours; a grid with holes
    (missing or failed runs) cell by cell, holes left blank. The boundary of the tumbling region
    is a black contour line with the tumbling side hatched; sampled runs are small dots and
    failed runs red crosses. ``select`` fixes other sweep axes (see :func:`phase_grid`).
    """
    grid = phase_grid(summary, x, y, value, select=select)
    if ax is None:
        fig, ax = plt.subplots(figsize=(5.6, 4.2))
    else:
        fig = ax.figure  # type: ignore[assignment]
    angle = _is_angle(summary, value)
    z = grid.value / np.pi if angle else grid.value
    finite = z[np.isfinite(z)]
    if finite.size == 0:
        raise SummaryError(f"no complete run has a finite {value!r}")
    lo, hi = float(finite.min()), float(finite.max())
    if hi - lo < 1e-12:
        lo, hi = lo - 0.05, hi + 0.05
    levels = MaxNLocator(nbins=12).tick_values(lo, hi)
    cmap = plt.get_cmap("viridis")
    contoured = grid.is_full and min(z.shape) >= 2
    mappable: ScalarMappable
    if contoured:
        mappable = ax.contourf(grid.x, grid.y, z, levels=levels, cmap=cmap, extend="neither")
    else:
        masked = np.ma.masked_invalid(z)
        mappable = ax.pcolormesh(
            _edges(grid.x), _edges(grid.y), masked, cmap=cmap, vmin=lo, vmax=hi, shading="flat"
        )
    cbar = fig.colorbar(mappable, ax=ax)
    cbar.set_label(axis_label(value) if value in AXIS_LABELS else
                   (f"{value} / $\\pi$" if angle else value))

    handles: list[Line2D | Patch] = []
    t = grid.tumbling
    if np.nanmax(t, initial=0.0) > 0.5 and np.nanmin(t, initial=1.0) < 0.5:
        if contoured:
            tm = np.ma.masked_invalid(t)
            ax.contour(grid.x, grid.y, tm, levels=[0.5], colors="k", linewidths=1.6)
            ax.contourf(grid.x, grid.y, tm, levels=[0.5, 1.5], colors="none", hatches=["//"])
        else:
            _cell_boundary(ax, grid)
        handles.append(Line2D([], [], color="k", lw=1.6, label="tumbling boundary"))
        handles.append(Patch(facecolor="none", edgecolor="k", hatch="//", label="tumbling"))
    gx, gy = np.meshgrid(grid.x, grid.y)
    ran = np.isfinite(grid.value)
    ax.plot(gx[ran], gy[ran], "o", ms=2.2, color="0.15", alpha=0.6, lw=0, clip_on=False)
    handles.append(Line2D([], [], marker="o", ms=3, color="0.15", lw=0, label="run"))
    if np.any(grid.failed):
        ax.plot(gx[grid.failed], gy[grid.failed], "x", ms=6, mew=1.5, color="tab:red", lw=0)
        handles.append(
            Line2D([], [], marker="x", ms=6, mew=1.5, color="tab:red", lw=0, label="failed run")
        )
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.0, -0.14), ncol=len(handles),
              frameon=False, fontsize=8, handlelength=1.6, columnspacing=1.2)
    ax.set_xlabel(axis_label(x))
    ax.set_ylabel(axis_label(y))
    if contoured:
        ax.set_xlim(grid.x[0], grid.x[-1])
        ax.set_ylim(grid.y[0], grid.y[-1])
    else:
        ex, ey = _edges(grid.x), _edges(grid.y)
        ax.set_xlim(ex[0], ex[-1])
        ax.set_ylim(ey[0], ey[-1])
    ax.grid(False)
    if title:
        ax.set_title(title, fontsize=10)
    return fig


def plot_sweep_phase(
    source: str | os.PathLike[str],
    x: str | None = None,
    y: str | None = None,
    value: str = "min_inclination_angle",
) -> Figure:
    """The phase diagram of a sweep directory or summary file (:func:`load_summary`).

    ``x`` and ``y`` default to the first sweep axes not already chosen (:func:`sweep_axes`).
    Raises :class:`SummaryError` when the file is unsuitable or fewer than two axes exist.
    """
    summary = load_summary(source)
    axes = sweep_axes(summary)
    rest = [a for a in axes if a not in (x, y)]
    if len(rest) < (x is None) + (y is None):
        raise SummaryError(
            f"a phase diagram needs two sweep axes; the summary has {', '.join(axes) or 'none'}"
        )
    x = x if x is not None else rest.pop(0)
    y = y if y is not None else rest.pop(0)
    return plot_phase_diagram(summary, x, y, value)
