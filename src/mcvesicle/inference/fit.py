"""Infer the membrane's material variation from an inclination-angle series, a pressure
series at a probe, or both.

The unknowns are the paper's k = kappa_bar/C, the mode M of the variation, its phase, the
reduced area (equivalently eps, with Q = 3) and the viscosity ratio lambda, plus the initial
inclination as a nuisance parameter. The misfit of the angle is its difference taken modulo
pi (the long axis has no direction), in radians:

    r_i = ((phi_model(tau_i) - phi_i + pi/2) mod pi) - pi/2,    minimise sum r_i^2;

that of the pressure (units of mu_out shear_rate) and of D their plain differences, each
series weighted by its noise when several are fitted together. The series that decides
whether a model explains the data (``Fit.series``) is the angle when there is one, else the
pressure.

Stages (``model = "auto"``):

1. **Theory, M = 2.** The leading-order angle equation (:func:`.models.theory_angles`)
   depends on mu = 2 (1 + lambda) delta and k only: from the angle alone, lambda and
   delta cannot be told apart. A measured deformation fixes delta (and so the reduced area);
   a given lambda fixes the other. A grid of starts, then Levenberg-Marquardt-type least
   squares (scipy, trust region) from the best few. A solution at the end of a range, or
   whose mu gives no reduced area, is no solution: stage 2 starts without it.
2. **Full simulations** where the theory cannot explain the data (and for a pressure series
   alone, which the theory does not predict): if it has no solution or its residual
   exceeds the noise of the data (estimated from second differences) by more than 10 %,
   candidate modes are fitted with the boundary-integral engine
   (:func:`.models.bim_series`): M = 2 from the theory's solution, then the modes whose
   passage frequency M/(4 pi) carries the most power in the series, from a grid of
   starts, until one explains the data (EXPLAINED: within 10 % of the noise). A pressure
   series is simulated with PRESSURE_DT (its tension-borne signal has a time-step error
   of several noise levels at the angle's step, docs/inference.md). Each fit has the
   reduced area among its unknowns (from D's, else the theory's, else
   NOMINAL_REDUCED_AREA), and lambda when D is measured and lambda not given; without D,
   lambda is the given one or assumed to be 1. The finite-difference Jacobian is one
   batched ensemble run. The M with the smallest residual is reported, with the residuals
   of those tried. If even that one misses the data, it and a close second (within RIVAL
   of its residual) are fitted once more with finer simulations (half the step, 1.5 times
   the points), each from its coarse solution.

Standard errors come from the local curvature of the misfit, cov = s^2 (J^T J)^-1 with
s^2 the residual variance; derived quantities by linear propagation. They describe the
noise of this series under the model, not the model's own error (the leading-order theory
at eps = 0.1, for instance, is biased by O(eps); see docs/inference.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from ..errors import McvesicleError
from ..parameters import deformation_amplitude, eps_from_reduced_area
from ..regimes import classify
from .data import DataError, Observation
from .models import (
    BimResolution,
    PaperParameters,
    bim_series,
    reduced_area_from_deformation,
    theory_angles,
)

Array = NDArray[np.float64]
BatchModel = Callable[[Array], Array]  # (B, p) parameter sets -> (B, n) angles

#: Boltzmann's constant (J/K).
K_BOLTZMANN = 1.380649e-23
#: Where the full simulations start the reduced area when neither a deformation series nor
#: the theory gives one (eps 0.027).
NOMINAL_REDUCED_AREA = 0.99
#: The largest kappa_bar/C the full simulations try.
K_LARGEST = 60.0
#: A model explains the data when its rms residual is at most this times the noise.
EXPLAINED = 1.1
#: A second mode within this factor of the best one's residual is refined too.
RIVAL = 1.5
#: The most residual evaluations (each one batched ensemble run) a mode's fit takes.
MAX_EVALS = 30
#: The full simulations' step for a pressure series (docs/inference.md, "Method").
PRESSURE_DT = 0.0025
#: The factors on 1 - R_A the grid of starts spans for a pressure series alone.
PRESSURE_SPREAD = (0.5, 1.0, 3.0, 10.0)
#: Where the full simulations start the initial inclination without an angle series.
NOMINAL_INCLINATION = math.pi / 4


@dataclass(frozen=True)
class Options:
    """What the user knows and how hard to try.

    ``viscosity_ratio``: lambda if known. ``model``: ``auto`` (theory, then full
    simulations if needed), ``theory`` or ``bim``. ``c``: the paper's C = Ca/eps used by the
    full simulations (the theory depends on kappa_bar/C only). ``modes``: the candidate
    modes of the full simulations. ``resolution``: theirs (None: N 32 and a step of 0.01,
    PRESSURE_DT when a pressure series is fitted). ``h0``: the mean spontaneous curvature
    (for the spontaneous-curvature twin of the result).
    """

    viscosity_ratio: float | None = None
    model: Literal["auto", "theory", "bim"] = "auto"
    c: float = 1.0
    modes: tuple[int, ...] = (1, 2, 3, 4, 5, 6)
    resolution: BimResolution | None = None
    h0: float = 0.0

    def resolution_for(self, obs: Observation) -> BimResolution:
        """The full simulations' resolution for these data."""
        if self.resolution is not None:
            return self.resolution
        return BimResolution(dt=PRESSURE_DT) if obs.pressure is not None else BimResolution()

    def __post_init__(self) -> None:
        if self.viscosity_ratio is not None and not self.viscosity_ratio > 0:
            raise DataError("--viscosity-ratio must be > 0")
        if not self.c > 0:
            raise DataError("--C must be > 0")
        if not self.modes or min(self.modes) < 1:
            raise DataError("candidate modes must be integers >= 1")
        if self.model not in ("auto", "theory", "bim"):
            raise DataError(f"--model: 'auto', 'theory' or 'bim', got {self.model!r}")


@dataclass(frozen=True)
class Estimate:
    value: float
    stderr: float | None  # None: not determined by these data (assumed or fixed)

    def as_dict(self) -> dict[str, float | None]:
        """{"value", "stderr"}; a value that could not be determined (NaN) is null."""
        return {"value": self.value if math.isfinite(self.value) else None,
                "stderr": self.stderr}


@dataclass
class Fit:
    """The result: estimates, the regime, and what is needed to plot the fit."""

    kappa_bar_over_c: Estimate
    mode: Estimate
    reduced_area: Estimate
    viscosity_ratio: Estimate
    phase: Estimate
    inclination: Estimate
    regime: str
    model: str
    rms: float  # of the residual of ``series``
    noise: float  # of ``series``
    tau: Array
    data: Array  # the observed ``series``
    fitted: Array  # the model's, on the data's branch for an angle
    candidates: dict[int, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    h0: float = 0.0  # mean spontaneous curvature, for the spontaneous-curvature twin
    series: Literal["inclination_angle", "pressure"] = "inclination_angle"
    probe: tuple[float, float] | None = None

    @property
    def eps(self) -> Estimate:
        ra = self.reduced_area
        if not math.isfinite(ra.value):
            return Estimate(math.nan, None)
        eps = eps_from_reduced_area(ra.value)
        # d eps / d R_A = -eps / (2 (1 - R_A))
        err = None if ra.stderr is None else eps * ra.stderr / (2 * (1 - ra.value))
        return Estimate(eps, err)

    def to_json(self, radius: float | None = None, viscosity: float | None = None,
                shear_rate: float | None = None, temperature: float = 296.0) -> dict[str, object]:
        """FIT.json: one {"value", "stderr"} object per quantity, the regime, and notes.

        Given the vesicle radius a = L/(2 pi) (m), the outer viscosity (Pa s) and the shear
        rate (1/s), the amplitude of the bending-rigidity variation, eps kappa_bar <B> =
        (kappa_bar/C) mu a^3 shear_rate (from Ca = mu a^3 shear_rate / <B> = eps C), in J and
        in units of k_B T at ``temperature``.
        """
        out: dict[str, object] = {
            "kappa_bar_over_C": self.kappa_bar_over_c.as_dict(),
            "zeta_bar_over_C": Estimate(
                -(1 - self.h0) * self.kappa_bar_over_c.value,
                None if self.kappa_bar_over_c.stderr is None
                else abs(1 - self.h0) * self.kappa_bar_over_c.stderr).as_dict(),
            "M": self.mode.as_dict(),
            "eps": self.eps.as_dict(),
            "reduced_area": self.reduced_area.as_dict(),
            "viscosity_ratio": self.viscosity_ratio.as_dict(),
            "phase": self.phase.as_dict(),
            "initial_inclination": self.inclination.as_dict(),
            "regime": self.regime,
            "model": self.model,
            "series": self.series,
            **({"probe": list(self.probe)} if self.probe is not None else {}),
            "rms_residual": self.rms,
            "noise": self.noise,
            "residual_by_mode": {str(m): r for m, r in sorted(self.candidates.items())},
            "notes": self.notes,
        }
        if radius is not None and viscosity is not None and shear_rate is not None:
            scale = viscosity * radius**3 * shear_rate
            k = self.kappa_bar_over_c
            joule = Estimate(k.value * scale, None if k.stderr is None else k.stderr * scale)
            kt = K_BOLTZMANN * temperature
            out["bending_contrast_J"] = joule.as_dict()
            out["bending_contrast_kT"] = Estimate(
                joule.value / kt, None if joule.stderr is None else joule.stderr / kt).as_dict()
        return out


def wrap(r: Array) -> Array:
    """Angle differences modulo pi, in [-pi/2, pi/2)."""
    return (r + np.pi / 2) % np.pi - np.pi / 2


def primary(obs: Observation) -> tuple[Literal["inclination_angle", "pressure"], Array]:
    """The series that decides whether a model explains the data, and its name: the angle
    if observed, else the pressure."""
    if obs.angle is not None:
        return "inclination_angle", obs.angle
    assert obs.pressure is not None  # an Observation has one or the other
    return "pressure", obs.pressure


def noise_level(obs: Observation) -> float:
    """The noise of the observation's :func:`primary` series (:func:`_noise`)."""
    return _noise(primary(obs)[1])


def _noise(series: Array) -> float:
    """White-noise level from second differences (robust: 1.4826 x median absolute value).

    For white noise sigma, f_(i+1) - 2 f_i + f_(i-1) has standard deviation sqrt(6) sigma;
    on a densely sampled smooth motion the signal adds little.
    """
    d2 = series[2:] - 2 * series[1:-1] + series[:-2]
    d2 = d2[np.isfinite(d2)]  # a missing sample (NaN) leaves out the differences it is in
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / math.sqrt(6.0))


def dominant_modes(obs: Observation, count: int = 2) -> list[int]:
    """Modes whose passage frequency M/(4 pi) carries the most power in the detrended
    :func:`primary` series."""
    values = primary(obs)[1]
    known = np.isfinite(values)
    grid = np.linspace(obs.tau[known][0], obs.tau[known][-1], 1024)
    phi = np.interp(grid, obs.tau[known], values[known])
    phi -= np.polyval(np.polyfit(grid, phi, 1), grid)
    power = np.abs(np.fft.rfft(phi * np.hanning(grid.size))) ** 2
    freq = np.fft.rfftfreq(grid.size, d=grid[1] - grid[0])
    modes: dict[int, float] = {}
    for f, p in zip(freq[1:], power[1:], strict=True):
        m = round(4 * np.pi * f)
        if 1 <= m <= 8:
            modes[m] = max(modes.get(m, 0.0), float(p))
    return sorted(modes, key=lambda m: -modes[m])[:count]


@dataclass(frozen=True)
class _Solution:
    x: Array
    cov: Array | None
    rms: float  # of the residual vector
    residual: Array


def _least_squares(residuals: BatchModel, x0: Array, lower: Array, upper: Array,
                   steps: Array, max_evals: int) -> _Solution:
    """Least squares with the Jacobian by forward differences, evaluated as one batch.

    ``residuals`` maps parameter sets (B, p) to residual vectors (B, m); a non-finite row
    (a failed simulation) counts as the worst misfit.
    """
    p = x0.size
    span = np.where(np.isfinite(upper - lower), upper - lower, 1.0)
    x0 = np.clip(x0, lower + 1e-6 * span, upper - 1e-6 * span)
    cache: dict[bytes, tuple[Array, Array]] = {}

    def evaluate(x: Array) -> tuple[Array, Array]:
        key = x.tobytes()
        if key not in cache:
            h = steps * np.where(x + steps > upper, -1.0, 1.0)
            res = residuals(np.vstack([x, x + np.diag(h)]))
            if not np.all(np.isfinite(res[0])):
                return np.full(res.shape[1], 1e3), np.zeros((res.shape[1], p))
            jac = (res[1:] - res[0]).T / h
            cache.clear()
            cache[key] = (res[0], np.nan_to_num(jac))
        return cache[key]

    result = least_squares(lambda x: evaluate(x)[0], x0, jac=lambda x: evaluate(x)[1],
                           bounds=(lower, upper), x_scale=steps * 10, max_nfev=max_evals)
    res, jac = evaluate(result.x)
    s2 = float(res @ res) / max(res.size - p, 1)
    cov: Array | None
    try:
        cov = np.asarray(s2 * np.linalg.inv(jac.T @ jac), dtype=np.float64)
    except np.linalg.LinAlgError:
        cov = None
    return _Solution(result.x, cov, float(np.sqrt(np.mean(res**2))), res)


def _stderr(cov: Array | None, i: int) -> float | None:
    if cov is None or not np.isfinite(cov[i, i]) or cov[i, i] < 0:
        return None
    return float(np.sqrt(cov[i, i]))


@dataclass(frozen=True)
class _Theory:
    k: Estimate
    psi: Estimate
    phi0: Estimate
    reduced_area: Estimate  # NaN where the fitted mu gives none
    viscosity_ratio: Estimate
    rms: float
    fitted: Array
    notes: tuple[str, ...]
    failure: str | None = None  # why the solution cannot start the next stage, if it cannot


def fit_theory(obs: Observation, viscosity_ratio: float | None) -> _Theory:
    """Stage 1: the M = 2 angle equation; see the module docstring for what is identified."""
    tau, data = obs.tau, obs.angle
    if data is None:
        raise DataError(f"{obs.source}: the theory fits an inclination_angle series; these "
                        "data have none (use --model auto or bim)")
    notes: list[str] = []
    delta_obs = delta_err = None
    if obs.deformation is not None:
        delta_obs = deformation_amplitude(
            reduced_area_from_deformation(float(np.mean(obs.deformation))))
        # d delta / d D = 1 + O(D) (delta = D at leading order).
        delta_err = float(np.std(obs.deformation) / np.sqrt(obs.deformation.size)) or 1e-12
    mu_fixed = None
    if delta_obs is not None and viscosity_ratio is not None:
        mu_fixed = 2 * (1 + viscosity_ratio) * delta_obs

    def model(x: Array) -> Array:
        mu = np.full(x.shape[0], mu_fixed) if mu_fixed is not None else np.exp(x[:, 3])
        return theory_angles(tau, mu, x[:, 0], x[:, 1], x[:, 2])

    def residuals(x: Array) -> Array:
        return wrap(model(x) - data)

    # Starts: k on a grid, the phase around the circle, mu over two decades.
    ks = [0.2, 0.5, 0.8, 1.0, 1.2, 1.6, 2.5, 4.0]
    psis = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    mus = [None] if mu_fixed is not None else np.log([0.05, 0.15, 0.5, 1.5])
    starts = np.array([[k, psi, data[0]] + ([] if mu is None else [mu])
                       for k in ks for psi in psis for mu in mus])
    misfit = np.sqrt(np.mean(wrap(model(starts) - data) ** 2, axis=1))
    p = starts.shape[1]
    lower = np.array([0.0, -np.inf, -np.inf, np.log(0.005)][:p])
    upper = np.array([30.0, np.inf, np.inf, np.log(20.0)][:p])
    steps = np.array([1e-5, 1e-5, 1e-5, 1e-5][:p])
    best: _Solution | None = None
    for i in np.argsort(misfit)[:4]:
        sol = _least_squares(residuals, starts[i], lower, upper, steps, 200)
        if best is None or sol.rms < best.rms:
            best = sol
    assert best is not None
    x, cov = best.x, best.cov
    # a solution at the end of a range (k at its largest, mu at either end; k = 0 is a
    # homogeneous membrane) is not the theory's answer but where its search stopped
    def at(value: float, limit: float) -> bool:
        return abs(value - limit) <= 1e-6 * abs(limit)

    at_bound = (["kappa_bar/C"] if at(x[0], upper[0]) else []) + (
        ["mu"] if p == 4 and (at(x[3], lower[3]) or at(x[3], upper[3])) else [])
    k = Estimate(float(x[0]), _stderr(cov, 0))
    psi = Estimate(float(x[1] % (2 * np.pi)), _stderr(cov, 1))
    phi0 = Estimate(float(x[2]), _stderr(cov, 2))
    ra: Estimate
    if mu_fixed is not None:
        assert delta_obs is not None and viscosity_ratio is not None
        lam = Estimate(viscosity_ratio, None)
        ra = _reduced_area_of_delta(delta_obs, delta_err)
    else:
        mu = float(np.exp(x[3]))
        log_mu_err = _stderr(cov, 3)
        mu_err = None if log_mu_err is None else mu * log_mu_err
        if delta_obs is not None:  # lambda = mu / (2 delta) - 1
            value = mu / (2 * delta_obs) - 1
            err = None if mu_err is None else math.hypot(
                mu_err / (2 * delta_obs), mu * (delta_err or 0.0) / (2 * delta_obs**2))
            lam = Estimate(value, err)
            ra = _reduced_area_of_delta(delta_obs, delta_err)
        else:
            if viscosity_ratio is None:
                viscosity_ratio = 1.0
                notes.append("the angle alone fixes only mu = 2 (1 + lambda) delta: the "
                             "viscosity ratio is assumed to be 1; give --viscosity-ratio or a "
                             "deformation column")
            lam = Estimate(viscosity_ratio, None)
            delta = mu / (2 * (1 + viscosity_ratio))
            err = None if mu_err is None else mu_err / (2 * (1 + viscosity_ratio))
            ra = _reduced_area_of_delta(delta, err)
    failure = None
    if at_bound:
        failure = f"{at_bound[0]} at the end of its range"
    elif not np.isfinite(ra.value):
        failure = "its mu gives a deformation amplitude for which no reduced area exists"
    return _Theory(k, psi, phi0, ra, lam, best.rms, data + best.residual, tuple(notes),
                   failure)


def _reduced_area_of_delta(delta: float, err: float | None) -> Estimate:
    """R_A = 1 - 3 delta^2 / 2 (eq. (3.25) ``eqn:rstwoeqRA``), dR_A = 3 delta d delta;
    NaN where delta gives none (delta^2 >= 2/3)."""
    ra = 1 - 1.5 * delta**2
    if not 0 < ra < 1:
        return Estimate(math.nan, None)
    return Estimate(ra, None if err is None else 3 * delta * err)


#: The reduced areas :func:`reduced_area_from_pressure` tries, from nearly circular on.
PRESSURE_REDUCED_AREAS = tuple(1.0 - np.geomspace(1e-4, 0.3, 12))


def reduced_area_from_pressure(obs: Observation, options: Options) -> float:
    """The reduced area whose uniform membrane has the data's mean pressure at the probe
    after the first strain unit (interpolated in log(1 - R_A) between the runs of
    PRESSURE_REDUCED_AREAS at the angle's step): where the full simulations start it
    when neither the angle nor D gives one. The material varies the pressure about
    that level; NOMINAL_REDUCED_AREA where no uniform membrane matches."""
    assert obs.pressure is not None
    late = (obs.tau >= 1.0) & np.isfinite(obs.pressure)
    points = options.resolution_for(obs).points
    vesicles = [PaperParameters(0.0, ra, options.viscosity_ratio or 1.0, 0.0,
                                NOMINAL_INCLINATION, 2, options.c)
                for ra in PRESSURE_REDUCED_AREAS]
    pressure = bim_series(obs.tau, vesicles, BimResolution(points), obs.probe)[2]
    level = np.nanmean(pressure[:, late], axis=1)
    target = float(np.mean(obs.pressure[late]))
    x = np.log(1.0 - np.array(PRESSURE_REDUCED_AREAS))
    for i in range(len(x) - 1):  # the first crossing from the nearly circular end
        a, b = level[i] - target, level[i + 1] - target
        if np.isfinite(a) and np.isfinite(b) and a * b <= 0 and a != b:
            return float(1.0 - np.exp(x[i] + (x[i + 1] - x[i]) * a / (a - b)))
    return NOMINAL_REDUCED_AREA


@dataclass(frozen=True)
class _Bim:
    mode: int
    k: Estimate
    phase: Estimate
    phi0: Estimate
    viscosity_ratio: Estimate
    reduced_area: Estimate
    rms: float  # of the residual of the primary series
    fitted: Array  # the model's primary series (the angle on the data's branch)
    angle: Array  # the model's angle


def fit_bim(obs: Observation, mode: int, reduced_area: float, viscosity_ratio: float | None,
            lam_guess: float, start: tuple[float, float, float] | None, options: Options
            ) -> _Bim:
    """Stage 2 for one mode: k, phase, the initial angle and the reduced area (from
    ``reduced_area``) by simulation, with lambda if unknown, fitting every measured series
    (angle, D, pressure) together.

    Parameters: x = (k, phase, phi0[, log lambda], log(1 - R_A)). Residuals: each series'
    difference (the angle's modulo pi) over its noise.
    """
    tau, data = obs.tau, obs.angle
    resolution = options.resolution_for(obs)
    fit_lambda = viscosity_ratio is None
    # each series' weight: its noise, but no finer than 1 % of D's mean or 0.1 % of the
    # pressure's spread (the model's own error; noise-free data would otherwise let one
    # series outweigh the others entirely)
    sigma_angle = max(_noise(data), 1e-4) if data is not None else 1.0
    sigma_d = (max(_noise(obs.deformation), 0.01 * float(np.mean(obs.deformation)), 1e-6)
               if obs.deformation is not None else 1.0)
    sigma_p = (max(_noise(obs.pressure), 1e-3 * float(np.nanstd(obs.pressure)), 1e-12)
               if obs.pressure is not None else 1.0)
    missing = np.isnan(obs.pressure) if obs.pressure is not None else np.zeros(tau.size, bool)

    def unpack(row: Array) -> PaperParameters:
        i = 3
        lam = float(np.exp(row[i])) if viscosity_ratio is None else viscosity_ratio
        ra = 1.0 - float(np.exp(row[i + fit_lambda]))
        return PaperParameters(kappa_bar_over_c=float(row[0]), reduced_area=ra,
                               viscosity_ratio=lam, phase=float(row[1]),
                               inclination=float(row[2]), mode=mode, c=options.c)

    def simulate(x: Array, resolution: BimResolution = resolution
                 ) -> tuple[Array, Array, Array]:
        vesicles: list[PaperParameters | None] = []
        for row in x:
            vesicle = unpack(row)
            try:
                vesicle.config(1.0, resolution, 1)
            except McvesicleError:  # e.g. a negative bending stiffness: the worst misfit
                vesicles.append(None)
            else:
                vesicles.append(vesicle)
        valid = [v for v in vesicles if v is not None]
        series = np.full((3, len(vesicles), tau.size), np.nan)
        if valid:
            rows = [i for i, v in enumerate(vesicles) if v is not None]
            series[:, rows] = bim_series(tau, valid, resolution, obs.probe)
        return series[0], series[1], series[2]

    def residuals(x: Array, resolution: BimResolution = resolution) -> Array:
        phi, d, pressure = simulate(x, resolution)
        parts = []
        if data is not None:
            parts.append(wrap(phi - data) / sigma_angle)
        if obs.deformation is not None:
            parts.append((d - obs.deformation) / sigma_d)
        if obs.pressure is not None:
            parts.append(np.where(missing, 0.0, (pressure - obs.pressure) / sigma_p))
        return np.hstack(parts)

    lam0 = float(np.clip(lam_guess, 0.05, 20.0))
    lam_start = [math.log(lam0)] if fit_lambda else []
    extra = [*lam_start, math.log(1.0 - reduced_area)]
    k_top = 0.9 / (eps_from_reduced_area(reduced_area) * options.c)
    phi_start = float(data[0]) if data is not None else NOMINAL_INCLINATION
    # a pressure alone only roughly places the reduced area (reduced_area_from_pressure: a
    # tumbling vesicle's mean pressure is not its uniform twin's): the grid spans it too
    spread = PRESSURE_SPREAD if data is None and obs.deformation is None else (1.0,)
    if start is not None:
        starts = np.array([[min(start[0], k_top), start[1], start[2], *extra]])
    else:
        grid = [[k, ph, phi_start, *lam_start, math.log(min(f * (1.0 - reduced_area), 0.39))]
                for f in spread for k in np.geomspace(0.5, k_top, 7)
                for ph in np.linspace(0, 2 * np.pi, 6, endpoint=False)]
        starts = np.array(grid)
        # ranked at the angle's step: enough to tell the basins apart, and 4 x cheaper
        residual = residuals(starts, BimResolution(resolution.points,
                                                   max(resolution.dt, BimResolution().dt)))
        ok = np.all(np.isfinite(residual), axis=1)  # failed runs rank last
        if not np.any(ok) and obs.pressure is not None:
            raise DataError(f"{obs.source}: no trial vesicle of mode {mode} has a pressure at "
                            f"the probe {obs.probe} throughout: its membrane covers or nears "
                            "the probe; give a probe farther from the vesicle")
        misfit = np.where(ok, np.sqrt(np.mean(np.where(ok[:, None], residual, 0.0) ** 2,
                                              axis=1)), np.inf)
        starts = starts[np.argsort(misfit)[:1]]
    p = starts.shape[1]
    # B/<B> = 1 + eps kappa_bar cos(...) must stay positive, k < 1/(eps C): a bound where D
    # pins the reduced area; without D the reduced area is free, and a set beyond the limit
    # is refused by its configuration and counts as the worst misfit (simulate)
    k_max = (min(K_LARGEST, 0.95 / (eps_from_reduced_area(reduced_area) * options.c))
             if obs.deformation is not None else K_LARGEST)
    lower = [0.0, -np.inf, -np.inf] + ([math.log(0.01)] if fit_lambda else []) + [
        math.log(1e-5)]
    upper = [k_max, np.inf, np.inf] + ([math.log(100.0)] if fit_lambda else []) + [
        math.log(0.4)]
    sol = _least_squares(residuals, starts[0], np.array(lower), np.array(upper),
                         np.full(p, 1e-4), MAX_EVALS)
    x, cov = sol.x, sol.cov
    best = unpack(x)
    i = 3
    lam = Estimate(best.viscosity_ratio, None)
    if fit_lambda:
        err = _stderr(cov, i)
        lam = Estimate(best.viscosity_ratio, None if err is None else best.viscosity_ratio * err)
        i += 1
    err = _stderr(cov, i)
    ra = Estimate(best.reduced_area, None if err is None else (1 - best.reduced_area) * err)
    if data is not None:  # the primary series is the angle, the first part of the residual
        primary_res = sol.residual[: tau.size] * sigma_angle
        fitted = angle = data + primary_res
    else:  # the pressure, the last part; the regime needs the model's angle
        assert obs.pressure is not None
        primary_res = sol.residual[-tau.size:][~missing] * sigma_p
        fitted = obs.pressure.copy()
        fitted[~missing] += primary_res
        angle = simulate(x[None])[0][0]
    return _Bim(mode, Estimate(float(x[0]), _stderr(cov, 0)),
                Estimate(float(x[1] % (2 * np.pi)), _stderr(cov, 1)),
                Estimate(float(x[2]), _stderr(cov, 2)), lam, ra,
                float(np.sqrt(np.mean(primary_res**2))), fitted, angle)


def infer(obs: Observation, options: Options = Options(),
          progress: Callable[[str], None] | None = None) -> Fit:
    """Fit the data (stages in the module docstring) and classify the fitted motion."""
    say = progress or (lambda message: None)
    series, observed = primary(obs)
    noise = noise_level(obs)
    # what "explained" means: within EXPLAINED of the noise, and of a floor for noise-free data
    floor = 1e-6 if obs.angle is not None else 1e-4 * float(np.nanstd(observed))
    target = EXPLAINED * max(noise, floor)
    theory: _Theory | None = None
    if obs.angle is not None or options.model == "theory":  # refused without an angle
        say("theory fit (M = 2)")
        theory = fit_theory(obs, options.viscosity_ratio)
    notes = list(theory.notes) if theory is not None else [
        "the theory predicts no pressure: the full simulations fit the pressure series"]
    # the theory's solution, if it can start the next stage
    solution = theory if theory is not None and theory.failure is None else None
    explained = solution is not None and solution.rms <= target
    if theory is not None and solution is None:
        notes.append(f"the M = 2 theory does not fit these data ({theory.failure})")
    if theory is not None and (options.model == "theory"
                               or (options.model == "auto" and explained)):
        fit = Fit(theory.k, Estimate(2, 0.0), theory.reduced_area, theory.viscosity_ratio,
                  theory.psi, theory.phi0, "", "theory", theory.rms, noise, obs.tau, observed,
                  theory.fitted, {2: theory.rms}, notes)
        if not explained:
            notes.append(f"the theory leaves a residual of {theory.rms:.3g} rad against a noise "
                         f"of {noise:.3g} rad: consider --model bim")
        model_angle = theory.fitted
    else:
        lam_given = options.viscosity_ratio
        if obs.deformation is not None:
            ra = reduced_area_from_deformation(float(np.mean(obs.deformation)))
        else:  # the simulations fit the reduced area, from the theory's if it has one
            if theory is not None:
                ra = solution.reduced_area.value if solution is not None else (
                    NOMINAL_REDUCED_AREA)
            else:
                say("reduced area from the mean pressure")
                ra = reduced_area_from_pressure(obs, options)
            if lam_given is None:  # as the theory assumed, now for the simulations
                lam_given = 1.0
                notes = [note for note in notes if theory is None or note not in theory.notes]
                notes.append(f"the {'angle' if obs.angle is not None else 'pressure'} alone "
                             "fixes lambda and the reduced area only together: the full "
                             "simulations fit the reduced area with lambda assumed to be 1; "
                             "give --viscosity-ratio or a deformation column")
        # Modes in order of plausibility: 2 (from the theory's solution), the dominant
        # passage frequency, then the other candidates; stop once one explains the data.
        order = [m for m in dict.fromkeys([2, *dominant_modes(obs, count=8),
                                           *options.modes]) if m in options.modes]
        results: list[_Bim] = []
        for m in order:
            say(f"boundary-integral fit, M = {m}")
            # The theory's solution starts M = 2; for other modes it means nothing.
            theirs = solution if m == 2 else None
            start = ((theirs.k.value, theirs.psi.value, theirs.phi0.value)
                     if theirs is not None else None)
            lam0 = theirs.viscosity_ratio.value if theirs is not None else 1.0
            results.append(fit_bim(obs, m, ra, lam_given, lam0, start, options))
            if min(r.rms for r in results) <= target:
                break
        results.sort(key=lambda r: r.rms)
        if results[0].rms > target:
            # No mode explains the data: refine the simulations once (half the step, 1.5
            # times the points) for the best mode and a close second, each from its coarse
            # solution (the coarse model's own error can rank them the wrong way round)
            coarse = options.resolution_for(obs)
            finer = BimResolution(2 * round(0.75 * coarse.points), 0.5 * coarse.dt)
            fine = replace(options, resolution=finer)
            for r in [r for r in results[:2] if r.rms <= RIVAL * results[0].rms]:
                say(f"boundary-integral fit, M = {r.mode}, finer: N {finer.points}, "
                    f"dt {finer.dt:g}")
                refined = fit_bim(obs, r.mode, r.reduced_area.value, lam_given,
                                  r.viscosity_ratio.value, (r.k.value, r.phase.value,
                                                            r.phi0.value), fine)
                if refined.rms < r.rms:
                    results = [q for q in results if q is not r] + [refined]
        best = min(results, key=lambda r: r.rms)
        fit = Fit(best.k, Estimate(best.mode, 0.0), best.reduced_area, best.viscosity_ratio,
                  best.phase, best.phi0, "", "bim", best.rms, noise, obs.tau, observed,
                  best.fitted, {r.mode: r.rms for r in results}, notes)
        if fit.mode.value % 2 == 1:
            notes.append("for odd M the phase is determined modulo pi only")
        model_angle = best.angle
    fit.h0, fit.series, fit.probe = options.h0, series, obs.probe
    notes.append("kappa_bar_over_C is a bending-stiffness variation; the spontaneous-curvature "
                 "variation zeta_bar = -(1 - H0) kappa_bar (zeta_bar_over_C) gives the same "
                 "angle series at leading order (paper section 2.5): these data cannot tell "
                 "the two apart")
    # The model's angle lies on the data's branch up to multiples of pi: unwrap it.
    fit.regime = classify(obs.tau, np.unwrap(2 * model_angle) / 2).regime
    return fit
