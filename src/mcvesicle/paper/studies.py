"""Studies beyond the paper (docs/studies.md), shared by their benchmarks and the report.

The pressure probe the paper's conclusion proposes: vesicles of the paper's family (eps
0.01, Q 3, C 1, lambda 1, phase 0, initial inclination pi/4; boundary-integral engine, its
defaults) with probes on the y axis, across the flow, at PROBE_DISTANCES from the centre
(:class:`mcvesicle.config.Probes`): M = 2 swinging and tumbling, M = 4, and the uniform
membrane, whose pressure at a fixed point is steady.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from ..config import parse_config
from ..parameters import eps_from_reduced_area
from ..regimes import classify
from ..simulate import run_ensemble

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
    """The pressure at one probe for each case, and its difference from the uniform
    membrane's."""
    from ..plots.style import plt

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for label, _, _ in PROBE_CASES:
        top.plot(study.tau, study.pressure[label][:, probe], label=label)
        if label != "uniform":
            bottom.plot(study.tau, study.pressure[label][:, probe]
                        - study.pressure["uniform"][:, probe], label=label)
    top.set_ylabel(f"pressure at (0, {PROBE_DISTANCES[probe]:g})")
    bottom.set_ylabel("minus the uniform membrane's")
    bottom.set_xlabel("strain")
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
    engine: dict[str, object] = (
        {"engine": "bim", "numerics": {"points": points, "dt": dt, "t_end": t_end,
                                       "adaptive": False}}
        if levelset is None else
        {"engine": "levelset", "numerics": {"dt": dt, "t_end": t_end},
         "levelset": {"cells": levelset[0], "box": [levelset[1], levelset[1]]}})
    configs = [parse_config({
        **engine,
        "paper": {"eps": 0.1, "Q": 3.0, "C": c, "lambda": 1.0, "M": 4, "kappa_bar_over_C": k},
        "initial": {"kind": "ellipse", "inclination": inclination},
        "output": {"save_every": max(1, round(0.05 / dt))}}) for c, k in keys]
    return {key: _regime(ds) for key, ds in zip(keys, run_ensemble(configs), strict=True)}


def _regime(ds: xr.Dataset) -> tuple[str, float, str]:
    """A run's regime over its last 70 % (``failed`` when it stopped too early to tell),
    half its peak-to-peak swing, and its status."""
    try:
        verdict = classify(ds["time"].values, ds["inclination_angle"].values, discard=0.3)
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
            numerics: dict[str, object] = (
                {"points": points, "dt": dt, "t_end": t_end, "adaptive": False}
                if engine == "bim" else {"dt": 0.05, "t_end": t_end, "advection": "full"})
            configs = [parse_config({
                "engine": engine,
                "paper": {"eps": eps, "Q": 3.0, "C": 1.0, "lambda": lam, "M": m,
                          "kappa_bar_over_C": k},
                "initial": {"kind": "ellipse" if engine == "bim" else "modes"},
                "numerics": numerics,
                "output": {"save_every": max(1, round(0.05 / dt)) if engine == "bim" else 1}})
                for m, k in keys]
            runs = run_ensemble(configs)
            for m in modes:
                out[(m, ra, lam)] = bracket({k: _regime(ds) for (mode, k), ds
                                             in zip(keys, runs, strict=True) if mode == m})
    return out
