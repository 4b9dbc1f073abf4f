"""The two engines' probes compared: a uniform vesicle tank-treading in shear, its pressure
and disturbance velocity at fixed points by the boundary integrals and by the level-set
grid (docs/studies.md, "The pressure probe").

Run: ``python benchmarks/probe_engines.py [--t-end 8] [--dt 0.02]`` (about 15 minutes on
one core: the level set at 128^2 and 256^2 in its default 8 x 8 box, and at 256^2 in a
16 x 16 box, which has the spacing of 128^2 in the default box and a quarter of its
confinement). Means over the last strain unit of :func:`mcvesicle.paper.studies.
engine_probes`: the pressure differences p(0, r) - p(r, 0), which the pressure's constant
drops out of, and the disturbance velocity at (0, 2) and (2, 0); each level-set row with
its difference from the boundary integrals relative to their value.
"""

from __future__ import annotations

import argparse

from mcvesicle.paper.studies import ENGINE_PROBES, engine_probes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=8.0)
    parser.add_argument("--dt", type=float, default=0.02)
    args = parser.parse_args()
    study = engine_probes(t_end=args.t_end, dt=args.dt)
    ref_p = study.pressure_difference["boundary integrals"]
    ref_u = study.disturbance["boundary integrals"]
    print("| run | status | p(0,2) - p(2,0) | p(0,3) - p(3,0) | u - y at (0,2) | "
          "v at (2,0) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for label, dp in study.pressure_difference.items():
        u = study.disturbance[label]
        cells = [dp[0], dp[1], u[0, 0], u[1, 1]]
        refs = [ref_p[0], ref_p[1], ref_u[0, 0], ref_u[1, 1]]
        text = [f"{c:.4g}" if label == "boundary integrals" else
                f"{c:.4g} ({100 * (c / r - 1):+.1f} %)" for c, r in zip(cells, refs, strict=True)]
        print(f"| {label} | {study.status[label]} | " + " | ".join(text) + " |")
    print(f"\n(probes {', '.join(str(p) for p in ENGINE_PROBES)}; "
          f"mean over t in [{args.t_end - 1:g}, {args.t_end:g}])")


if __name__ == "__main__":
    main()
