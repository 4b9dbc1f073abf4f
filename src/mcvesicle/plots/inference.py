"""An observed inclination-angle series against the model fitted to it."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from .style import plt


def plot_fit(tau: ArrayLike, observed: ArrayLike, fitted: ArrayLike, title: str = "",
             summary: str = "") -> Figure:
    """Data (dots) and fitted model (line), angle over pi against strain, residual below.

    ``fitted`` is the model on the same branch as the data (the residual is taken modulo
    pi, so both are drawn on one continuous branch).
    """
    tau, observed, fitted = (np.asarray(v, dtype=float) for v in (tau, observed, fitted))
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 4.8), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 1]})
    top.plot(tau, observed / np.pi, ".", ms=2.5, color="0.45", label="data")
    top.plot(tau, fitted / np.pi, "-", lw=1.5, color="C3", label="fit")
    top.set_ylabel(r"inclination angle $\phi/\pi$")
    top.legend(loc="best")
    if title:
        top.set_title(title, fontsize=10)
    if summary:
        top.text(0.01, 0.02, summary, transform=top.transAxes, fontsize=8, va="bottom")
    bottom.plot(tau, np.degrees(observed - fitted), ".", ms=2, color="0.3")
    bottom.axhline(0.0, color="C3", lw=1)
    bottom.set_ylabel("residual (deg)")
    bottom.set_xlabel(r"strain $\dot\gamma t$")
    return fig
