"""The zero contour of a jet level set, as points on the curve.

The level-set engine samples its membrane with it at every step (docs/levelset.md, One
step, item 1), and writes these points to its Trajectory as the boundary-integral engine
writes its own.

The contour is found on the bicubic Hermite interpolant H of the jet (:mod:`.jet`): rays
from an interior point (the centroid of the cells where phi < 0) at N equispaced polar
angles are bracketed on a fine radial sample and their zero is refined by Newton's method
along the ray with the exact derivative grad H . e. For a star-shaped interface this gives
points accurate to the interpolant (fourth order in h for a smooth phi); the points are
then spaced equally in arclength by the spectral tools of :mod:`mcvesicle.geometry`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ...errors import DegenerateShapeError
from ...geometry import Curve, interpolate_periodic, resample_equal_arclength
from .jet import Jet, NodeGrid, hermite

Array = NDArray[np.float64]


def zero_contour(grid: NodeGrid, jet: Jet, n_points: int, arclength: bool = True
                 ) -> tuple[Array, Array]:
    """(x, y) of n_points on {H = 0}, counter-clockwise (equal arclength by default)."""
    x, y = grid.nodes()
    inside = jet.phi < 0
    if not np.any(inside):
        raise DegenerateShapeError("the level set has no interior (phi >= 0 everywhere)")
    cx, cy = float(np.mean(x[inside])), float(np.mean(y[inside]))
    theta = 2 * np.pi * np.arange(n_points) / n_points
    ex, ey = np.cos(theta), np.sin(theta)
    # Bracket the first sign change along each ray.
    reach = 0.5 * min(grid.width, grid.ny * grid.h)
    # Radial samples a quarter cell apart: the interface crosses each ray once, and no two
    # crossings of a resolved interface are closer than a cell.
    radii = np.linspace(0.0, reach, 2 * max(grid.nx, grid.ny) + 1)[:, None]
    values = hermite(grid, jet, cx + radii * ex, cy + radii * ey)[0]
    change = (values[:-1] < 0) & (values[1:] >= 0)
    if not np.all(change.any(axis=0)):
        raise DegenerateShapeError("a ray from the interior does not cross the interface")
    k = np.argmax(change, axis=0)
    lo, hi = radii[k, 0], radii[k + 1, 0]
    r = 0.5 * (lo + hi)
    for _ in range(30):  # safeguarded Newton on H(c + r e) = 0
        value, gx, gy = hermite(grid, jet, cx + r * ex, cy + r * ey)
        lo = np.where(value < 0, r, lo)
        hi = np.where(value >= 0, r, hi)
        slope = gx * ex + gy * ey
        step = np.where(slope > 0, value / np.where(slope > 0, slope, 1.0), 0.0)
        r_new = r - step
        bad = (r_new <= lo) | (r_new >= hi) | (slope <= 0)
        r_new = np.where(bad, 0.5 * (lo + hi), r_new)
        if np.max(np.abs(r_new - r)) < 1e-14 * reach:
            r = r_new
            break
        r = r_new
    px, py = cx + r * ex, cy + r * ey
    if not arclength:
        return px, py
    alpha = resample_equal_arclength(Curve.from_points(px, py), n_points)
    return interpolate_periodic(px, alpha), interpolate_periodic(py, alpha)
