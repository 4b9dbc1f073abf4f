"""Membrane snapshots coloured by the bending stiffness (the paper's Fig. 4)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from .style import failure, plt


def _softest_pair(bending: np.ndarray) -> tuple[int, int]:
    """Indices of the two softest points on opposite halves of the membrane (M = 2 domains)."""
    n = bending.size
    i = int(np.argmin(bending))
    opposite = (i + n // 4 + np.arange(n // 2)) % n
    j = int(opposite[np.argmin(bending[opposite])])
    return i, j


def plot_snapshots(
    ds: xr.Dataset,
    times: Sequence[float] | np.ndarray,
    *,
    magnify: float = 1.0,
    title: str | None = None,
) -> Figure:
    """Shapes at the given strains, coloured by B/<B>, with a line joining the softest points.

    ``magnify`` scales the deviation from the circle (nearly circular shapes are otherwise
    indistinguishable by eye); the caption states it when it is not 1, and when the run
    failed.
    """
    fig, axes = plt.subplots(1, len(times), figsize=(1.6 * len(times), 2.0), squeeze=False)
    bmin, bmax = float(ds["bending"].min()), float(ds["bending"].max())
    if bmax - bmin < 1e-12:
        bmin, bmax = bmin - 0.5, bmax + 0.5
    norm = plt.Normalize(bmin, bmax)
    for ax, t in zip(axes[0], times, strict=True):
        k = int(np.argmin(np.abs(ds["time"].values - t)))
        x, y = ds["x"].values[k], ds["y"].values[k]
        cx, cy = x.mean(), y.mean()
        r, th = np.hypot(x - cx, y - cy), np.arctan2(y - cy, x - cx)
        r = 1.0 + magnify * (r - 1.0)
        x, y = r * np.cos(th), r * np.sin(th)
        pts = np.stack([np.append(x, x[0]), np.append(y, y[0])], axis=1)
        segs = np.stack([pts[:-1], pts[1:]], axis=1)
        bend = ds["bending"].values[k]
        lc = LineCollection(list(segs), cmap="viridis_r", norm=norm, linewidths=3)
        lc.set_array(bend)
        ax.add_collection(lc)
        i, j = _softest_pair(bend)
        ax.plot([x[i], x[j]], [y[i], y[j]], "k-", lw=0.8)
        ax.set_xlim(-1.6, 1.6)
        ax.set_ylim(-1.6, 1.6)
        ax.set_aspect("equal")
        ax.axis("off")
        ax.set_title(rf"$\tau$ = {ds['time'].values[k]:.2f}", fontsize=8)
    cbar = fig.colorbar(lc, ax=list(axes[0]), shrink=0.8, pad=0.02)
    cbar.set_label(r"$B/\langle B\rangle$")
    notes = [f"deviation from the circle magnified x{magnify:g}"] if magnify != 1.0 else []
    if failure(ds) is not None:
        notes.append(f"run {failure(ds)}")
    if title or notes:
        note = f" ({'; '.join(notes)})" if notes else ""
        fig.suptitle(((title or "") + note).lstrip(), fontsize=9, y=1.04)
    return fig
