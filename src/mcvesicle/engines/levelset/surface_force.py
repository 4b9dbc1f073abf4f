"""The membrane force as a continuum surface force on the MAC grid, and its adjoint.

The membrane is the zero set of the level set, sampled at N points X_j equally spaced in
arclength (spacing ds = L/N). A force density F (per unit length) known at the points is
the trigonometric interpolant F(alpha) = sum_j C_j(alpha) F_j, with the cardinal functions
C_j(alpha) = sin(N (alpha - alpha_j)/2) cot((alpha - alpha_j)/2) / N. The continuum surface
force (Brackbill, Kothe & Zemach 1992) spreads it over a band of the grid,

    f(x) = delta_eps(d(x)) F(alpha(x)),

with d the signed distance to the membrane, alpha(x) the parameter of the closest point
(so F is extended constant along normals, like the material label), and the cosine delta
delta_eps(d) = (1 + cos(pi d / eps)) / (2 eps) for |d| < eps, eps = 2 h, whose samples at
spacing h sum to exactly 1/h. It is evaluated at the u faces (x component) and the
interior v faces (y component).

The membrane velocity is read back with the adjoint of the same weights,

    U_j = (h^2 / ds) sum_faces delta_eps(d) C_j(alpha) u(face),

a band average that tends to u(X_j) for a smooth field (the sum is a quadrature of
int u C_j ds / ds, and int C_j C_k ds = ds delta_jk). Being adjoint, spreading and reading
make the grid's membrane mobility symmetric, like the boundary-integral single layer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from ...geometry import Curve
from .fluid import Grid
from .reinit import ClosedCurve

Array = NDArray[np.float64]

#: Half-width of the smoothed delta, in grid cells.
DELTA_HALF_WIDTH = 2.0


def cardinal(theta: Array, n: int) -> Array:
    """The trigonometric cardinal function of N (even) equispaced points at theta."""
    half = 0.5 * theta
    s = np.sin(half)
    small = np.abs(s) < 1e-12
    value = np.sin(n * half) * np.cos(half) / (n * np.where(small, 1.0, s))
    return np.where(small, np.cos(n * half), value)


def smoothed_delta(d: Array, eps: float) -> Array:
    """(1 + cos(pi d / eps)) / (2 eps) on |d| < eps, zero outside."""
    return np.where(np.abs(d) < eps, (1.0 + np.cos(np.pi * d / eps)) / (2.0 * eps), 0.0)


def _band(curve: ClosedCurve, qx: Array, qy: Array, eps: float, n: int, fine: Array
          ) -> tuple[NDArray[np.intp], Array]:
    """Flat indices of the points within eps of the curve and their weights (m, N)."""
    tree = cKDTree(fine.T)
    near, _ = tree.query(np.stack([qx.ravel(), qy.ravel()], axis=-1))
    # The fine sample is within ~h/8 of every curve point; keep a margin.
    index = np.flatnonzero(near < eps + 0.5 * eps)
    alpha, p, normal = curve.project(qx.ravel()[index], qy.ravel()[index])
    d = (qx.ravel()[index] - p[0]) * normal[0] + (qy.ravel()[index] - p[1]) * normal[1]
    delta = smoothed_delta(d, eps)
    keep = delta > 0
    index, alpha, delta = index[keep], alpha[keep], delta[keep]
    nodes = 2 * np.pi * np.arange(n) / n
    weights = delta[:, None] * cardinal(alpha[:, None] - nodes[None, :], n)
    return index, weights


@dataclass(frozen=True)
class SurfaceForce:
    """Spreading of point forces to the faces and the adjoint reading of velocities."""

    grid: Grid
    n_points: int
    spacing: float  # ds = L / N
    spread_u: sp.csr_matrix  # (ny nx, N): F_x -> f at the u faces
    spread_v: sp.csr_matrix  # ((ny - 1) nx, N): F_y -> f at the interior v faces

    @classmethod
    def on(cls, grid: Grid, x: Array, y: Array) -> SurfaceForce:
        """The operators for the membrane through the points (x, y), equal in arclength."""
        n = x.size
        curve = ClosedCurve(x, y)
        eps = DELTA_HALF_WIDTH * grid.h
        fine = curve.evaluate(2 * np.pi * np.arange(8 * n) / (8 * n))[0]
        mats = []
        for (qx, qy), rows in ((grid.u_points, grid.ny * grid.nx),
                               ((grid.v_points[0][1:-1], grid.v_points[1][1:-1]),
                                (grid.ny - 1) * grid.nx)):
            index, weights = _band(curve, qx, qy, eps, n, fine)
            coo = sp.coo_matrix((weights.ravel(), (np.repeat(index, n),
                                                   np.tile(np.arange(n), index.size))),
                                shape=(rows, n))
            mats.append(coo.tocsr())
        return cls(grid, n, float(Curve.from_points(x, y).length) / n, mats[0], mats[1])

    def spread(self, fx: Array, fy: Array) -> tuple[Array, Array]:
        """Face forces (u faces (ny, nx), interior v faces (ny - 1, nx)) from F (N,) each."""
        g = self.grid
        return ((self.spread_u @ fx).reshape(g.ny, g.nx),
                (self.spread_v @ fy).reshape(g.ny - 1, g.nx))

    def read(self, u: Array, v_interior: Array) -> tuple[Array, Array]:
        """Membrane velocity (N,) each from the face velocities (the adjoint of spread)."""
        scale = self.grid.h**2 / self.spacing
        return (scale * (self.spread_u.T @ u.ravel()),
                scale * (self.spread_v.T @ v_interior.ravel()))
