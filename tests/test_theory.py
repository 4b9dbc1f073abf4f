"""The reduced-order theory engine against independent computations.

Each closed form is compared with a numerical solution of the system it approximates, in
the regime where it should hold, and the error is shown to shrink at the stated order.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mcvesicle.config import parse_config
from mcvesicle.engines.theory import (
    AngleEquation,
    composite_solution,
    critical_kappa_bar_over_c,
    large_k_solution,
    periodic_state,
    run_theory,
    small_k_solution,
    steady_deformation,
)
from mcvesicle.engines.theory.steady import steady_tension
from mcvesicle.parameters import deformation_amplitude
from mcvesicle.regimes import classify


def paper_config(k: float, t_end: float = 4 * np.pi, **extra):
    paper = {"eps": 0.01, "Q": 3.0, "C": 1.0, "lambda": 1.0, "M": 2, "kappa_bar_over_C": k}
    numerics = {"t_end": t_end, "dt": 0.01, **extra.pop("numerics", {})}
    return parse_config({"engine": "theory", "paper": {**paper, **extra}, "numerics": numerics})


# --- the modal system and the angle equation ---------------------------------------------


@pytest.mark.parametrize("k", [0.8, 0.9, 1.0, 1.1, 1.2])
def test_modal_system_and_angle_equation_agree(k):
    """Fig. 5 cases: the modal ODE and eqn:phitO1M=2 (derived prefactor) agree to 1e-6."""
    cfg = paper_config(k)
    ds = run_theory(cfg)
    tau = ds["time"].values
    eq = AngleEquation.from_physics(cfg.physics.reduced_area, 1.0, k)
    phi = eq.solve(tau, np.pi / 4)
    assert np.max(np.abs(ds["inclination_angle"].values - phi)) < 1e-6
    # The printed prefactor (beta twice too large) does not describe the modal system.
    printed = AngleEquation.from_physics(cfg.physics.reduced_area, 1.0, k, prefactor="paper")
    assert np.max(np.abs(ds["inclination_angle"].values - printed.solve(tau, np.pi / 4))) > 0.05


def test_fig5_swinging_at_08_and_tumbling_at_12():
    swing = run_theory(paper_config(0.8))
    tumble = run_theory(paper_config(1.2))
    s = classify(swing["time"].values, swing["inclination_angle"].values, discard=0.1)
    t = classify(tumble["time"].values, tumble["inclination_angle"].values, discard=0.1)
    assert s.regime == "swinging" and t.regime == "tumbling"
    assert s.period == pytest.approx(2 * np.pi, rel=1e-2)  # half the material's turn (4 pi)
    assert t.period == pytest.approx(2 * np.pi, rel=1e-2)  # loses pi per material half-turn
    assert 0.0 < s.min_inclination_angle < np.pi / 4


def test_area_form_is_conserved_with_mode3_bending_and_five_modes():
    """Default closure: sum (n^2-1)(a_n^2+b_n^2) constant to 1e-9 relative; the printed one
    drifts (erratum E1)."""
    def run(closure):
        cfg = parse_config({
            "physics": {"reduced_area": 0.99, "viscosity_ratio": 1.0, "capillary": 0.05},
            "membrane": {"bending": [{"mode": 3, "amplitude": 0.05}]},
            "initial": {"inclination": 0.5, "shape": [{"mode": 3, "amplitude": 0.3},
                                                      {"mode": 4, "amplitude": 0.2, "phase": 1.0},
                                                      {"mode": 5, "amplitude": 0.1}]},
            "numerics": {"t_end": 10.0, "dt": 0.01, "modes": 5, "closure": closure},
        })
        excess = 1.0 - run_theory(cfg)["reduced_area"].values
        return np.max(np.abs(excess / excess[0] - 1.0))

    assert run("area") < 1e-9
    assert run("paper") > 1e-3


def test_eps_split_invariance_and_the_paper_variables():
    """(eps, Q, C, kbar) = (0.01, 3, 1, 0.8) and (0.03, 1, 1/3, 0.8/3) are one physical problem.

    The engine is compared with an independent integration of the paper's printed variables
    (a_n, b_n in t_paper, eqn:angen/bngen with the area closure), rescaled by eps.
    """
    a = paper_config(0.8, t_end=3.0)
    b = parse_config({"paper": {"eps": 0.03, "Q": 1.0, "C": 1 / 3, "kappa_bar": 0.8 / 3,
                                "lambda": 1.0, "M": 2}, "numerics": {"t_end": 3.0, "dt": 0.01}})
    da, db = run_theory(a), run_theory(b)
    for name in ("inclination_angle", "deformation", "a", "b", "x"):
        assert np.max(np.abs(da[name].values - db[name].values)) < 1e-9

    eps, q, c, kbar, lam = 0.01, 3.0, 1.0, 0.8, 1.0

    def paper_rhs(t, y):
        a2, b2 = y
        c2, d2 = kbar * np.cos(eps * t), -kbar * np.sin(eps * t)
        p0 = (6 * b2 - 6 * (3 * (a2**2 + b2**2) + a2 * c2 + b2 * d2) / c) / (6 * (a2**2 + b2**2))
        alpha = c * p0 + 3
        k2 = 1 / (c * (1 + lam))
        return [k2 * (-alpha * a2 - c2), 1 / (1 + lam) + k2 * (-alpha * b2 - d2)]

    tau = da["time"].values
    y0 = [0.0, q]  # inclination pi/4
    sol = solve_ivp(paper_rhs, (0, tau[-1] / eps), y0, t_eval=tau / eps, rtol=1e-12,
                    atol=1e-14, method="DOP853")
    assert np.max(np.abs(eps * sol.y[0] - da["a"].values[:, 2])) < 1e-8
    assert np.max(np.abs(eps * sol.y[1] - da["b"].values[:, 2])) < 1e-8


def test_relaxation_to_the_uniform_steady_state():
    """Uniform membrane from a perturbed shape: b2 -> delta (eqn:rstwoeqRA), a2 -> 0,
    other modes -> 0, P -> 1/delta - 3/Ca, D -> delta (eqn:TaylorDeformConstB)."""
    cfg = parse_config({
        "physics": {"reduced_area": 0.995, "viscosity_ratio": 2.0, "capillary": 0.1},
        "initial": {"inclination": 0.3, "shape": [{"mode": 3, "amplitude": 0.4},
                                                  {"mode": 4, "amplitude": -0.3}]},
        "numerics": {"t_end": 15.0, "dt": 0.05, "modes": 4},
    })
    ds = run_theory(cfg)
    delta = deformation_amplitude(0.995)
    end = ds.isel(time=-1)
    assert end["b"].values[2] == pytest.approx(delta, rel=1e-8)
    assert np.max(np.abs(end["a"].values[2:])) < 1e-8
    assert np.max(np.abs(end["b"].values[3:])) < 1e-8
    assert end["deformation"].values == pytest.approx(steady_deformation(0.995), rel=1e-8)
    assert end["tension"].values[0] == pytest.approx(steady_tension(0.995, 0.1), rel=1e-7)
    assert end["inclination_angle"].values == pytest.approx(np.pi / 4, abs=1e-8)


# --- the M != 2 periodic state ----------------------------------------------------------------


@pytest.mark.parametrize("mode", [3, 4])
def test_periodic_state_for_m_not_2(mode):
    """The exact periodic state matches the modal ODE's long-time state; the paper's
    quasi-steady form eqn:ambmnot2 is its Ca -> 0 limit with an error O(Ca)."""
    errors = []
    for ca in (0.02, 0.01):
        amp = 0.3 * ca  # kappa_bar/C = 0.3
        cfg = parse_config({
            "physics": {"reduced_area": 0.99, "viscosity_ratio": 1.0, "capillary": ca},
            "membrane": {"bending": [{"mode": mode, "amplitude": amp}]},
            "numerics": {"t_end": 6.0, "dt": 0.01},
        })
        ds = run_theory(cfg)
        state = periodic_state(0.99, 1.0, ca, mode, complex(amp))
        tau = ds["time"].values[-50:]
        am, bm = state.modes(tau)
        assert np.max(np.abs(ds["a"].values[-50:, mode] - am)) < 1e-8
        assert np.max(np.abs(ds["b"].values[-50:, mode] - bm)) < 1e-8
        assert ds["b"].values[-1, 2] == pytest.approx(state.b2, rel=1e-8)
        assert ds["inclination_angle"].values[-1] == pytest.approx(np.pi / 4, abs=1e-9)
        alpha_m = ca * state.tension + mode**2 - 1
        quasi = -amp / alpha_m * np.cos(mode * tau / 2)
        errors.append(np.max(np.abs(am - quasi)) / np.max(np.abs(am)))
    assert errors[1] < 0.6 * errors[0]  # O(Ca): halving Ca halves the relative error
    assert errors[1] < 0.05


def test_m1_has_no_leading_order_effect():
    """Mode 1 is a translation: a mode-1 bending variation leaves the uniform dynamics."""
    cfg = parse_config({"physics": {"reduced_area": 0.99, "capillary": 0.05},
                        "membrane": {"bending": [{"mode": 1, "amplitude": 0.05}]},
                        "numerics": {"t_end": 3.0}})
    ds = run_theory(cfg)
    assert np.max(np.abs(ds["inclination_angle"].values - np.pi / 4)) < 1e-12


# --- material: spontaneous curvature and advection -------------------------------------------


def test_spontaneous_curvature_equals_bending_at_leading_order():
    """Section 2.5: zeta = -kappa with H0 = 0 gives the same motion as kappa; with H0 = 1 a
    bending variation has no effect and only zeta acts."""
    phys = {"reduced_area": 0.9985, "viscosity_ratio": 1.0, "capillary": 0.01}
    mode = {"mode": 2, "amplitude": 0.009, "phase": 0.3}
    neg = {**mode, "amplitude": -0.009}
    num = {"t_end": 8.0, "dt": 0.02}
    bend = run_theory(parse_config({"physics": phys, "membrane": {"bending": [mode]},
                                    "numerics": num}))
    curv = run_theory(parse_config({"physics": phys, "numerics": num, "membrane": {
        "spontaneous_curvature": {"mean": 0.0, "modes": [neg]}}}))
    assert np.max(np.abs(bend["inclination_angle"].values
                         - curv["inclination_angle"].values)) < 1e-9
    h1 = run_theory(parse_config({"physics": phys, "numerics": num, "membrane": {
        "bending": [mode], "spontaneous_curvature": {"mean": 1.0}}}))
    assert np.max(np.abs(h1["inclination_angle"].values - np.pi / 4)) < 1e-9


def test_full_advection_reduces_to_mean_advection_at_steady_state_and_near_the_circle():
    """Full advection by eqn:us: in uniform tank-treading u_s = -1/2 exactly, so the marked
    point turns at -1/2; with M = 2 swinging the correction to the angle vanishes at least
    like delta (measured ratios 0.37, 0.36, 0.32 per halving of delta: it steepens)."""
    steady = run_theory(parse_config({"physics": {"reduced_area": 0.99, "capillary": 0.05},
                                      "numerics": {"t_end": 4.0, "advection": "full"}}))
    rate = np.gradient(steady["material_phase"].values, steady["time"].values)
    assert np.max(np.abs(rate + 0.5)) < 1e-6

    diffs = []
    for eps in (0.02, 0.01):
        runs = [run_theory(paper_config(0.8, t_end=2 * np.pi, eps=eps,
                                        numerics={"advection": adv, "modes": 6}))
                for adv in ("mean", "full")]
        diffs.append(np.max(np.abs(runs[0]["inclination_angle"].values
                                   - runs[1]["inclination_angle"].values)))
    assert diffs[1] / diffs[0] < 0.65  # at least first order in delta = eps Q


# --- asymptotic solutions of the angle equation ----------------------------------------------


def test_small_k_solution():
    """posol: error O(k^2 + mu k); the linearised periodic solution: O(k^2) at any mu."""
    tau = np.linspace(0, 6 * np.pi, 3000)
    late = tau > 2 * np.pi
    mu = 0.02
    err_paper, err_linear = [], []
    for k in (0.04, 0.02):
        phi = AngleEquation(mu, k).solve(tau, np.pi / 4)
        err_paper.append(np.max(np.abs(phi - small_k_solution(tau, mu, k))[late]))
        err_linear.append(np.max(np.abs(phi - small_k_solution(tau, mu, k, "linear"))[late]))
    assert err_linear[1] / err_linear[0] == pytest.approx(0.25, abs=0.03)
    assert err_paper[1] < 0.6 * err_paper[0]  # at least first order in k at fixed mu
    assert err_paper[1] < 0.02 * 0.02 + 2 * mu * 0.02


def test_large_k_solution():
    """Rigid-body tumbling: error O(1/k^2), with mu = eps/beta (derived beta)."""
    tau = np.linspace(0, 6 * np.pi, 3000)
    late = tau > 2 * np.pi
    mu = AngleEquation.from_physics(1 - 1.5 * 0.03**2, 1.0, 1.0).mu
    errs = []
    for k in (20.0, 40.0):
        phi = AngleEquation(mu, k).solve(tau, np.pi / 2)
        errs.append(np.max(np.abs(phi - large_k_solution(tau, mu, k))[late]))
    assert errs[1] / errs[0] == pytest.approx(0.25, abs=0.04)
    # With the printed beta the O(1/k) term is wrong and the error stops at first order.
    printed = np.max(np.abs(AngleEquation(mu, 40.0).solve(tau, np.pi / 2)
                            - large_k_solution(tau, mu / 2, 40.0))[late])
    assert printed > 3 * errs[1]


@pytest.mark.parametrize("c", [0.1, 0.5])  # 1 - 4c > 0: swing; < 0: tumble
def test_composite_solution_converges(c):
    """Matched asymptotics near k = 1 (po_left/po_right with E4 fixed): the error in the
    outer regions shrinks as mu -> 0 with (k-1)/mu fixed."""
    errs = []
    for mu in (0.02, 0.005):
        k = 1.0 + c * mu
        tau = np.linspace(0.0, 3.3 * np.pi, 20000)
        phi = AngleEquation(mu, k).solve(tau, 3 * np.pi / 8)
        window = (tau > 0.3) & (tau < 3.3 * np.pi)
        errs.append(np.max(np.abs(phi - composite_solution(tau, mu, k))[window]))
    assert errs[1] < 0.6 * errs[0]
    assert errs[1] < 0.05


def _regime_after(mu, k):
    phi = AngleEquation(mu, k).solve([0.0, 4 * np.pi], 3 * np.pi / 8)
    return phi[-1] < -np.pi / 2  # lost more than pi/2 in two material half-turns: tumbling


def test_critical_kappa_bar_over_c():
    """Bisection on the angle equation: k_c = 1 + mu/4 + o(mu)."""
    rel = []
    for mu in (0.04, 0.01):
        lo, hi = 0.9, 1.2
        for _ in range(20):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if _regime_after(mu, mid) else (mid, hi)
        rel.append(abs(0.5 * (lo + hi) - critical_kappa_bar_over_c(mu)) / mu)
    assert rel[1] < rel[0] and rel[1] < 0.1
