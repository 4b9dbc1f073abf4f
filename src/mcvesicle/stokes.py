"""Free-space Stokes single- and double-layer potentials on closed curves, spectrally
accurate: the operators the boundary-integral engine solves with and the level-set engine
preconditions with.

Setting. The curve Gamma is sampled at N points (N even) equispaced in a periodic parameter
``alpha_j = 2 pi j / N`` and traversed counter-clockwise, so that ``Curve.normal``
``n = (t_y, -t_x)`` points outward and the curvature H is positive on a circle. The outer
viscosity is 1; ``r = x - y`` (target minus source), ``rho = |r|``, ``h = 2 pi / N`` and
``s'_j = |dX/dalpha|(alpha_j)`` (``Curve.speed``).

Operators (kernels per unit arclength of the source point y)::

    S[f](x) = 1/(4 pi) int_Gamma ( -log rho I + r r^T / rho^2 ) f(y) ds_y
    D[q](x) = 1/pi     int_Gamma ( r . n_y ) r r^T / rho^4     q(y) ds_y

S is the velocity of a force density f per unit length acting on a fluid of unit viscosity
(the 2D Stokeslet). On Gamma, D is understood as its principal value; its kernel is smooth
there, with diagonal limit ``-(H / (2 pi)) t t^T`` (expand ``r = -X' d + X'' d^2/2`` about the
source, d = alpha_y - alpha_x: ``r . n_y = (X'' . n) d^2 / 2 = -H s'^2 d^2 / 2`` and
``r r^T / rho^4 = t t^T / (s'^2 d^2)``).

Sign conventions and jump relations (all verified in ``tests/test_stokes.py``):

* ``f`` is the force per unit length that the membrane exerts on the fluid, i.e. minus the
  jump of the fluid traction: ``f = sigma_in n - sigma_out n``. For a drop with tension gamma
  this is ``f = -gamma H n`` (pointing inwards).
* ``S[f]`` is continuous across Gamma; its traction jumps by ``sigma_out n - sigma_in n = -f``.
* ``D[q]`` jumps: ``D_out[q] = D[q] + q/2`` and ``D_in[q] = D[q] - q/2`` (limits from the
  exterior / interior, D the principal value on Gamma). For a rigid-body field
  ``q = U + omega (-y, x)``: ``D_in[q] = -q``, ``D_out[q] = 0``, hence ``D[q] = -q/2`` on Gamma.
* With these, the interior (viscosity lam) and exterior (viscosity 1) Lorentz representations
  add up to the interface equation

      ((1 + lam)/2) u - (1 - lam) D[u] = u_inf + S[f]   on Gamma,

  which for lam = 1 is ``u = u_inf + S[f]``.

Discretisation. S uses Kress's product quadrature for the logarithm: with
``L_ij = log(4 sin^2((alpha_i - alpha_j)/2))``,

    S_ij = s'_j/(4 pi) [ -(1/2) (R_ij + h log(rho_ij^2 / e^{L_ij})) I + h r r^T / rho^2 ]_ij,

where R are the weights of :func:`kress_weights`; on the diagonal ``log(rho^2 / e^L)`` is
replaced by its limit ``log(s'_i^2)`` and ``r r^T / rho^2`` by ``t t^T``. D uses the trapezoidal
rule, ``D_ij = (h/pi) (r . n_j) r r^T / rho^4 s'_j``, with diagonal ``-(h/(2 pi)) H_i s'_i t t^T``.
Both are spectrally accurate for smooth Gamma and densities.

Layout. A vector density on Gamma is stacked as ``[q_x; q_y]`` along the last axis, shape
``(..., 2N)`` (first the N x-components, then the N y-components); matrices are
``(..., 2N, 2N)`` and act on that layout. A leading batch axis ``(K, N)`` of the curve gives a
batch of K independent operators. Off-surface targets are ``(..., M, 2)`` arrays of points and
the velocities returned there have the same shape.
"""

from __future__ import annotations

from functools import lru_cache

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .geometry import FASTMATH, Curve

Array = NDArray[np.float64]

__all__ = [
    "apply_double_layer",
    "apply_single_layer",
    "double_layer_kernel",
    "double_layer_matrix",
    "evaluate_double_layer_off",
    "evaluate_single_layer_off",
    "interface_operator",
    "kress_weights",
    "log_split",
    "off_curve_matrices",
    "off_curve_rows",
    "single_layer_kernel",
    "single_layer_matrix",
    "split_components",
    "stack_components",
]


def stack_components(qx: ArrayLike, qy: ArrayLike) -> Array:
    """Stack components (..., N), (..., N) into the density layout [q_x; q_y] of shape (..., 2N)."""
    return np.concatenate([np.asarray(qx, dtype=float), np.asarray(qy, dtype=float)], axis=-1)


def split_components(q: ArrayLike) -> tuple[Array, Array]:
    """Inverse of :func:`stack_components`: (..., 2N) -> (q_x, q_y), each (..., N)."""
    q = np.asarray(q, dtype=float)
    n = q.shape[-1] // 2
    return q[..., :n], q[..., n:]


def _circulant(first_column: Array) -> Array:
    """The circulant matrix C_ij = c_{(i - j) mod N} of a vector c."""
    n = first_column.shape[-1]
    idx = np.arange(n)
    return first_column[(idx[:, None] - idx[None, :]) % n]


@lru_cache(maxsize=64)
def _kress_column(n: int) -> Array:
    """First column c_k = R(2 pi k / N) of the Kress weights (R as in :func:`kress_weights`)."""
    if n < 4 or n % 2:
        raise ValueError(f"Kress quadrature needs an even number of points >= 4, got {n}")
    m = np.arange(n // 2 + 1, dtype=float)
    coeff = np.zeros(n // 2 + 1)
    coeff[1:] = -2.0 * np.pi / m[1:]  # rfft-normalised symbol; the Nyquist term gets -2 pi/(N/2)
    column = np.fft.irfft(coeff, n=n)
    column.setflags(write=False)
    return column


@lru_cache(maxsize=64)
def log_split(n: int) -> Array:
    """A = R - h L off the diagonal, A_ii = R_ii: the parameter-only part of the log term."""
    h = 2.0 * np.pi / n
    k = np.arange(n)
    log4sin2 = np.zeros(n)
    log4sin2[1:] = np.log(4.0 * np.sin(np.pi * k[1:] / n) ** 2)
    a = _circulant(_kress_column(n) - h * log4sin2)
    a.setflags(write=False)
    return a


def kress_weights(n: int) -> Array:
    """Kress weights R_ij for int_0^{2 pi} log(4 sin^2((t_i - tau)/2)) phi(tau) dtau.

    ``sum_j R_ij phi(t_j)`` is exact for trigonometric polynomials of degree <= N/2, with
    ``t_j = 2 pi j / N``, ``R_ij = R(t_i - t_j)`` and
    ``R(t) = -(4 pi/N) sum_{m=1}^{N/2-1} cos(m t)/m - (4 pi/N^2) cos(N t/2)``
    (Kress, Linear Integral Equations, sec. 12.3). N must be even.
    """
    return _circulant(_kress_column(n))


def single_layer_matrix(curve: Curve) -> Array:
    """Matrix (..., 2N, 2N) of S on Gamma acting on [f_x; f_y] (Kress + trapezoid, see module).

    S_ij = s'_j/(4 pi) [ -(1/2)(R_ij - h L_ij + h log rho_ij^2) I + h r_ij r_ij^T / rho_ij^2 ],
    with diagonal limits log rho_ii^2 - L_ii -> log s'_i^2 and r r^T/rho^2 -> t_i t_i^T.
    The bracket is symmetric in (i, j), so each pair is computed once (compiled: this runs
    every time step).
    """
    n = curve.n_points
    batch = curve.x.shape[:-1]
    flat = [np.ascontiguousarray(a).reshape(-1, n)
            for a in (curve.x, curve.y, curve.dx, curve.dy, curve.speed)]
    out = np.empty((flat[0].shape[0], 2 * n, 2 * n))
    single_layer_kernel(*flat, log_split(n), out)
    return out.reshape(*batch, 2 * n, 2 * n)


@numba.njit(cache=True)
def single_layer_kernel(x: Array, y: Array, dx: Array, dy: Array, speed: Array,
                        log_split: Array, out: Array) -> None:
    """out = S (K, 2N, 2N) of :func:`single_layer_matrix` from the curves' rows (K, N) and
    :func:`log_split` (N); compiled, so other compiled code calls it directly."""
    k, n = x.shape
    h = 2.0 * np.pi / n
    for c in range(k):
        w = speed[c] / (4.0 * np.pi)
        for i in range(n):
            for j in range(i, n):
                if i == j:
                    rx, ry = dx[c, i], dy[c, i]
                else:
                    rx, ry = x[c, i] - x[c, j], y[c, i] - y[c, j]
                r2 = rx * rx + ry * ry
                iso = -0.5 * (log_split[i, j] + h * np.log(r2))
                gxx = iso + h * rx * rx / r2
                gxy = h * rx * ry / r2
                gyy = iso + h * ry * ry / r2
                out[c, i, j], out[c, n + i, n + j] = gxx * w[j], gyy * w[j]
                out[c, i, n + j] = out[c, n + i, j] = gxy * w[j]
                out[c, j, i], out[c, n + j, n + i] = gxx * w[i], gyy * w[i]
                out[c, j, n + i] = out[c, n + j, i] = gxy * w[i]


def double_layer_matrix(curve: Curve) -> Array:
    """Matrix (..., 2N, 2N) of the principal-value D on Gamma acting on [q_x; q_y] (trapezoid).

    D_ij = (h/pi) (r_ij . n_j) s'_j r_ij r_ij^T / rho_ij^4, diagonal -(h/(2 pi)) H_i s'_i t_i t_i^T
    (one compiled pass over the node pairs).
    """
    n = curve.n_points
    batch = curve.x.shape[:-1]
    flat = [np.ascontiguousarray(a).reshape(-1, n)
            for a in (curve.x, curve.y, curve.dx, curve.dy, curve.speed, curve.curvature)]
    out = np.empty((flat[0].shape[0], 2 * n, 2 * n))
    double_layer_kernel(*flat, out)
    return out.reshape(*batch, 2 * n, 2 * n)


@numba.njit(cache=True)
def double_layer_kernel(x: Array, y: Array, dx: Array, dy: Array, speed: Array,
                        curvature: Array, out: Array) -> None:
    """out = D (K, 2N, 2N) of :func:`double_layer_matrix` from the curves' rows (K, N);
    compiled, so other compiled code calls it directly."""
    k, n = x.shape
    h = 2.0 * np.pi / n
    for c in range(k):
        for i in range(n):
            for j in range(n):
                if i == j:  # the limit: r -> X'_i, (r . n) s' / rho^4 -> -H s' / (2 s'^2)
                    rx, ry = dx[c, i], dy[c, i]
                    r2 = rx * rx + ry * ry
                    w = -(h / (2.0 * np.pi)) * curvature[c, i] * speed[c, i] / r2
                else:
                    rx, ry = x[c, i] - x[c, j], y[c, i] - y[c, j]
                    r2 = rx * rx + ry * ry
                    w = (h / np.pi) * (rx * dy[c, j] - ry * dx[c, j]) / (r2 * r2)
                out[c, i, j] = w * rx * rx
                out[c, i, n + j] = out[c, n + i, j] = w * rx * ry
                out[c, n + i, n + j] = w * ry * ry


@lru_cache(maxsize=64)
def _identity(n: int) -> Array:
    eye = np.eye(n)
    eye.setflags(write=False)
    return eye


def interface_operator(curve: Curve, viscosity_ratio: ArrayLike) -> Array | None:
    """A = ((1 + lam)/2) I - (1 - lam) D, (K, 2N, 2N), of the interface equation
    A u = u_inf + S[f] (the module docstring) for viscosity ratios lam (K,); None when every
    lam is 1, where A = I."""
    lam = np.asarray(viscosity_ratio, dtype=float).reshape(-1)
    if (lam == 1.0).all():
        return None
    n2 = 2 * curve.n_points
    return np.asarray((0.5 * (1.0 + lam))[:, None, None] * _identity(n2) - (1.0 - lam)[
        :, None, None] * double_layer_matrix(curve), dtype=np.float64)


def _matvec(matrix: Array, q: ArrayLike) -> Array:
    q = np.asarray(q, dtype=float)
    if q.shape[-1] != matrix.shape[-1]:
        raise ValueError(f"density must have last axis 2N = {matrix.shape[-1]}, got {q.shape}")
    return np.matmul(matrix, q[..., None])[..., 0]


def apply_single_layer(curve: Curve, f: ArrayLike) -> Array:
    """S[f] on Gamma for a density f stacked as (..., 2N); returns (..., 2N)."""
    return _matvec(single_layer_matrix(curve), f)


def apply_double_layer(curve: Curve, q: ArrayLike) -> Array:
    """Principal-value D[q] on Gamma for q stacked as (..., 2N); returns (..., 2N)."""
    return _matvec(double_layer_matrix(curve), q)


def _off_pairs(curve: Curve, targets: ArrayLike) -> tuple[Array, Array, Array]:
    """r = x_m - X_j for targets (..., M, 2) and nodes: rx, ry, rho^2 of shape (..., M, N)."""
    targets = np.asarray(targets, dtype=float)
    if targets.shape[-1] != 2:
        raise ValueError(f"targets must have shape (..., M, 2), got {targets.shape}")
    rx = targets[..., :, 0, None] - curve.x[..., None, :]
    ry = targets[..., :, 1, None] - curve.y[..., None, :]
    r2 = rx * rx + ry * ry
    if np.any(r2 == 0.0):
        raise ValueError("a target point coincides with a node of the curve")
    return rx, ry, r2


@numba.njit(cache=True, fastmath=FASTMATH)
def off_curve_rows(tx: Array, ty: Array, source: NDArray[np.intp], x: Array, y: Array,
                   dx: Array, dy: Array, speed: Array, with_double: bool, single: Array,
                   double: Array, least: Array) -> None:
    """For each target p (tx, ty) (P,) the trapezoidal S and (if ``with_double``) D rows
    (P, 2, 2n) from the nodes of its own curve ``source[p]`` of the batch (x, y, ...)
    (K, n), on the stacked density layout (``evaluate_*_off``'s sums: row 0 the x
    component, row 1 the y), and in least (P,) its least squared distance to those nodes."""
    n = x.shape[1]
    w_s = 1.0 / (2.0 * n)  # (2 pi / N) / (4 pi)
    w_d = 2.0 / n  # (2 pi / N) / pi
    for p in range(tx.shape[0]):
        j = source[p]
        best = np.inf
        for b in range(n):
            rx, ry = tx[p] - x[j, b], ty[p] - y[j, b]
            r2 = rx * rx + ry * ry
            best = min(best, r2)
            a = w_s * speed[j, b]
            log_r = -0.5 * np.log(r2)
            xx, xy, yy = rx * rx / r2, rx * ry / r2, ry * ry / r2
            single[p, 0, b] = a * (log_r + xx)
            single[p, 0, n + b] = single[p, 1, b] = a * xy
            single[p, 1, n + b] = a * (log_r + yy)
            if not with_double:
                continue
            c = w_d * (rx * dy[j, b] - ry * dx[j, b]) / r2
            double[p, 0, b] = c * xx
            double[p, 0, n + b] = double[p, 1, b] = c * xy
            double[p, 1, n + b] = c * yy
        least[p] = best


@numba.njit(cache=True, fastmath=FASTMATH)
def off_curve_sums(tx: Array, ty: Array, owner: NDArray[np.int64], x: Array, y: Array,
                   dx: Array, dy: Array, speed: Array, force: Array, q: Array, thresh: Array,
                   out: Array, near: NDArray[np.bool_], single: bool = True) -> None:
    """Add to out (M, 2) the trapezoidal S_j[f_j] + D_j[q_j] (S only if ``single``) of
    every curve j of a batch (K, N) at the targets (tx, ty) (M,), skipping each target's
    own curve (``owner``, -1: none), and mark in near (K, M) the targets within thresh_j of
    j's nodes instead (their sums are dropped: one pass finds the distance and the sums).
    Densities force, q (K, 2N) stacked."""
    k, n = x.shape
    w_s = 1.0 / (2.0 * n)  # (2 pi / N) / (4 pi)
    w_d = 2.0 / n  # (2 pi / N) / pi
    for j in range(k):
        limit = thresh[j] * thresh[j]
        for i in range(tx.shape[0]):
            if owner[i] == j:
                continue
            best = np.inf
            ux = 0.0
            uy = 0.0
            for m in range(n):
                rx = tx[i] - x[j, m]
                ry = ty[i] - y[j, m]
                r2 = rx * rx + ry * ry
                best = min(best, r2)
                inv = 1.0 / r2
                c = w_d * (rx * dy[j, m] - ry * dx[j, m]) * (rx * q[j, m] + ry * q[j, n + m]) * (
                    inv * inv)
                ux += c * rx
                uy += c * ry
                if single:
                    gx = force[j, m] * speed[j, m] * w_s
                    gy = force[j, n + m] * speed[j, m] * w_s
                    proj = (rx * gx + ry * gy) * inv
                    log_r = -0.5 * np.log(r2)
                    ux += log_r * gx + rx * proj
                    uy += log_r * gy + ry * proj
            if best < limit:
                near[j, i] = True
            else:
                out[i, 0] += ux
                out[i, 1] += uy


def off_curve_matrices(curve: Curve, targets: ArrayLike) -> tuple[Array, Array]:
    """The matrices (2M, 2N) of :func:`evaluate_single_layer_off` and
    :func:`evaluate_double_layer_off` from one curve's densities to targets (M, 2)."""
    t = np.asarray(targets, dtype=float).reshape(-1, 2)
    m, n = t.shape[0], curve.n_points
    single, double = np.empty((m, 2, 2 * n)), np.empty((m, 2, 2 * n))
    off_curve_rows(np.ascontiguousarray(t[:, 0]), np.ascontiguousarray(t[:, 1]),
                   np.zeros(m, dtype=np.intp), curve.x[None], curve.y[None], curve.dx[None],
                   curve.dy[None], curve.speed[None], True, single, double, np.empty(m))
    return (single.transpose(1, 0, 2).reshape(2 * m, 2 * n),
            double.transpose(1, 0, 2).reshape(2 * m, 2 * n))


def evaluate_single_layer_off(curve: Curve, f: ArrayLike, targets: ArrayLike) -> Array:
    """S[f] at points off Gamma by the trapezoidal rule; f (..., 2N), targets/result (..., M, 2).

    u(x_m) = h/(4 pi) sum_j ( -(1/2) log rho_mj^2 I + r r^T / rho^2 ) f_j s'_j. Spectrally
    accurate only for targets farther than a few spacings h s' from Gamma.
    """
    n = curve.n_points
    fx, fy = split_components(f)
    rx, ry, r2 = _off_pairs(curve, targets)
    ws = (2.0 * np.pi / n) / (4.0 * np.pi) * curve.speed
    gx, gy = (fx * ws)[..., None, :], (fy * ws)[..., None, :]
    proj = (rx * gx + ry * gy) / r2
    log_r = -0.5 * np.log(r2)
    ux = (log_r * gx + rx * proj).sum(axis=-1)
    uy = (log_r * gy + ry * proj).sum(axis=-1)
    return np.stack([ux, uy], axis=-1)


def evaluate_double_layer_off(curve: Curve, q: ArrayLike, targets: ArrayLike) -> Array:
    """D[q] at points off Gamma by the trapezoidal rule; q (..., 2N), targets/result (..., M, 2).

    u(x_m) = (h/pi) sum_j (r_mj . n_j) r r^T / rho^4 q_j s'_j; this is the limit-free value
    (D_in = D - q/2 near Gamma from inside, D_out = D + q/2 from outside). Spectrally accurate
    only for targets farther than a few spacings h s' from Gamma.
    """
    n = curve.n_points
    qx, qy = split_components(q)
    rx, ry, r2 = _off_pairs(curve, targets)
    rn_s = rx * curve.dy[..., None, :] - ry * curve.dx[..., None, :]  # (r . n_j) s'_j
    c = (2.0 / n) * rn_s * (rx * qx[..., None, :] + ry * qy[..., None, :]) / (r2 * r2)
    return np.stack([(c * rx).sum(axis=-1), (c * ry).sum(axis=-1)], axis=-1)
