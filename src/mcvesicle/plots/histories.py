"""Angle histories over the material mode (the paper's Fig. 6) and steady results (Fig. 2)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from .style import plt

__all__ = ["mode_colours", "plot_angle_histories", "plot_steady_comparison"]


def mode_colours(modes: ArrayLike) -> NDArray[np.float64]:
    """One RGBA colour per mode number (rows), distinct for up to ten modes.

    Modes 1..10 take the qualitative ``tab10`` colours in order, so a mode keeps its colour
    from figure to figure; with more than ten distinct modes the ``viridis`` map is sampled.
    """
    m = np.asarray(modes, dtype=np.int64)
    if m.size and (m.max() > 10 or m.min() < 1):
        ranks = np.searchsorted(np.unique(m), m)
        return plt.get_cmap("viridis")(ranks / max(np.unique(m).size - 1, 1))
    return plt.get_cmap("tab10")((m - 1) % 10)


def _fold_for_plot(phi: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles folded into (-pi/2, pi/2] with nan at the wrap jumps, so lines do not cross."""
    f = phi - np.pi * np.round(phi / np.pi)
    jump = np.abs(np.diff(f)) > 0.5 * np.pi
    out = f.copy()
    out[1:][jump] = np.nan
    return out


def plot_angle_histories(
    trajectories: Mapping[int, xr.Dataset],
    title: str | None = None,
    *,
    layout: str = "single",
    fold: bool = False,
) -> Figure:
    """Inclination angle phi/pi against strain, one colour per material mode M (Fig. 6).

    ``trajectories`` maps each mode M to its run. ``layout="single"`` draws every M in one
    panel with a legend (line styles cycle too, so coinciding curves stay distinguishable);
    ``"grid"`` gives each M its own small panel (shared axes), which keeps swinging visible
    beside tumbling. With ``fold`` the angle is folded into
    (-pi/2, pi/2] (an inclination angle is defined modulo pi), so a tumbling run stays in
    range; otherwise it is the continuous (unwrapped) angle.
    """
    if layout not in ("single", "grid"):
        raise ValueError(f"layout must be 'single' or 'grid', got {layout!r}")
    if not trajectories:
        raise ValueError("no trajectories to plot")
    modes = sorted(trajectories)
    colours = mode_colours(modes)
    if layout == "single":
        fig, ax0 = plt.subplots(figsize=(6.4, 4.0))
        axes = [ax0] * len(modes)
    else:
        ncol = min(4, len(modes))
        nrow = -(-len(modes) // ncol)
        fig, grid = plt.subplots(
            nrow, ncol, figsize=(2.2 * ncol + 0.6, 1.9 * nrow + 0.7), sharex=True, sharey=True,
            squeeze=False, layout="constrained",
        )
        axes = list(grid.ravel())
        for extra in axes[len(modes):]:
            extra.set_visible(False)
    dashes = ("-", "--", "-.", ":")
    for k, (ax, m, colour) in enumerate(zip(axes, modes, colours, strict=False)):
        ds = trajectories[m]
        t = ds["time"].values
        phi = ds["inclination_angle"].values
        y = (_fold_for_plot(phi) if fold else phi) / np.pi
        style = dashes[k % len(dashes)] if layout == "single" else "-"
        ax.plot(t, y, style, color=colour, lw=1.5, label=f"{m}")
        if layout == "grid":
            ax.set_title(f"$M = {m}$", fontsize=9, pad=3)
    ylabel = r"inclination angle $\phi/\pi$"
    xlabel = r"strain $\dot\gamma t$"
    if layout == "single":
        ax0.set_xlabel(xlabel)
        ax0.set_ylabel(ylabel)
        ax0.legend(title="$M$", loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
        if fold:
            ax0.set_ylim(-0.5, 0.5)
        if title:
            ax0.set_title(title, fontsize=10)
    else:
        fig.supxlabel(xlabel, fontsize=10)
        fig.supylabel(ylabel, fontsize=10)
        if fold:
            axes[0].set_ylim(-0.5, 0.5)
        if title:
            fig.suptitle(title, fontsize=10)
    return fig


def _panel_label(ax: Axes, letter: str) -> None:
    ax.set_title(f"({letter})", loc="left", fontweight="bold", fontsize=10)


def plot_steady_comparison(
    eps: ArrayLike,
    simulated_D: ArrayLike,
    simulated_phi: ArrayLike,
    theory_D: ArrayLike,
    theory_phi: ArrayLike,
    *,
    theory_eps: ArrayLike | None = None,
    in_pi: bool = True,
    title: str | None = None,
) -> Figure:
    """Steady deformation D (a) and inclination angle (b) against eps (the paper's Fig. 2).

    Simulations are symbols at ``eps``; theory is a line, at ``theory_eps`` when given (a finer
    grid) and otherwise at ``eps``. Angles are in radians and drawn as phi/pi when ``in_pi``.
    Non-finite simulation values (failed runs) are left out.
    """
    e = np.asarray(eps, dtype=np.float64)
    te = e if theory_eps is None else np.asarray(theory_eps, dtype=np.float64)
    sim_d, sim_p = (np.asarray(v, dtype=np.float64) for v in (simulated_D, simulated_phi))
    th_d, th_p = (np.asarray(v, dtype=np.float64) for v in (theory_D, theory_phi))
    for name, arr, ref in (
        ("simulated_D", sim_d, e), ("simulated_phi", sim_p, e),
        ("theory_D", th_d, te), ("theory_phi", th_p, te),
    ):
        if arr.shape != ref.shape or arr.ndim != 1:
            raise ValueError(f"{name} must be 1-D with the shape {ref.shape} of its eps values")
    scale = np.pi if in_pi else 1.0
    order = np.argsort(te)
    fig, (ax_d, ax_p) = plt.subplots(1, 2, figsize=(8.4, 3.4), layout="constrained")
    for ax, sim, th in ((ax_d, sim_d, th_d), (ax_p, sim_p / scale, th_p / scale)):
        ok = np.isfinite(sim)
        ax.plot(te[order], th[order], "-", color="tab:blue", lw=1.5, label="theory")
        ax.plot(e[ok], sim[ok], "o", color="tab:red", mfc="none", mew=1.3, ms=5,
                label="simulation")
        ax.set_xlabel(r"$\epsilon$")
        ax.legend(loc="best")
    ax_d.set_ylabel("steady deformation $D$")
    ax_p.set_ylabel(r"steady inclination angle $\phi/\pi$" if in_pi
                    else r"steady inclination angle $\phi$ (rad)")
    _panel_label(ax_d, "a")
    _panel_label(ax_p, "b")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig
