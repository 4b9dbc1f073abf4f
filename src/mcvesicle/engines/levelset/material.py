"""The material label carried on the grid, and its extension off the interface.

Status: a building block of the Eulerian engine (docs/levelset.md).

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
from .reinit import ClosedCurve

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
    """The field made constant along the normals of the zero set of ``level_set``."""
    curve = ClosedCurve(*zero_contour(grid, level_set, 4 * max(grid.nx, grid.ny)))
    x, y = grid.nodes()
    eps = 1e-3 * grid.h

    def at_closest(qx: Array, qy: Array) -> tuple[Array, Array, Array]:
        p, _ = curve.closest(qx, qy)
        value, gx, gy = hermite(grid, field, p[0], p[1])
        return (value.reshape(qx.shape), gx.reshape(qx.shape), gy.reshape(qx.shape))

    value = at_closest(x, y)[0]
    # Derivatives of the extended field by centred differences (it is smooth off the
    # medial axis): the value at x +- eps is the field at the closest point of x +- eps.
    east, west = at_closest(x + eps, y)[0], at_closest(x - eps, y)[0]
    north, south = at_closest(x, y + eps)[0], at_closest(x, y - eps)[0]
    ne, nw = at_closest(x + eps, y + eps)[0], at_closest(x - eps, y + eps)[0]
    se, sw = at_closest(x + eps, y - eps)[0], at_closest(x - eps, y - eps)[0]
    return Jet(value, (east - west) / (2 * eps), (north - south) / (2 * eps),
               (ne - nw - se + sw) / (4 * eps * eps))
