"""Free-space Stokes layer potentials: quadrature, signs, jump relations."""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
from scipy.integrate import quad

from mcvesicle.geometry import Curve
from mcvesicle.stokes import (
    apply_double_layer,
    apply_single_layer,
    double_layer_matrix,
    evaluate_double_layer_off,
    evaluate_single_layer_off,
    kress_weights,
    single_layer_matrix,
    split_components,
    stack_components,
)

LEVELS = (8, 16, 32, 64)


# --------------------------------------------------------------------------------------------
# Geometries given analytically in the parameter, so that references can use any tau.


class Ellipse:
    """X(tau) = c + Q(phi) (a cos tau, b sin tau): a rotated, shifted ellipse (circle if a = b)."""

    def __init__(self, a: float, b: float, centre=(0.3, -0.2), phi: float = 0.4) -> None:
        self.a, self.b, self.c, self.cs, self.sn = a, b, centre, math.cos(phi), math.sin(phi)

    def point(self, t: float) -> tuple[float, float]:
        u, v = self.a * math.cos(t), self.b * math.sin(t)
        return self.c[0] + self.cs * u - self.sn * v, self.c[1] + self.sn * u + self.cs * v

    def deriv(self, t: float) -> tuple[float, float]:
        u, v = -self.a * math.sin(t), self.b * math.cos(t)
        return self.cs * u - self.sn * v, self.sn * u + self.cs * v

    def curve(self, n: int) -> Curve:
        t = 2.0 * np.pi * np.arange(n) / n
        u, v = self.a * np.cos(t), self.b * np.sin(t)
        return Curve.from_points(
            self.c[0] + self.cs * u - self.sn * v, self.c[1] + self.sn * u + self.cs * v
        )


CIRCLE = Ellipse(1.3, 1.3)
ELLIPSE = Ellipse(2.0, 1.0)
GEOMETRIES = {"circle": CIRCLE, "ellipse": ELLIPSE}


def density(t):
    """A smooth, non-polynomial test density (entire x-part, y-part analytic in |Im t| < 0.66)."""
    return np.exp(np.sin(t)), np.cos(t) / (2.0 + np.sin(2.0 * t)) + 0.3


def density_at(n: int) -> np.ndarray:
    return stack_components(*density(2.0 * np.pi * np.arange(n) / n))


def _quad_periodic(g, t0: float, peak: float | None = None) -> float:
    """int of g over [t0, t0 + 2 pi]: a log singularity at t0 sits at the ends; peak is a hint."""
    pts = None if peak is None else [peak]
    val, _ = quad(g, t0, t0 + 2.0 * np.pi, epsabs=1e-14, epsrel=1e-13, limit=400, points=pts)
    return val


def _stokeslet_times(geo: Ellipse, x, y, t, comp: int) -> float:
    px, py = geo.point(t)
    dx, dy = geo.deriv(t)
    rx, ry = x - px, y - py
    r2 = rx * rx + ry * ry
    fx, fy = (float(v) for v in density(t))
    rf = (rx * fx + ry * fy) / r2
    val = -0.5 * math.log(r2) * (fx, fy)[comp] + (rx, ry)[comp] * rf
    return val * math.hypot(dx, dy) / (4.0 * math.pi)


def _stresslet_times(geo: Ellipse, x, y, t, comp: int) -> float:
    px, py = geo.point(t)
    dx, dy = geo.deriv(t)
    rx, ry = x - px, y - py
    r2 = rx * rx + ry * ry
    qx, qy = (float(v) for v in density(t))
    rn_s = rx * dy - ry * dx  # (r . n) s'
    return rn_s * (rx * qx + ry * qy) * (rx, ry)[comp] / (math.pi * r2 * r2)


def quad_single(geo: Ellipse, x: float, y: float, t0: float) -> np.ndarray:
    """S[f](x, y) by adaptive quadrature over [t0, t0 + 2 pi]."""
    return np.array(
        [_quad_periodic(lambda t, k=k: _stokeslet_times(geo, x, y, t, k), t0) for k in (0, 1)]
    )


def quad_double(geo: Ellipse, x: float, y: float, t0: float, peak: float | None = None):
    """D[q](x, y) by adaptive quadrature over [t0, t0 + 2 pi] (x off Gamma)."""
    return np.array(
        [_quad_periodic(lambda t, k=k: _stresslet_times(geo, x, y, t, k), t0, peak) for k in (0, 1)]
    )


def _chord(geo: Ellipse, t0: float, t: float) -> tuple[float, float, float, float]:
    """X(t0) - X(t) = 2 sin(d/2) X'(m), m = (t0 + t)/2, d = t0 - t (exact for an ellipse)."""
    mx, my = geo.deriv(0.5 * (t0 + t))
    return 2.0 * math.sin(0.5 * (t0 - t)), mx, my, mx * mx + my * my


def _stokeslet_on(geo: Ellipse, t0: float, t: float, comp: int) -> float:
    """Stokeslet kernel on Gamma without cancellation: rho = |2 sin(d/2)| |X'(m)|, r || X'(m)."""
    s, mx, my, m2 = _chord(geo, t0, t)
    fx, fy = (float(v) for v in density(t))
    log_rho = math.log(abs(s)) + 0.5 * math.log(m2)
    val = -log_rho * (fx, fy)[comp] + (mx, my)[comp] * (mx * fx + my * fy) / m2
    return val * math.hypot(*geo.deriv(t)) / (4.0 * math.pi)


def _stresslet_on(geo: Ellipse, t0: float, t: float, comp: int) -> float:
    """Double-layer kernel on Gamma in closed form for the ellipse.

    (r . n_t) s'(t) = X'(m) x X'(t) 2 sin(d/2) = -2 a b sin^2(d/2), so
    (1/pi) (r . n) r r^T / rho^4 s' = -(a b / (2 pi)) X'(m) X'(m)^T / |X'(m)|^4: smooth, with
    no cancellation at t = t0 (where it gives the limit -(H/(2 pi)) t t^T s').
    """
    _, mx, my, m2 = _chord(geo, t0, t)
    qx, qy = (float(v) for v in density(t))
    return -(geo.a * geo.b / (2.0 * math.pi)) * (mx, my)[comp] * (mx * qx + my * qy) / m2**2


@cache
def on_surface_reference(name: str, kind: str) -> np.ndarray:
    """Refined S[f] or D[f] at the 8 nodes alpha = 2 pi k / 8 (common to all LEVELS), (2, 8)."""
    geo = GEOMETRIES[name]
    kernel = _stokeslet_on if kind == "S" else _stresslet_on
    t = 2.0 * np.pi * np.arange(8) / 8
    return np.array(
        [
            [_quad_periodic(lambda t, t0=t0, k=k: kernel(geo, t0, t, k), t0) for t0 in t]
            for k in (0, 1)
        ]
    )


def on_surface_errors(name: str, kind: str) -> np.ndarray:
    geo, ref = GEOMETRIES[name], on_surface_reference(name, kind)
    apply = apply_single_layer if kind == "S" else apply_double_layer
    errs = []
    for n in LEVELS:
        ux, uy = split_components(apply(geo.curve(n), density_at(n)))
        sub = slice(None, None, n // 8)
        errs.append(max(np.max(np.abs(ux[sub] - ref[0])), np.max(np.abs(uy[sub] - ref[1]))))
    return np.array(errs)


def assert_geometric(errs: np.ndarray, final: float) -> None:
    """Errors at N = 8, 16, 32, 64 fall geometrically (log-reduction per doubling grows)."""
    assert errs[-1] <= final
    gains = -np.diff(np.log10(errs))  # decades gained per doubling of N
    assert np.all(gains > 1.5)
    # Geometric convergence e ~ C rho^-N gains ever more decades per doubling (twice as many
    # asymptotically); an algebraic rate N^-p gains a constant p log10(2) decades.
    assert gains[1] > 1.5 * gains[0]


# --------------------------------------------------------------------------------------------
# Kress weights


@pytest.mark.parametrize("n", [8, 16, 64])
def test_kress_weights_exact_on_trigonometric_modes(n: int) -> None:
    t = 2.0 * np.pi * np.arange(n) / n
    r = kress_weights(n)
    worst = 0.0
    for m in range(n // 2 + 1):
        for g, exact in (
            (np.cos(m * t), -2.0 * np.pi * np.cos(m * t) / m if m else 0.0 * t),
            (np.sin(m * t), -2.0 * np.pi * np.sin(m * t) / m if m else 0.0 * t),
        ):
            worst = max(worst, float(np.max(np.abs(r @ g - exact))))
    assert worst <= 1e-13
    assert np.max(np.abs(r - r.T)) <= 1e-15  # symmetric circulant
    assert np.max(np.abs(r - np.roll(np.roll(r, 1, 0), 1, 1))) == 0.0


def test_kress_weights_reject_odd_n() -> None:
    with pytest.raises(ValueError, match="even"):
        kress_weights(9)


# --------------------------------------------------------------------------------------------
# Single layer


def circle_single_layer_exact(radius: float, fx: dict, fy: dict, theta: np.ndarray):
    """S[f] on a circle for a trigonometric density, in closed form.

    On the circle rho^2 = 4 R^2 sin^2((theta - phi)/2) and r r^T / rho^2 = (I - P(theta + phi))/2
    with P(psi) = [[cos psi, sin psi], [sin psi, -cos psi]]. Hence, with
    int log(4 sin^2((theta - phi)/2)) e^{i m phi} dphi = -2 pi e^{i m theta} / |m| (0 for m = 0),
    S[f] = R/(4 pi) [ sum_m (pi/m) f_m(theta) - 2 pi log R f_0 + pi f_0 - (1/2) int P f dphi ],
    where only the first harmonic a cos + b sin of f survives in int P f:
    int cos(theta + phi) g = pi (a cos theta - b sin theta), int sin(theta + phi) g =
    pi (a sin theta + b cos theta). Densities are {m: (a_m, b_m)} for a_m cos + b_m sin.
    """

    def log_part(g: dict) -> np.ndarray:
        out = -2.0 * np.pi * math.log(radius) * g.get(0, (0.0, 0.0))[0] * np.ones_like(theta)
        for m, (a, b) in g.items():
            if m:
                out += (np.pi / m) * (a * np.cos(m * theta) + b * np.sin(m * theta))
        return out

    def c_int(g: dict) -> np.ndarray:
        a, b = g.get(1, (0.0, 0.0))
        return np.pi * (a * np.cos(theta) - b * np.sin(theta))

    def s_int(g: dict) -> np.ndarray:
        a, b = g.get(1, (0.0, 0.0))
        return np.pi * (a * np.sin(theta) + b * np.cos(theta))

    px = c_int(fx) + s_int(fy)
    py = s_int(fx) - c_int(fy)
    ux = log_part(fx) + np.pi * fx.get(0, (0.0, 0.0))[0] - 0.5 * px
    uy = log_part(fy) + np.pi * fy.get(0, (0.0, 0.0))[0] - 0.5 * py
    return radius / (4.0 * np.pi) * ux, radius / (4.0 * np.pi) * uy


def test_single_layer_circle_closed_form() -> None:
    radius = 1.3
    fx = {0: (0.5, 0.0), 1: (0.7, -0.4), 3: (1.0, 0.2)}
    fy = {0: (-0.2, 0.0), 1: (-0.3, 0.9), 2: (0.4, 1.1)}

    def trig(g: dict, t: np.ndarray) -> np.ndarray:
        return sum(a * np.cos(m * t) + b * np.sin(m * t) for m, (a, b) in g.items())

    worst = 0.0
    for n in (16, 32, 64):
        theta = 2.0 * np.pi * np.arange(n) / n
        curve = Curve.from_points(0.4 + radius * np.cos(theta), -1.0 + radius * np.sin(theta))
        u = apply_single_layer(curve, stack_components(trig(fx, theta), trig(fy, theta)))
        ex, ey = circle_single_layer_exact(radius, fx, fy, theta)
        worst = max(worst, float(np.max(np.abs(u - stack_components(ex, ey)))))
    assert worst <= 1e-13


@pytest.mark.parametrize("name", ["circle", "ellipse"])
def test_single_layer_spectral_convergence(name: str) -> None:
    """Measured: circle 6.2e-3, 9.4e-5, 8.8e-8, 5.6e-13; ellipse 1.1e-2, 1.5e-4, 1.5e-7, 9.3e-13."""
    errs = on_surface_errors(name, "S")
    assert_geometric(errs, 2e-12)


def test_single_layer_of_normal_vanishes_and_weighted_symmetry() -> None:
    """S[n] = 0 on Gamma (div-free Stokeslet, Gauss); S_ij / s'_j is symmetric."""
    curve = ELLIPSE.curve(64)
    s = single_layer_matrix(curve)
    assert np.max(np.abs(s @ stack_components(*curve.normal))) <= 1e-12
    sym = s / np.tile(curve.speed, 2)[None, :]
    assert np.max(np.abs(sym - sym.T)) <= 1e-14 * np.max(np.abs(sym))


# --------------------------------------------------------------------------------------------
# Double layer


def test_double_layer_rigid_body_identity() -> None:
    """D[q] = -q/2 on Gamma for q = U + omega (x - x0)^perp (D_in[q] = -q, jump -q/2)."""
    curve = ELLIPSE.curve(64)
    d = double_layer_matrix(curve)
    ones, zeros = np.ones(64), np.zeros(64)
    fields = [
        stack_components(ones, zeros),
        stack_components(zeros, ones),
        stack_components(-(curve.y - 0.7), curve.x + 0.25),
    ]
    worst = max(float(np.max(np.abs(d @ q + 0.5 * q))) for q in fields)
    assert worst <= 1e-12


@pytest.mark.parametrize("name", ["circle", "ellipse"])
def test_double_layer_spectral_convergence(name: str) -> None:
    """Measured: circle 3.2e-3, 1.6e-5, 4.3e-10, 1.0e-15; ellipse 1.7e-2, 7.1e-5, 1.9e-9, 6.7e-16.

    The reference uses the cancellation-free closed-form kernel of :func:`_stresslet_on`.
    """
    errs = on_surface_errors(name, "D")
    assert_geometric(errs, 1e-13)


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
def test_double_layer_jump_relations_from_near_surface_limits() -> None:
    """D_in = D - q/2, D_out = D + q/2: Richardson limit of quad values at X -/+ eps n.

    The near-surface integrand peaks like 1/eps, so quad may warn that 1e-14 absolute accuracy
    is out of reach; measured worst error of the O(eps^3) limit vs D[q] -/+ q/2 is 2e-8 (a sign
    error in the jump would give |q| ~ 1).
    """
    geo = ELLIPSE
    n = 64
    curve = geo.curve(n)
    dq = split_components(apply_double_layer(curve, density_at(n)))
    q = density(2.0 * np.pi * np.arange(n) / n)
    nx, ny = curve.normal
    worst = 0.0
    for i in (5, 22, 41):
        t0 = 2.0 * np.pi * i / n
        px, py = geo.point(t0)
        for side in (-1.0, 1.0):
            vals = []
            for eps in (1e-3, 2e-3, 4e-3):
                x, y = px + side * eps * nx[i], py + side * eps * ny[i]
                vals.append(quad_double(geo, x, y, t0 - np.pi, peak=t0))
            limit = (8.0 * vals[0] - 6.0 * vals[1] + vals[2]) / 3.0  # O(eps^3)
            expect = np.array([dq[0][i], dq[1][i]]) + side * 0.5 * np.array([q[0][i], q[1][i]])
            worst = max(worst, float(np.max(np.abs(limit - expect))))
    assert worst <= 1e-7


def test_double_layer_of_constant_off_surface() -> None:
    """D[e] = -e strictly inside and 0 outside (trapezoid far from Gamma)."""
    curve = ELLIPSE.curve(64)
    e = stack_components(np.full(64, 0.3), np.full(64, -1.2))
    inside = evaluate_double_layer_off(curve, e, np.array([[0.3, -0.2], [0.9, 0.1]]))
    outside = evaluate_double_layer_off(curve, e, np.array([[4.0, 2.0], [-3.0, -2.5]]))
    assert np.max(np.abs(inside - np.array([-0.3, 1.2]))) <= 1e-12
    assert np.max(np.abs(outside)) <= 1e-12


# --------------------------------------------------------------------------------------------
# Off-surface evaluation


@pytest.mark.parametrize("point", [(0.5, -0.1), (3.5, 2.0)])
def test_off_surface_against_quad(point: tuple[float, float]) -> None:
    curve = ELLIPSE.curve(64)
    f = density_at(64)
    targets = np.array([point])
    s_ref = quad_single(ELLIPSE, *point, 0.0)
    d_ref = quad_double(ELLIPSE, *point, 0.0)
    assert np.max(np.abs(evaluate_single_layer_off(curve, f, targets)[0] - s_ref)) <= 1e-12
    assert np.max(np.abs(evaluate_double_layer_off(curve, f, targets)[0] - d_ref)) <= 1e-12


def test_single_layer_continuous_across_gamma() -> None:
    """Off-surface S at the centre of a large circle vs the on-surface operator's mean value.

    For a density f = e (constant) on a circle of radius R, S[e] is constant inside
    (= R/(4 pi) (-2 pi log R + pi) e by the closed form) and equals the on-surface value.
    """
    radius, n = 1.3, 64
    theta = 2.0 * np.pi * np.arange(n) / n
    curve = Curve.from_points(radius * np.cos(theta), radius * np.sin(theta))
    e = stack_components(np.full(n, 0.8), np.full(n, -0.5))
    on = split_components(apply_single_layer(curve, e))
    off = evaluate_single_layer_off(curve, e, np.array([[0.0, 0.0], [0.2, -0.3]]))
    value = radius / (4.0 * np.pi) * (-2.0 * np.pi * math.log(radius) + np.pi)
    assert np.max(np.abs(off - value * np.array([0.8, -0.5]))) <= 1e-13
    assert np.max(np.abs(on[0] - 0.8 * value)) <= 1e-13
    assert np.max(np.abs(on[1] + 0.5 * value)) <= 1e-13


# --------------------------------------------------------------------------------------------
# The full interface equation for lam != 1


def drop_in_strain(lam: float, d: float, e: float, p0: float, theta: np.ndarray):
    """Exact 2D Stokes flow in and around the unit circle in u_inf = (x, -y); returns (u, f).

    Derivation (checked with sympy). With u = (psi_y, -psi_x) and biharmonic psi ~ sin(2 theta),
    take psi_out = (r^2/2 + B + C/r^2) sin 2theta (decaying disturbance, unit viscosity) and
    psi_in = (d r^2/2 + e r^4) sin 2theta, i.e. u_in = d (x, -y) + e (2x^3 + 6xy^2,
    -6x^2 y - 2y^3), viscosity lam, pressures p_out = 4B cos 2theta / r^2,
    p_in = 12 lam e (x^2 - y^2) + p0. At r = 1: u_r = (2B + 2C + 1) cos 2theta outside and
    (d + 2e) cos 2theta inside; u_theta = (2C - 1) sin 2theta and -(d + 4e) sin 2theta.
    Continuity of velocity gives B = d + 3e - 1, C = (1 - d - 4e)/2. With the stresses
    sigma = -p I + mu (grad u + grad u^T) at r = 1, n = e_r and f_theta = f . e_theta (the
    counter-clockwise tangent), the force that the interface exerts on the fluid,
    f = sigma_in n - sigma_out n, is
        f_r = -p0 + (2 (1 + lam) d - 4) cos 2theta,
        f_theta = (4 - 2 (1 + lam)(d + 6e)) sin 2theta.
    Taylor's clean drop with tension gamma (tangential stress continuous, normal stress jump
    gamma H with H = 1) is d = 2/(1 + lam), e = 0, p0 = gamma: f = -gamma n and the interface
    moves with the uniform interior strain u = 2/(1 + lam) (x, -y).
    """
    c2, s2 = np.cos(2.0 * theta), np.sin(2.0 * theta)
    fr = -p0 + (2.0 * (1.0 + lam) * d - 4.0) * c2
    ft = (4.0 - 2.0 * (1.0 + lam) * (d + 6.0 * e)) * s2
    x, y = np.cos(theta), np.sin(theta)
    f = stack_components(fr * x - ft * y, fr * y + ft * x)
    u = stack_components(
        d * x + e * (2.0 * x**3 + 6.0 * x * y**2), -d * y - e * (6.0 * x**2 * y + 2.0 * y**3)
    )
    return u, f


@pytest.mark.parametrize("lam", [0.1, 1.0, 4.5, 40.0])
@pytest.mark.parametrize("case", ["taylor", "forced"])
def test_interface_equation_drop_in_strain(lam: float, case: str) -> None:
    d, e, p0 = (2.0 / (1.0 + lam), 0.0, 0.7) if case == "taylor" else (0.6, -0.25, 1.1)
    worst = 0.0
    for n in (32, 64):
        theta = 2.0 * np.pi * np.arange(n) / n
        curve = Curve.from_points(np.cos(theta), np.sin(theta))
        exact, f = drop_in_strain(lam, d, e, p0, theta)
        u_inf = stack_components(curve.x, -curve.y)
        lhs = 0.5 * (1.0 + lam) * np.eye(2 * n) - (1.0 - lam) * double_layer_matrix(curve)
        u = np.linalg.solve(lhs, u_inf + apply_single_layer(curve, f))
        worst = max(worst, float(np.max(np.abs(u - exact))))
    assert worst <= 1e-10


# --------------------------------------------------------------------------------------------
# Batch axis


def test_batch_axis_matches_single_calls() -> None:
    n = 32
    t = 2.0 * np.pi * np.arange(n) / n
    r = 1.0 + 0.2 * np.cos(3 * t) + 0.1 * np.sin(2 * t)
    shapes = [
        (np.cos(t), np.sin(t)),
        (2.0 * np.cos(t) + 0.3, np.sin(t) - 0.1),
        (r * np.cos(t), r * np.sin(t)),
    ]
    xs = np.stack([s[0] for s in shapes])
    ys = np.stack([s[1] for s in shapes])
    batch = Curve.from_points(xs, ys)
    singles = [Curve.from_points(*s) for s in shapes]
    dens = np.stack([density_at(n) * (k + 1.0) for k in range(3)])
    targets = np.array([[0.1, 0.05], [5.0, -3.0]])

    def rel(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))

    for build in (single_layer_matrix, double_layer_matrix):
        mats = build(batch)
        assert mats.shape == (3, 2 * n, 2 * n)
        assert max(rel(mats[k], build(c)) for k, c in enumerate(singles)) <= 1e-15
    for apply in (apply_single_layer, apply_double_layer):
        out = apply(batch, dens)
        assert max(rel(out[k], apply(c, dens[k])) for k, c in enumerate(singles)) <= 1e-14
    for evaluate in (evaluate_single_layer_off, evaluate_double_layer_off):
        out = evaluate(batch, dens, targets)
        assert out.shape == (3, 2, 2)
        errs = [rel(out[k], evaluate(c, dens[k], targets)) for k, c in enumerate(singles)]
        assert max(errs) <= 1e-14
    # a (2, 3, N) batch too
    deep = Curve.from_points(np.stack([xs, xs + 1.0]), np.stack([ys, ys]))
    shifted = Curve.from_points(xs[2] + 1.0, ys[2])
    assert rel(single_layer_matrix(deep)[1, 2], single_layer_matrix(shifted)) <= 1e-15
