"""Where does a vesicle tremble? Its regime in (lambda, kappa_bar/C) at R_A 0.9 per mode
(docs/studies.md, "Trembling").

Run: ``python benchmarks/trembling_map.py [--modes 2 3 4] [--points 64] [--dt 0.01]
[--t-end 40]``. The paper's family (Q 3, C 1, phase 0) from the ellipse at pi/4, by the
boundary-integral engine with fixed steps, classified with its deformation over the last
70 % (:func:`mcvesicle.paper.studies.trembling_map`). Each cell: the regime's letter (K
tank-treading, S swinging, R trembling, T tumbling, U unsettled, F failed), half the
angle's peak-to-peak in degrees, the relative peak-to-peak of D and the mean relative
amplitude of the shape's mode M (:func:`mcvesicle.paper.studies.mode_amplitude`; for
M = 2, D's own mode), both in per cent.
"""

from __future__ import annotations

import argparse

import numpy as np

from mcvesicle.paper.studies import TREMBLING_RATIOS, TREMBLING_SCAN, trembling_map

LETTER = {"tank-treading": "K", "swinging": "S", "trembling": "R", "tumbling": "T",
          "unsettled": "U", "failed": "F"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", type=int, nargs="+", default=[2, 3, 4])
    parser.add_argument("--points", type=int, default=64)
    parser.add_argument("--dt", type=float, default=0.01)
    parser.add_argument("--t-end", type=float, default=40.0)
    args = parser.parse_args()
    motions = trembling_map(tuple(args.modes), points=args.points, dt=args.dt,
                            t_end=args.t_end)
    amplitudes = [k for k in TREMBLING_SCAN if any(key[2] == k for key in motions)]
    print("| M | lambda | " + " | ".join(f"kappa_bar/C {k:g}" for k in amplitudes) + " |")
    print("| --- | --- |" + " --- |" * len(amplitudes))
    for m in args.modes:
        for lam in TREMBLING_RATIOS:
            cells = []
            for k in amplitudes:
                motion = motions[(m, lam, k)]
                tumbling = motion.regime == "tumbling"
                cells.append(f"{LETTER[motion.regime]}" + (
                    "" if tumbling else f" {np.degrees(motion.swing):.2g} deg, "
                                        f"{100 * motion.shape:.2g} %, "
                                        f"{100 * motion.mode_shape:.2g} %")
                    + ("" if motion.status == "complete" else f" ({motion.status})"))
            print(f"| {m} | {lam:g} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
