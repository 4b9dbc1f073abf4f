"""Background flows u_inf(x, y), in units of a * shear_rate."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

FLOWS = ("shear", "extensional", "poiseuille", "none")


def background_velocity(
    kind: str, x: Array, y: Array, width: float = 5.0
) -> tuple[Array, Array]:
    """The undisturbed flow at the points (x, y).

    * ``shear``: u = (y, 0), the paper's flow (clockwise vorticity -1);
    * ``extensional``: u = (x, -y)/2, planar strain with the same strain rate as the shear;
    * ``poiseuille``: u = ((w/2)(1 - (y/w)^2), 0), a channel of half-width w whose wall shear
      rate is 1 (walls not modelled: the unbounded parabolic profile);
    * ``none``: fluid at rest (relaxation).
    """
    if kind == "shear":
        return y.copy(), np.zeros_like(y)
    if kind == "extensional":
        return 0.5 * x, -0.5 * y
    if kind == "none":
        return np.zeros_like(x), np.zeros_like(y)
    if kind == "poiseuille":
        return 0.5 * width * (1.0 - (y / width) ** 2), np.zeros_like(y)
    raise ValueError(f"unknown flow '{kind}' (allowed: {', '.join(FLOWS)})")
