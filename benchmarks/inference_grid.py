"""Recovery of the material variation on a grid of cases the fit was not tuned on.

Run: ``python benchmarks/inference_grid.py [--deformation] [CASE ...]`` (about an hour on
one core for all fourteen cases; give case indices to run some). Each case is a
boundary-integral run at a finer resolution than the fitting model (N 48, dt 0.005 against
N 32, dt 0.01), sampled every 0.05 strain over tau in [0, 4 pi], with 1 degree of
Gaussian angle noise; lambda = 1, C = 1, initial inclination pi/4, modes 2 to 6, two
amplitudes each at eps 0.01 and 0.05 (both regimes where the mode has them), and the
phase drawn at random. As a new user would, only the angle series is given to the fit
(with ``--deformation`` also its Taylor deformation). A case is recovered when the fitted
M is the true one and kappa_bar/C lies within 10 % of the true value. The signal is the
rms difference between the case's angle series and that of the same vesicle with a uniform
membrane: below the noise, no fit can tell the variation from none. The amplitude of the
stiffness variation, eps kappa_bar (B/<B> = 1 + eps kappa_bar cos(M theta0 + phase)), is
printed beside kappa_bar/C. Prints one row a case and the recovery rate.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from mcvesicle.engines.bim.run import run_bim
from mcvesicle.inference.data import observation
from mcvesicle.inference.models import BimResolution, PaperParameters
from mcvesicle.paper.studies import recover
from mcvesicle.parameters import reduced_area_from_eps
from mcvesicle.regimes import classify

CASES = [  # (eps, M, kappa_bar/C)
    (0.01, 2, 0.6), (0.01, 2, 1.5), (0.05, 2, 0.9), (0.05, 2, 2.0),
    (0.01, 3, 2.0), (0.05, 3, 1.0),
    (0.01, 4, 2.5), (0.01, 4, 40.0), (0.05, 4, 1.5), (0.05, 4, 8.0),
    (0.01, 5, 4.0), (0.05, 5, 2.0),
    (0.01, 6, 5.0), (0.05, 6, 3.0),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="*", type=int, help="case indices (default: all)")
    parser.add_argument("--deformation", action="store_true",
                        help="give the fit the Taylor deformation series too")
    args = parser.parse_args()
    rng = np.random.default_rng(2027)
    print("| eps | M | kappa_bar/C | phase | regime | signal (deg) | fitted M | "
          "fitted kappa_bar/C | error | R_A (true) | eps kappa_bar (true) | rms / noise (deg) | "
          "time | recovered |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    recovered = tried = 0
    for i, (eps, mode, k) in enumerate(CASES):
        phase = float(rng.uniform(0.0, 2.0 * np.pi))  # one draw per case, whatever is run
        noise = rng.normal(0.0, np.radians(1.0), 400)
        if args.cases and i not in args.cases:
            continue
        truth = PaperParameters(k, reduced_area_from_eps(eps), 1.0, phase, np.pi / 4, mode)
        ds = run_bim(truth.config(4 * np.pi, BimResolution(48, 0.005), 10))
        tau, clean = ds["time"].values, ds["inclination_angle"].values
        regime = classify(tau, clean).regime
        uniform = run_bim(replace(truth, kappa_bar_over_c=0.0).config(
            4 * np.pi, BimResolution(48, 0.005), 10))["inclination_angle"].values
        signal = float(np.degrees(np.sqrt(np.mean((clean - uniform) ** 2))))
        obs = observation(tau, clean + noise[: tau.size],
                          ds["deformation"].values if args.deformation else None)
        attempt = recover(obs, mode, k)
        tried += 1
        recovered += attempt.recovered
        fit = attempt.fit
        if fit is None:
            print(f"| {eps} | {mode} | {k} | {phase:.2f} | {regime} | {signal:.2f} | "
                  f"failed: {attempt.error} | | | | | | | no |", flush=True)
            continue
        kf = fit.kappa_bar_over_c
        print(f"| {eps} | {mode} | {k} | {phase:.2f} | {regime} | {signal:.2f} | "
              f"{int(fit.mode.value)} | "
              f"{kf.value:.4g} | {100 * (kf.value / k - 1):+.1f} % | "
              f"{fit.reduced_area.value:.5f} ({truth.reduced_area:.5f}) | "
              f"{fit.eps.value * kf.value:.3f} ({eps * k:.3f}) | "
              f"{np.degrees(fit.rms):.2f} / {np.degrees(fit.noise):.2f} | "
              f"{attempt.seconds:.0f} s | {'yes' if attempt.recovered else 'no'} |", flush=True)
    print(f"\nrecovered {recovered} of {tried}")


if __name__ == "__main__":
    main()
