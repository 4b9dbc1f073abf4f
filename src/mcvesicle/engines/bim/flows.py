"""Background flows u_inf(x, y), in units of a * shear_rate."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

FLOWS = ("shear", "extensional", "poiseuille", "none")


def add_background_velocity(kind: str, x: Array, y: Array, width: float, scale: float,
                            out: Array) -> None:
    """Add ``scale`` times the undisturbed flow at the points (x, y), (K, N) each, to
    ``out`` (K, 2N), stacked [u_x; u_y]:

    * ``shear``: u = (y, 0), the paper's flow (clockwise vorticity -1);
    * ``extensional``: u = (x, -y)/2, planar strain with the same strain rate as the shear;
    * ``poiseuille``: u = ((w/2)(1 - (y/w)^2), 0), a channel of half-width w whose wall shear
      rate is 1 (walls not modelled: the unbounded parabolic profile);
    * ``none``: fluid at rest (relaxation).
    """
    n = x.shape[-1]
    if kind == "shear":
        out[:, :n] += scale * y
    elif kind == "extensional":
        out[:, :n] += (0.5 * scale) * x
        out[:, n:] -= (0.5 * scale) * y
    elif kind == "poiseuille":
        out[:, :n] += (0.5 * scale * width) * (1.0 - (y / width) ** 2)
    elif kind != "none":
        raise ValueError(f"unknown flow '{kind}' (allowed: {', '.join(FLOWS)})")


def background_pressure(kind: str, x: Array, width: float) -> Array:
    """The undisturbed flow's pressure at points of abscissa x, in units of mu shear_rate,
    zero at x = 0: grad p = laplacian u, so zero for the linear flows and -x/w for the
    Poiseuille profile (u_xx + u_yy = -1/w)."""
    if kind == "poiseuille":
        return -np.asarray(x, dtype=float) / width
    if kind not in FLOWS:
        raise ValueError(f"unknown flow '{kind}' (allowed: {', '.join(FLOWS)})")
    return np.zeros_like(np.asarray(x, dtype=float))
