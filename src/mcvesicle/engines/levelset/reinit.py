"""Reinitialisation of a jet level set to the signed distance, by closest points.

Status: a building block of the Eulerian engine (docs/levelset.md).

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

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from .contour import zero_contour
from .jet import Jet, NodeGrid, jet_of

Array = NDArray[np.float64]


class ClosedCurve:
    """The trigonometric interpolant of equispaced samples of a closed curve."""

    def __init__(self, x: Array, y: Array) -> None:
        n = x.size
        coef = np.fft.fft(np.stack([x, y]), axis=-1) / n
        k = np.fft.fftfreq(n, d=1.0 / n)
        coef[:, n // 2] *= 0.5  # split the Nyquist mode so that the interpolant is real
        self.k = np.append(k, n // 2)
        self.coef = np.append(coef, coef[:, n // 2:n // 2 + 1], axis=-1)
        self.samples = np.stack([x, y], axis=-1)
        self.tree = cKDTree(self.samples)

    def evaluate(self, alpha: Array) -> tuple[Array, Array, Array]:
        """X, X', X'' at the parameters alpha, each (2, m)."""
        e = np.exp(1j * np.outer(self.k, alpha))
        ik = 1j * self.k
        stacked = np.concatenate([self.coef, self.coef * ik, self.coef * ik * ik]) @ e
        return np.real(stacked[:2]), np.real(stacked[2:4]), np.real(stacked[4:])

    def closest(self, qx: Array, qy: Array, iterations: int = 8) -> tuple[Array, Array]:
        """Closest points (2, m) on the curve and the unit outward normals there (2, m)."""
        n = self.samples.shape[0]
        q = np.stack([qx.ravel(), qy.ravel()])
        _, index = self.tree.query(q.T)
        alpha = 2 * np.pi * index / n
        for _ in range(iterations):
            p, dp, ddp = self.evaluate(alpha)
            r = p - q
            g = np.sum(r * dp, axis=0)
            slope = np.sum(dp * dp, axis=0) + np.sum(r * ddp, axis=0)
            step = np.where(slope > 0, g / np.where(slope > 0, slope, 1.0), 0.0)
            alpha = alpha - np.clip(step, -2 * np.pi / n, 2 * np.pi / n)
        p, dp, _ = self.evaluate(alpha)
        speed = np.hypot(dp[0], dp[1])
        normal = np.stack([dp[1], -dp[0]]) / speed  # outward for a counter-clockwise curve
        return p, normal


def reinitialise(grid: NodeGrid, jet: Jet, contour_points: int | None = None) -> Jet:
    """The jet of the signed distance to the current zero set (module docstring)."""
    n = contour_points or 4 * max(grid.nx, grid.ny)
    curve = ClosedCurve(*zero_contour(grid, jet, n))
    x, y = grid.nodes()
    sign = np.where(jet.phi < 0, -1.0, 1.0)
    eps = 1e-3 * grid.h

    def distance_gradient(qx: Array, qy: Array) -> tuple[Array, Array, Array]:
        p, normal = curve.closest(qx, qy)
        d = np.hypot(qx.ravel() - p[0], qy.ravel() - p[1]).reshape(qx.shape)
        return sign * d, normal[0].reshape(qx.shape), normal[1].reshape(qx.shape)

    return jet_of(distance_gradient, x, y, eps)
