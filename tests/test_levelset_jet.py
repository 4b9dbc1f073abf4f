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


def test_zero_contour_is_fourth_order_accurate():
    from mcvesicle.engines.levelset.contour import zero_contour

    errors = []
    for n in (16, 32, 64):
        grid = NodeGrid(n, n, 1.0, 0.0)
        jet = Jet.from_function(grid, lambda x, y: circle(x, y, 0.47, 0.52, 0.23))
        px, py = zero_contour(grid, jet, 64)
        errors.append(np.max(np.abs(np.hypot(px - 0.47, py - 0.52) - 0.23)))
        steps = np.hypot(np.diff(px, append=px[0]), np.diff(py, append=py[0]))
        assert np.ptp(steps) < 1e-3 * steps.mean()  # equal arclength
        assert np.all(np.diff(np.unwrap(np.arctan2(py - 0.52, px - 0.47))) > 0)
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 3.5), (errors, orders)


def test_reinitialisation_restores_the_signed_distance():
    """phi = d (1 + 2 d) keeps the zero set of the distance d to a circle but not |grad phi|
    = 1; reinitialisation gives d back, with its gradient and cross derivative, at the
    orders of the Hermite interpolant (4 for phi, 3 for the gradient, 2 for phi_xy)."""
    from mcvesicle.engines.levelset.reinit import reinitialise

    def stretched(x, y):
        d, dx, dy, dxy = circle(x, y, 0.47, 0.52, 0.23)
        g, g1, g2 = d * (1 + 2 * d), 1 + 4 * d, 4.0
        return g, g1 * dx, g1 * dy, g1 * dxy + g2 * dx * dy

    errors = []
    for n in (20, 40, 80):
        grid = NodeGrid(n, n, 1.0, 0.0)
        jet = reinitialise(grid, Jet.from_function(grid, stretched))
        x, y = grid.nodes()
        d, dx, dy, dxy = circle(x, y, 0.47, 0.52, 0.23)
        band = np.abs(d) < 4 * grid.h  # the accurate band (reinit.BAND_CELLS = 6)
        errors.append([np.max(np.abs(a - b)[band]) for a, b in
                       ((jet.phi, d), (np.hypot(jet.phi_x - dx, jet.phi_y - dy), 0.0),
                        (jet.phi_xy, dxy))])
    errors = np.array(errors)
    orders = np.log2(errors[:-1] / errors[1:])
    print("reinit errors", errors.tolist(), "orders", orders.tolist())
    assert np.all(orders[:, 0] > 3.5) and np.all(orders[:, 1] > 2.5)
    assert orders[-1, 2] > 1.5, orders  # phi_xy: pre-asymptotic on the coarsest grid


def test_material_label_is_extended_along_normals():
    """cos theta0 (1 + 2 d) extended from a circle centred at the label's origin is
    cos theta0 again (constant along the radial normals), within three cells of the
    interface, at the orders of the Hermite interpolant."""
    from mcvesicle.engines.levelset.material import extend, label_jets

    errors = []
    for n in (20, 40, 80):
        grid = NodeGrid(n, n, 1.0, 0.0)
        level_set = Jet.from_function(grid, lambda x, y: circle(x, y, 0.47, 0.52, 0.23))
        cos, _ = label_jets(grid, (0.47, 0.52))
        d, dx, dy, dxy = level_set.phi, level_set.phi_x, level_set.phi_y, level_set.phi_xy
        g = 1 + 2 * d  # spoil the field off the interface, keep it on
        spoilt = Jet(cos.phi * g, cos.phi_x * g + 2 * cos.phi * dx,
                     cos.phi_y * g + 2 * cos.phi * dy,
                     cos.phi_xy * g + 2 * (cos.phi_x * dy + cos.phi_y * dx) + 2 * cos.phi * dxy)
        fixed = extend(grid, level_set, spoilt)
        band = np.abs(d) < 3 * grid.h
        errors.append([np.max(np.abs(fixed.phi - cos.phi)[band]),
                       np.max(np.hypot(fixed.phi_x - cos.phi_x, fixed.phi_y - cos.phi_y)[band]),
                       np.max(np.abs(fixed.phi_xy - cos.phi_xy)[band])])
    errors = np.array(errors)
    orders = np.log2(errors[:-1] / errors[1:])
    print("extension errors", errors.tolist(), "orders", orders.tolist())
    assert np.all(orders[:, 0] > 3.5) and np.all(orders[:, 1] > 2.5) and orders[-1, 2] > 2.0


def test_low_pass_keeps_resolved_modes_and_removes_sub_stencil_wiggles():
    """The interface filter of reinitialisation: a mode of wavelength 2.5 cutoffs is kept to
    1e-6, one of 0.8 cutoff is removed to 1e-9 (weights exp(-36 (k/k_c)^36))."""
    from mcvesicle.engines.levelset.reinit import low_pass

    t = 2 * np.pi * np.arange(512) / 512
    radius = 1 + 0.1 * np.cos(3 * t)
    smooth_x, smooth_y = radius * np.cos(t), radius * np.sin(t)
    length = float(np.sum(np.hypot(np.diff(smooth_x, append=smooth_x[:1]),
                                   np.diff(smooth_y, append=smooth_y[:1]))))
    cutoff = length / 7.5  # mode 3 has wavelength 2.5 cutoffs
    x, y = low_pass(smooth_x, smooth_y, cutoff)
    assert max(np.abs(x - smooth_x).max(), np.abs(y - smooth_y).max()) < 1e-6
    wiggle = 1e-3 * np.cos(10 * t)  # wavelength 0.75 cutoffs
    x, y = low_pass(smooth_x + wiggle, smooth_y, cutoff)
    assert np.abs(x - smooth_x).max() < 1e-9
