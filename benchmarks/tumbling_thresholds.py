"""Does every even M tumble at a large enough kappa_bar/C? The tumbling threshold per mode,
reduced area and viscosity ratio (docs/studies.md, "Not covered yet").

Run: ``python benchmarks/tumbling_thresholds.py [--modes 2 3 4 5 6 8] [--reduced-areas 0.99
0.9 0.8] [--ratios 1 3] [--points 64] [--dt 0.01] [--t-end 40] [--no-theory]
[--confirm]`` (hundreds of runs to t_end; fewer modes or ``--no-theory`` take less).
The paper's family (Q 3, C 1, phase 0) at each reduced area, from the ellipse at pi/4:
the amplitudes of ``mcvesicle.paper.studies.THRESHOLD_SCAN`` below the positivity limit of B
(kappa_bar/C < 1/eps), each run to t_end by the boundary-integral engine (fixed steps)
and by the theory's modal model with full advection, and classified over the last 70 %.
Each cell: the bracket of the threshold, boundary integrals / theory; "none up to K": no
amplitude tumbled, K the largest the positivity limit allows. With ``--confirm`` the two
runs that decide each boundary-integral bracket are run again with twice the points and
half the step (:func:`mcvesicle.paper.studies.confirm_brackets`); a cell whose verdicts
change there is marked "(not converged: ...)".
"""

from __future__ import annotations

import argparse

from mcvesicle.paper.studies import confirm_brackets, tumbling_thresholds
from mcvesicle.parameters import eps_from_reduced_area


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", type=int, nargs="+", default=[2, 3, 4, 5, 6, 8])
    parser.add_argument("--reduced-areas", type=float, nargs="+", default=[0.99, 0.9, 0.8])
    parser.add_argument("--ratios", type=float, nargs="+", default=[1.0, 3.0])
    parser.add_argument("--points", type=int, default=64)
    parser.add_argument("--dt", type=float, default=0.01)
    parser.add_argument("--t-end", type=float, default=40.0)
    parser.add_argument("--no-theory", action="store_true")
    parser.add_argument("--confirm", action="store_true")
    args = parser.parse_args()
    modes, areas, ratios = tuple(args.modes), tuple(args.reduced_areas), tuple(args.ratios)
    bim = tumbling_thresholds(modes, areas, ratios, "bim", args.points, args.dt, args.t_end)
    theory = (None if args.no_theory else
              tumbling_thresholds(modes, areas, ratios, "theory", t_end=args.t_end))
    confirmed = (confirm_brackets(bim, 2 * args.points, args.dt / 2, args.t_end)
                 if args.confirm else None)
    columns = [(ra, lam) for ra in areas for lam in ratios]
    print("| M | " + " | ".join(f"R_A {ra:g}, lambda {lam:g} (1/eps = "
                                 f"{1 / eps_from_reduced_area(ra):.3g})" for ra, lam in columns)
          + " |")
    print("| --- |" + " --- |" * len(columns))
    for m in modes:
        cells = []
        for ra, lam in columns:
            b = bim[(m, ra, lam)]
            cell = b.text() + (f" (failed at {', '.join(f'{k:g}' for k in b.failed)})"
                               if b.failed else "")
            if confirmed is not None:
                below, above = confirmed[(m, ra, lam)]
                calm = below is None or below != "tumbling"
                if not (calm and (above is None or above == "tumbling")):
                    cell += f" (not converged: {below} below, {above} above)"
            if theory is not None:
                cell += " / " + theory[(m, ra, lam)].text()
            cells.append(cell)
        print(f"| {m} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
