"""The boundary-integral engine with its defaults, over the reduced areas users run.

Run: ``python benchmarks/bim_defaults.py [--section grid|convergence|threshold]
[--processes 2] [--store DIR]`` (on two cores: the grid about three hours, its wrinkling
runs at Ca 1e4 reaching N 512; convergence 15 minutes; threshold hours, for its wrinkling
run at lambda 4.25). Every run sets
only the physics (and in the grid the initial kind) and t_end; everything else is the
default (N 64, dt 0.01 as the largest step, ALE points, error-controlled steps).

- grid: R_A x lambda x Ca x initial kind to t = 50; per run its status, the relative area
  and length errors at t = 50, the final inclination angle, the smallest step, the final
  N (and when it doubled), wall time.
- convergence: the tank-treading runs again with dt/2 (tolerance/4) and with 2N: the
  change of the angle at t = 50.
- threshold: lambda across the tumbling threshold at R_A 0.66 and 0.9 (Ca 10, t = 160).

Results are cached as JSON in ``--store`` (default: the working directory), so a killed
run continues. docs/bim.md quotes these tables.
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

REDUCED_AREAS = (0.5, 0.65, 0.8, 0.95, 0.99)
VISCOSITY_RATIOS = (1.0, 5.0)
CAPILLARIES = (1.0, 100.0, 1e4)
KINDS = ("modes", "ellipse")
T_END = 50.0


# Refinements of the grid's tank-treading runs (default initial kind): the step (dt and
# tolerance scaled as a second-order error, dt/2 and tolerance/4) and the points (2N).
REFINED = {"default": {}, "dt/2": {"dt": 0.005, "tolerance": 2.5e-8}, "2N": {"points": 128}}
CONVERGENCE = [(ra, 1.0, ca) for ra in REDUCED_AREAS for ca in (1.0, 1e4)] + [
    (0.95, 5.0, 100.0), (0.99, 5.0, 100.0), (0.66, 1.0, 1e4)]  # the last: the classic case
# The tumbling threshold in lambda, to t = 160 (near the threshold the first flip comes
# late), defaults otherwise: (R_A, Ca): lambdas. At R_A 0.66, Ca 1e4 also the steady angle
# against lambda, which the boundary-integral literature reports.
THRESHOLD = {(0.66, 10.0): (3.75, 4.0, 4.25, 4.5), (0.9, 10.0): (5.0, 5.25, 5.5, 5.75),
             (0.66, 1e4): (2.0, 3.0, 4.0, 4.25)}


def one(case: tuple[float, float, float, str], numerics: dict[str, float] | None = None,
        t_end: float = T_END) -> dict[str, object]:
    from threadpoolctl import threadpool_limits

    from mcvesicle.config import parse_config
    from mcvesicle.engines.bim.run import run_bim
    from mcvesicle.errors import ConfigError

    ra, lam, ca, kind = case
    table = {"engine": "bim",
             "physics": {"reduced_area": ra, "viscosity_ratio": lam, "capillary": ca},
             "numerics": {"t_end": t_end, **(numerics or {})},
             "output": {"save_every": 100}}
    if kind != "default":
        table["initial"] = {"kind": kind}
    try:
        config = parse_config(table)
    except ConfigError as err:
        return {"case": case, "status": f"refused: {err}"}
    start = time.perf_counter()
    with threadpool_limits(1):
        ds = run_bim(config)
    area, length = ds["area"].values, ds["length"].values
    return {"case": case, "status": ds.attrs["status"],
            "area": float(abs(area[-1] / area[0] - 1)),
            "length": float(abs(length[-1] / length[0] - 1)),
            "angle": float(ds["inclination_angle"].values[-1]),
            "t": float(ds["time"].values[-1]),
            "smallest_step": float(np.min(ds["time_step"].values[1:])),
            "steps": int(ds["steps"].values[-1]), "rejected": int(ds["rejected_steps"].values[-1]),
            "points": int(ds["points"].values[-1]),
            "unresolved_from": ds.attrs.get("unresolved_from"),
            "refined_at": ds["time"].values[1:][np.diff(ds["points"].values) > 0].tolist(),
            "times": ds["time"].values.tolist(), "angles": ds["inclination_angle"].values.tolist(),
            "seconds": time.perf_counter() - start}


def refined(job: tuple[tuple[float, float, float], str]) -> dict[str, object]:
    (ra, lam, ca), name = job
    return one((ra, lam, ca, "default"), REFINED[name])


def threshold(job: tuple[float, float, float]) -> dict[str, object]:
    ra, lam, ca = job
    return one((ra, lam, ca, "default"), t_end=160.0)


def _points(result: dict) -> str:
    """The final N, and the strain units at which it doubled."""
    at = ", ".join(f"{t:.4g}" for t in result.get("refined_at", []))
    return f"{result.get('points', '?')}" + (f" ({at})" if at else "")


def _header(title: str, columns: list[str]) -> None:
    print(f"## {title}")
    print("| " + " | ".join(columns) + " |")
    print("|" + " --- |" * len(columns))


def _cached(store: Path, jobs: list, run, processes: int) -> dict[str, dict]:
    done = json.loads(store.read_text()) if store.is_file() else {}
    todo = [j for j in jobs if str(j) not in done]
    with ProcessPoolExecutor(processes) as pool:
        for job, result in zip(todo, pool.map(run, todo), strict=True):
            done[str(job)] = result
            store.write_text(json.dumps(done))
    return done


def grid_table(store: Path, processes: int) -> None:
    cases = list(itertools.product(REDUCED_AREAS, VISCOSITY_RATIOS, CAPILLARIES, KINDS))
    done = _cached(store, cases, one, processes)
    _header(f"Defaults only, t = {T_END:g}: R_A, lambda, Ca, initial kind",
            ["R_A", "lambda", "Ca", "kind", "status", "area error", "length error", "angle",
             "smallest step", "N (refined at t)", "wall s"])
    worst = 0.0
    for c in cases:
        r = done[str(c)]
        if "area" not in r:
            print(f"| {c[0]} | {c[1]:g} | {c[2]:g} | {c[3]} | {r['status']} | | | | | | |")
            continue
        worst = max(worst, r["area"], r["length"])
        print(f"| {c[0]} | {c[1]:g} | {c[2]:g} | {c[3]} | {r['status']} | {r['area']:.1e} | "
              f"{r['length']:.1e} | {r['angle']:.5f} | {r['smallest_step']:.1e} | "
              f"{_points(r)} | {r['seconds']:.1f} |")
    print(f"largest relative area or length error at t = {T_END:g}: {worst:.1e}")



def convergence_table(store: Path, processes: int) -> None:
    jobs = [(case, name) for case in CONVERGENCE for name in REFINED]
    done = _cached(store, jobs, refined, processes)
    _header(f"Steady angle at t = {T_END:g}: the defaults against dt/2 (tolerance/4) and 2N",
            ["R_A", "lambda", "Ca", "angle (defaults)", "dt/2 - defaults", "2N - defaults",
             "area error (defaults, 2N)"])
    worst = 0.0
    for case in CONVERGENCE:
        r = {name: done[str((case, name))] for name in REFINED}
        if any("angle" not in v for v in r.values()):
            print(f"| {case[0]} | {case[1]:g} | {case[2]:g} | "
                  + " | ".join(v["status"] for v in r.values()) + " | | |")
            continue
        d_t = r["dt/2"]["angle"] - r["default"]["angle"]
        d_n = r["2N"]["angle"] - r["default"]["angle"]
        worst = max(worst, abs(d_t), abs(d_n))
        print(f"| {case[0]} | {case[1]:g} | {case[2]:g} | {r['default']['angle']:.6f} | "
              f"{d_t:+.1e} | {d_n:+.1e} | {r['default']['area']:.1e}, {r['2N']['area']:.1e} |")
    print(f"largest change of the angle under refinement: {worst:.1e}")


def threshold_table(store: Path, processes: int) -> None:
    from mcvesicle.engines.theory.steady import critical_viscosity_ratio
    from mcvesicle.regimes import flip_or_settle

    jobs = [(ra, lam, ca) for (ra, ca), lams in THRESHOLD.items() for lam in lams]
    done = _cached(store, jobs, threshold, processes)
    print("## Tumbling threshold in lambda, defaults, t = 160")
    for ra in sorted({ra for ra, _ in THRESHOLD}):
        print(f"R_A {ra}: the paper's critical lambda {critical_viscosity_ratio(ra):.3f}")
    for job in jobs:
        r = done[str(job)]
        if "angle" not in r:
            print(f"R_A {job[0]}, lambda {job[1]}, Ca {job[2]:g}: {r['status']}")
            continue
        motion, value = flip_or_settle(np.array(r["times"]), np.array(r["angles"]))
        said = {"tumbling": f"tumbles (first at t = {value:.0f})",
                "tank-treading": f"tank-treads at {r['angle']:.4f}",
                "unsettled": f"undecided (the angle moved by {value:+.4f} over the last 5)"}
        angles, times = np.array(r["angles"]), np.array(r["times"])
        below = (f", angle below zero from t = {times[np.argmax(angles < 0)]:.0f} (minimum "
                 f"{angles.min():.2f})" if np.any(angles < 0) else "")
        print(f"R_A {job[0]}, lambda {job[1]}, Ca {job[2]:g}: {said[motion]}{below}, area "
              f"error {r['area']:.1e}, N {_points(r)}, {r['status']}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--store", type=Path, default=Path("."),
                        help="folder of the JSON caches (a killed run continues)")
    parser.add_argument("--section", choices=("grid", "convergence", "threshold", "all"),
                        default="all")
    args = parser.parse_args()
    if args.section in ("grid", "all"):
        grid_table(args.store / "bim_defaults.json", args.processes)
    if args.section in ("convergence", "all"):
        convergence_table(args.store / "bim_convergence.json", args.processes)
    if args.section in ("threshold", "all"):
        threshold_table(args.store / "bim_threshold.json", args.processes)


if __name__ == "__main__":
    main()
