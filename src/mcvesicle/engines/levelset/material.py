"""The material label carried on the grid, and its extension off the interface.

The level-set engine carries its membrane's material labels with it (docs/levelset.md).

The boundary-integral engine evaluates B/<B> and a H~ at a membrane point from its label
theta0, the point's polar angle at t = 0. The Eulerian engine carries the same label as
two smooth fields, c = cos theta0 and s = sin theta0 (no branch cut), each as a jet
advected by :func:`.jet.advect` like the level set. Transport is exact along
characteristics, but off the interface the fields only matter through their values at the
interface. :func:`extend` therefore resets them to be constant along normals: every node
takes the value at its closest point on the zero set, the same construction as
:mod:`.reinit`. The label at a point of the interface is then atan2(s, c).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .contour import zero_contour
from .jet import Jet, NodeGrid, hermite
from .reinit import BAND_CELLS, ClosedCurve

Array = NDArray[np.float64]


def label_jets(grid: NodeGrid, centre: tuple[float, float]) -> tuple[Jet, Jet]:
    """Jets of cos theta0 and sin theta0 for the polar angle theta0 about ``centre``.

    theta0 = atan2(y - yc, x - xc); its cosine and sine are (x - xc)/r and (y - yc)/r.
    """
    x, y = grid.nodes()
    dx, dy = x - centre[0], y - centre[1]
    r2 = np.maximum(dx * dx + dy * dy, (1e-3 * grid.h) ** 2)
    r = np.sqrt(r2)
    r3 = r2 * r
    cos = Jet(dx / r, dy * dy / r3, -dx * dy / r3, _cos_xy(dx, dy, r))
    sin = Jet(dy / r, -dx * dy / r3, dx * dx / r3, _sin_xy(dx, dy, r))
    return cos, sin


def _cos_xy(dx: Array, dy: Array, r: Array) -> Array:
    """d^2/dx dy of dx/r = -dy (r^2 - 3 dx^2) / r^5."""
    return -dy * (r * r - 3 * dx * dx) / r**5


def _sin_xy(dx: Array, dy: Array, r: Array) -> Array:
    """d^2/dx dy of dy/r = -dx (r^2 - 3 dy^2) / r^5."""
    return -dx * (r * r - 3 * dy * dy) / r**5


def extend(grid: NodeGrid, level_set: Jet, field: Jet) -> Jet:
    """The field made constant along the normals of the zero set of ``level_set``.

    Nodes within :data:`.reinit.BAND_CELLS` cells of the interface take the value at their
    closest point (with derivatives by centred differences); farther out, where the field
    is never read, the value at the nearest sample of the interface and zero derivatives.
    """
    curve = ClosedCurve(*zero_contour(grid, level_set, 4 * max(grid.nx, grid.ny)))
    x, y = grid.nodes()
    eps = 1e-3 * grid.h
    q = np.stack([x.ravel(), y.ravel()], axis=-1)
    d_sample, index = curve.tree.query(q)
    near = d_sample < BAND_CELLS * grid.h
    sample_values = hermite(grid, field, curve.samples[:, 0], curve.samples[:, 1])[0]
    value = sample_values[index]
    gx, gy, gxy = (np.zeros_like(value) for _ in range(3))
    xs, ys = x.ravel()[near], y.ravel()[near]

    def at_closest(qx: Array, qy: Array) -> Array:
        p, _ = curve.closest(qx, qy)
        return hermite(grid, field, p[0], p[1])[0]

    value[near] = at_closest(xs, ys)
    # Derivatives of the extended field by centred differences (it is smooth off the
    # medial axis): the value at x +- eps is the field at the closest point of x +- eps.
    east, west = at_closest(xs + eps, ys), at_closest(xs - eps, ys)
    north, south = at_closest(xs, ys + eps), at_closest(xs, ys - eps)
    ne, nw = at_closest(xs + eps, ys + eps), at_closest(xs - eps, ys + eps)
    se, sw = at_closest(xs + eps, ys - eps), at_closest(xs - eps, ys - eps)
    # The closest point jumps across the medial axis, where these differences are of order
    # 1/eps. The labels are bounded by 1, so slopes beyond 2/h (4/h^2 for the cross
    # derivative) are not resolved anyway: bounding them keeps the Hermite interpolant
    # next to such nodes within O(1) of the values, and leaves the interface untouched.
    bound = 2.0 / grid.h
    gx[near] = np.clip((east - west) / (2 * eps), -bound, bound)
    gy[near] = np.clip((north - south) / (2 * eps), -bound, bound)
    gxy[near] = np.clip((ne - nw - se + sw) / (4 * eps * eps), -2 * bound / grid.h,
                        2 * bound / grid.h)
    return Jet(*(a.reshape(x.shape) for a in (value, gx, gy, gxy)))
