"""The pressure probe the paper proposes: what a fixed point near a heterogeneous membrane
records, how the material's signal decays with distance, and what its spectrum says of M
(docs/studies.md, "The pressure probe").

Run: ``python benchmarks/pressure_probe.py [--points 64] [--t-end 50.27] [--figure FILE]``
(under a minute on one core). The cases of :mod:`mcvesicle.paper.studies` (eps 0.01, M 2
swinging and tumbling, M 4, and the uniform membrane; probes across the flow at 1.5 to 8
radii), in one ensemble. The first table gives, per case and probe, the rms of the
pressure about its mean after the first strain unit and the material's signal (the rms of
the difference from the uniform membrane's pressure), and the signal's decay exponent
between the two outermost probes; the second the signal's amplitude at r = 2 at the
harmonics h / (4 pi) of the passage frequency (a mode-M pattern tank-treading at the
material's angular velocity of about -1/2 repeats M times per turn of 4 pi), after 4 pi.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mcvesicle.paper.studies import (
    HARMONICS,
    PROBE_CASES,
    PROBE_DISTANCES,
    plot_pressure_probe,
    pressure_probe,
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=64)
    parser.add_argument("--t-end", type=float, default=16 * np.pi)
    parser.add_argument("--figure", type=Path, default=None)
    args = parser.parse_args()
    study = pressure_probe(args.points, args.t_end)
    late = study.tau >= 1.0
    print("| case | status | " + " | ".join(f"r = {d:g}" for d in PROBE_DISTANCES)
          + " | decay exponent |")
    print("| --- | --- |" + " --- |" * (len(PROBE_DISTANCES) + 1))
    for label, _, _ in PROBE_CASES:
        spread = np.std(study.pressure[label][late], axis=0)
        if label == "uniform":
            cells, exponent = [f"{s:.2g}" for s in spread], "-"
        else:
            cells = [f"{s:.3g} / {g:.3g}" for s, g in
                     zip(spread, study.signal(label), strict=True)]
            exponent = f"{study.decay_exponent(label):.2f}"
        print(f"| {label} | {study.status[label]} | " + " | ".join(cells) + f" | {exponent} |")
    print("\n(each cell: the pressure's rms about its mean / the material's signal; uniform: "
          "the rms)\n")
    print("| case | " + " | ".join(f"h = {h}" for h in HARMONICS) + " |")
    print("| --- |" + " --- |" * len(HARMONICS))
    for label, _, _ in PROBE_CASES[:-1]:
        print(f"| {label} | " + " | ".join(f"{a:.2g}" for a in study.harmonics(label)) + " |")
    if args.figure:
        plot_pressure_probe(study, args.figure)


if __name__ == "__main__":
    main()
