"""Recovery of the material variation from synthetic BIM angle series (docs/inference.md).

Run: ``python benchmarks/inference_recovery.py [CASE ...]`` (about ten minutes on one core
for all eight cases; give case indices to run some). Each case
is a boundary-integral run at a finer resolution than the fitting model (N 64, dt 0.005
against N 32, dt 0.01), sampled every 0.05 strain over tau in [0, 4 pi], with 1 degree of
Gaussian angle noise and its Taylor deformation; lambda = 1, C = 1, phase 0.5, initial
inclination pi/4, and nothing but the series is given to the fit.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from mcvesicle.engines.bim.run import run_bim
from mcvesicle.inference.data import observation
from mcvesicle.inference.fit import Options, infer
from mcvesicle.inference.models import BimResolution, PaperParameters
from mcvesicle.parameters import reduced_area_from_eps
from mcvesicle.regimes import classify

CASES = [  # (eps, M, kappa_bar/C)
    (0.01, 2, 0.8), (0.01, 2, 1.2), (0.01, 4, 3.0), (0.01, 4, 60.0),
    (0.1, 2, 0.5), (0.1, 2, 1.5), (0.1, 4, 0.3), (0.1, 4, 1.0),
]


def main(which: list[int]) -> None:
    rng = np.random.default_rng(2026)
    print("| eps | M | kappa_bar/C | regime | fitted M | fitted kappa_bar/C | error | "
          "lambda | R_A (true) | model | rms / noise (deg) | time | theory alone |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for i, (eps, mode, k) in enumerate(CASES):
        noise = rng.normal(0.0, np.radians(1.0), 400)  # one draw per case, whatever is run
        if which and i not in which:
            continue
        truth = PaperParameters(k, reduced_area_from_eps(eps), 1.0, 0.5, np.pi / 4, mode)
        ds = run_bim(truth.config(4 * np.pi, BimResolution(64, 0.005), 10))
        tau, clean = ds["time"].values, ds["inclination_angle"].values
        regime = classify(tau, clean).regime
        angle = clean + noise[: tau.size]
        obs = observation(tau, angle, ds["deformation"].values)
        start = time.perf_counter()
        fit = infer(obs)
        elapsed = time.perf_counter() - start
        theory = infer(obs, Options(model="theory"))
        kt = theory.kappa_bar_over_c.value
        kf = fit.kappa_bar_over_c
        print(f"| {eps} | {mode} | {k} | {regime} | {int(fit.mode.value)} | "
              f"{kf.value:.4g} +- {kf.stderr or float('nan'):.2g} | "
              f"{100 * (kf.value / k - 1):+.1f} % | {fit.viscosity_ratio.value:.3f} | "
              f"{fit.reduced_area.value:.5f} ({truth.reduced_area:.5f}) | {fit.model} | "
              f"{np.degrees(fit.rms):.2f} / {np.degrees(fit.noise):.2f} | {elapsed:.0f} s | "
              f"k {kt:.3g} ({100 * (kt / k - 1):+.0f} %), "
              f"lambda {theory.viscosity_ratio.value:.2g}, rms {np.degrees(theory.rms):.1f} |",
              flush=True)


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]])  # case indices; none: all
