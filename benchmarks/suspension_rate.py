"""Seconds per strain unit of a suspension through a long run, half a unit at a time.

Run: ``python benchmarks/suspension_rate.py [--k 64] [--t-end 2.5] [--couette]`` (a minute
at K 64). The lattice of ``mcvesicle bench`` (K vesicles, R_A 0.9, Ca 10, N 32, on a square
lattice of pitch 3 in shear; with ``--couette`` its 30 % Couette cell instead) with the
defaults, on one core: the wall time between the run's progress reports (every 10 steps)
within each half unit of strain, and the steps taken there. The first half unit holds the
start-up's smaller steps and the relaxation of the initial ellipses; the later ones show
the rate of a long run.
"""

from __future__ import annotations

import argparse
import time

from threadpoolctl import threadpool_limits

from mcvesicle.bench import couette_suspension, lattice_suspension
from mcvesicle.simulate import run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--k", type=int, default=64)
    parser.add_argument("--t-end", type=float, default=2.5)
    parser.add_argument("--couette", action="store_true")
    args = parser.parse_args()
    config = (couette_suspension(args.t_end) if args.couette
              else lattice_suspension(args.k, args.t_end))
    with threadpool_limits(1):
        run(lattice_suspension(2, 0.01))  # compile
        reports: list[tuple[float, float]] = []
        run(config, progress=lambda f: reports.append((f * args.t_end, time.perf_counter())))
    reports = reports[:-1]  # the last report comes after the loop
    print("window | s per strain unit | steps")
    start = 0.0
    while start < args.t_end:
        window = [r for r in reports if start <= r[0] <= start + 0.5]
        if len(window) > 1:
            (t0, wall0), (t1, wall1) = window[0], window[-1]
            print(f"{start:.1f} to {start + 0.5:.1f} | {(wall1 - wall0) / (t1 - t0):.2f} | "
                  f"{10 * (len(window) - 1)}")
        start += 0.5


if __name__ == "__main__":
    main()
