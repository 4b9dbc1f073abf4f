"""Gradient-augmented ("jet") level-set transport (Nave, Rosales & Seibold, JCP 2010).

The interface transport of ``engine = "levelset"``, verified on its own
(tests/test_levelset_jet.py).

The level set phi is carried with its gradient and cross derivative at the grid nodes,
the jet J = (phi, phi_x, phi_y, phi_xy). Between nodes phi is the bicubic Hermite
interpolant of the four corner jets, so the jet holds a C^1 cubic representation on the
same grid that a plain level set would sample. A step of the transport
phi_t + u . grad phi = 0 from t to t + dt is semi-Lagrangian and local:

* each node x is traced back along the characteristic to its foot X(x) at time t, by the
  classical Runge-Kutta method, together with the Jacobian G = dX/dx of the back-map, from
  the variational equation dG/ds = grad u(X(s)) G along the same path;
* phi^(n+1)(x) = H(X), grad phi^(n+1)(x) = G^T grad H(X), with H the Hermite interpolant of
  the old jet (phi is constant along characteristics; its gradient follows by the chain
  rule);
* phi_xy^(n+1) from centred differences of the updated gradient at x +- eps e_x and
  x +- eps e_y (each traced the same way), eps = 1e-3 h, which keeps the scheme one cell
  wide ("optimally local").

The domain is periodic in x with period ``width``; in y the feet are clamped to the grid
(the walls do not move normally, so characteristics do not leave it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .kernels import hermite_points

Array = NDArray[np.float64]
#: u(x, y) -> (u, v, du/dx, du/dy, dv/dx, dv/dy), all shaped like x.
Velocity = Callable[[Array, Array], tuple[Array, Array, Array, Array, Array, Array]]


@dataclass(frozen=True)
class NodeGrid:
    """Nodes x_i = i h (i < nx, periodic with period width), y_j = y0 + j h (j <= ny)."""

    nx: int
    ny: int
    width: float
    y0: float

    @property
    def h(self) -> float:
        return self.width / self.nx

    def nodes(self) -> tuple[Array, Array]:
        x = np.arange(self.nx) * self.h
        y = self.y0 + np.arange(self.ny + 1) * self.h
        return np.meshgrid(x, y)


@dataclass
class Jet:
    """phi and its derivatives at the nodes, each (ny + 1, nx)."""

    phi: Array
    phi_x: Array
    phi_y: Array
    phi_xy: Array

    @classmethod
    def from_function(cls, grid: NodeGrid,
                      f: Callable[[Array, Array], tuple[Array, Array, Array, Array]]) -> Jet:
        return cls(*f(*grid.nodes()))


def hermite(grid: NodeGrid, jet: Jet, x: Array, y: Array) -> tuple[Array, Array, Array]:
    """The bicubic Hermite interpolant H and its gradient at the points (x, y).

    In the cell [x_i, x_i + h] x [y_j, y_j + h] with local coordinates (s, t) in [0, 1]^2,
    H = sum over the corners of f V(s) V(t) + h f_x S(s) V(t) + h f_y V(s) S(t)
    + h^2 f_xy S(s) S(t), with the cubic Hermite value and slope bases V and S (compiled,
    :func:`.kernels.hermite_points`).
    """
    x, y = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
    shape = x.shape
    xf, yf = np.ascontiguousarray(x).ravel(), np.ascontiguousarray(y).ravel()
    value, gx, gy = np.empty(xf.size), np.empty(xf.size), np.empty(xf.size)
    hermite_points(jet.phi, jet.phi_x, jet.phi_y, jet.phi_xy, grid.h, grid.width, grid.y0,
                   xf, yf, value, gx, gy)
    return value.reshape(shape), gx.reshape(shape), gy.reshape(shape)


def trace_back(velocity: Velocity, x: Array, y: Array, dt: float
               ) -> tuple[Array, Array, Array]:
    """Feet (X, Y) of the characteristics through (x, y) a time dt earlier, and G = dX/dx.

    RK4 on dX/ds = -u(X), dG/ds = -grad u(X) G (backward in time), frozen velocity field.
    Returns X, Y and G as (..., 2, 2).
    """
    Grad = tuple[Array, Array, Array, Array]  # G as its components (G_xx, G_xy, G_yx, G_yy)

    def rhs(px: Array, py: Array, g: Grad | None) -> tuple[Array, Array, Grad]:
        """The right-hand side at (px, py) with Jacobian g (None: the identity), component
        by component (batched 2 x 2 products cost more than the arithmetic)."""
        u, v, ux, uy, vx, vy = velocity(px, py)
        if g is None:
            return -u, -v, (-ux, -uy, -vx, -vy)
        gxx, gxy, gyx, gyy = g
        return -u, -v, (-(ux * gxx + uy * gyx), -(ux * gxy + uy * gyy),
                        -(vx * gxx + vy * gyx), -(vx * gxy + vy * gyy))

    def stage(k: tuple[Array, Array, Grad], c: float) -> tuple[Array, Array, Grad]:
        """The point and Jacobian I + c k: the argument of the next stage."""
        kx, ky, (kxx, kxy, kyx, kyy) = k
        return x + c * kx, y + c * ky, (1.0 + c * kxx, c * kxy, c * kyx, 1.0 + c * kyy)

    k1 = rhs(x, y, None)
    k2 = rhs(*stage(k1, dt / 2))
    k3 = rhs(*stage(k2, dt / 2))
    k4 = rhs(*stage(k3, dt))

    def combine(a: Array, b: Array, c: Array, d: Array) -> Array:
        return dt / 6 * (a + 2 * b + 2 * c + d)

    feet_x = x + combine(k1[0], k2[0], k3[0], k4[0])
    feet_y = y + combine(k1[1], k2[1], k3[1], k4[1])
    gxx, gxy, gyx, gyy = (combine(*parts) for parts in zip(k1[2], k2[2], k3[2], k4[2],
                                                              strict=True))
    g = np.stack([np.stack([1.0 + gxx, gxy], -1), np.stack([gyx, 1.0 + gyy], -1)], -2)
    return feet_x, feet_y, g


def advect(grid: NodeGrid, jet: Jet, velocity: Velocity, dt: float) -> Jet:
    """One step of the jet scheme (module docstring)."""
    return advect_all(grid, [jet], velocity, dt)[0]


def advect_all(grid: NodeGrid, jets: list[Jet], velocity: Velocity, dt: float) -> list[Jet]:
    """One step of the jet scheme for several fields carried by the same flow.

    The characteristics (and their Jacobians) through the nodes and the offset points
    x +- eps e_x, x +- eps e_y are traced once and serve every field.
    """
    x, y = grid.nodes()
    eps = 1e-3 * grid.h
    offsets = ((0.0, 0.0), (eps, 0.0), (-eps, 0.0), (0.0, eps), (0.0, -eps))
    traces = [trace_back(velocity, x + ox, y + oy, dt) for ox, oy in offsets]
    out = []
    for jet in jets:
        parts = []
        for fx, fy, g in traces:
            value, hx, hy = hermite(grid, jet, fx, fy)
            # grad phi_new = G^T grad H(X)
            parts.append((value, g[..., 0, 0] * hx + g[..., 1, 0] * hy,
                          g[..., 0, 1] * hx + g[..., 1, 1] * hy))
        (phi, phi_x, phi_y), east, west, north, south = parts
        out.append(Jet(phi, phi_x, phi_y, _cross(east[2], west[2], north[1], south[1], eps)))
    return out


def _cross(east_y: Array, west_y: Array, north_x: Array, south_x: Array, eps: float) -> Array:
    """phi_xy from the gradients at x +- eps: symmetric in the order of differentiation."""
    return 0.5 * ((east_y - west_y) + (north_x - south_x)) / (2 * eps)


def jet_of(value_and_gradient: Callable[[Array, Array], tuple[Array, Array, Array]],
           x: Array, y: Array, eps: float) -> Jet:
    """The jet at (x, y) of a field known with its gradient at any points: phi_xy from
    centred differences of the gradient, (phi_y(x + eps) - phi_y(x - eps) + phi_x(y + eps)
    - phi_x(y - eps)) / (4 eps), symmetric in the two orders of differentiation."""
    phi, phi_x, phi_y = value_and_gradient(x, y)
    east_y = value_and_gradient(x + eps, y)[2]
    west_y = value_and_gradient(x - eps, y)[2]
    north_x = value_and_gradient(x, y + eps)[1]
    south_x = value_and_gradient(x, y - eps)[1]
    return Jet(phi, phi_x, phi_y, _cross(east_y, west_y, north_x, south_x, eps))
