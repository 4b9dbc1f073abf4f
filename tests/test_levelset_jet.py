"""Gradient-augmented level-set transport: Hermite interpolation and the jet scheme."""

from __future__ import annotations

import numpy as np

from mcvesicle.engines.levelset.jet import Jet, NodeGrid, advect, hermite, trace_back

PI = np.pi


def swirl(x, y):
    """A steady, periodic-in-x swirl with no flow through y = 0 and y = 1."""
    u = np.sin(PI * x) ** 2 * np.sin(2 * PI * y)
    v = -np.sin(PI * y) ** 2 * np.sin(2 * PI * x)
    ux = 2 * PI * np.sin(PI * x) * np.cos(PI * x) * np.sin(2 * PI * y)
    uy = 2 * PI * np.sin(PI * x) ** 2 * np.cos(2 * PI * y)
    vx = -2 * PI * np.sin(PI * y) ** 2 * np.cos(2 * PI * x)
    vy = -2 * PI * np.sin(PI * y) * np.cos(PI * y) * np.sin(2 * PI * x)
    return u, v, ux, uy, vx, vy


def circle(x, y, cx=0.5, cy=0.72, r=0.15):
    """Signed distance to a circle and its exact jet."""
    dx, dy = x - cx, y - cy
    rho = np.hypot(dx, dy)
    return rho - r, dx / rho, dy / rho, -dx * dy / rho**3


def test_hermite_interpolation_is_exact_for_bicubics():
    grid = NodeGrid(8, 8, 1.0, 0.0)

    def f(x, y):
        return (x**3 * y**2 - 2 * x * y**3 + x**2, 3 * x**2 * y**2 - 2 * y**3 + 2 * x,
                2 * x**3 * y - 6 * x * y**2, 6 * x**2 * y - 6 * y**2)

    jet = Jet.from_function(grid, f)
    rng = np.random.default_rng(0)
    px, py = rng.uniform(0, 0.87, 200), rng.uniform(0, 1, 200)
    value, gx, gy = hermite(grid, jet, px, py)
    exact = f(px, py)
    for got, want in ((value, exact[0]), (gx, exact[1]), (gy, exact[2])):
        assert np.max(np.abs(got - want)) < 1e-12


def test_characteristics_and_their_jacobian():
    """Back-tracing and dX/dx against finite differences of the traced feet."""
    x, y = np.array([0.3, 0.61]), np.array([0.4, 0.22])
    fx, fy, g = trace_back(swirl, x, y, 0.05)
    e = 1e-6
    ex, ey, _ = trace_back(swirl, x + e, y, 0.05)
    nx, ny, _ = trace_back(swirl, x, y + e, 0.05)
    numeric = np.stack([np.stack([(ex - fx) / e, (nx - fx) / e], -1),
                        np.stack([(ey - fy) / e, (ny - fy) / e], -1)], -2)
    assert np.max(np.abs(g - numeric)) < 1e-5


def _reference(x, y, t_end, steps=400):
    """phi0 at the feet of the exact characteristics (fine RK4 backward)."""
    px, py = x.copy(), y.copy()
    dt = t_end / steps
    for _ in range(steps):
        px, py, _ = trace_back(swirl, px, py, dt)
    return circle(px, py)[0]


def test_jet_scheme_converges_at_third_order():
    t_end, errors = 0.5, []
    for n in (32, 64, 128):
        grid = NodeGrid(n, n, 1.0, 0.0)
        jet = Jet.from_function(grid, circle)
        steps = n // 2  # dt = h: unit CFL
        for _ in range(steps):
            jet = advect(grid, jet, swirl, t_end / steps)
        x, y = grid.nodes()
        band = np.abs(jet.phi) < 0.1
        errors.append(np.max(np.abs(jet.phi[band] - _reference(x[band], y[band], t_end))))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    print("jet errors", errors, "orders", orders)
    assert np.all(orders > 2.6), (errors, orders)
