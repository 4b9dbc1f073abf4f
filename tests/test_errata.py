"""Symbolic derivations behind docs/errata.md: each erratum is derived here, not asserted.

The paper's modal equations (labels eqn:angen, eqn:bngen) are taken as the starting point;
every other printed formula is derived from them with sympy and compared.
"""

from __future__ import annotations

import sympy as sp

C, lam, Q, kbar, eps, t = sp.symbols("C lambda Q kappabar epsilon t", positive=True)
P0 = sp.Symbol("P_0")


def modal_rates(a: dict, b: dict, c: dict, d: dict, p0):
    """da_n/dt, db_n/dt of eqn:angen/eqn:bngen with H0 = 0 and no spontaneous curvature."""
    da, db = {}, {}
    for n in a:
        alpha = C * p0 + n**2 - 1
        k = n / (2 * C * (1 + lam))
        da[n] = k * (-alpha * a[n] - c[n])
        db[n] = sp.KroneckerDelta(n, 2) / (1 + lam) + k * (-alpha * b[n] - d[n])
    return da, db


def closure(a, b, c, d, weight, drive):
    """P0 = [drive*b2 - C^-1 sum n w_n C_n] / sum n w_n (a_n^2 + b_n^2), with C_n of eqcn."""
    num = drive * b[2] - sum(n * weight(n) * ((n**2 - 1) * (a[n] ** 2 + b[n] ** 2)
                                              + a[n] * c[n] + b[n] * d[n]) for n in a) / C
    den = sum(n * weight(n) * (a[n] ** 2 + b[n] ** 2) for n in a)
    return num / den


def _symbols(modes):
    a = {n: sp.Symbol(f"a{n}") for n in modes}
    b = {n: sp.Symbol(f"b{n}") for n in modes}
    c = {n: sp.Symbol(f"c{n}") for n in modes}
    d = {n: sp.Symbol(f"d{n}") for n in modes}
    return a, b, c, d


def _form_rate(a, b, da, db, g):
    return sp.simplify(sum(g(n) * (a[n] * da[n] + b[n] * db[n]) for n in a))


def test_E1_area_closure_conserves_the_area_form():
    """d/dt sum (n^2-1)(a_n^2+b_n^2) = 0 fixes P0 with weights n(n^2-1) and 6 b_2."""
    a, b, c, d = _symbols((2, 3, 4))
    p_area = closure(a, b, c, d, lambda n: n**2 - 1, 6)
    da, db = modal_rates(a, b, c, d, p_area)
    assert _form_rate(a, b, da, db, lambda n: n**2 - 1) == 0
    # Solving the conservation condition for P0 gives the same closure, uniquely.
    da, db = modal_rates(a, b, c, d, P0)
    solved = sp.solve(_form_rate(a, b, da, db, lambda n: n**2 - 1), P0)
    assert len(solved) == 1 and sp.simplify(solved[0] - p_area) == 0


def test_E1_printed_closure_conserves_the_wrong_form():
    """The printed P0 (weights n(2n^2-1), 14 b_2) conserves sum (2n^2-1)|a_n|^2 instead."""
    a, b, c, d = _symbols((2, 3, 4))
    p_paper = closure(a, b, c, d, lambda n: 2 * n**2 - 1, 14)
    da, db = modal_rates(a, b, c, d, p_paper)
    assert _form_rate(a, b, da, db, lambda n: 2 * n**2 - 1) == 0
    area_rate = _form_rate(a, b, da, db, lambda n: n**2 - 1)
    assert area_rate != 0
    # ... and the two agree when only mode 2 is active.
    only2 = {a[3]: 0, b[3]: 0, a[4]: 0, b[4]: 0}
    assert sp.simplify(area_rate.subs(only2)) == 0


def test_E2_angle_equation_prefactor_is_half_the_printed_one():
    """With (a2, b2) = Q (cos 2phi, sin 2phi), the mode-2 system gives
    phi_t = [cos 2phi + (kbar/C) sin(2phi + eps t)] / (2 (1+lam) Q), not beta = 1/((1+lam)Q)."""
    phi = sp.Symbol("phi")
    a = {2: Q * sp.cos(2 * phi)}
    b = {2: Q * sp.sin(2 * phi)}
    c = {2: kbar * sp.cos(eps * t)}
    d = {2: -kbar * sp.sin(eps * t)}
    p_area = closure(a, b, c, d, lambda n: n**2 - 1, 6)
    da, db = modal_rates(a, b, c, d, p_area)
    # phi = atan2(b2, a2)/2  =>  phi_t = (a2 db2 - b2 da2) / (2 Q^2)
    phi_t = sp.simplify((a[2] * db[2] - b[2] * da[2]) / (2 * Q**2))
    derived = (sp.cos(2 * phi) + kbar / C * sp.sin(2 * phi + eps * t)) / (2 * (1 + lam) * Q)
    assert sp.simplify(sp.expand_trig(phi_t - derived)) == 0
    # and the shape stays on the circle a2^2 + b2^2 = Q^2:
    assert sp.simplify(a[2] * da[2] + b[2] * db[2]) == 0
    beta_paper = 1 / ((1 + lam) * Q)
    ratio = sp.simplify(derived / (beta_paper * (sp.cos(2 * phi)
                                                 + kbar / C * sp.sin(2 * phi + eps * t))))
    assert ratio == sp.Rational(1, 2)


def test_E3_sign_of_alpha2_b2_in_section_4_1():
    """eqn:bngen with n = 2, H0 = 0:
    db2/dt = 1/(1+lam) + (C^-1/(1+lam)) (-alpha2 b2 + kbar sin(eps t)); the paper prints +alpha2 b2.
    """
    a, b, _, _ = _symbols((2,))
    alpha2 = sp.Symbol("alpha2")
    p_from_alpha = (alpha2 - 3) / C
    _, db = modal_rates(a, b, {2: kbar * sp.cos(eps * t)}, {2: -kbar * sp.sin(eps * t)},
                        p_from_alpha)
    derived = 1 / (1 + lam) + (-alpha2 * b[2] + kbar * sp.sin(eps * t)) / (C * (1 + lam))
    printed = 1 / (1 + lam) + (alpha2 * b[2] + kbar * sp.sin(eps * t)) / (C * (1 + lam))
    assert sp.simplify(db[2] - derived) == 0
    assert sp.simplify(db[2] - printed) != 0


def test_E5_inner_equation_sign_and_its_solution():
    """Expanding eq: pos with phi = eps^(1/2) p1 gives p1' = beta (2 sigma p1 + sigma^2/2 - alpha);
    the paper prints the negative (pinnereq1). Its printed solution pin1 solves the derived
    equation, not the printed one."""
    sigma, alpha, p1, c1 = sp.symbols("sigma alpha p1 C1", real=True)
    beta = sp.Symbol("beta", positive=True)
    delta = sp.Symbol("delta", positive=True)  # delta = eps^(1/2)
    phi = delta * p1
    rhs = beta * (sp.cos(2 * phi) - (1 + delta**2 * alpha) * sp.cos(2 * phi + delta * sigma))
    # eps^(1/2) phi_sigma = delta * delta * p1'  ->  p1' = rhs / delta^2 at leading order
    leading = sp.series(rhs, delta, 0, 3).removeO().coeff(delta, 2)
    derived = beta * (2 * sigma * p1 + sigma**2 / 2 - alpha)
    assert sp.simplify(leading - derived) == 0
    upsilon = sp.sqrt(sp.pi / beta) * (1 - 4 * beta * alpha) / 8
    pin1 = -sigma / 4 + upsilon * (sp.erf(sp.sqrt(beta) * sigma) + c1) * sp.exp(beta * sigma**2)
    residual = sp.diff(pin1, sigma) - derived.subs(p1, pin1)
    assert sp.simplify(residual) == 0
    printed = beta * (alpha - sigma**2 / 2 - 2 * sigma * p1)
    assert sp.simplify(sp.diff(pin1, sigma) - printed.subs(p1, pin1)) != 0


def test_E4_leading_inner_solution_has_sigma_squared():
    """p0 = atan(C0 exp(beta sigma^2)) solves p0' = beta sigma sin 2p0 (pinnereq0); in tau,
    beta sigma^2 = beta (tau - 3pi/2)^2 / eps, the square that po_right drops."""
    sigma, beta, c0 = sp.symbols("sigma beta C0", positive=True)
    p0 = sp.atan(c0 * sp.exp(beta * sigma**2))
    assert sp.simplify(sp.diff(p0, sigma) - beta * sigma * sp.sin(2 * p0)) == 0
    wrong = sp.atan(c0 * sp.exp(beta * sigma))
    assert sp.simplify(sp.diff(wrong, sigma) - beta * sigma * sp.sin(2 * wrong)) != 0
