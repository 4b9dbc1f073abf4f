"""Studies beyond the paper (docs/studies.md), shared by their benchmarks and the report.

The pressure probe the paper's conclusion proposes: vesicles of the paper's family (eps
0.01, Q 3, C 1, lambda 1, phase 0, initial inclination pi/4; boundary-integral engine, its
defaults) with probes on the y axis, across the flow, at PROBE_DISTANCES from the centre
(:class:`mcvesicle.config.Probes`): M = 2 swinging and tumbling, M = 4, and the uniform
membrane, whose pressure at a fixed point is steady.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from ..config import Config, parse_config
from ..inference.data import Observation
from ..inference.fit import Fit, infer
from ..parameters import eps_from_reduced_area
from ..regimes import classify
from ..simulate import run, run_ensemble

Array = NDArray[np.float64]

#: Distances of the probes from the vesicle's centre, on the y axis.
PROBE_DISTANCES = (1.5, 2.0, 3.0, 5.0, 8.0)
#: (label, M, kappa_bar/C): swinging and tumbling M = 2 (Fig. 3a), M = 4, the uniform one.
PROBE_CASES = (("M 2, kappa_bar/C 0.8", 2, 0.8), ("M 2, kappa_bar/C 1.2", 2, 1.2),
               ("M 4, kappa_bar/C 3", 4, 3.0), ("uniform", 2, 0.0))
#: The harmonics h / (4 pi) of the passage frequency the spectrum is read at.
HARMONICS = tuple(range(1, 9))


@dataclass
class ProbeStudy:
    """The pressure at the probes, (time, probe) per case, with the runs' statuses."""

    tau: Array
    pressure: dict[str, Array]
    status: dict[str, str]

    def signal(self, label: str, after: float = 1.0) -> Array:
        """The material's signal at each probe: the rms difference from the uniform
        membrane's pressure after ``after`` strain units."""
        late = self.tau >= after
        difference = self.pressure[label][late] - self.pressure["uniform"][late]
        return np.asarray(np.sqrt(np.mean(difference**2, axis=0)), dtype=np.float64)

    def decay_exponent(self, label: str) -> float:
        """d log(signal) / d log(r) between the two outermost probes."""
        s = self.signal(label)
        return float(np.log(s[-1] / s[-2]) / np.log(PROBE_DISTANCES[-1] / PROBE_DISTANCES[-2]))

    def harmonics(self, label: str, probe: int = 1, after: float = 4 * np.pi) -> Array:
        """The amplitude of the material's signal at probe ``probe`` at the frequencies
        h / (4 pi) of HARMONICS (Hann window, after ``after``)."""
        late = self.tau >= after
        d = self.pressure[label][late, probe] - self.pressure["uniform"][late, probe]
        window = np.hanning(d.size)
        d = (d - d.mean()) * window
        return np.array([2 * abs(np.sum(d * np.exp(-0.5j * h * self.tau[late]))) / window.sum()
                         for h in HARMONICS])


def pressure_probe(points: int = 64, t_end: float = 16 * np.pi) -> ProbeStudy:
    """Run the cases of PROBE_CASES at N ``points`` to ``t_end``, frames every 0.05."""
    configs = [parse_config({
        "engine": "bim",
        "paper": {"eps": 0.01, "Q": 3.0, "C": 1.0, "kappa_bar_over_C": k, "M": mode,
                  "lambda": 1.0},
        "initial": {"inclination": float(np.pi / 4)},
        "numerics": {"points": points, "t_end": t_end}, "output": {"save_every": 5},
        "probes": {"points": [[0.0, d] for d in PROBE_DISTANCES]}})
        for _, mode, k in PROBE_CASES]
    runs = run_ensemble(configs)
    tau = runs[0]["time"].values
    return ProbeStudy(tau, {label: ds["probe_pressure"].values
                            for (label, _, _), ds in zip(PROBE_CASES, runs, strict=True)},
                      {label: str(ds.attrs["status"])
                       for (label, _, _), ds in zip(PROBE_CASES, runs, strict=True)})


def plot_pressure_probe(study: ProbeStudy, path: Path, probe: int = 1) -> Path:
    """The pressure at one probe for each case, its difference from the uniform
    membrane's, and that difference's spectrum at the HARMONICS
    (:meth:`ProbeStudy.harmonics`)."""
    from ..plots.style import plt

    fig, (top, middle, bottom) = plt.subplots(3, 1, figsize=(7, 8.5))
    middle.sharex(top)  # the spectrum below has its own axis
    for label, _, _ in PROBE_CASES:
        top.plot(study.tau, study.pressure[label][:, probe], label=label)
        if label != "uniform":
            middle.plot(study.tau, study.pressure[label][:, probe]
                        - study.pressure["uniform"][:, probe], label=label)
            bottom.semilogy(HARMONICS, study.harmonics(label, probe), "o-", label=label)
    top.set_ylabel(f"pressure at (0, {PROBE_DISTANCES[probe]:g})")
    middle.set_ylabel("minus the uniform membrane's")
    middle.set_xlabel("strain")
    bottom.set_xlabel("harmonic h of the frequency 1 / (4 pi)")
    bottom.set_ylabel("amplitude of the difference")
    top.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


#: Fig. 6's M = 4 amplitudes: the paper reports swinging at 2 and tumbling at 4.
FIG6_AMPLITUDES = (2.0, 4.0)
#: The amplitudes that bracket the M = 4 tumbling threshold (with Fig. 6's).
FIG6_SCAN = (0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 3.0, 4.0)


def fig6_m4_regimes(cs: tuple[float, ...], amplitudes: tuple[float, ...] = FIG6_SCAN,
                    points: int = 64, dt: float = 0.01, t_end: float = 20.0,
                    inclination: float = float(np.pi / 4),
                    levelset: tuple[int, float] | None = None
                    ) -> dict[tuple[float, float], tuple[str, float, str]]:
    """Fig. 6's M = 4 vesicle (eps 0.1, Q 3, lambda 1) at each C of ``cs`` and each
    kappa_bar/C of ``amplitudes``, to ``t_end`` with fixed steps ``dt`` from the ellipse at
    ``inclination``: by the boundary-integral engine at N ``points``, or with ``levelset``
    = (cells, box side) by the level-set engine in that box. Returns {(C, kappa_bar/C):
    (regime, half the peak-to-peak swing, status)}, the regime by
    :func:`mcvesicle.regimes.classify` over the last 70 %. Sets whose stiffness would not
    stay positive (eps C kappa_bar/C >= 1) are left out."""
    keys = [(c, k) for c in cs for k in amplitudes if 0.1 * c * k < 1.0]
    configs = [fig6_config(c, k, points, dt, t_end, inclination, levelset) for c, k in keys]
    return {key: _regime(ds) for key, ds in zip(keys, run_ensemble(configs), strict=True)}


def fig6_config(c: float, amplitude: float, points: int = 64, dt: float = 0.01,
                t_end: float = 20.0, inclination: float = float(np.pi / 4),
                levelset: tuple[int, float] | None = None) -> Config:
    """One run of :func:`fig6_m4_regimes` (and of examples/sweeps/fig6_mode4.toml)."""
    engine: dict[str, object] = (
        {"engine": "bim", "numerics": {"points": points, "dt": dt, "t_end": t_end,
                                       "adaptive": False}}
        if levelset is None else
        {"engine": "levelset", "numerics": {"dt": dt, "t_end": t_end},
         "levelset": {"cells": levelset[0], "box": [levelset[1], levelset[1]]}})
    return parse_config({
        **engine,
        "paper": {"eps": 0.1, "Q": 3.0, "C": c, "lambda": 1.0, "M": 4,
                  "kappa_bar_over_C": amplitude},
        "initial": {"kind": "ellipse", "inclination": inclination},
        "output": {"save_every": max(1, round(0.05 / dt))}})


def _regime(ds: xr.Dataset, shape: bool = False) -> tuple[str, float, str]:
    """A run's regime over its last 70 % (``failed`` when it stopped too early to tell),
    half its peak-to-peak swing, and its status; with ``shape``, the deformation's
    oscillation counts too (trembling)."""
    try:
        verdict = classify(ds["time"].values, ds["inclination_angle"].values,
                           ds["deformation"].values if shape else None, discard=0.3)
    except ValueError:  # too few frames left
        return "failed", float("nan"), str(ds.attrs["status"])
    return verdict.regime, float(verdict.amplitude), str(ds.attrs["status"])


#: The amplitudes kappa_bar/C a tumbling-threshold scan tries (those that keep B positive).
THRESHOLD_SCAN = (0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0)


@dataclass(frozen=True)
class Bracket:
    """A tumbling threshold in kappa_bar/C as a scan of amplitudes brackets it."""

    below: float | None  # the largest amplitude under the first tumbling one that does not
    above: float | None  # the smallest amplitude that tumbles (None: none does)
    largest: float  # the largest amplitude run (B positive: below 1 / (eps C))
    failed: tuple[float, ...]  # amplitudes whose run stopped early

    def text(self) -> str:
        if self.above is None:
            return f"none up to {self.largest:g}"
        if self.below is None:
            return f"at most {self.above:g}"
        return f"({self.below:g}, {self.above:g}]"


def bracket(regimes: dict[float, tuple[str, float, str]]) -> Bracket:
    """From {amplitude: (regime, swing, status)}; a run that stopped early counts as
    neither side."""
    amplitudes = sorted(regimes)
    failed = tuple(k for k in amplitudes if regimes[k][2] != "complete")
    known = [k for k in amplitudes if k not in failed]
    tumbles = [k for k in known if regimes[k][0] == "tumbling"]
    above = tumbles[0] if tumbles else None
    calm = [k for k in known if regimes[k][0] != "tumbling" and (above is None or k < above)]
    return Bracket(max(calm) if calm and above is not None else None, above, amplitudes[-1],
                   failed)


def family_config(eps: float, ratio: float, mode: int, amplitude: float, engine: str = "bim",
                  points: int = 64, dt: float = 0.01, t_end: float = 40.0) -> Config:
    """One vesicle of the paper's family (Q 3, C 1, phase 0) as the threshold scan and the
    trembling map run it (and their sweep files under examples/sweeps/): by the
    boundary-integral engine from the ellipse at pi/4 with fixed steps ``dt``, frames every
    0.05; or (``engine = "theory"``) by the modal model with full advection from its
    default shape."""
    numerics: dict[str, object] = (
        {"points": points, "dt": dt, "t_end": t_end, "adaptive": False}
        if engine == "bim" else {"dt": 0.05, "t_end": t_end, "advection": "full"})
    return parse_config({
        "engine": engine,
        "paper": {"eps": eps, "Q": 3.0, "C": 1.0, "lambda": ratio, "M": mode,
                  "kappa_bar_over_C": amplitude},
        "initial": {"kind": "ellipse" if engine == "bim" else "modes"},
        "numerics": numerics,
        "output": {"save_every": max(1, round(0.05 / dt)) if engine == "bim" else 1}})


def tumbling_thresholds(modes: tuple[int, ...], reduced_areas: tuple[float, ...],
                        ratios: tuple[float, ...], engine: str = "bim", points: int = 64,
                        dt: float = 0.01, t_end: float = 40.0
                        ) -> dict[tuple[int, float, float], Bracket]:
    """The tumbling threshold in kappa_bar/C of each (M, R_A, lambda): the amplitudes of
    THRESHOLD_SCAN below the positivity limit 1 / (eps C) (C = 1, Q = 3), each run to
    ``t_end`` from the ellipse at pi/4 (the boundary-integral engine at N ``points``, fixed
    steps ``dt``; or ``engine = "theory"``, the modal model with full advection) and
    classified over its last 70 %."""
    out = {}
    for ra in reduced_areas:
        eps = float(eps_from_reduced_area(ra))
        scan = [k for k in THRESHOLD_SCAN if eps * k < 0.95]
        for lam in ratios:
            keys = [(m, k) for m in modes for k in scan]
            configs = [family_config(eps, lam, m, k, engine, points, dt, t_end)
                       for m, k in keys]
            runs = run_ensemble(configs)
            for m in modes:
                out[(m, ra, lam)] = bracket({k: _regime(ds) for (mode, k), ds
                                             in zip(keys, runs, strict=True) if mode == m})
    return out


#: The probes the two engines' flows are compared at: across and along the flow.
ENGINE_PROBES = ((0.0, 2.0), (2.0, 0.0), (0.0, 3.0), (3.0, 0.0))
#: (cells, box side) of the level-set runs compared with the boundary integrals: the grid
#: refined in the default box, and the finer grid's spacing in a box twice as wide.
ENGINE_GRIDS = ((128, 8.0), (256, 8.0), (256, 16.0))


@dataclass
class EngineProbes:
    """Each engine's flow at ENGINE_PROBES late in the run (mean over the last strain
    unit): the pressure differences p(0, r) - p(r, 0) at r = 2 and 3 (free of the
    pressure's constant, which the level set fixes by its mean over the box) and the
    disturbance velocity u - u_shear, per run label."""

    pressure_difference: dict[str, Array]  # (2,): r = 2, 3
    disturbance: dict[str, Array]  # (probes, 2)
    status: dict[str, str]


def engine_probes(grids: tuple[tuple[int, float], ...] = ENGINE_GRIDS, t_end: float = 8.0,
                  dt: float = 0.02) -> EngineProbes:
    """A uniform vesicle (R_A 0.9, lambda 1, Ca 1, from its default shape at pi/4) in shear
    to ``t_end``, where it tank-treads steadily: the boundary-integral engine (its
    defaults) and the level-set engine at each (cells, box side) of ``grids`` (fixed steps
    ``dt``)."""
    base = {"physics": {"reduced_area": 0.9, "viscosity_ratio": 1.0, "capillary": 1.0},
            "initial": {"inclination": float(np.pi / 4)},
            "probes": {"points": [list(p) for p in ENGINE_PROBES]}}
    runs = {"boundary integrals": run(parse_config({
        **base, "engine": "bim", "numerics": {"t_end": t_end}}))}
    for cells, box in grids:
        runs[f"level set {cells}^2, box {box:g}"] = run(parse_config({
            **base, "engine": "levelset", "numerics": {"dt": dt, "t_end": t_end},
            "output": {"save_every": max(1, round(0.1 / dt))},
            "levelset": {"cells": cells, "box": [box, box]}}))
    out = EngineProbes({}, {}, {})
    y = np.array([p[1] for p in ENGINE_PROBES])
    for label, ds in runs.items():
        late = ds["time"].values >= t_end - 1.0
        p = np.nanmean(ds["probe_pressure"].values[late], axis=0)
        u = np.nanmean(ds["probe_velocity_x"].values[late], axis=0) - y
        v = np.nanmean(ds["probe_velocity_y"].values[late], axis=0)
        out.pressure_difference[label] = np.array([p[0] - p[1], p[2] - p[3]])
        out.disturbance[label] = np.column_stack([u, v])
        out.status[label] = str(ds.attrs["status"])
    return out


#: The trembling map's viscosity ratios and amplitudes kappa_bar/C (R_A 0.9: 1/eps = 11.6).
TREMBLING_RATIOS = (1.0, 2.0, 4.0, 8.0)
TREMBLING_SCAN = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)


@dataclass(frozen=True)
class Motion:
    """A run's regime (:func:`mcvesicle.regimes.classify` with its deformation, over the
    last 70 %), half the peak-to-peak of its angle (rad), the relative peak-to-peak of D,
    the mean mode-M amplitude of the shape (:func:`mode_amplitude`), and its status."""

    regime: str
    swing: float
    shape: float
    mode_shape: float
    status: str


def mode_amplitude(x: Array, y: Array, mode: int) -> Array:
    """|r_M| / r_0 of each frame's shape (frames, points), r(theta) about the points' mean
    = r_0 + sum_m Re(r_m e^(i m theta)): the trapezoidal Fourier coefficient over the
    points' polar angles theta (each point weighted by its share of the turn). Mode 2 is
    the deformation D measures; a mode-M pattern's own shape mode travels with the
    material."""
    z = (x - x.mean(axis=1, keepdims=True)) + 1j * (y - y.mean(axis=1, keepdims=True))
    theta = np.unwrap(np.angle(z), axis=1)
    turn = 2 * np.pi * np.sign(theta[:, -1:] - theta[:, :1])
    closed = np.concatenate([theta[:, -1:] - turn, theta, theta[:, :1] + turn], axis=1)
    weight = 0.5 * np.abs(closed[:, 2:] - closed[:, :-2])
    r = np.abs(z)
    r0 = np.sum(r * weight, axis=1) / np.sum(weight, axis=1)
    rm = 2 * np.abs(np.sum(r * np.exp(-1j * mode * theta) * weight, axis=1)) / np.sum(
        weight, axis=1)
    return np.asarray(rm / r0, dtype=np.float64)


def trembling_map(modes: tuple[int, ...], ratios: tuple[float, ...] = TREMBLING_RATIOS,
                  amplitudes: tuple[float, ...] = TREMBLING_SCAN, points: int = 64,
                  dt: float = 0.01, t_end: float = 40.0, reduced_area: float = 0.9
                  ) -> dict[tuple[int, float, float], Motion]:
    """{(M, lambda, kappa_bar/C): Motion} of the paper's family (Q 3, C 1, phase 0) at
    ``reduced_area`` from the ellipse at pi/4, by the boundary-integral engine at N
    ``points`` with fixed steps ``dt`` to ``t_end``."""
    eps = float(eps_from_reduced_area(reduced_area))
    keys = [(m, lam, k) for m in modes for lam in ratios for k in amplitudes if eps * k < 0.95]
    configs = [family_config(eps, lam, m, k, "bim", points, dt, t_end) for m, lam, k in keys]
    out = {}
    for key, ds in zip(keys, run_ensemble(configs), strict=True):
        regime, swing, status = _regime(ds, shape=True)
        late = ds["time"].values >= 0.3 * t_end
        d = ds["deformation"].values[late]
        rm = mode_amplitude(ds["x"].values[late], ds["y"].values[late], key[0])
        out[key] = Motion(regime, swing, float(np.ptp(d) / np.mean(d)) if d.size else np.nan,
                          float(np.mean(rm)) if rm.size else np.nan, status)
    return out


def confirm_brackets(brackets: dict[tuple[int, float, float], Bracket], points: int = 128,
                     dt: float = 0.005, t_end: float = 40.0
                     ) -> dict[tuple[int, float, float], tuple[str | None, str | None]]:
    """Rerun the two amplitudes that decide each bracket of :func:`tumbling_thresholds`
    (keys (M, R_A, lambda)) at N ``points`` and steps ``dt``, in one ensemble: {key:
    (regime below, regime above)}, None where the bracket has no such end. Where nothing
    tumbled, the largest amplitude run is the one below."""
    runs = []
    for (m, ra, lam), b in brackets.items():
        eps = float(eps_from_reduced_area(ra))
        below = b.below if b.above is not None else b.largest
        runs += [((m, ra, lam), side, family_config(eps, lam, m, k, "bim", points, dt, t_end))
                 for side, k in (("below", below), ("above", b.above)) if k is not None]
    verdicts: dict[tuple[int, float, float], dict[str, str]] = {key: {} for key in brackets}
    for (key, side, _), ds in zip(runs, run_ensemble([c for _, _, c in runs]), strict=True):
        verdicts[key][side] = _regime(ds)[0]
    return {key: (v.get("below"), v.get("above")) for key, v in verdicts.items()}


#: A synthetic case is recovered when M is exact and kappa_bar/C within this fraction.
RECOVERED = 0.1


@dataclass(frozen=True)
class Recovery:
    """One fit of a synthetic case (the inference grids): the fit (None where it raised,
    with the reason), its time, and whether it recovered the truth."""

    fit: Fit | None
    error: str
    seconds: float
    recovered: bool


def recover(obs: Observation, mode: int, amplitude: float) -> Recovery:
    """Fit ``obs`` with :func:`mcvesicle.inference.fit.infer`'s defaults and judge it
    against the true ``mode`` and kappa_bar/C ``amplitude``."""
    start = time.perf_counter()
    try:
        fit = infer(obs)
    except Exception as err:  # a case that fails counts as not recovered, and says why
        return Recovery(None, str(err), time.perf_counter() - start, False)
    ok = (int(fit.mode.value) == mode
          and abs(fit.kappa_bar_over_c.value / amplitude - 1) <= RECOVERED)
    return Recovery(fit, "", time.perf_counter() - start, ok)
