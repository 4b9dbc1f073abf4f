"""The MAC-grid flow solver of the level-set engine, verified on its own."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import sympy as s

from mcvesicle.engines.levelset.fluid import (
    FlowSolver,
    FlowState,
    Grid,
    PressureSolver,
    ViscousSolver,
    divergence,
)


def _laplacian(grid: Grid, p):
    """The 5-point Laplacian at cell centres, periodic in x, Neumann (mirror) at the walls."""
    h = grid.h
    ghost = np.vstack([p[:1], p, p[-1:]])
    return ((np.roll(p, -1, 1) - 2 * p + np.roll(p, 1, 1)) / h**2
            + (ghost[2:] - 2 * p + ghost[:-2]) / h**2)


def test_pressure_solver_inverts_the_neumann_laplacian_exactly():
    grid = Grid(16, 12, 2.0)
    rhs = np.random.default_rng(0).standard_normal((12, 16))
    rhs -= rhs.mean()
    p = PressureSolver(grid).solve(rhs)
    assert np.max(np.abs(_laplacian(grid, p) - rhs)) < 1e-11 * np.max(np.abs(rhs))


def _exact_stress_divergence():
    """div(mu (grad w + grad w^T)) for a manufactured (u, v, mu), by sympy."""
    x, y = s.symbols("x y")
    u = s.sin(x) * s.cos(2 * y) + s.Rational(1, 3) * y
    v = s.cos(x) * s.sin(y) ** 2
    mu = 1 + s.Rational(1, 2) * s.sin(x + y) ** 2
    fx = s.diff(2 * mu * s.diff(u, x), x) + s.diff(mu * (s.diff(u, y) + s.diff(v, x)), y)
    fy = s.diff(mu * (s.diff(u, y) + s.diff(v, x)), x) + s.diff(2 * mu * s.diff(v, y), y)
    return [s.lambdify((x, y), e, "numpy") for e in (u, v, mu, fx, fy)]


def test_viscous_operator_is_second_order_and_symmetric():
    """The assembled full-stress operator against the exact divergence of the stress.

    Interior rows only (the manufactured field does not satisfy the walls' conditions).
    """
    u_f, v_f, mu_f, fx_f, fy_f = _exact_stress_divergence()
    errors = []
    for n in (32, 64, 128):
        grid = Grid(n, n, 2 * np.pi)
        mu = mu_f(*grid.centres)
        solver = ViscousSolver(grid, mu, mass=0.0)
        assert abs(solver.matrix - solver.matrix.T).max() < 1e-12 * abs(solver.matrix).max()
        xu, yu = grid.u_points
        xv, yv = grid.v_points
        w = np.concatenate([u_f(xu, yu).ravel(), v_f(xv, yv)[1:-1].ravel()])
        out = -(solver.matrix @ w)  # the matrix is minus the stress divergence
        au = out[: n * n].reshape(n, n)
        av = out[n * n:].reshape(n - 1, n)
        eu = np.abs(au - fx_f(xu, yu))[2:-2]
        ev = np.abs(av - fy_f(xv, yv)[1:-1])[2:-2]
        errors.append(max(eu.max(), ev.max()))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 1.9), (errors, orders)


def from_rest(grid: Grid, mu, steps: int, dt: float):
    """The flow between the shearing walls after ``steps`` steps from rest (Re = 1e-3)."""
    flow = FlowSolver(grid, reynolds=1e-3)
    state = flow.rest()
    for _ in range(steps):
        state = flow.step(state, mu, dt=dt)
    return state


def test_couette_flow_from_rest_is_reached_exactly_and_divergence_free():
    grid = Grid(16, 16, 4.0)
    state = from_rest(grid, np.ones((16, 16)), 40, 0.01)
    _, y = grid.u_points
    assert np.max(np.abs(state.u - y)) < 1e-8
    assert np.max(np.abs(state.v)) < 1e-8
    assert np.max(np.abs(divergence(grid, state.u, state.v))) < 1e-9


def test_a_run_starts_in_the_undisturbed_shear_which_stays_as_it_is():
    """The level-set engine's initial flow: the simple shear of the walls, a steady state of
    the discrete scheme at any Reynolds number (BDF1 and BDF2 steps leave it to 1e-9)."""
    grid = Grid(16, 16, 4.0)
    flow = FlowSolver(grid, reynolds=1.0)
    start = flow.undisturbed()
    assert np.array_equal(start.u, grid.u_points[1]) and not start.v.any()
    once = flow.step(start, np.ones((16, 16)), 0.05)
    twice = flow.step(once, np.ones((16, 16)), 0.05, previous=start)
    for state in (once, twice):
        assert np.max(np.abs(state.u - start.u)) < 1e-9 and np.max(np.abs(state.v)) < 1e-9


def test_two_viscosity_couette_is_exact():
    """Layers of viscosity 4 (y < 0) and 1 (y > 0) between walls moving at -+H/2.

    The shear stress tau is uniform, du/dy = tau/mu, so u is piecewise linear with
    tau = H / (H/2 (1/4 + 1)); harmonic corner viscosities make the discrete steady state
    equal to it at the u points.
    """
    grid = Grid(8, 16, 2.0)
    _, yc = grid.centres
    state = from_rest(grid, np.where(yc < 0, 4.0, 1.0), 60, 0.02)
    height = grid.height
    tau = height / (height / 2 * (1 / 4 + 1))
    _, y = grid.u_points
    exact = np.where(y < 0, -height / 2 + tau * (y + height / 2) / 4,
                     -height / 2 + tau * height / 8 + tau * y)
    assert np.max(np.abs(state.u - exact)) < 1e-8


def test_grid_refuses_too_few_cells():
    with pytest.raises(ValueError, match="4 x 4"):
        Grid(3, 8, 1.0)


def test_a_level_set_carried_by_the_computed_couette_flow():
    """The flow solver and the jet transport together: a circle sheared by u = y.

    The exact solution is phi0(x - y t, y); the computed flow is exact Couette flow, and
    the jet scheme is then exact up to its interpolation error.
    """
    from mcvesicle.engines.levelset.fluid import velocity_at
    from mcvesicle.engines.levelset.jet import Jet, NodeGrid, advect

    grid = Grid(32, 32, 4.0)
    state = from_rest(grid, np.ones((32, 32)), 40, 0.01)
    nodes = NodeGrid(64, 64, 4.0, -2.0)

    def phi0(x, y):
        dx, dy = x - 2.03, y - 0.017  # the centre off the nodes
        rho = np.hypot(dx, dy)
        return rho - 0.8, dx / rho, dy / rho, -dx * dy / rho**3

    jet = Jet.from_function(nodes, phi0)
    t_end, steps = 0.5, 20
    for _ in range(steps):
        jet = advect(nodes, jet, lambda x, y: velocity_at(grid, state, x, y), t_end / steps)
    x, y = nodes.nodes()
    exact = phi0(np.mod(x - y * t_end, 4.0), y)[0]
    band = np.abs(exact) < 0.3
    error = np.max(np.abs(jet.phi - exact)[band])
    print("couette transport error", error)
    assert error < 5e-5  # measured 1.2e-5


def test_bdf2_inertia_converges_at_second_order_in_time():
    """A manufactured unsteady flow at Re = 1 (a periodic cell on the Couette flow, with a
    pressure; its body force derived symbolically) on a fixed 32^2 grid, to t = 1. The
    changes of the velocity (RMS) as dt halves from 0.1 to 0.0125 fall at order 1.1, 1.06
    for BDF1 and 1.83, 1.91 for BDF2 (with the rotational pressure update), so the
    projection keeps the second order of the BDF2 inertia."""
    x, y, t = s.symbols("x y t")
    width = height = 4.0
    g = s.cos(2 * t)
    psi = 0.5 * g * s.sin(2 * s.pi * x / width) * (1 - (2 * y / height) ** 2) ** 2
    u, v = y + s.diff(psi, y), -s.diff(psi, x)  # zero on the walls, apart from their shear
    p = 0.7 * g * s.cos(2 * s.pi * x / width) * s.sin(s.pi * y / height)
    fu, fv = (s.diff(c, t) + u * s.diff(c, x) + v * s.diff(c, y) + s.diff(p, var)
              - s.diff(c, x, 2) - s.diff(c, y, 2) for c, var in ((u, x), (v, y)))
    exact_u, exact_v, exact_p, force_u, force_v = (
        s.lambdify((x, y, t), e + 0 * x, "numpy") for e in (u, v, p, fu, fv))
    grid = Grid(32, 32, width)
    (xu, yu), (xv, yv), (xc, yc) = grid.u_points, grid.v_points, grid.centres

    def exact(time: float) -> FlowState:
        return FlowState(exact_u(xu, yu, time), exact_v(xv, yv, time), exact_p(xc, yc, time))

    def solve(dt: float, order: int) -> FlowState:
        flow = FlowSolver(grid, reynolds=1.0)
        state, previous = exact(0.0), exact(-dt) if order == 2 else None
        for k in range(1, round(1.0 / dt) + 1):
            force = force_u(xu, yu, k * dt), force_v(xv, yv, k * dt)
            new = flow.step(state, np.ones((32, 32)), dt, force, previous=previous)
            state, previous = new, state if order == 2 else None
        return state

    for order, low, high in ((1, 0.9, 1.25), (2, 1.75, 2.3)):
        runs = [solve(dt, order) for dt in (0.1, 0.05, 0.025, 0.0125)]
        changes = np.array([np.sqrt(np.mean((a.u - b.u) ** 2) + np.mean((a.v - b.v) ** 2))
                            for a, b in itertools.pairwise(runs)])
        orders = np.log2(changes[:-1] / changes[1:])
        assert np.all((orders > low) & (orders < high)), (order, changes, orders)
