"""The pressure probe the paper proposes: what a fixed point near a heterogeneous membrane
records, how the material's signal decays with distance, and whether M reads off its
spectrum (docs/studies.md, "The pressure probe").

Run: ``python benchmarks/pressure_probe.py [--t-end 25.13] [--figure FILE.png]`` (a few
minutes on one core). Vesicles of the paper's family (eps 0.01, Q 3, C 1, lambda 1, phase
0, initial inclination pi/4; boundary-integral engine, the defaults, N 64): M = 2 with
kappa_bar/C 0.8 (swinging) and 1.2 (tumbling), M = 4 with 3 (swinging), and the uniform
membrane (kappa_bar = 0). Probes on the y axis, across the flow, at 1.5 to 8 radii from the
centre. Per case and probe: the rms of the pressure about its mean after the first strain
unit; the material's signal, the rms of the difference from the uniform membrane's
pressure; and the spectral peak of that difference in units of the passage frequency
1/(4 pi), where a mode-M pattern that tank-treads at the material's angular velocity of
about -1/2 repeats M times per turn (the readable M). The decay exponent of the signal
between the two outermost probes closes each row.
"""

from __future__ import annotations

import argparse

import numpy as np

from mcvesicle.config import parse_config
from mcvesicle.simulate import run

DISTANCES = (1.5, 2.0, 3.0, 5.0, 8.0)
CASES = [("M 2, kappa_bar/C 0.8", 2, 0.8), ("M 2, kappa_bar/C 1.2", 2, 1.2),
         ("M 4, kappa_bar/C 3", 4, 3.0), ("uniform", 2, 0.0)]


def _series(mode: int, k: float, t_end: float) -> tuple[np.ndarray, np.ndarray, str]:
    config = parse_config({
        "engine": "bim",
        "paper": {"eps": 0.01, "Q": 3.0, "C": 1.0, "kappa_bar_over_C": k, "M": mode,
                  "lambda": 1.0},
        "initial": {"inclination": float(np.pi / 4)},
        "numerics": {"points": 64, "t_end": t_end}, "output": {"save_every": 5},
        "probes": {"points": [[0.0, d] for d in DISTANCES]}})
    ds = run(config)
    return ds["time"].values, ds["probe_pressure"].values, str(ds.attrs["status"])


def _peak(tau: np.ndarray, signal: np.ndarray) -> float:
    """The frequency of the largest spectral peak, in units of 1/(4 pi), of a series sampled
    evenly (Hann window, zero-padded eightfold)."""
    x = (signal - signal.mean()) * np.hanning(signal.size)
    power = np.abs(np.fft.rfft(x, 8 * x.size)) ** 2
    freq = np.fft.rfftfreq(8 * x.size, d=tau[1] - tau[0])
    return float(4 * np.pi * freq[1 + np.argmax(power[1:])])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=8 * np.pi)
    parser.add_argument("--figure", type=str, default=None)
    args = parser.parse_args()
    runs = {label: _series(mode, k, args.t_end) for label, mode, k in CASES}
    tau, uniform, _ = runs["uniform"]
    late = tau >= 1.0
    print("| case | status | " + " | ".join(f"r = {d:g}" for d in DISTANCES)
          + " | decay exponent |")
    print("| --- | --- |" + " --- |" * (len(DISTANCES) + 1))
    for label, _, _ in CASES:
        t, pressure, status = runs[label]
        assert np.array_equal(t, tau)
        cells = []
        signal = np.sqrt(np.mean((pressure[late] - uniform[late]) ** 2, axis=0))
        for j in range(len(DISTANCES)):
            p = pressure[late, j]
            if label == "uniform":
                cells.append(f"{np.std(p):.3g}")
            else:
                cells.append(f"{np.std(p):.3g} / {signal[j]:.3g} / "
                             f"{_peak(tau[late], p - uniform[late, j]):.2f}")
        exponent = (np.log(signal[-1] / signal[-2]) / np.log(DISTANCES[-1] / DISTANCES[-2])
                    if label != "uniform" else np.nan)
        print(f"| {label} | {status} | " + " | ".join(cells) + f" | {exponent:.2f} |")
    print("\n(each cell: rms of the pressure / rms of its difference from the uniform "
          "membrane's / that difference's spectral peak in units of 1/(4 pi); uniform: rms)")
    if args.figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        for label, _, _ in CASES:
            t, pressure, _ = runs[label]
            top.plot(t, pressure[:, 1], label=label)
            if label != "uniform":
                bottom.plot(t, pressure[:, 1] - uniform[:, 1], label=label)
        top.set_ylabel(f"pressure at (0, {DISTANCES[1]:g})")
        bottom.set_ylabel("minus the uniform membrane's")
        bottom.set_xlabel("strain")
        top.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(args.figure, dpi=120)


if __name__ == "__main__":
    main()
