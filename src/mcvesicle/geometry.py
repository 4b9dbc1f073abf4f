"""Spectral geometry of closed plane curves (no fluid knowledge).

A curve is sampled at N points ``(x_j, y_j)``, equispaced in a periodic parameter
``alpha_j = 2 pi j / N`` and traversed counter-clockwise. Derivatives in ``alpha`` are
computed by FFT, and integrals by the trapezoidal rule, which is spectrally accurate for
smooth periodic integrands. Every function accepts a leading batch axis: arrays of shape
``(..., N)`` are treated as independent curves along the last axis.

Conventions follow the paper (appendix E): the outward normal is the tangent rotated
clockwise, the curvature ``H = s . dn/ds`` is positive on a counter-clockwise circle, and
the inclination angle is that of the long axis of the ellipse with the same inertia tensor
(eq. (E 25) ``eq:InertiaTensor``, eq. (E 26) ``eq:ddef``, eq. (3.32) ``eqn:incAngle``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from .errors import DegenerateShapeError

Array = NDArray[np.float64]


def fourier_derivative(f: ArrayLike, order: int = 1) -> Array:
    """Spectral derivative d^order f / d alpha^order of periodic samples along the last axis.

    For odd orders the Nyquist coefficient is dropped so that real input gives real output
    and the operator stays skew-adjoint.
    """
    f = np.asarray(f, dtype=float)
    n = f.shape[-1]
    if order == 0:
        return f.copy()
    k = np.fft.fftfreq(n, d=1.0 / n)
    if order % 2 == 1 and n % 2 == 0:
        k = k.copy()
        k[n // 2] = 0.0
    return np.fft.irfft(np.fft.rfft(f, axis=-1) * (1j * k[: n // 2 + 1]) ** order, n=n, axis=-1)


#: Up to this many points, derivatives are taken by compiled products with the dense
#: spectral differentiation matrices, which cost less than FFTs at these sizes (per-call
#: overhead); above, by FFT.
DENSE_DERIVATIVES_MAX = 256


@lru_cache(maxsize=32)
def derivative_matrices(n: int) -> Array:
    """[D1^T | D2^T], (N, 2N): the exact matrices of fourier_derivative of orders 1 and 2."""
    eye = np.eye(n)
    mats = np.concatenate([fourier_derivative(eye, 1), fourier_derivative(eye, 2)], axis=1)
    mats.setflags(write=False)
    return mats


#: numba fastmath flags of the compiled kernels: they let sums vectorise, and results stay
#: deterministic (no approximate functions, NaN and inf kept).
FASTMATH = {"reassoc", "contract", "nsz"}


@numba.njit(cache=True, fastmath=FASTMATH)
def curve_kernel(x: Array, y: Array, mats: Array, out: Array) -> None:
    """out = (x', y', |r'|, H), (4, K, N), for each row of x and y (K, N): the derivatives
    as products with mats = :func:`derivative_matrices` (one pass per curve). Compiled, so
    other compiled code calls it directly."""
    k, n = x.shape
    acc_x, acc_y = np.empty(2 * n), np.empty(2 * n)
    for c in range(k):
        acc_x[:] = 0.0
        acc_y[:] = 0.0
        for j in range(n):
            xj, yj = x[c, j], y[c, j]
            for i in range(2 * n):
                acc_x[i] += xj * mats[j, i]
                acc_y[i] += yj * mats[j, i]
        for i in range(n):
            dx, dy = acc_x[i], acc_y[i]
            speed = np.sqrt(dx * dx + dy * dy)
            out[0, c, i] = dx
            out[1, c, i] = dy
            out[2, c, i] = speed
            out[3, c, i] = (dx * acc_y[n + i] - dy * acc_x[n + i]) / speed**3


@numba.njit(cache=True, fastmath=FASTMATH)
def _area_length_kernel(x: Array, y: Array, mats: Array, out: Array) -> None:
    """out[:, c] = (area, length) of each row of x and y (K, N): x' by mats[:, :N] = D1^T,
    then the trapezoidal rule."""
    k, n = x.shape
    h = 2.0 * np.pi / n
    dx, dy = np.empty(n), np.empty(n)
    for c in range(k):
        dx[:] = 0.0
        dy[:] = 0.0
        for j in range(n):
            xj, yj = x[c, j], y[c, j]
            for i in range(n):
                dx[i] += xj * mats[j, i]
                dy[i] += yj * mats[j, i]
        area = 0.0
        length = 0.0
        for i in range(n):
            area += x[c, i] * dy[i] - y[c, i] * dx[i]
            length += np.sqrt(dx[i] * dx[i] + dy[i] * dy[i])
        out[0, c] = 0.5 * h * area
        out[1, c] = h * length


def area_and_length(x: Array, y: Array) -> tuple[Array, Array]:
    """Enclosed area and length of curves (..., N), as :class:`Curve` gives them, without
    the rest of the geometry."""
    n = x.shape[-1]
    if n > DENSE_DERIVATIVES_MAX:
        curve = Curve.from_points(x, y)
        return curve.area, curve.length
    out = np.empty((2, *x.shape[:-1]))
    if x.ndim == 2:  # the hot path: rows as they are, views or not
        _area_length_kernel(x, y, derivative_matrices(n), out)
    else:
        _area_length_kernel(x.reshape(-1, n), y.reshape(-1, n), derivative_matrices(n),
                            out.reshape(2, -1))
    return out[0], out[1]


def _trapezoid(f: Array) -> Array:
    """Integral over one period of samples equispaced in alpha on [0, 2 pi)."""
    return f.sum(axis=-1) * (2.0 * np.pi / f.shape[-1])


@dataclass(frozen=True)
class Curve:
    """A sampled closed curve with its first geometric quantities.

    Attributes are arrays of shape ``(..., N)`` unless stated otherwise.
    """

    x: Array
    y: Array
    dx: Array  # dx/dalpha
    dy: Array
    speed: Array  # |dr/dalpha| = ds/dalpha
    curvature: Array  # H = (x' y'' - y' x'') / |r'|^3

    @classmethod
    def from_points(cls, x: ArrayLike, y: ArrayLike) -> Curve:
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if x.shape != y.shape or x.shape[-1] < 4:
            raise ValueError("x and y must have the same shape with at least 4 points")
        n = x.shape[-1]
        if n > DENSE_DERIVATIVES_MAX:
            dx, dy = fourier_derivative(x), fourier_derivative(y)
            speed = np.hypot(dx, dy)
            curvature = (dx * fourier_derivative(y, 2) - dy * fourier_derivative(x, 2)) / speed**3
            return cls(x, y, dx, dy, speed, curvature)
        out = np.empty((4, *x.shape))
        curve_kernel(np.ascontiguousarray(x).reshape(-1, n),
                     np.ascontiguousarray(y).reshape(-1, n), derivative_matrices(n),
                     out.reshape(4, -1, n))
        return cls(x, y, *out)

    @property
    def n_points(self) -> int:
        return self.x.shape[-1]

    @property
    def tangent(self) -> tuple[Array, Array]:
        return self.dx / self.speed, self.dy / self.speed

    @property
    def normal(self) -> tuple[Array, Array]:
        """Outward unit normal (tangent rotated clockwise) of a counter-clockwise curve."""
        tx, ty = self.tangent
        return ty, -tx

    @property
    def length(self) -> Array:
        return _trapezoid(self.speed)

    @property
    def area(self) -> Array:
        return 0.5 * _trapezoid(self.x * self.dy - self.y * self.dx)

    @property
    def reduced_area(self) -> Array:
        """R_A = 4 pi A / L^2, unity for a circle."""
        return 4.0 * np.pi * self.area / self.length**2

    @property
    def centroid(self) -> tuple[Array, Array]:
        area = self.area
        cx = _trapezoid(0.5 * self.x**2 * self.dy) / area
        cy = -_trapezoid(0.5 * self.y**2 * self.dx) / area
        return cx, cy

    def second_moments(self) -> tuple[Array, Array, Array]:
        """Area moments (int x^2, int xy, int y^2) of the enclosed region about its centroid.

        The paper's inertia tensor (eq. (E 25) ``eq:InertiaTensor``) is
        ``[[Myy, -Mxy], [-Mxy, Mxx]]`` in terms of these.
        """
        cx, cy = self.centroid
        u = self.x - np.asarray(cx)[..., None]
        v = self.y - np.asarray(cy)[..., None]
        mxx = _trapezoid(u**3 * self.dy) / 3.0
        myy = -_trapezoid(v**3 * self.dx) / 3.0
        mxy = _trapezoid(0.5 * u**2 * v * self.dy)
        return mxx, mxy, myy

    def inertia_tensor(self) -> Array:
        """The paper's tensor int [[y^2, -xy], [-xy, x^2]] dx dy about the centroid, (..., 2, 2)."""
        mxx, mxy, myy = self.second_moments()
        return np.stack([np.stack([myy, -mxy], -1), np.stack([-mxy, mxx], -1)], -2)

    def deformation(self) -> Array:
        """Taylor deformation D = (L1 - L2)/(L1 + L2) of the equivalent ellipse (eq. (E 26)
        ``eq:ddef``)."""
        lam = np.linalg.eigvalsh(self.inertia_tensor())
        s1, s2 = np.sqrt(lam[..., 1]), np.sqrt(lam[..., 0])
        return (s1 - s2) / (s1 + s2)

    def inclination_angle(self) -> Array:
        """Angle of the long axis from the flow (x) direction, folded into (-pi/2, pi/2]."""
        mxx, mxy, myy = self.second_moments()
        return fold_inclination(0.5 * np.arctan2(2.0 * mxy, mxx - myy))

    def radius_modes(self, n_modes: int) -> tuple[Array, Array]:
        """Fourier modes of the radius about the centroid, normalised by a = L / (2 pi).

        r(theta)/a = 1 + sum_{n>=0} a_n cos(n theta) + b_n sin(n theta) (eq. (2.1) ``eqn:rhodef``,
        with the paper's eps included), for a curve that is star-shaped about its centroid.
        The integral over the polar angle is changed to one over alpha,
        a_n = (1/pi) int r cos(n theta) theta'(alpha) d alpha, so no interpolation is needed.
        Returns arrays of shape (..., n_modes + 1) for n = 0..n_modes.
        """
        cx, cy = self.centroid
        u = self.x - np.asarray(cx)[..., None]
        v = self.y - np.asarray(cy)[..., None]
        r2 = u**2 + v**2
        dtheta = (u * self.dy - v * self.dx) / r2
        if np.any(dtheta <= 0.0):
            raise DegenerateShapeError("curve is not star-shaped about its centroid")
        scale = (self.length / (2.0 * np.pi))[..., None]
        r = np.sqrt(r2)
        weight = (r / scale) * dtheta * (2.0 / self.n_points)
        # exp(i n theta) as powers of (u + i v)/r: no trigonometric function per mode.
        powers = np.empty((*u.shape, n_modes + 1), dtype=complex)
        powers[..., 0] = 1.0
        powers[..., 1:] = ((u + 1j * v) / r)[..., None]
        np.cumprod(powers, axis=-1, out=powers)
        c = np.einsum("...j,...jn->...n", weight, powers)
        a, b = c.real.copy(), c.imag.copy()
        a[..., 0] = a[..., 0] / 2.0 - 1.0
        return a, b


def fold_inclination(phi: ArrayLike) -> Array:
    """Fold an inclination angle (defined modulo pi) into (-pi/2, pi/2]."""
    phi = np.asarray(phi, dtype=float)
    return np.pi / 2 - np.mod(np.pi / 2 - phi, np.pi)


def unwrap_inclination(phi: ArrayLike, axis: int = -1) -> Array:
    """Make a time series of inclination angles continuous (through tumbles), period pi."""
    return 0.5 * np.unwrap(2.0 * np.asarray(phi, dtype=float), axis=axis)


def curve_from_modes(
    a: ArrayLike, b: ArrayLike, n_points: int, *, offset: float = 0.0
) -> tuple[Array, Array, Array]:
    """Points of r(theta) = 1 + sum_n a_n cos(n theta) + b_n sin(n theta), theta equispaced.

    ``a`` and ``b`` hold modes n = 0, 1, ...; returns (x, y, theta) with
    theta_j = offset + 2 pi j / N.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    theta = offset + 2.0 * np.pi * np.arange(n_points) / n_points
    n = np.arange(a.shape[-1])
    r = 1.0 + np.cos(np.outer(theta, n)) @ a + np.sin(np.outer(theta, n)) @ b
    if np.any(r <= 0.0):
        raise DegenerateShapeError("shape modes give a non-positive radius")
    return r * np.cos(theta), r * np.sin(theta), theta


def resample_equal_arclength(curve: Curve, n_points: int | None = None) -> Array:
    """Parameter values alpha at which the curve's points are equispaced in arclength.

    Solves s(alpha_j) = j L / N by Newton's method on the spectral arclength function.
    """
    n = curve.n_points if n_points is None else n_points
    speed = curve.speed
    k = np.fft.rfftfreq(speed.size, d=1.0 / speed.size)
    c = np.fft.rfft(speed) / speed.size
    mean = c[0].real
    length = 2.0 * np.pi * mean
    targets = length * np.arange(n) / n

    def s_of(alpha: Array) -> tuple[Array, Array]:
        # s(alpha) = mean*alpha + sum_k 2 Re(c_k (e^{ik alpha} - 1)/(ik)); ds/dalpha = speed.
        e = np.exp(1j * np.outer(alpha, k[1:]))
        s = mean * alpha + 2.0 * np.real((e - 1.0) @ (c[1:] / (1j * k[1:])))
        ds = mean + 2.0 * np.real(e @ c[1:])
        return s, ds

    alpha = 2.0 * np.pi * np.arange(n) / n
    for _ in range(50):
        s, ds = s_of(alpha)
        step = (s - targets) / ds
        alpha = alpha - step
        if np.max(np.abs(step)) < 1e-14:
            break
    return alpha


def interpolate_periodic(f: ArrayLike, alpha: ArrayLike) -> Array:
    """Trigonometric interpolation of samples f (equispaced on [0, 2 pi)) at points alpha."""
    f = np.asarray(f, dtype=float)
    n = f.shape[-1]
    c = np.fft.fft(f, axis=-1) / n
    k = np.fft.fftfreq(n, d=1.0 / n)
    if n % 2 == 0:
        c = c.copy()
        c[..., n // 2] *= 0.5  # split the Nyquist mode symmetrically so the result is real
        k = np.append(k, n // 2)
        c = np.append(c, c[..., n // 2 : n // 2 + 1], axis=-1)
    return np.real(c @ np.exp(1j * np.outer(k, np.asarray(alpha, dtype=float))))


def upsample_periodic(f: ArrayLike, m: int) -> Array:
    """Samples (..., N) equispaced on [0, 2 pi) resampled to m >= N equispaced points by
    trigonometric interpolation: exact for data that are a trigonometric polynomial of the
    N points, and every (m/N)-th new sample is an old one."""
    return interpolate_periodic(f, 2.0 * np.pi * np.arange(m) / m)


def resample_fft(f: ArrayLike, m: int) -> Array:
    """Samples (..., N) equispaced on [0, 2 pi) at m >= N equispaced points: the
    trigonometric interpolant of :func:`upsample_periodic` (the Nyquist mode split between
    +-N/2), by zero-padding the FFT, O(m log m), equal to it to round-off."""
    f = np.asarray(f, dtype=float)
    n = f.shape[-1]
    if m == n:
        return f.copy()
    c = np.fft.rfft(f, axis=-1)
    if n % 2 == 0:  # below the new Nyquist, the old one is a pair of modes +-N/2
        c[..., n // 2] *= 0.5
    padded = np.zeros((*f.shape[:-1], m // 2 + 1), dtype=complex)
    padded[..., : n // 2 + 1] = c
    return np.fft.irfft(padded, n=m, axis=-1) * (m / n)


@lru_cache(maxsize=32)
def resampling_matrix(n: int, m: int) -> Array:
    """The (N, m) matrix R with ``f @ R == resample_fft(f, m)`` (a product is cheaper than
    FFTs for the small N of membranes resampled again and again)."""
    r = resample_fft(np.eye(n), m)
    r.setflags(write=False)
    return r


def points_inside(points: ArrayLike, polygon: ArrayLike) -> NDArray[np.bool_]:
    """Whether each point (M, 2) lies inside the closed polygon (N, 2), by the even-odd rule
    (for a sampled curve: inside its chords)."""
    p = np.asarray(points, dtype=float)
    q = np.asarray(polygon, dtype=float)
    x, y = p[:, 0, None], p[:, 1, None]
    x0, y0 = q[None, :, 0], q[None, :, 1]
    x1, y1 = np.roll(x0, -1, axis=1), np.roll(y0, -1, axis=1)
    crosses = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        at = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return np.asarray(((crosses & (x < at)).sum(axis=1) % 2) == 1)


#: Segments of a polygon under one bounding box in :func:`nearest_points`.
NEAREST_CHUNK = 16


@numba.njit(cache=True, fastmath=FASTMATH)
def _nearest_kernel(px: Array, py: Array, owner: NDArray[np.int64], sx: Array, sy: Array,
                    chunks: NDArray[np.int64], box: Array, out: Array) -> None:
    """For each target (px, py), the nearest point of the closed polygons (sx, sy) other
    than its ``owner``'s: out (M, 3) = distance, x, y. The polygons' segments come in
    chunks (C, 5) = polygon, first segment, end segment, first and end node of the polygon
    (segment b joins node b to the next, the last to the first), each inside its bounding
    box (C, 4). The chunk whose box is nearest is searched first; then only the chunks
    whose box lies nearer than the nearest point so far."""
    nc = chunks.shape[0]
    reach = np.empty(nc)
    for a in range(px.shape[0]):
        first = -1
        for c in range(nc):
            if chunks[c, 0] == owner[a]:
                reach[c] = np.inf
                continue
            ox = max(box[c, 0] - px[a], 0.0, px[a] - box[c, 1])
            oy = max(box[c, 2] - py[a], 0.0, py[a] - box[c, 3])
            reach[c] = ox * ox + oy * oy
            if first < 0 or reach[c] < reach[first]:
                first = c
        best, bx, by = np.inf, np.nan, np.nan
        for step in range(nc + 1):
            c = first if step == 0 else step - 1
            if c < 0 or (step > 0 and (c == first or reach[c] >= best)):
                continue
            lo, hi = chunks[c, 3], chunks[c, 4]
            for b in range(chunks[c, 1], chunks[c, 2]):
                e = b + 1 if b + 1 < hi else lo
                ex, ey = sx[e] - sx[b], sy[e] - sy[b]
                wx, wy = px[a] - sx[b], py[a] - sy[b]
                t = min(max((wx * ex + wy * ey) / (ex * ex + ey * ey), 0.0), 1.0)
                qx, qy = sx[b] + t * ex, sy[b] + t * ey
                d2 = (px[a] - qx) ** 2 + (py[a] - qy) ** 2
                if d2 < best:
                    best, bx, by = d2, qx, qy
        out[a, 0], out[a, 1], out[a, 2] = np.sqrt(best), bx, by


def nearest_points(points: ArrayLike, owner: ArrayLike, polygons: list[Array]
                   ) -> tuple[Array, Array]:
    """The distance from each point (M, 2) to the nearest of the closed ``polygons`` ((N_j, 2)
    each) other than polygon ``owner`` (M,) (-1: none), and that nearest point (M, 2).

    For sampled curves the polygons are their chords: the distance is the curve's to
    O(h^2 kappa) (h the node spacing). Infinite where there is no other polygon."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    src = np.concatenate(polygons) if polygons else np.zeros((0, 2))
    sizes = np.array([len(q) for q in polygons], dtype=np.int64)
    ends = np.cumsum(sizes)
    per = -(-sizes // NEAREST_CHUNK)  # chunks of each polygon
    polygon = np.repeat(np.arange(len(polygons)), per)
    lo, hi = (ends - sizes)[polygon], ends[polygon]
    first = lo + NEAREST_CHUNK * (np.arange(polygon.size) - np.repeat(np.cumsum(per) - per, per))
    end = np.minimum(first + NEAREST_CHUNK, hi)
    nodes = first[:, None] + np.arange(NEAREST_CHUNK + 1)  # a chunk's segments' ends
    nodes = np.where(nodes < hi[:, None], nodes, lo[:, None])  # the last joins the first
    corners = src[nodes] if polygons else np.zeros((0, 1, 2))
    boxes = np.stack([corners[..., 0].min(axis=1), corners[..., 0].max(axis=1),
                      corners[..., 1].min(axis=1), corners[..., 1].max(axis=1)], axis=-1)
    chunks = np.stack([polygon, first, end, lo, hi], axis=-1)
    out = np.empty((p.shape[0], 3))
    _nearest_kernel(np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1]),
                    np.asarray(owner, dtype=np.int64).reshape(-1),
                    np.ascontiguousarray(src[:, 0]), np.ascontiguousarray(src[:, 1]),
                    chunks.reshape(-1, 5), boxes.reshape(-1, 4), out)
    return out[:, 0], out[:, 1:]


def gaps(positions: ArrayLike) -> Array:
    """The smallest distance from each of K closed curves (K, 2N), stacked [x; y], to
    another, (K,); inf for K = 1, and -1 where a point of one lies inside another."""
    xs = np.asarray(positions, dtype=float)
    k, n = xs.shape[0], xs.shape[-1] // 2
    polygons = [np.stack([x[:n], x[n:]], axis=-1) for x in xs]
    dist, _ = nearest_points(np.concatenate(polygons), np.repeat(np.arange(k), n), polygons)
    out = dist.reshape(k, n).min(axis=1)
    out[crossed(xs)] = -1.0
    return np.asarray(out, dtype=np.float64)


def crossed(positions: ArrayLike) -> NDArray[np.bool_]:
    """Whether a point of each of K closed curves (K, 2N), stacked [x; y], lies inside
    another, (K,): only curves whose bounding boxes overlap are tested."""
    xs = np.asarray(positions, dtype=float)
    k, n = xs.shape[0], xs.shape[-1] // 2
    curves = xs.reshape(k, 2, n)
    lo, hi = curves.min(axis=2), curves.max(axis=2)
    out = np.zeros(k, dtype=bool)
    overlap = ((lo[:, None] < hi[None, :]) & (lo[None, :] < hi[:, None])).all(axis=-1)
    for i, j in zip(*np.nonzero(np.triu(overlap, 1)), strict=True):
        p, q = curves[i].T, curves[j].T
        if points_inside(p, q).any() or points_inside(q, p).any():
            out[i] = out[j] = True
    return out


def shape_with_reduced_area(
    reduced_area: float,
    direction: dict[int, tuple[float, float]],
    n_points: int,
) -> tuple[Array, Array, Array]:
    """A curve of length 2 pi with exactly the given reduced area.

    The shape is r(theta) = 1 + s * sum_n (p_n cos(n theta) + q_n sin(n theta)) for the
    ``direction`` {n: (p_n, q_n)}, rescaled to length 2 pi, with the amplitude s found by
    root finding so that 4 pi A / L^2 equals ``reduced_area`` to rounding error.
    Returns (x, y, theta) with theta the polar angle of each point (equispaced).
    """
    if not 0.0 < reduced_area <= 1.0:
        raise ValueError("reduced_area must lie in (0, 1]")
    nmax = max(direction) if direction else 0
    p = np.zeros(nmax + 1)
    q = np.zeros(nmax + 1)
    for n, (pn, qn) in direction.items():
        p[n], q[n] = pn, qn
    if reduced_area == 1.0 or not np.any(p[2:] ** 2 + q[2:] ** 2 > 0):
        if reduced_area < 1.0:
            raise ValueError("a shape direction with modes n >= 2 is needed for reduced_area < 1")
        x, y, theta = curve_from_modes(np.zeros(1), np.zeros(1), n_points)
        return x, y, theta
    theta = 2.0 * np.pi * np.arange(n_points) / n_points
    modes = np.arange(nmax + 1)
    pattern = np.cos(np.outer(theta, modes)) @ p + np.sin(np.outer(theta, modes)) @ q
    s_max = 0.95 / max(np.max(-pattern), 1e-300) if np.any(pattern < 0) else 10.0

    def ra(s: float) -> float:
        r = 1.0 + s * pattern
        return float(Curve.from_points(r * np.cos(theta), r * np.sin(theta)).reduced_area)

    if ra(s_max) > reduced_area:
        raise ValueError(
            f"reduced_area {reduced_area} cannot be reached with these shape modes "
            f"(smallest reachable {ra(s_max):.3f})"
        )
    s = brentq(lambda s: ra(s) - reduced_area, 0.0, s_max, xtol=1e-15, rtol=1e-15)
    r = 1.0 + s * pattern
    x, y = r * np.cos(theta), r * np.sin(theta)
    scale = 2.0 * np.pi / float(Curve.from_points(x, y).length)
    return scale * x, scale * y, theta
