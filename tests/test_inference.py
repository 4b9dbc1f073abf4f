"""Inferring the material variation from an angle series: models, data checks, recovery."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from mcvesicle.cli import app
from mcvesicle.engines.bim.run import run_bim
from mcvesicle.engines.theory import AngleEquation
from mcvesicle.geometry import Curve, shape_with_reduced_area
from mcvesicle.inference.data import DataError, observation, read_observation
from mcvesicle.inference.fit import K_BOLTZMANN, Options, fit_theory, infer, noise_level
from mcvesicle.inference.models import (
    BimResolution,
    PaperParameters,
    reduced_area_from_deformation,
    theory_angles,
)
from mcvesicle.io import write_trajectory
from mcvesicle.parameters import reduced_area_from_eps

NOISE = np.radians(1.0)


def synthetic_bim(eps, mode, k, seed, t_end=4 * np.pi):
    """A BIM trajectory at a finer resolution than the fitting model (N 64, dt 0.005),
    sampled every 0.05 strain, with 1 degree of angle noise."""
    truth = PaperParameters(k, reduced_area_from_eps(eps), 1.0, 0.5, np.pi / 4, mode)
    ds = run_bim(truth.config(t_end, BimResolution(64, 0.005), 10))
    rng = np.random.default_rng(seed)
    angle = ds["inclination_angle"].values + rng.normal(0.0, NOISE, ds.sizes["time"])
    return truth, ds["time"].values, angle, ds["deformation"].values


def test_batched_angle_model_matches_the_adaptive_solver():
    tau = np.sort(np.random.default_rng(0).uniform(0, 4 * np.pi, 300))
    tau[0] = 0.0
    cases = ((0.12, 0.8, 0.3), (0.12, 1.2, 1.0), (1.2, 1.5, 2.0), (0.05, 0.5, 4.0))
    batch = theory_angles(tau, *(np.array(v) for v in zip(*cases, strict=True)),
                          np.full(len(cases), 0.6))
    for row, (mu, k, psi) in zip(batch, cases, strict=True):
        reference = AngleEquation(mu, k, psi).solve(tau, 0.6)
        assert np.max(np.abs(row - reference)) < 1e-4  # RK4 + Hermite, O(h^4)


@pytest.mark.parametrize("deformation", [0.01, 0.1, 0.3])
def test_reduced_area_from_deformation_inverts_the_shape_family(deformation):
    ra = reduced_area_from_deformation(deformation)
    x, y, _ = shape_with_reduced_area(ra, {2: (1.0, 0.0)}, 256)
    assert abs(float(Curve.from_points(x, y).deformation()) - deformation) < 1e-10
    delta = np.sqrt(2 * (1 - ra) / 3)
    assert abs(delta - deformation) < 2 * deformation**2  # D = delta + O(delta^2)


@pytest.mark.parametrize("deformation", [0.0, 0.5, 0.59])
def test_a_deformation_beyond_the_shape_family_is_refused(deformation):
    """The family ends at R_A 0.52, D 0.489: beyond, no shape of the fit has that D."""
    with pytest.raises(DataError, match=r"deformation: the mean .* \(0, 0\.489\)"):
        reduced_area_from_deformation(deformation)


def _series(n=400):
    tau = np.linspace(0, 4 * np.pi, n)
    return tau, 0.7 + 0.1 * np.sin(tau)


@pytest.mark.parametrize(("change", "message"), [
    (lambda t, a: (t[::-1], a), "time must increase"),
    (lambda t, a: (t, np.where(np.arange(a.size) == 7, np.nan, a)), "row 8"),
    (lambda t, a: (t[:50] / 10, a[:50]), "at least 2 pi"),
    (lambda t, a: (t[:10], a[:10]), "at least 20"),
    (lambda t, a: (t, np.degrees(a)), "degrees"),
    (lambda t, a: (t, 40 + 5 * np.sin(t)), "degrees"),
])
def test_bad_data_is_refused_with_a_reason(change, message):
    tau, angle = change(*_series())
    with pytest.raises(DataError, match=message):
        observation(tau, angle)


@pytest.mark.parametrize("digits", [3, 6, 16])
def test_a_series_of_one_period_is_accepted_as_written(digits):
    """[0, 2 pi] with times rounded as a CSV may hold them is one period; a period short
    by more than half a sample is refused."""
    tau = np.round(np.linspace(0.0, 2 * np.pi, 201), digits)
    observation(tau, 0.7 + 0.1 * np.sin(tau))
    short = tau[:-1]  # one sample (pi/100) short of the period
    with pytest.raises(DataError, match=r"covers 6\.25\d+ strain units; at least 2 pi = 6\.2832"):
        observation(short, 0.7 + 0.1 * np.sin(short))


def test_noise_level_is_estimated_from_the_data():
    tau, angle = _series(2000)
    rng = np.random.default_rng(3)
    obs = observation(tau, angle + rng.normal(0, NOISE, tau.size))
    assert abs(noise_level(obs) / NOISE - 1) < 0.1


@pytest.mark.parametrize(("k", "psi", "regime"), [(0.8, 0.3, "swinging"), (1.3, 2.0, "tumbling")])
def test_theory_parameters_are_recovered_from_theory_data(k, psi, regime):
    """The inverse of the forward model: noise-limited recovery, lambda from mu and D."""
    tau = np.linspace(0, 4 * np.pi, 400)
    rng = np.random.default_rng(4)
    delta, lam = 0.03, 2.0
    angle = theory_angles(tau, [2 * (1 + lam) * delta], [k], [psi], [0.7])[0]
    angle = angle + rng.normal(0, NOISE, tau.size)
    deformation = delta + rng.normal(0, 1e-4, tau.size)
    fit = infer(observation(tau, angle, deformation), Options(model="theory"))
    assert fit.regime == regime and fit.model == "theory"
    assert abs(fit.kappa_bar_over_c.value / k - 1) < 0.02
    assert abs(fit.kappa_bar_over_c.value - k) < 4 * fit.kappa_bar_over_c.stderr
    assert abs((fit.phase.value - psi + np.pi) % (2 * np.pi) - np.pi) < 0.05
    assert abs(fit.viscosity_ratio.value - lam) < 4 * fit.viscosity_ratio.stderr


def test_mode_4_is_found_by_simulation():
    """The leading-order theory has no dynamics for M = 4: the BIM stage finds the mode."""
    _, tau, angle, deformation = synthetic_bim(0.01, 4, 3.0, seed=5)
    fit = infer(observation(tau, angle, deformation))
    assert fit.model == "bim" and fit.mode.value == 4
    assert abs(fit.kappa_bar_over_c.value / 3.0 - 1) < 0.1
    assert fit.candidates[2] > 2 * fit.candidates[4]  # M = 2 explains the data far worse
    assert fit.regime == "swinging"


def test_a_theory_that_leaves_its_bounds_hands_over_and_is_not_an_error(tmp_path: Path):
    """A mode-4 angle series without D: the M = 2 theory runs mu to the end of its range,
    where no reduced area exists. Alone it reports what it fitted, the reduced area as
    undetermined (null) and why; in ``auto`` it does not stop the fit (next test)."""
    _, tau, angle, _ = synthetic_bim(0.01, 4, 2.5, seed=7)
    obs = observation(tau, angle)
    theory = fit_theory(obs, None)
    assert theory.failure is not None and "mu" in theory.failure
    assert np.isnan(theory.reduced_area.value)
    csv = tmp_path / "m4.csv"
    csv.write_text("time,inclination_angle\n" + "\n".join(
        f"{t:.6f},{a:.6f}" for t, a in zip(tau, angle, strict=True)) + "\n")
    out = tmp_path / "FIT.json"
    result = CliRunner().invoke(app, ["infer", str(csv), "--out", str(out), "--model",
                                      "theory", "--quiet"])
    assert result.exit_code == 0, result.stderr
    fit = json.loads(out.read_text())
    assert fit["reduced_area"] == {"value": None, "stderr": None} == fit["eps"]
    assert any("does not fit these data" in note for note in fit["notes"])


def test_the_simulations_take_over_from_a_theory_that_left_its_bounds():
    """The issue's case (mode 4, eps 0.01, kappa_bar/C 2.5, phase 0, N 48, dt 0.005, no D):
    the full simulations fit the reduced area with lambda assumed 1 and find M = 4."""
    truth = PaperParameters(2.5, reduced_area_from_eps(0.01), 1.0, 0.0, np.pi / 4, 4)
    ds = run_bim(truth.config(4 * np.pi, BimResolution(48, 0.005), 10))
    rng = np.random.default_rng(8)
    angle = ds["inclination_angle"].values + rng.normal(0.0, NOISE, ds.sizes["time"])
    fit = infer(observation(ds["time"].values, angle))
    assert fit.model == "bim" and fit.mode.value == 4
    assert abs(fit.kappa_bar_over_c.value / 2.5 - 1) < 0.1
    assert fit.viscosity_ratio.stderr is None  # assumed, and said
    assert any("lambda assumed to be 1" in note for note in fit.notes)


def test_cli_infers_from_a_csv_in_physical_units(tmp_path: Path):
    """End to end: seconds and a shear rate in, kappa_bar/C, M and the contrast in J out."""
    _, tau, angle, deformation = synthetic_bim(0.01, 2, 1.2, seed=6)
    shear_rate, radius, viscosity = 2.0, 1e-5, 1e-3
    csv = tmp_path / "vesicle.csv"
    rows = "\n".join(f"{t / shear_rate:.6f},{a:.6f},{d:.6f}"
                     for t, a, d in zip(tau, angle, deformation, strict=True))
    csv.write_text("time,inclination_angle,deformation\n" + rows + "\n")
    out = tmp_path / "fit" / "FIT.json"
    result = CliRunner().invoke(app, [
        "infer", str(csv), "--out", str(out), "--shear-rate", str(shear_rate),
        "--radius", str(radius), "--viscosity", str(viscosity), "--quiet"])
    assert result.exit_code == 0, result.stderr
    fit = json.loads(out.read_text())
    assert out.with_suffix(".png").stat().st_size > 10_000
    for key in ("kappa_bar_over_C", "M", "eps", "reduced_area", "viscosity_ratio", "phase"):
        assert set(fit[key]) == {"value", "stderr"}
    assert fit["M"]["value"] == 2 and fit["regime"] == "tumbling"
    k = fit["kappa_bar_over_C"]["value"]
    assert abs(k / 1.2 - 1) < 0.1
    assert abs(fit["eps"]["value"] / 0.01 - 1) < 0.1
    contrast = k * viscosity * radius**3 * shear_rate
    assert fit["bending_contrast_J"]["value"] == pytest.approx(contrast, rel=1e-12)
    assert fit["bending_contrast_kT"]["value"] == pytest.approx(
        contrast / (K_BOLTZMANN * 296.0), rel=1e-12)


@pytest.mark.parametrize(("args", "message"), [
    (["--out", "fit.txt"], "--out"),
    (["--out", "fit.json", "--radius", "1e-5"], "together"),
    (["--out", "fit.json", "--model", "magic"], "--model"),
    (["--out", "fit.json", "--time-unit", "seconds"], "--shear-rate"),
    (["--out", "fit.json", "--bim-points", "15"], "--bim-points"),
])
def test_cli_refuses_bad_options_and_writes_nothing(tmp_path: Path, args, message):
    tau, angle = _series()
    csv = tmp_path / "d.csv"
    csv.write_text("time,inclination_angle\n" + "\n".join(
        f"{t},{a}" for t, a in zip(tau, angle, strict=True)) + "\n")
    args = [a if a not in ("fit.txt", "fit.json") else str(tmp_path / a) for a in args]
    result = CliRunner().invoke(app, ["infer", str(csv), *args])
    assert result.exit_code == 2
    assert message in result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.csv"]


def test_cli_refuses_a_csv_without_the_angle_column(tmp_path: Path):
    csv = tmp_path / "d.csv"
    csv.write_text("time,angle\n0,1\n")
    result = CliRunner().invoke(app, ["infer", str(csv), "--out", str(tmp_path / "f.json")])
    assert result.exit_code == 2 and "inclination_angle" in result.stderr


@pytest.mark.parametrize(("change", "message"), [
    ({"angle": None, "pressure": None}, "nothing to fit"),
    ({"probe": None}, "--probe X Y"),
    ({"few": True}, "column 'pressure' has 10 values"),
])
def test_a_pressure_series_is_checked(change, message):
    tau, angle = _series()
    pressure = 0.1 + 0.01 * np.sin(tau)
    if change.get("few"):
        pressure[10:] = np.nan
    kwargs = {"angle": angle, "pressure": pressure, "probe": (0.0, 2.0)}
    kwargs.update({k: v for k, v in change.items() if k != "few"})
    with pytest.raises(DataError, match=message):
        observation(tau, kwargs["angle"], pressure=kwargs["pressure"], probe=kwargs["probe"])


def test_the_pressure_at_a_probe_alone_gives_the_mode_and_amplitude(tmp_path: Path):
    """End to end from a trajectory with probes: a mode-2 vesicle (eps 0.01, kappa_bar/C 0.8)
    simulated finer than the fit (N 48, dt 0.00125 against N 32, dt 0.0025), its pressure
    at (0, 2) with 1 % noise and no angle; the fit finds M = 2 and kappa_bar/C within 2 %
    (the benchmark's error on this case is below 0.1 %)."""
    truth = PaperParameters(0.8, reduced_area_from_eps(0.01), 1.0, 1.0, np.pi / 4, 2)
    ds = run_bim(truth.config(2 * np.pi, BimResolution(48, 0.00125), 40, (0.0, 2.0)))
    p = ds["probe_pressure"].values[:, 0]
    assert np.isnan(p[0]) and np.all(np.isfinite(p[1:]))  # none before the first solve
    rng = np.random.default_rng(11)
    noisy = p + rng.normal(0.0, 0.01 * np.sqrt(np.nanmean(p**2)), p.size)
    csv = tmp_path / "probe.csv"
    csv.write_text("time,pressure\n" + "\n".join(
        f"{t:.4f},{'' if np.isnan(v) else f'{v:.8g}'}"
        for t, v in zip(ds["time"].values, noisy, strict=True)) + "\n")
    out = tmp_path / "FIT.json"
    result = CliRunner().invoke(app, ["infer", str(csv), "--out", str(out), "--probe", "0",
                                      "2", "--quiet"])
    assert result.exit_code == 0, result.stderr
    fit = json.loads(out.read_text())
    assert fit["series"] == "pressure" and fit["probe"] == [0.0, 2.0]
    assert fit["M"]["value"] == 2 and fit["model"] == "bim"
    assert abs(fit["kappa_bar_over_C"]["value"] / 0.8 - 1) < 0.02
    assert fit["rms_residual"] <= 1.1 * fit["noise"]
    assert any("predicts no pressure" in note for note in fit["notes"])
    nc = write_trajectory(ds, tmp_path / "run.nc")  # a trajectory has its probes by position
    assert read_observation(nc, probe=(0.0, 2.0)).pressure[1] == pytest.approx(p[1], rel=1e-12)
    result = CliRunner().invoke(app, ["infer", str(nc), "--out", str(tmp_path / "g.json"),
                                      "--probe", "5", "5"])
    assert result.exit_code == 2 and "no probe at (5.0, 5.0)" in result.stderr


def test_cli_refuses_a_pressure_column_without_its_probe(tmp_path: Path):
    tau, _ = _series()
    csv = tmp_path / "d.csv"
    csv.write_text("time,pressure\n" + "\n".join(f"{t},{0.1 + 0.01 * np.sin(t)}"
                                                 for t in tau) + "\n")
    result = CliRunner().invoke(app, ["infer", str(csv), "--out", str(tmp_path / "f.json")])
    assert result.exit_code == 2 and "--probe X Y" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.csv"]
