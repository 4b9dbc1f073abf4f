"""Recovery of the material variation from a pressure series at a probe alone.

Run: ``python benchmarks/inference_pressure.py [--probe X Y] [--model-error] [CASE ...]``
(about an hour on one core for all eight cases; give case indices to run some).
``--model-error`` prints instead, per case, the rms difference of the fit's model at the
true parameters from the truth, over the noise, for the fit's N 32 at steps of 0.01,
0.005 and 0.0025 and for N 48 at 0.0025 (a minute). Each case is a
boundary-integral run with a probe at (0, 2) (across the flow, one radius from the
membrane) at a finer resolution than the fitting model (N 48, dt 0.00125 against N 32,
dt 0.0025), sampled every 0.05 strain over tau in [0, 4 pi] (the first sample, which has
no pressure, missing), with Gaussian noise of 1 % of the pressure's rms (a sensor's
relative accuracy); lambda = 1, C = 1, initial inclination pi/4, modes 2 to 6 at eps 0.01
and 0.05, swinging and tumbling, the phase drawn at random. Only the pressure is given
to the fit. A case is recovered when the fitted M is the true one and kappa_bar/C lies
within 10 % of the true value. The signal is the rms difference from the same vesicle's
pressure with a uniform membrane, over the noise. Prints one row a case and the
recovery rate.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from mcvesicle.engines.bim.run import run_bim
from mcvesicle.inference.data import observation
from mcvesicle.inference.models import BimResolution, PaperParameters, bim_series
from mcvesicle.paper.studies import recover
from mcvesicle.parameters import reduced_area_from_eps
from mcvesicle.regimes import classify

CASES = [  # (eps, M, kappa_bar/C)
    (0.01, 2, 0.6), (0.01, 2, 1.5), (0.05, 2, 0.9), (0.01, 3, 2.0),
    (0.01, 4, 2.5), (0.05, 4, 1.5), (0.05, 5, 2.0), (0.05, 6, 3.0),
]
#: The truth's resolution: finer than the fit's in both N and dt.
TRUTH = BimResolution(48, 0.00125)
#: The fit's model at these resolutions against the truth (``--model-error``).
MODEL_RESOLUTIONS = (BimResolution(32, 0.01), BimResolution(32, 0.005),
                     BimResolution(32, 0.0025), BimResolution(48, 0.0025))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="*", type=int, help="case indices (default: all)")
    parser.add_argument("--probe", type=float, nargs=2, default=[0.0, 2.0])
    parser.add_argument("--model-error", action="store_true")
    args = parser.parse_args()
    probe = (float(args.probe[0]), float(args.probe[1]))
    rng = np.random.default_rng(2028)
    if args.model_error:
        print("| eps | M | kappa_bar/C | " + " | ".join(
            f"N {r.points}, dt {r.dt:g}" for r in MODEL_RESOLUTIONS) + " |")
        print("| --- | --- | --- |" + " --- |" * len(MODEL_RESOLUTIONS))
    else:
        print("| eps | M | kappa_bar/C | phase | regime | signal / noise | fitted M | "
              "fitted kappa_bar/C | error | R_A (true) | rms / noise | time | recovered |")
        print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    recovered = tried = 0
    for i, (eps, mode, k) in enumerate(CASES):
        phase = float(rng.uniform(0.0, 2.0 * np.pi))  # one draw per case, whatever is run
        unit_noise = rng.normal(0.0, 1.0, 400)
        if args.cases and i not in args.cases:
            continue
        truth = PaperParameters(k, reduced_area_from_eps(eps), 1.0, phase, np.pi / 4, mode)
        save = round(0.05 / TRUTH.dt)
        ds = run_bim(truth.config(4 * np.pi, TRUTH, save, probe))
        tau, clean = ds["time"].values, ds["probe_pressure"].values[:, 0]
        regime = classify(tau, ds["inclination_angle"].values).regime
        uniform = run_bim(replace(truth, kappa_bar_over_c=0.0).config(
            4 * np.pi, TRUTH, save, probe))["probe_pressure"].values[:, 0]
        sigma = 0.01 * float(np.sqrt(np.nanmean(clean**2)))
        if args.model_error:
            errors = []
            for resolution in MODEL_RESOLUTIONS:
                model = bim_series(tau, [truth], resolution, probe)[2][0]
                errors.append(float(np.sqrt(np.nanmean((model - clean) ** 2))) / sigma)
            print(f"| {eps} | {mode} | {k} | " + " | ".join(f"{e:.2f}" for e in errors) + " |",
                  flush=True)
            continue
        signal = float(np.sqrt(np.nanmean((clean - uniform) ** 2)))
        obs = observation(tau, None, pressure=clean + sigma * unit_noise[: tau.size],
                          probe=probe)
        attempt = recover(obs, mode, k)
        tried += 1
        recovered += attempt.recovered
        fit = attempt.fit
        if fit is None:
            print(f"| {eps} | {mode} | {k} | {phase:.2f} | {regime} | {signal / sigma:.3g} | "
                  f"failed: {attempt.error} | | | | | | no |", flush=True)
            continue
        kf = fit.kappa_bar_over_c
        print(f"| {eps} | {mode} | {k} | {phase:.2f} | {regime} | {signal / sigma:.3g} | "
              f"{int(fit.mode.value)} | {kf.value:.4g} | {100 * (kf.value / k - 1):+.1f} % | "
              f"{fit.reduced_area.value:.5f} ({truth.reduced_area:.5f}) | "
              f"{fit.rms / fit.noise:.2f} | {attempt.seconds:.0f} s | "
              f"{'yes' if attempt.recovered else 'no'} |", flush=True)
    if not args.model_error:
        print(f"\nrecovered {recovered} of {tried}")


if __name__ == "__main__":
    main()
