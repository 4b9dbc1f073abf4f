"""Reinitialisation of a jet level set to the signed distance, by closest points.

The level-set engine resets its level set with it every ``levelset.reinit_every`` steps
(docs/levelset.md).

Transport keeps the zero set but not the distance property; a bending force computed from
a level set far from a distance function is inaccurate. The zero set of the Hermite
interpolant is sampled finely (:func:`.contour.zero_contour`, equal arclength) and
represented by its trigonometric interpolant X(alpha). For every node x the closest point
is found by Newton's method on

    g(alpha) = (X(alpha) - x) . X'(alpha) = 0,   g' = |X'|^2 + (X - x) . X'',

from the nearest sample, and the jet is reset to phi = sign(phi) |x - X|, grad phi = the
outward unit normal at X (parallel to x - X at the solution, and accurate next to the
interface), and phi_xy from centred differences of the new gradient at x +- eps
(eps = 1e-3 h), as in the transport step. Points on the medial axis (the centre of a
circle) have no unique closest point; their value is right, their gradient arbitrary.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from .contour import zero_contour
from .jet import Jet, NodeGrid, jet_of

Array = NDArray[np.float64]


@dataclass(frozen=True)
class CurveSample:
    """Points (m, 2) on a counter-clockwise curve, their slopes X' (m, 2) and a k-d tree:
    the cheap stand-in for the closest point far from the curve."""

    points: Array
    slopes: Array
    tree: cKDTree

    def nearest(self, q: Array) -> tuple[Array, NDArray[np.intp], Array, Array]:
        """For points q (m, 2): the distance to the nearest sample, its index, the offset
        q - sample (m, 2) and the side, +1 outside and -1 inside (from the outward normal
        (y', -x') at the sample)."""
        distance, index = self.tree.query(q)
        offset = q - self.points[index]
        slope = self.slopes[index]
        cross = offset[:, 0] * slope[:, 1] - offset[:, 1] * slope[:, 0]
        return distance, index, offset, np.where(cross < 0, -1.0, 1.0)


class ClosedCurve:
    """The trigonometric interpolant of N (even) equispaced samples of a closed curve."""

    def __init__(self, x: Array, y: Array) -> None:
        n = x.size
        if n % 2:
            raise ValueError("a ClosedCurve needs an even number of samples")
        coef = np.fft.rfft(np.stack([x, y]), axis=-1) / n  # k = 0 .. N/2
        weight = np.full(n // 2 + 1, 2.0)
        weight[0] = weight[-1] = 1.0  # the real interpolant: Re sum_k w_k c_k e^(ik alpha)
        k = np.arange(n // 2 + 1)
        c = coef * weight
        self._coef = np.concatenate([c, c * 1j * k, -c * k * k]).T  # (N/2 + 1, 6)
        self.samples = np.stack([x, y], axis=-1)
        self.tree = cKDTree(self.samples)

    def sample(self, m: int) -> CurveSample:
        """m points equispaced in the parameter, with their slopes and a k-d tree."""
        p, dp, _ = self.evaluate(2 * np.pi * np.arange(m) / m)
        return CurveSample(p.T, dp.T, cKDTree(p.T))

    def evaluate(self, alpha: Array) -> tuple[Array, Array, Array]:
        """X, X', X'' at the parameters alpha, each (2, m).

        The powers e^(ik alpha) are built by a cumulative product (rounding grows like
        k eps, below 1e-13 for the sizes used), several times cheaper than k exponentials.
        """
        powers = np.empty((alpha.size, self._coef.shape[0]), dtype=np.complex128)
        powers[:, 0] = 1.0
        powers[:, 1:] = np.exp(1j * alpha)[:, None]
        np.cumprod(powers, axis=1, out=powers)
        out = np.real(powers @ self._coef).T
        return out[:2], out[2:4], out[4:]

    def closest(self, qx: Array, qy: Array, iterations: int = 8) -> tuple[Array, Array]:
        """Closest points (2, m) on the curve and the unit outward normals there (2, m)."""
        _, p, normal = self.project(qx, qy, iterations)
        return p, normal

    def project(self, qx: Array, qy: Array, iterations: int = 8
                ) -> tuple[Array, Array, Array]:
        """Parameters alpha (m,) of the closest points, the points (2, m) and the normals."""
        n = self.samples.shape[0]
        q = np.stack([np.ravel(qx), np.ravel(qy)])
        _, index = self.tree.query(q.T)
        alpha = 2 * np.pi * index / n
        for _ in range(iterations):
            p, dp, ddp = self.evaluate(alpha)
            r = p - q
            g = np.sum(r * dp, axis=0)
            slope = np.sum(dp * dp, axis=0) + np.sum(r * ddp, axis=0)
            step = np.clip(np.where(slope > 0, g / np.where(slope > 0, slope, 1.0), 0.0),
                           -2 * np.pi / n, 2 * np.pi / n)
            alpha = alpha - step
            if np.max(np.abs(step), initial=0.0) < 1e-14:
                break
        p, dp, _ = self.evaluate(alpha)
        speed = np.hypot(dp[0], dp[1])
        normal = np.stack([dp[1], -dp[0]]) / speed  # outward for a counter-clockwise curve
        return np.mod(alpha, 2 * np.pi), p, normal


#: Nodes farther than this many cells from the interface get the distance to the nearest
#: sample of the curve (value and direction only): the Hermite interpolant is used near the
#: interface alone, where the cells' corners are within sqrt(2) h of it.
BAND_CELLS = 6.0


def distance_jet(grid: NodeGrid, curve: ClosedCurve, sign: Array | None = None) -> Jet:
    """The jet of the signed distance to a curve (negative inside).

    ``sign`` (+-1 at the nodes) is the side of each node; by default it is taken from the
    outward normal at the closest point. Within :data:`BAND_CELLS` cells of the curve the
    closest point is found by Newton's method (module docstring); farther out the nearest
    sample of the curve stands for it, with phi_xy = 0. On the medial axis the closest point
    jumps, and the centred differences of the gradient there would give a cross derivative
    of order 1/eps: it is bounded by 4/h (the distance's gradient has unit length), which
    keeps the Hermite interpolant between such nodes within O(h) of their values.
    """
    x, y = grid.nodes()
    eps = 1e-3 * grid.h
    q = np.stack([x.ravel(), y.ravel()], axis=-1)
    d_sample, _, rel, side = curve.sample(curve.samples.shape[0]).nearest(q)
    if sign is not None:
        side = sign.ravel()
    near = d_sample < BAND_CELLS * grid.h
    d_far = np.maximum(d_sample, 1e-300)
    phi = side * d_sample
    phi_x, phi_y = side * rel[:, 0] / d_far, side * rel[:, 1] / d_far
    phi_xy = np.zeros_like(phi)
    side_near = side[near]

    def distance_gradient(qx: Array, qy: Array) -> tuple[Array, Array, Array]:
        p, normal = curve.closest(qx, qy)
        d = side_near * np.hypot(qx - p[0], qy - p[1])
        return d, normal[0], normal[1]

    jet = jet_of(distance_gradient, x.ravel()[near], y.ravel()[near], eps)
    bound = 4.0 / grid.h
    phi[near], phi_x[near], phi_y[near] = jet.phi, jet.phi_x, jet.phi_y
    phi_xy[near] = np.clip(jet.phi_xy, -bound, bound)
    return Jet(*(a.reshape(x.shape) for a in (phi, phi_x, phi_y, phi_xy)))


def low_pass(x: Array, y: Array, cutoff: float) -> tuple[Array, Array]:
    """Equal-arclength samples of a closed curve with the Fourier modes k of wavelength
    L/k below ``cutoff`` removed, with the weights exp(-36 (k/k_c)^36), k_c = L/cutoff (the
    modes below 0.8 k_c are changed by about 1 %, those above k_c damped by e^-36)."""
    n = x.size
    length = float(np.sum(np.hypot(np.diff(x, append=x[:1]), np.diff(y, append=y[:1]))))
    k = np.arange(n // 2 + 1) / max(length / cutoff, 1.0)
    weights = np.exp(-36.0 * k**36)
    f = np.fft.rfft(np.stack([x, y]), axis=-1) * weights
    out = np.fft.irfft(f, n=n, axis=-1)
    return out[0], out[1]


#: Shortest wavelength kept on the interface at reinitialisation, in cells (the default of
#: ``levelset.filter_cells``).
FILTER_CELLS = 4.0


def reinitialise(grid: NodeGrid, jet: Jet, contour_points: int | None = None,
                 filter_cells: float = FILTER_CELLS) -> Jet:
    """The jet of the signed distance to the current zero set (module docstring), with the
    zero set's wavelengths below ``filter_cells`` cells removed (:func:`low_pass`; 0: none).

    The surface force is spread over four cells, so the flow cannot act on shorter
    wiggles of the interface, which the transport's interpolation errors seed every
    step: unfiltered, they grew over a few hundred steps until the run failed.
    """
    n = contour_points or 4 * max(grid.nx, grid.ny)
    x, y = zero_contour(grid, jet, n)
    if filter_cells > 0:
        x, y = low_pass(x, y, filter_cells * grid.h)
    curve = ClosedCurve(x, y)
    return distance_jet(grid, curve, np.where(jet.phi < 0, -1.0, 1.0))
