"""An observed series (inclination angle or pressure) against the model fitted to it."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from .style import plt


def plot_fit(tau: ArrayLike, observed: ArrayLike, fitted: ArrayLike, title: str = "",
             summary: str = "", series: str = "inclination_angle") -> Figure:
    """Data (dots) and fitted model (line) against strain, residual below: the angle over pi
    (``fitted`` on the same branch as the data: the residual is taken modulo pi) or, with
    ``series = "pressure"``, the pressure at the probe."""
    angle = series == "inclination_angle"
    tau, observed, fitted = (np.asarray(v, dtype=float) for v in (tau, observed, fitted))
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 4.8), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 1]})
    scale = np.pi if angle else 1.0
    top.plot(tau, observed / scale, ".", ms=2.5, color="0.45", label="data")
    top.plot(tau, fitted / scale, "-", lw=1.5, color="C3", label="fit")
    top.set_ylabel(r"inclination angle $\phi/\pi$" if angle
                   else r"pressure at the probe $p/(\mu\dot\gamma)$")
    top.legend(loc="best")
    if title:
        top.set_title(title, fontsize=10)
    if summary:
        top.text(0.01, 0.02, summary, transform=top.transAxes, fontsize=8, va="bottom")
    residual = np.degrees(observed - fitted) if angle else observed - fitted
    bottom.plot(tau, residual, ".", ms=2, color="0.3")
    bottom.axhline(0.0, color="C3", lw=1)
    bottom.set_ylabel("residual (deg)" if angle else "residual")
    bottom.set_xlabel(r"strain $\dot\gamma t$")
    return fig
