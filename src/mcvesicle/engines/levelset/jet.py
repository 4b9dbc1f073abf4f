"""Gradient-augmented ("jet") level-set transport (Nave, Rosales & Seibold, JCP 2010).

Status: a building block of the Eulerian engine, verified on its own
(tests/test_levelset_jet.py); docs/levelset.md says what is missing.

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


def _cubic(s: Array) -> tuple[Array, ...]:
    """Hermite basis on [0, 1] (value at 0, slope at 0, value at 1, slope at 1) and slopes."""
    s2, s3 = s * s, s * s * s
    values = (2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2)
    slopes = (6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s)
    return values + slopes


def hermite(grid: NodeGrid, jet: Jet, x: Array, y: Array) -> tuple[Array, Array, Array]:
    """The bicubic Hermite interpolant H and its gradient at the points (x, y)."""
    h = grid.h
    xs = np.mod(x, grid.width) / h
    ys = np.clip((y - grid.y0) / h, 0.0, grid.ny * (1 - 1e-12))
    i = np.minimum(xs.astype(int), grid.nx - 1)
    j = np.minimum(ys.astype(int), grid.ny - 1)
    s, t = xs - i, ys - j
    i1 = (i + 1) % grid.nx
    bx = _cubic(s)
    by = _cubic(t)
    value = np.zeros_like(s)
    gx = np.zeros_like(s)
    gy = np.zeros_like(s)
    # Corner (a, b) in {0, 1}^2 uses the basis functions 2a, 2a+1 in x and 2b, 2b+1 in y.
    for a, ii in ((0, i), (1, i1)):
        for b, jj in ((0, j), (1, j + 1)):
            f, fx, fy, fxy = (arr[jj, ii] for arr in (jet.phi, jet.phi_x, jet.phi_y,
                                                      jet.phi_xy))
            vx, sx = bx[2 * a], bx[2 * a + 1]  # value / slope basis in x
            dvx, dsx = bx[4 + 2 * a], bx[5 + 2 * a]  # their derivatives in s
            vy, sy = by[2 * b], by[2 * b + 1]
            dvy, dsy = by[4 + 2 * b], by[5 + 2 * b]
            value += f * vx * vy + h * fx * sx * vy + h * fy * vx * sy + h * h * fxy * sx * sy
            gx += (f * dvx * vy + h * fx * dsx * vy + h * fy * dvx * sy
                   + h * h * fxy * dsx * sy) / h
            gy += (f * vx * dvy + h * fx * sx * dvy + h * fy * vx * dsy
                   + h * h * fxy * sx * dsy) / h
    return value, gx, gy


def trace_back(velocity: Velocity, x: Array, y: Array, dt: float
               ) -> tuple[Array, Array, Array]:
    """Feet (X, Y) of the characteristics through (x, y) a time dt earlier, and G = dX/dx.

    RK4 on dX/ds = -u(X), dG/ds = -grad u(X) G (backward in time), frozen velocity field.
    Returns X, Y and G as (..., 2, 2).
    """
    def rhs(px: Array, py: Array, g: Array) -> tuple[Array, Array, Array]:
        u, v, ux, uy, vx, vy = velocity(px, py)
        grad = np.stack([np.stack([ux, uy], -1), np.stack([vx, vy], -1)], -2)
        return -u, -v, -grad @ g

    g0 = np.broadcast_to(np.eye(2), (*x.shape, 2, 2))
    k1 = rhs(x, y, g0)
    k2 = rhs(x + dt / 2 * k1[0], y + dt / 2 * k1[1], g0 + dt / 2 * k1[2])
    k3 = rhs(x + dt / 2 * k2[0], y + dt / 2 * k2[1], g0 + dt / 2 * k2[2])
    k4 = rhs(x + dt * k3[0], y + dt * k3[1], g0 + dt * k3[2])
    feet = [p + dt / 6 * (a + 2 * b + 2 * c + d)
            for p, a, b, c, d in zip((x, y, g0), k1, k2, k3, k4, strict=True)]
    return feet[0], feet[1], feet[2]


def advect(grid: NodeGrid, jet: Jet, velocity: Velocity, dt: float) -> Jet:
    """One step of the jet scheme (module docstring)."""
    x, y = grid.nodes()
    eps = 1e-3 * grid.h

    def value_and_gradient(px: Array, py: Array) -> tuple[Array, Array, Array]:
        fx, fy, g = trace_back(velocity, px, py, dt)
        value, hx, hy = hermite(grid, jet, fx, fy)
        # grad phi_new = G^T grad H(X)
        return value, g[..., 0, 0] * hx + g[..., 1, 0] * hy, g[..., 0, 1] * hx + g[..., 1, 1] * hy

    return jet_of(value_and_gradient, x, y, eps)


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
    phi_xy = 0.5 * ((east_y - west_y) + (north_x - south_x)) / (2 * eps)
    return Jet(phi, phi_x, phi_y, phi_xy)
