"""The membrane force as a continuum surface force on the MAC grid, and its adjoint.

The membrane is the zero set of the level set, sampled at N points X_j equally spaced in
arclength (spacing ds = L/N). A force density F (per unit length) known at the points is
the trigonometric interpolant F(alpha) = sum_j C_j(alpha) F_j, with the cardinal functions
C_j(alpha) = sin(N (alpha - alpha_j)/2) cot((alpha - alpha_j)/2) / N, extended off the
membrane constant along normals (alpha(x) the parameter of the closest point, d(x) the
signed distance). The continuum surface force (Brackbill, Kothe & Zemach 1992)
f = delta_eps(d) F(alpha) is spread in two parts, with the cosine delta
delta_eps(d) = (1 + cos(pi d / eps)) / (2 eps) on |d| < eps, eps = 2 h, and its integral,
the smoothed Heaviside H_eps:

    f = F_n(alpha) grad_h H_eps(d) + F_t(alpha) delta_eps(d) t(alpha),

F_n, F_t the normal and tangential components and grad_h the MAC gradient of H_eps at the
cell centres: the normal part tends to F_n delta_eps n and is a discrete gradient when F_n
is uniform ("balanced force", see :class:`SurfaceForce`). It is evaluated at the u faces (x
component) and the interior v faces (y component).

The membrane velocity is read back with the adjoint of the same weights,

    U_j = (h^2 / ds) sum_faces w_j(face) u(face),

a band average that tends to u(X_j) for a smooth field (the sum is a quadrature of
int u C_j ds / ds, and int C_j C_k ds = ds delta_jk). Being adjoint, spreading and reading
make the grid's membrane mobility symmetric, like the boundary-integral single layer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy import ndimage

from ...geometry import Curve
from .fluid import Grid
from .reinit import ClosedCurve, CurveSample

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


def _signed_distance(curve: ClosedCurve, sample: CurveSample, qx: Array, qy: Array,
                     reach: float) -> tuple[NDArray[np.bool_], Array, Array, Array]:
    """For flat points: which are within ``reach`` of the curve, and for those the
    closest-point parameter alpha, the signed distance d (outside positive) and the unit
    tangent (2, m) there; farther points get d = +inf (the search stops at ``reach``: most
    of the grid is far)."""
    near_d = sample.tree.query(np.stack([qx, qy], axis=-1), distance_upper_bound=reach)[0]
    near = near_d < reach
    alpha, p, normal = curve.project(qx[near], qy[near])
    d = np.full(qx.size, np.inf)
    d[near] = (qx[near] - p[0]) * normal[0] + (qy[near] - p[1]) * normal[1]
    return near, alpha, d, np.stack([-normal[1], normal[0]])


def _far_sides(sample: CurveSample, near: NDArray[np.bool_], qx: Array, qy: Array) -> Array:
    """+1 outside and -1 inside for the cells (2-D arrays) off the band ``near``; 1 on it.

    The band is wider than a cell, so no chain of side-by-side cells off it crosses the
    curve: every connected region off the band lies on one side, and one nearest-sample
    query per region decides it (instead of one per cell)."""
    regions, _ = ndimage.label(~near)
    labels, first = np.unique(regions, return_index=True)
    first, labels = first[labels > 0], labels[labels > 0]
    q = np.stack([qx.ravel()[first], qy.ravel()[first]], axis=-1)
    side = np.ones(labels.size + 1)
    side[labels] = sample.nearest(q)[3]
    return side[regions]


@dataclass(frozen=True)
class SurfaceForce:
    """Spreading of point forces to the faces and the adjoint reading of velocities.

    The force F at the points is split into its normal and tangential parts F_n, F_t (with
    the membrane's outward normal and tangent at the points). The normal part is spread as
    F_n(alpha) times the MAC gradient of the smoothed Heaviside H_eps(d) of the cell
    centres, the tangential part as F_t(alpha) delta_eps(d) t(alpha) at the faces. Both tend
    to the continuum surface force delta_eps(d) F(alpha), and the normal part is "balanced"
    (Francois et al. 2006): a uniform normal force, such as a circle's tension, is exactly a
    discrete gradient, which the projection removes to rounding for a uniform viscosity.
    """

    grid: Grid
    n_points: int
    spacing: float  # ds = L / N
    normal: tuple[Array, Array]  # at the points
    tangent: tuple[Array, Array]
    normal_u: sp.csr_matrix  # (ny nx, N): F_n -> f at the u faces
    normal_v: sp.csr_matrix  # ((ny - 1) nx, N): F_n -> f at the interior v faces
    tangent_u: sp.csr_matrix  # F_t -> f at the u faces
    tangent_v: sp.csr_matrix

    @classmethod
    def on(cls, grid: Grid, x: Array, y: Array) -> SurfaceForce:
        """The operators for the membrane through the points (x, y), equal in arclength."""
        n = x.size
        h = grid.h
        eps = DELTA_HALF_WIDTH * h
        curve = ClosedCurve(x, y)
        sample = curve.sample(8 * n)
        nodes = 2 * np.pi * np.arange(n) / n
        # The fine sample is within ~h/8 of every curve point: a margin of a cell suffices.
        reach = eps + 1.5 * h
        xc, yc = grid.centres
        near, _, d_c, _ = _signed_distance(curve, sample, xc.ravel(), yc.ravel(), reach)
        near = near.reshape(xc.shape)
        d_c = np.where(near, d_c.reshape(xc.shape), np.inf * _far_sides(sample, near, xc, yc))
        heaviside = smoothed_heaviside(d_c, eps)
        grad_u = (heaviside - np.roll(heaviside, 1, axis=1)) / h
        grad_v = (heaviside[1:] - heaviside[:-1]) / h
        mats = {}
        for name, (qx, qy), grad, comp in (
            ("u", grid.u_points, grad_u, 0),
            ("v", (grid.v_points[0][1:-1], grid.v_points[1][1:-1]), grad_v, 1),
        ):
            near, alpha, d, tangent = _signed_distance(curve, sample, qx.ravel(), qy.ravel(),
                                                       reach)
            index = np.flatnonzero(near)
            basis = cardinal(alpha[:, None] - nodes[None, :], n)
            w_normal = grad.ravel()[index][:, None] * basis
            w_tangent = (smoothed_delta(d[index], eps) * tangent[comp])[:, None] * basis
            rows, cols = np.repeat(index, n), np.tile(np.arange(n), index.size)
            shape = (qx.size, n)
            mats[f"normal_{name}"] = sp.csr_matrix((w_normal.ravel(), (rows, cols)), shape)
            mats[f"tangent_{name}"] = sp.csr_matrix((w_tangent.ravel(), (rows, cols)), shape)
        c = Curve.from_points(x, y)
        return cls(grid, n, float(c.length) / n, c.normal, c.tangent, **mats)

    def spread(self, fx: Array, fy: Array) -> tuple[Array, Array]:
        """Face forces (u faces (ny, nx), interior v faces (ny - 1, nx)) from F (N,) each."""
        g = self.grid
        (nx, ny), (tx, ty) = self.normal, self.tangent
        fn, ft = nx * fx + ny * fy, tx * fx + ty * fy
        return ((self.normal_u @ fn + self.tangent_u @ ft).reshape(g.ny, g.nx),
                (self.normal_v @ fn + self.tangent_v @ ft).reshape(g.ny - 1, g.nx))

    def read(self, u: Array, v_interior: Array) -> tuple[Array, Array]:
        """Membrane velocity (N,) each from the face velocities (the adjoint of spread)."""
        scale = self.grid.h**2 / self.spacing
        uf, vf = u.ravel(), v_interior.ravel()
        un = scale * (self.normal_u.T @ uf + self.normal_v.T @ vf)
        ut = scale * (self.tangent_u.T @ uf + self.tangent_v.T @ vf)
        (nx, ny), (tx, ty) = self.normal, self.tangent
        return nx * un + tx * ut, ny * un + ty * ut


def smoothed_heaviside(d: Array, eps: float) -> Array:
    """0 for d < -eps, 1 for d > eps, (1 + d/eps + sin(pi d/eps)/pi)/2 between: the integral
    of :func:`smoothed_delta`."""
    with np.errstate(invalid="ignore"):
        mid = 0.5 * (1.0 + d / eps + np.sin(np.pi * np.clip(d, -eps, eps) / eps) / np.pi)
    return np.where(d < -eps, 0.0, np.where(d > eps, 1.0, mid))
