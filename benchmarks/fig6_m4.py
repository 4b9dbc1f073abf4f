"""Fig. 6, M = 4: is there a C for which the paper's observation holds (swinging at
kappa_bar/C = 2, tumbling at 4)? (docs/studies.md, "Fig. 6, M = 4".)

Run: ``python benchmarks/fig6_m4.py [--c 0.1 0.5 ...] [--points 64] [--dt 0.01]
[--t-end 20] [--inclination 0.785] [--amplitudes 2 4] [--levelset CELLS BOX]`` (a minute
or two on one core; the level-set engine takes minutes a run). The paper gives eps
= 0.1 (R_A 0.865), lambda 1, M 4 and kappa_bar/C, not C, which sets the stiffness variation
eps C kappa_bar/C and Ca = eps C. For each C the amplitudes of
``mcvesicle.paper.studies.FIG6_SCAN`` for which B stays positive run in one ensemble (fixed
steps, from the ellipse at the initial inclination); each row gives the regimes, the
bracket of the tumbling threshold (the largest amplitude that does not tumble, the
smallest that does) and whether the paper's pair of verdicts holds. ``--levelset 64 8``
runs the level-set engine instead, at 64^2 in an 8 x 8 box.
"""

from __future__ import annotations

import argparse

import numpy as np

from mcvesicle.paper.studies import FIG6_SCAN, bracket, fig6_m4_regimes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--c", type=float, nargs="+",
                        default=[0.1, 0.3, 1.0, 1.5, 2.0, 2.4, 4.0, 8.0])
    parser.add_argument("--points", type=int, default=64)
    parser.add_argument("--dt", type=float, default=0.01)
    parser.add_argument("--t-end", type=float, default=20.0)
    parser.add_argument("--inclination", type=float, default=float(np.pi / 4))
    parser.add_argument("--amplitudes", type=float, nargs="+", default=list(FIG6_SCAN))
    parser.add_argument("--levelset", type=float, nargs=2, default=None,
                        metavar=("CELLS", "BOX"))
    args = parser.parse_args()
    scan = tuple(args.amplitudes)
    levelset = None if args.levelset is None else (int(args.levelset[0]), args.levelset[1])
    result = fig6_m4_regimes(tuple(args.c), scan, args.points, args.dt, args.t_end,
                             args.inclination, levelset)
    print("| C | Ca | " + " | ".join(f"{k:g}" for k in scan)
          + " | threshold in | paper's pair (2 swings, 4 tumbles) |")
    print("| --- | --- |" + " --- |" * (len(scan) + 2))
    for c in args.c:
        cells = []
        for k in scan:
            if (c, k) not in result:
                cells.append("-")
                continue
            regime, _, status = result[(c, k)]
            cells.append(("T" if regime == "tumbling" else regime[0].upper())
                         + ("" if status == "complete" else " (failed)"))
        row = {k: v for (rc, k), v in result.items() if rc == c}
        pair = [row.get(k, ("-",))[0] for k in (2.0, 4.0)]
        verdict = ("B not positive at 4" if pair[1] == "-" else
                   "holds" if pair[0] != "tumbling" and pair[1] == "tumbling" else "no")
        print(f"| {c:g} | {0.1 * c:g} | " + " | ".join(cells)
              + f" | {bracket(row).text()} | {verdict} |")
    print("\n(S swinging, T tumbling, U unsettled, - not run: B would not stay positive)")


if __name__ == "__main__":
    main()
