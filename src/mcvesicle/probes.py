"""The flow at fixed points outside the membranes (probes): velocity and pressure.

Outside the membranes the boundary-integral representation of :mod:`mcvesicle.stokes`
gives the disturbance of the background flow,

    u(x) = sum_j S_j[f_j](x) + D_j[q_j](x),      p(x) = sum_j P_S,j[f_j](x) + P_D,j[q_j](x),

with q_j = (1 - lambda_j) u_j and, for unit viscosity, r = x - y, rho = |r|, the pressures
that go with the Stokeslet and the stresslet kernels of :mod:`mcvesicle.stokes`,

    P_S[f](x) = 1/(2 pi) int_Gamma (r . f) / rho^2 ds_y,
    P_D[q](x) = 1/pi     int_Gamma ( -(q . n_y) / rho^2 + 2 (r . q)(r . n_y) / rho^4 ) ds_y

(each kernel pair solves grad p = laplacian u, div u = 0 away from y: ``tests/test_probes.py``
checks it symbolically). Each integral is the trapezoidal rule (the velocities by
:func:`mcvesicle.stokes.off_curve_sums`) on the curve and densities
resampled (FFT, exact for band-limited data) to the fewest 2^k N nodes that put the point
FAR of their spacings away: the close evaluation by upsampling, spectrally accurate at any
distance down to FAR h / MAX_UPSAMPLE (4e-5 for N 64 on a vesicle of radius 1). Points
nearer than that to a membrane, and points inside one, get NaN.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .close_evaluation import FAR
from .geometry import FASTMATH, Curve, points_inside, resample_fft
from .stokes import off_curve_sums

Array = NDArray[np.float64]

#: The most a curve is resampled for a point near it (2^14 N nodes): points nearer than
#: FAR h / MAX_UPSAMPLE to a membrane of spacing h are not evaluated (NaN).
MAX_UPSAMPLE = 2**14


@numba.njit(cache=True, fastmath=FASTMATH)
def _pressure_sums(tx: Array, ty: Array, x: Array, y: Array, dx: Array, dy: Array,
                   speed: Array, f: Array, q: Array, pressure: Array) -> None:
    """Add to pressure (M,) the trapezoidal P_S[f] + P_D[q] of one curve (n,) at the
    targets (tx, ty) (M,); f, q stacked (2n,)."""
    n = x.shape[0]
    h = 2.0 * np.pi / n
    for i in range(tx.shape[0]):
        p = 0.0
        for m in range(n):
            rx, ry = tx[i] - x[m], ty[i] - y[m]
            inv = 1.0 / (rx * rx + ry * ry)
            # P_S[f]: f ds = f s' d alpha
            p += (rx * f[m] + ry * f[n + m]) * speed[m] * inv / (2.0 * np.pi)
            # P_D[q]: n ds = (y', -x') d alpha
            rn = (rx * dy[m] - ry * dx[m]) * inv
            rq = (rx * q[m] + ry * q[n + m]) * inv
            p += (-(q[m] * dy[m] - q[n + m] * dx[m]) * inv + 2.0 * rq * rn) / np.pi
        pressure[i] += h * p


def layer_flow(curves: Curve, force: ArrayLike, q: ArrayLike | None, points: ArrayLike
               ) -> tuple[Array, Array]:
    """The velocity (M, 2) and pressure (M,) of sum_j S_j[f_j] + D_j[q_j] at points (M, 2)
    outside the curves (K, N), for densities force and q (K, 2N) stacked [x; y] (q None:
    no double layer); NaN at points inside a curve or nearer to one than its spacing
    times FAR / MAX_UPSAMPLE."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    f = np.atleast_2d(np.asarray(force, dtype=float))
    k, n = curves.x.reshape(-1, curves.n_points).shape
    xs, ys = curves.x.reshape(k, n), curves.y.reshape(k, n)
    qs = np.zeros_like(f) if q is None else np.atleast_2d(np.asarray(q, dtype=float))
    velocity, pressure = np.zeros((pts.shape[0], 2)), np.zeros(pts.shape[0])
    masked = np.zeros(pts.shape[0], dtype=bool)  # inside a curve, or too near one
    spacing = curves.speed.reshape(k, n).max(axis=-1) * (2.0 * np.pi / n)
    for j in range(k):
        inside = points_inside(pts, np.stack([xs[j], ys[j]], axis=-1))
        masked |= inside
        todo = ~inside
        upsample = 1
        while todo.any():
            if upsample > MAX_UPSAMPLE:
                masked |= todo
                break
            m = upsample * n
            curve = Curve.from_points(resample_fft(xs[j], m), resample_fft(ys[j], m))
            # FAR spacings from the nearest of these nodes: at least FAR - 1/(4 FAR) from
            # the curve itself (a node lies within half a spacing of its nearest point)
            least = np.sqrt(((pts[todo, None, 0] - curve.x) ** 2
                             + (pts[todo, None, 1] - curve.y) ** 2).min(axis=-1))
            at = np.flatnonzero(todo)[least >= FAR * spacing[j] / upsample]
            if at.size:
                fine_f = np.concatenate([resample_fft(f[j, :n], m), resample_fft(f[j, n:], m)])
                fine_q = np.concatenate([resample_fft(qs[j, :n], m),
                                         resample_fft(qs[j, n:], m)])
                tx, ty = np.ascontiguousarray(pts[at, 0]), np.ascontiguousarray(pts[at, 1])
                part_u, part_p = np.zeros((at.size, 2)), np.zeros(at.size)
                off_curve_sums(tx, ty, np.full(at.size, -1), curve.x[None], curve.y[None],
                               curve.dx[None], curve.dy[None], curve.speed[None],
                               fine_f[None], fine_q[None], np.zeros(1), part_u,
                               np.zeros((1, at.size), dtype=bool))
                _pressure_sums(tx, ty, curve.x, curve.y, curve.dx, curve.dy, curve.speed,
                               fine_f, fine_q, part_p)
                velocity[at] += part_u
                pressure[at] += part_p
                todo[at] = False
            upsample *= 2
    velocity[masked] = np.nan
    pressure[masked] = np.nan
    return velocity, pressure
