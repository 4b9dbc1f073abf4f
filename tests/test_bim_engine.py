"""The boundary-integral engine: conservation, convergence orders, and the theory's limits."""

from __future__ import annotations

import numpy as np
import pytest

from mcvesicle.config import parse_config
from mcvesicle.engines.bim.run import run_bim, run_bim_ensemble
from mcvesicle.engines.theory import run_theory
from mcvesicle.engines.theory.steady import (
    deformation_from_modes,
    inclination_from_modes,
    second_order_shape,
    steady_deformation,
    steady_inclination,
)
from mcvesicle.geometry import Curve
from mcvesicle.membrane import bending_energy
from mcvesicle.regimes import classify


def bim(physics=None, numerics=None, membrane=None, initial=None, save_every=10, paper=None):
    table = {"engine": "bim", "numerics": {"points": 32, "dt": 0.01, "t_end": 1.0,
                                           **(numerics or {})},
             "output": {"save_every": save_every}}
    if paper is not None:
        table["paper"] = paper
    else:
        table["physics"] = {"reduced_area": 0.9, "capillary": 1.0, **(physics or {})}
    if membrane:
        table["membrane"] = membrane
    if initial:
        table["initial"] = initial
    return parse_config(table)


def final_positions(ds):
    return np.concatenate([ds["x"].values[-1], ds["y"].values[-1]])


def relative_drift(ds, name):
    v = ds[name].values
    return float(np.max(np.abs(v / v[0] - 1.0)))


def test_initial_shape_has_exact_reduced_area_and_length():
    """Exact up to the spectral error of the N-point sample of the shape."""
    for ra, kind, n, tol in ((0.99865, "modes", 64, 1e-13), (0.9, "modes", 64, 1e-9),
                             (0.9, "modes", 128, 1e-13), (0.65, "ellipse", 64, 1e-11)):
        spacing = "parameter" if kind == "ellipse" else "arclength"
        cfg = bim({"reduced_area": ra}, {"points": n, "t_end": 0.01, "spacing": spacing},
                  initial={"kind": kind}, save_every=1)
        ds = run_bim(cfg)
        assert abs(float(ds["reduced_area"][0]) - ra) < tol
        assert abs(float(ds["length"][0]) - 2 * np.pi) < 1e-12


def test_ellipse_aspect_closed_form_against_a_sampled_ellipse():
    """The closed form pi^2 q / (4 E(1 - q^2)^2) against 4 pi A / L^2 of the ellipse sampled
    at 1024 points (trapezoidal rule, geometrically convergent): equal to rounding."""
    from mcvesicle.initial import ellipse_aspect

    t = 2 * np.pi * np.arange(1024) / 1024
    for ra in (0.3, 0.65, 0.9, 0.999):
        q = ellipse_aspect(ra)
        assert abs(Curve.from_points(np.cos(t), q * np.sin(t)).reduced_area - ra) < 1e-14
    assert ellipse_aspect(1.0) == 1.0


def test_reduced_area_065_conserves_area_and_length():
    """Issue case: R_A 0.65, lambda 1, N 64, dt 0.01, t_end 10, second order (Ca = 10)."""
    cfg = bim({"reduced_area": 0.65, "capillary": 10.0},
              {"points": 64, "t_end": 10.0, "spacing": "parameter"}, initial={"kind": "ellipse"})
    ds = run_bim(cfg)
    assert ds.attrs["status"] == "complete"
    assert relative_drift(ds, "area") < 1e-5
    assert relative_drift(ds, "length") < 1e-6


@pytest.mark.parametrize("points", ["material", "ale"])
@pytest.mark.parametrize("order", [1, 2])
def test_temporal_order_by_step_halving(order, points):
    """Errors at t = 1 against a fine-step reference fall like dt^order (within 0.2), with
    fixed steps. The error is measured on the shape's radius modes, which do not depend on
    where the points sit on the membrane (ALE points slide by an amount that itself
    depends on dt).

    N = 64 resolves the shape, so the spectral filter acts on modes of size ~1e-13 only
    (at N = 32 it would act on resolved modes and, being a split step, lower the order).
    """
    def shape(dt):
        cfg = bim({"reduced_area": 0.9, "capillary": 1.0},
                  {"dt": dt, "order": order, "t_end": 1.0, "points": 64, "adaptive": False,
                   "tangential_velocity": points}, save_every=1000)
        ds = run_bim(cfg)
        return np.concatenate([ds["a"].values[-1], ds["b"].values[-1]])

    reference = shape(0.01 / 32)
    errors = [np.max(np.abs(shape(dt) - reference)) for dt in (0.02, 0.01, 0.005)]
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(rates - order) < 0.2), rates


def test_stiff_membrane_does_not_force_a_small_step():
    """Ca = 1e-3 with dt = 0.01 (the explicit limit would be ~Ca h^3): stable, conservative."""
    cfg = bim({"reduced_area": 0.9, "capillary": 1e-3}, {"t_end": 2.0})
    ds = run_bim(cfg)
    assert ds.attrs["status"] == "complete"
    assert relative_drift(ds, "length") < 1e-6
    assert relative_drift(ds, "area") < 1e-3


def test_relaxation_at_rest_decreases_bending_energy_and_converges():
    cfg = bim({"reduced_area": 0.8, "capillary": 1.0, "flow": "none"},
              {"points": 64, "t_end": 3.0, "dt": 0.005, "spacing": "parameter"},
              initial={"kind": "ellipse", "inclination": 0.3}, save_every=1)
    ds = run_bim(cfg)
    curve = Curve.from_points(ds["x"].values, ds["y"].values)
    energy = bending_energy(curve, ds["bending"].values, ds["spontaneous_curvature"].values)
    assert np.all(np.diff(energy) <= 1e-10 * energy[0])
    assert energy[-1] < 0.9 * energy[0]
    late = np.abs(np.diff(energy[-100:])) / energy[-1]
    assert np.max(late) < 1e-6  # converged: relative change per step below 1e-6
    assert abs(float(ds["inclination_angle"][-1]) - 0.3) < 1e-8  # no flow, no rotation


def test_exact_circle_is_refused():
    with pytest.raises(ValueError, match="circle"):
        bim({"reduced_area": 1.0})


@pytest.mark.parametrize("lam", [1.0, 4.0])
def test_nearly_circular_steady_state(lam):
    """R_A -> 1: normal velocity vanishes at steady state and the material turns at -1/2."""
    deviations = []
    for ra in (0.999, 0.9999):
        cfg = bim({"reduced_area": ra, "viscosity_ratio": lam}, {"dt": 0.005, "t_end": 2.0},
                  save_every=1)
        ds = run_bim(cfg)
        x, y = ds["x"].values, ds["y"].values
        curve = Curve.from_points(x[-2], y[-2])  # central difference: O(dt^2) velocity
        ux, uy = (x[-1] - x[-3]) / 0.01, (y[-1] - y[-3]) / 0.01
        nx, ny = curve.normal
        omega = np.gradient(ds["material_phase"].values, ds["time"].values)[-10:].mean()
        # the points' normal velocity is the membrane's (ALE points differ only along the
        # tangent); the membrane tank-treads at |omega| r, r ~ 1
        assert np.max(np.abs(ux * nx + uy * ny)) < 1e-4 * abs(omega)
        deviations.append(abs(omega + 0.5))
    assert deviations[1] < 0.4 * deviations[0]  # -> -1/2 as R_A -> 1 (like delta)
    assert deviations[1] < 0.01


def test_steady_angle_and_deformation_match_the_theory():
    """phieq and eqn:TaylorDeformConstB: the errors fall at least like 1 - R_A."""
    errors = []
    for ra in (0.999, 0.995, 0.99):
        ds = run_bim(bim({"reduced_area": ra}, {"dt": 0.005, "t_end": 2.0}))
        errors.append((abs(float(ds["inclination_angle"][-1]) - steady_inclination(ra, 1.0)),
                       abs(float(ds["deformation"][-1]) - steady_deformation(ra))))
    errors = np.array(errors)
    excess = np.array([0.001, 0.005, 0.01])
    assert np.all(errors[:, 0] < 0.08 * excess)  # angle error / (1 - R_A) bounded
    assert np.all(errors[:, 1] < 0.03 * excess)
    slopes = np.diff(np.log(errors), axis=0) / np.diff(np.log(excess))[:, None]
    assert np.all(slopes > 1.0)  # measured ~1.5 for both (O(eps^3))


def test_steady_angle_with_viscosity_contrast_matches_the_theory():
    """phieq at lambda = 3 (the theory's own lambda dependence, derived independently of the
    double layer): the error falls faster than 1 - R_A (measured 1.1e-4, 1.2e-3, 3.3e-3 at
    R_A 0.999, 0.995, 0.99; slope about 1.5)."""
    excess = np.array([0.001, 0.005, 0.01])
    errors = np.array([abs(float(run_bim(bim(
        {"reduced_area": 1 - e, "viscosity_ratio": 3.0}, {"dt": 0.005, "t_end": 3.0}))[
        "inclination_angle"][-1]) - steady_inclination(1 - e, 3.0)) for e in excess])
    assert np.all(errors < 0.4 * excess)
    assert np.all(np.diff(np.log(errors)) / np.diff(np.log(excess)) > 1.2)


def test_angle_decreases_with_viscosity_ratio_and_tumbles_beyond_critical():
    phis = []
    for lam in (1.0, 2.0, 3.0):
        ds = run_bim(bim({"reduced_area": 0.9, "viscosity_ratio": lam, "capillary": 10.0},
                         {"t_end": 10.0}))
        phis.append(float(ds["inclination_angle"][-1]))
    assert phis[0] > phis[1] > phis[2] > 0
    ds = run_bim(bim({"reduced_area": 0.9, "viscosity_ratio": 10.0, "capillary": 10.0},
                     {"t_end": 20.0}))
    s = classify(ds["time"].values, ds["inclination_angle"].values, discard=0.2)
    assert s.regime == "tumbling"


PAPER = {"eps": 0.01, "Q": 3.0, "C": 1.0, "lambda": 1.0, "M": 2}


@pytest.mark.parametrize(("k", "regime", "rms_bound"), [(0.8, "swinging", 0.12),
                                                         (1.2, "tumbling", 0.06)])
def test_fig3a_against_theory(k, regime, rms_bound):
    """eps 0.01, Q 3, lambda 1, M 2: swinging at 0.8, tumbling at 1.2, close to the theory."""
    paper = {**PAPER, "kappa_bar_over_C": k}
    numerics = {"t_end": 4 * np.pi, "dt": 0.01}
    ds = run_bim(bim(paper=paper, numerics=numerics, save_every=5))
    theory = run_theory(parse_config({"paper": paper, "numerics": {**numerics},
                                      "output": {"save_every": 5}}))
    s = classify(ds["time"].values, ds["inclination_angle"].values, discard=0.1)
    assert s.regime == regime
    assert ds.attrs["status"] == "complete"
    rms = np.sqrt(np.mean((ds["inclination_angle"].values
                           - theory["inclination_angle"].values) ** 2))
    assert rms < rms_bound  # measured 0.090 and 0.034 rad


def test_spontaneous_curvature_mirrors_bending_at_leading_order():
    """Section 2.5: zeta = -kappa with H0 = 0 gives the motion of kappa, to O(eps)."""
    phys = {"reduced_area": 0.99865, "capillary": 0.01}
    mode = {"mode": 2, "amplitude": 0.008}
    runs = [
        run_bim(bim(phys, {"t_end": 4.0}, membrane={"bending": [mode]})),
        run_bim(bim(phys, {"t_end": 4.0}, membrane={"spontaneous_curvature": {
            "mean": 0.0, "modes": [{"mode": 2, "amplitude": -0.008}]}})),
    ]
    phi = [r["inclination_angle"].values for r in runs]
    swing = np.ptp(phi[0])
    assert swing > 0.5
    assert np.max(np.abs(phi[0] - phi[1])) < 0.1 * swing  # O(eps) = O(0.03 relative)


@pytest.mark.parametrize(("physics", "numerics", "membrane"), [
    ({"reduced_area": 0.95}, {"t_end": 0.5, "checkpoint_every": 13}, {"mode": 2, "amplitude": 0.1}),
    # ALE points and error-controlled steps, with rejections in the stiff start
    ({"reduced_area": 0.6}, {"t_end": 0.3, "checkpoint_every": 7, "points": 64,
                             "tangential_velocity": "ale", "adaptive": True, "filter": False,
                             "spacing": "parameter"}, {"mode": 3, "amplitude": 0.2}),
    # killed after N was refined from 16 (at t = 1.1; killed at t = 1.7)
    ({"reduced_area": 0.7}, {"t_end": 3.0, "checkpoint_every": 7, "points": 16,
                             "max_points": 64}, {"mode": 3, "amplitude": 0.2}),
])
def test_checkpoint_resume_is_bitwise(tmp_path, physics, numerics, membrane):
    cfg = bim(physics, numerics, membrane={"bending": [membrane]},
              initial={"kind": "ellipse"} if physics["reduced_area"] < 0.9 else None)
    reference = run_bim(cfg)
    ckpt = tmp_path / "run.ckpt"

    class Killed(Exception):
        pass

    def kill(fraction):
        if fraction > 0.55:
            raise Killed

    with pytest.raises(Killed):
        run_bim(cfg, progress=kill, checkpoint=ckpt)
    assert ckpt.is_file()
    resumed = run_bim(cfg, checkpoint=ckpt, resume=True)
    for name in ("x", "y", "tension", "inclination_angle", "bending", "time_step", "points"):
        assert np.array_equal(resumed[name].values, reference[name].values, equal_nan=True)


@pytest.mark.parametrize(("adaptive", "bound"), [(False, 1e-12), (True, 1e-4)])
def test_ensemble_matches_single_runs(adaptive, bound):
    """With fixed steps an ensemble equals its single runs; with error-controlled steps all
    members take the steps the most demanding one needs, so they agree to the scheme's
    error at the tolerance (measured 1.4e-5 in the positions)."""
    configs = [bim({"reduced_area": ra, "viscosity_ratio": lam},
                   {"t_end": 0.3, "adaptive": adaptive})
               for ra, lam in ((0.9, 1.0), (0.95, 3.0), (0.8, 0.5))]
    together = run_bim_ensemble(configs)
    for cfg, ds in zip(configs, together, strict=True):
        alone = run_bim(cfg)
        assert np.max(np.abs(final_positions(ds) - final_positions(alone))) < bound


def test_extensional_flow_aligns_with_the_stretching_axis():
    ds = run_bim(bim({"reduced_area": 0.9, "flow": "extensional", "capillary": 1.0},
                     {"t_end": 4.0}, initial={"inclination": 0.6}))
    assert abs(float(ds["inclination_angle"][-1])) < 1e-3
    assert float(ds["deformation"][-1]) > float(ds["deformation"][0])


def test_poiseuille_flow_translates_along_the_channel():
    ds = run_bim(bim({"reduced_area": 0.9, "flow": "poiseuille", "channel_width": 5.0},
                     {"t_end": 1.0}, initial={"center": (0.0, 1.0)}))
    cx = Curve.from_points(ds["x"].values, ds["y"].values).centroid[0]
    speed = (cx[-1] - cx[0]) / 1.0
    # Faxen-like: a nearly circular vesicle moves with the background flow averaged over its
    # membrane, (w/2)(1 - (y0^2 + 1/2)/w^2) = 2.35 at y0 = 1, w = 5 (2.4 at its centre).
    assert abs(speed - 2.35) < 0.01  # measured 2.347


def test_reparametrisation_carries_the_material_along():
    """Parameter-spaced ellipse redistributed every 20 steps: the same motion as the material
    run at the resolution's accuracy, the material fields following their labels. Both at a
    fixed N 64 (the redistributed run's spectrum turns up after t = 1, which would refine
    it: the marked point converges at second order in N, -1.2692, -1.2714, -1.2720 at N 64,
    128, 256)."""
    common = dict(physics={"reduced_area": 0.8, "capillary": 1.0},
                  membrane={"bending": [{"mode": 2, "amplitude": 0.3}]},
                  initial={"kind": "ellipse"})
    material = {"points": 64, "max_points": 64, "t_end": 2.0, "tangential_velocity": "material"}
    plain = run_bim(bim(numerics=material, **common))
    moved = run_bim(bim(numerics={**material, "reparametrize_every": 20}, **common))
    assert abs(float(plain["inclination_angle"][-1] - moved["inclination_angle"][-1])) < 1e-4
    assert abs(float(plain["material_phase"][-1] - moved["material_phase"][-1])) < 1e-3
    speed = Curve.from_points(moved["x"].values[-1], moved["y"].values[-1]).speed
    assert np.ptp(speed) / speed.mean() < 0.05  # redistributed (started near 0.5)
    b_plain = np.sort(plain["bending"].values[-1])
    assert abs(moved["bending"].values[-1].max() - b_plain.max()) < 0.01
    assert relative_drift(moved, "area") < 1e-4


def test_monitor_stops_a_run_and_keeps_what_was_computed():
    cfg = bim({"reduced_area": 0.9, "capillary": 1.0}, {"t_end": 1.0, "order": 1,
                                                        "area_tol": 4e-5, "adaptive": False},
              save_every=1)
    ds = run_bim(cfg)
    assert ds.attrs["status"].startswith("failed: area error")
    assert 1 < ds.sizes["time"] < 101
    area = ds["area"].values
    assert np.max(np.abs(area / area[0] - 1)) <= 4e-5  # only frames within tolerance kept


def test_m3_bending_supports_the_area_closure():
    """Mode-3 bending with shape modes 3-5: the full simulation keeps the excess area, as
    the default closure does; the printed closure drifts and misses mode 2 (erratum E1)."""
    base = {"physics": {"reduced_area": 0.99, "viscosity_ratio": 1.0, "capillary": 0.05},
            "membrane": {"bending": [{"mode": 3, "amplitude": 0.05}]},
            "initial": {"inclination": 0.5, "shape": [{"mode": 3, "amplitude": 0.3},
                                                      {"mode": 4, "amplitude": 0.2, "phase": 1.0},
                                                      {"mode": 5, "amplitude": 0.1}]},
            "output": {"save_every": 4}}
    numerics = {"t_end": 1.5, "dt": 0.005, "modes": 5, "points": 64}
    full = run_bim(parse_config({**base, "engine": "bim", "numerics": numerics}))
    amp = np.hypot(full["a"].values[:, 2], full["b"].values[:, 2])
    misfit = {}
    for closure in ("area", "paper"):
        t = run_theory(parse_config({**base, "numerics": {**numerics, "closure": closure}}))
        misfit[closure] = np.max(np.abs(np.hypot(t["a"].values[:, 2], t["b"].values[:, 2]) - amp))
    assert misfit["area"] < 0.5 * misfit["paper"]
    assert relative_drift(full, "area") < 1e-4


def test_second_order_steady_shape_matches_the_full_simulation():
    """eqn:rhotwoeq: the cos 2theta, cos 4theta and mean-radius modes of the steady shape
    agree with the theory's eps^2 rho^(2), with relative errors falling as R_A -> 1."""
    rel = []
    for ra in (0.999, 0.9995):
        ds = run_bim(bim({"reduced_area": ra, "capillary": 1.0}, {"dt": 0.005, "t_end": 2.0}))
        a = ds["a"].values[-1]
        shape = second_order_shape(ra, 1.0, 1.0)
        rel.append([abs(a[2] / shape.a2 - 1), abs(a[4] / shape.a4 - 1), abs(a[0] / shape.a0 - 1)])
    rel = np.array(rel)
    assert np.all(rel[1] < rel[0]) and np.all(rel[1] < 0.05), rel


def test_incangle_and_taylor_deformation_against_the_inertia_tensor():
    """eqn:incAngle (error O(eps^2)) and eqn:TaylorDeform (O(eps^3)) for a shape with first-
    and second-order mode-2 parts, against the inertia tensor of the exact curve."""
    errs = []
    for eps in (0.02, 0.01):
        a2, b2, a22, b22 = 0.6 * eps, 0.8 * eps, 0.5 * eps**2, -0.3 * eps**2
        theta = 2 * np.pi * np.arange(256) / 256
        r = 1 + (a2 + a22) * np.cos(2 * theta) + (b2 + b22) * np.sin(2 * theta)
        curve = Curve.from_points(r * np.cos(theta), r * np.sin(theta))
        errs.append((abs(float(curve.inclination_angle()) - inclination_from_modes(a2, b2, a22,
                                                                                   b22)),
                     abs(float(curve.deformation()) - deformation_from_modes(a2, b2, a22, b22))))
    errs = np.array(errs)
    assert errs[1, 0] / errs[0, 0] == pytest.approx(0.25, abs=0.06)
    assert errs[1, 1] / errs[0, 1] < 0.2  # third order or better


def test_frozen_geometry_operators_reproduce_the_elastic_traction():
    """At X = X*, bending @ X + bending_rhs + tension @ (sigma - b H^2/Ca) is the paper's
    eq:elastictraction evaluated directly with FFT derivatives (variable b, h and sigma);
    the two discretisations agree to spectral accuracy (measured 2e-4, 3e-9 at N 64, 128)."""
    from mcvesicle.initial import initial_points
    from mcvesicle.membrane import elastic_force, membrane_operators

    errors = []
    for n in (32, 64, 128):
        x, y, label = initial_points(bim({"reduced_area": 0.95},
                                         {"points": n, "spacing": "arclength"}))
        curve = Curve.from_points(x, y)
        b, h, sigma = 1 + 0.3 * np.cos(2 * label), 0.5 + 0.2 * np.sin(3 * label), np.cos(label)
        ops = membrane_operators(curve, b, h, np.array(0.1))
        xs = np.concatenate([x, y])
        linear = (ops.bending @ xs + ops.bending_rhs
                  + ops.tension @ (sigma - ops.tension_shift))
        direct = elastic_force(curve, b, h, sigma, np.array(0.1))
        errors.append(np.max(np.abs(linear - direct)) / np.max(np.abs(direct)))
    assert errors[1] < 1e-3 and errors[2] < 1e-7
    assert errors[2] < 1e-4 * errors[1]  # spectral, not algebraic, convergence


def test_option_objects_are_checked_where_they_are_built():
    from mcvesicle.engines.bim.solver import LinearSolver
    from mcvesicle.inference.data import DataError
    from mcvesicle.inference.fit import Options
    from mcvesicle.inference.models import BimResolution

    with pytest.raises(ValueError, match="'gmres' or 'direct', got 'gmress'"):
        LinearSolver("gmress")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="relative residual"):
        LinearSolver("gmres", tol=0.0)
    with pytest.raises(DataError, match="--model"):
        Options(model="exact")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="even number"):
        BimResolution(points=31)
