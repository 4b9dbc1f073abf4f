"""Compiled point-wise interpolation for the level-set engine (numba).

Profiled at 256^2, the transport spent most of its time in numpy temporaries of the
bicubic Hermite and bilinear gathers (:func:`.jet.hermite`, :func:`.fluid.velocity_at`):
one pass per point here, the same formulas.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@numba.njit(cache=True, inline="always")
def _basis(s: float) -> tuple[float, float, float, float, float, float, float, float]:
    s2 = s * s
    s3 = s2 * s
    return (2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2,
            6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s)


@numba.njit(cache=True)
def hermite_points(phi: Array, phi_x: Array, phi_y: Array, phi_xy: Array, h: float,
                   width: float, y0: float, x: Array, y: Array,
                   value: Array, gx: Array, gy: Array) -> None:
    """Bicubic Hermite interpolant and its gradient at flat points (see :func:`.jet.hermite`)."""
    ny1, nx = phi.shape
    ny = ny1 - 1
    for p in range(x.size):
        xs = (x[p] % width) / h
        ys = min(max((y[p] - y0) / h, 0.0), ny * (1 - 1e-12))
        i = min(int(xs), nx - 1)
        j = min(int(ys), ny - 1)
        s, t = xs - i, ys - j
        i1 = (i + 1) % nx
        bx = _basis(s)
        by = _basis(t)
        v = 0.0
        dx = 0.0
        dy = 0.0
        for a in range(2):
            ii = i if a == 0 else i1
            vx, sx, dvx, dsx = bx[2 * a], bx[2 * a + 1], bx[4 + 2 * a], bx[5 + 2 * a]
            for b in range(2):
                jj = j + b
                vy, sy, dvy, dsy = by[2 * b], by[2 * b + 1], by[4 + 2 * b], by[5 + 2 * b]
                f, fx, fy = phi[jj, ii], h * phi_x[jj, ii], h * phi_y[jj, ii]
                fxy = h * h * phi_xy[jj, ii]
                v += f * vx * vy + fx * sx * vy + fy * vx * sy + fxy * sx * sy
                dx += f * dvx * vy + fx * dsx * vy + fy * dvx * sy + fxy * dsx * sy
                dy += f * vx * dvy + fx * sx * dvy + fy * vx * dsy + fxy * sx * dsy
        value[p] = v
        gx[p] = dx / h
        gy[p] = dy / h


@numba.njit(cache=True)
def bilinear_points(field: Array, x0: float, hx: float, ys: Array, width: float, x: Array,
                    y: Array, value: Array, ddx: Array, ddy: Array) -> None:
    """Bilinear interpolant of field (len(ys), nx), periodic in x with uniform spacing hx
    from x0, on the rows ys (increasing, non-uniform); value and derivatives at the points."""
    nrows, nx = field.shape
    for p in range(x.size):
        sx = ((x[p] - x0) % width) / hx
        i = min(int(sx), nx - 1)
        s = sx - i
        i1 = (i + 1) % nx
        j = np.searchsorted(ys, y[p]) - 1
        j = min(max(j, 0), nrows - 2)
        hy = ys[j + 1] - ys[j]
        t = min(max((y[p] - ys[j]) / hy, 0.0), 1.0)
        f00, f10 = field[j, i], field[j, i1]
        f01, f11 = field[j + 1, i], field[j + 1, i1]
        value[p] = (1 - s) * (1 - t) * f00 + s * (1 - t) * f10 + (1 - s) * t * f01 + s * t * f11
        ddx[p] = ((1 - t) * (f10 - f00) + t * (f11 - f01)) / hx
        ddy[p] = ((1 - s) * (f01 - f00) + s * (f11 - f10)) / hy
