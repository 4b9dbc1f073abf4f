"""Speed measurements (``mcvesicle bench``): wall times on this machine, never asserted.

BLAS is limited to one thread, so the numbers are per core.
"""

from __future__ import annotations

import itertools
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from scipy.linalg import lu_factor
from threadpoolctl import threadpool_limits


def _best_of(fn: Callable[[], object], repeat: int = 3) -> float:
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return float(best)


def _lu_seconds() -> float:
    """One dense LU factorisation of a 3N x 3N matrix at N = 64 (the mean of 100), on one
    BLAS thread as the engine runs: the yardstick of a boundary-integral step."""
    a = np.random.default_rng(0).random((192, 192))
    with threadpool_limits(1):
        return _best_of(lambda: [lu_factor(a, check_finite=False) for _ in range(100)],
                        repeat=1) / 100


Row = tuple[str, str, str]


def theory_rows() -> list[Row]:
    """One Fig. 3a-length theory run (tau in [0, 4 pi]) in several settings."""
    from .config import parse_config
    from .engines.theory import AngleEquation, run_theory

    base = {"eps": 0.01, "Q": 3.0, "C": 1.0, "lambda": 1.0, "M": 2, "kappa_bar_over_C": 1.2}
    rows = []
    for label, numerics in (
        ("theory, Fig. 3a run (tau to 4 pi), mean advection", {}),
        ("theory, Fig. 3a run, 8 modes, full advection (64 points)",
         {"modes": 8, "advection": "full"}),
    ):
        numerics = {"t_end": 4 * np.pi, "dt": 0.01, **numerics}
        cfg = parse_config({"paper": base, "numerics": numerics})
        t = _best_of(partial(run_theory, cfg, chunks=1))
        rows.append((label, f"{t:.3f} s", ""))
    eq = AngleEquation.from_physics(1 - 1.5 * 0.03**2, 1.0, 1.2)
    tau = np.linspace(0, 4 * np.pi, 1257)
    rows.append(("angle equation alone, same run", f"{_best_of(lambda: eq.solve(tau, 0.8)):.3f} s",
                 ""))
    return rows


def _shear_065(points: int, t_end: float):
    from .config import parse_config

    return parse_config({
        "engine": "bim",
        "physics": {"reduced_area": 0.65, "viscosity_ratio": 1.0, "capillary": 10.0},
        "numerics": {"points": points, "t_end": t_end},  # every other setting default
        "output": {"save_every": 100},
    })


def bim_rows() -> list[Row]:
    """The issue's shear run, time per step against N, and the ensemble mode."""
    from .engines.bim import run_bim, run_bim_ensemble

    rows = []
    # To t = 10 at N = 64 (imports and compilation excluded by a warm-up run). The stepping
    # cost excludes the start-up too: it is timed from the first progress report (step 10).
    cfg = _shear_065(64, 10.0)
    run_bim(_shear_065(64, 0.05))
    # The yardstick: one dense LU factorisation of the 3N x 3N system at N = 64,
    # timed in turn with the runs (this machine's speed drifts by tens of per cent).
    best_wall, best_stepping, t_lu = np.inf, np.inf, np.inf
    for _ in range(3):
        marks: list[tuple[float, float]] = []

        def mark(fraction: float, marks: list[tuple[float, float]] = marks) -> None:
            marks.append((fraction, time.perf_counter()))

        start = time.perf_counter()
        ds = run_bim(cfg, progress=mark)
        best_wall = min(best_wall, time.perf_counter() - start)
        (f0, t0), (f1, t1) = marks[0], marks[-1]
        best_stepping = min(best_stepping, (t1 - t0) / (f1 - f0))
        t_lu = min(t_lu, _lu_seconds())
    area = ds["area"].values
    length = ds["length"].values
    steps = int(ds["steps"].values[-1])
    rows.append(("bim, R_A 0.65, lambda 1, Ca 10, N 64, defaults, t = 10",
                 f"{best_wall:.2f} s",
                 f"stepping {best_stepping:.3f} s; area err "
                 f"{np.max(np.abs(area / area[0] - 1)):.1e}, "
                 f"length err {np.max(np.abs(length / length[0] - 1)):.1e}"))
    rows.append(("dense LU factorisation of one 3N x 3N system, N = 64",
                 f"{t_lu * 1e3:.3f} ms",
                 f"stepping cost = {best_stepping / (steps * t_lu):.2f} LU per step "
                 f"({steps} steps)"))
    for n in (32, 64, 128, 256):
        # The steps after the start-up [0, dt], counted: error-controlled steps may halve.
        strain = 2.0 if n < 256 else 0.5
        short, long = _shear_065(n, 0.01), _shear_065(n, 0.01 + strain)
        steps = int(run_bim(long)["steps"].values[-1] - run_bim(short)["steps"].values[-1])
        t_short = _best_of(partial(run_bim, short), repeat=2)
        t_long = _best_of(partial(run_bim, long), repeat=2)
        rows.append((f"bim, time per step, N = {n}", f"{(t_long - t_short) / steps * 1e3:.2f} ms",
                     f"{steps} steps over t = {strain:g} after the start-up"))
    # Ensemble of K = 64 at N = 32 against 64 single runs, 100 steps each.
    k, steps = 64, 100
    configs = [_shear_065(32, steps * 0.01).replace({"physics.viscosity_ratio": 1.0 + 0.02 * i})
               for i in range(k)]
    t_single = _best_of(lambda: [run_bim(c) for c in configs[:8]], repeat=1) * (k / 8)
    t_ensemble = _best_of(lambda: run_bim_ensemble(configs), repeat=1)
    rows.append((f"bim, {k} single runs, N 32, {steps} steps (8 timed, scaled)",
                 f"{t_single:.2f} s", f"{t_single / k / steps * 1e3:.2f} ms per vesicle-step"))
    rows.append((f"bim, ensemble of {k}, N 32, {steps} steps", f"{t_ensemble:.2f} s",
                 f"{t_ensemble / k / steps * 1e3:.2f} ms per vesicle-step, "
                 f"{t_single / t_ensemble:.1f}x cheaper"))
    return rows


def lattice_suspension(k: int, t_end: float):
    """K vesicles (R_A 0.9, Ca 10, N 32) on a square lattice of pitch 3 in shear."""
    from .config import parse_config

    side = int(np.ceil(np.sqrt(k)))
    grid = [(3.0 * (i % side - 0.5 * (side - 1)), 3.0 * (i // side - 0.5 * (side - 1)))
            for i in range(k)]
    return parse_config({
        "engine": "bim", "physics": {"reduced_area": 0.9, "capillary": 10.0},
        "initial": {"kind": "ellipse"}, "numerics": {"points": 32, "t_end": t_end},
        "output": {"save_every": 1000},
        "vesicles": [{"initial": {"center": [x, y]}} for x, y in grid]})


def couette_suspension(t_end: float):
    """The 30 % Couette cell of docs/suspensions.md (R1 3, R2 10, 30 vesicles, N 32)."""
    from .config import parse_config

    return parse_config({
        "engine": "bim", "physics": {"reduced_area": 0.9, "capillary": 10.0, "flow": "none"},
        "numerics": {"points": 32, "t_end": t_end}, "output": {"save_every": 1000},
        "walls": {"geometry": "couette", "inner_radius": 3.0, "outer_radius": 10.0},
        "fill": {"area_fraction": 0.3, "seed": 1}})


def _report(reports: list[tuple[float, float]], end: float, fraction: float) -> None:
    reports.append((fraction * end, time.perf_counter()))


def suspension_rows() -> list[Row]:
    """Suspensions through ``simulate.run`` with the defaults: time per step and per strain
    unit against K, over t in [0.5, 1] (after the start-up's smaller steps), from the wall
    time at the run's progress reports (every 10 steps)."""
    from .simulate import run

    rows = []
    cases: list[tuple[str, Callable[[float], Any]]] = [
        (f"bim suspension, {k} vesicles, lattice of pitch 3 in shear, N 32",
         partial(lattice_suspension, k)) for k in (8, 32, 64)]
    cases.append(("bim suspension, Couette cell at 30 %, 30 vesicles, N 32",
                  couette_suspension))
    start, end = 0.5, 1.0
    run(lattice_suspension(2, 0.01))  # compile
    for label, build in cases:
        reports: list[tuple[float, float]] = []
        run(build(end), progress=partial(_report, reports, end))
        # the last report comes after the loop, not 10 steps after the one before
        window = [(t, wall) for t, wall in reports[:-1] if t >= start]
        (t0, wall0), (t1, wall1) = window[0], window[-1]
        steps = 10 * (len(window) - 1)
        rows.append((label, f"{(wall1 - wall0) / steps * 1e3:.0f} ms per step",
                     f"{(wall1 - wall0) / (t1 - t0):.1f} s per strain unit ({steps} steps "
                     f"over t = {t0:.2f} to {t1:.2f})"))
    return rows


def _simulate_seconds(config_path: Path, out: Path) -> tuple[float, int]:
    """Wall time of ``mcvesicle simulate`` as a whole process, and the steps it took."""
    import xarray as xr

    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "mcvesicle", "simulate", str(config_path), "-o",
                    str(out), "-q"], check=True, capture_output=True)
    seconds = time.perf_counter() - start
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        return seconds, int(ds["steps"].values[-1])


def _simulate_lu(config_path: Path) -> tuple[float, int]:
    """Wall time of ``mcvesicle simulate`` in dense LUs timed right before and after it
    (the machine's speed drifts, by tens of per cent from one minute to the next: each run
    is measured against its own yardstick), and the steps it took."""
    before = _lu_seconds()
    seconds, steps = _simulate_seconds(config_path, config_path.with_suffix(".nc"))
    return seconds / (0.5 * (before + _lu_seconds())), steps


def cli_rows(rounds: int = 5) -> list[Row]:
    """A step through the command line, every frame saved and checkpoints on: the time
    difference of two runs (about 4000 and 1000 steps) over their difference in steps, in
    dense LUs of the 3N system (each run against the LU timed around it); the median of
    ``rounds`` rounds, and their range."""
    from .config import parse_config

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for ra in (0.65, 0.9):
            paths = []
            for t_end in (10.0, 40.0):
                config = parse_config({
                    "engine": "bim",
                    "physics": {"reduced_area": ra, "viscosity_ratio": 1.0, "capillary": 10.0},
                    "numerics": {"t_end": t_end},  # every other setting default
                    "output": {"save_every": 1},
                })
                path = Path(tmp) / f"run_{ra}_{t_end:g}.toml"
                path.write_text(config.to_toml(), encoding="utf-8")
                paths.append(path)
            _simulate_seconds(paths[0], paths[0].with_suffix(".nc"))  # compiles on a new machine
            ratios = []
            for _ in range(rounds):
                (short, n_short), (long, n_long) = (_simulate_lu(p) for p in paths)
                ratios.append((long - short) / (n_long - n_short))
            t_lu = _lu_seconds()
            rows.append((f"bim through the CLI, R_A {ra}, lambda 1, Ca 10, N 64, defaults, "
                         f"every frame saved: ({n_long} - {n_short} steps)",
                         f"{np.median(ratios) * t_lu * 1e3:.3f} ms per step at the last LU "
                         f"({t_lu * 1e3:.3f} ms)",
                         f"{np.median(ratios):.2f} LU per step (median of {rounds} rounds, "
                         f"{min(ratios):.2f} to {max(ratios):.2f})"))
    return rows


def _process_seconds(*args: str, repeat: int = 3) -> float:
    """The best wall time of ``python args`` as a whole process."""
    return _best_of(lambda: subprocess.run([sys.executable, *args], check=True,
                                           capture_output=True), repeat=repeat)


def startup_rows() -> list[Row]:
    """What a short run costs: a one-step boundary-integral run through ``mcvesicle
    simulate`` as a whole process, beside the imports it cannot do without (numpy and
    scipy.linalg, xarray, which imports dask.array when dask is installed, and numba) and
    ``mcvesicle --version``, all in the same run."""
    from .config import parse_config

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "one_step.toml"
        config = parse_config({
            "engine": "bim", "physics": {"reduced_area": 0.9, "capillary": 10.0},
            "numerics": {"t_end": 0.01}})  # one step dt, after the start-up steps
        path.write_text(config.to_toml(), encoding="utf-8")
        _simulate_seconds(path, path.with_suffix(".nc"))  # compiled kernels cached
        run = min(_simulate_seconds(path, path.with_suffix(".nc"))[0] for _ in range(3))
    imports = _process_seconds("-c", "import scipy.linalg, xarray, dask.array, numba")
    version = _process_seconds("-m", "mcvesicle", "--version")
    return [("bim through the CLI, one step (t = 0.01, R_A 0.9), whole process",
             f"{run:.2f} s", f"of which the imports numpy, scipy.linalg, xarray, dask.array "
             f"and numba alone take {imports:.2f} s; `mcvesicle --version` {version:.2f} s")]


def levelset_rows() -> list[Row]:
    """Time per step of the level-set engine at 64^2, 128^2 and 256^2 (R_A 0.9 in shear,
    box 8 x 8, dt 0.02), SBDF1 and SBDF2, from progress marks after the first step (start-up
    excluded)."""
    from .config import parse_config
    from .engines.levelset import run_levelset

    rows = []
    for (cells, steps), order in itertools.product(((64, 21), (128, 11), (256, 6)), (1, 2)):
        cfg = parse_config({
            "engine": "levelset", "physics": {"reduced_area": 0.9, "capillary": 10.0},
            "initial": {"kind": "ellipse"}, "numerics": {"dt": 0.02, "t_end": 0.02 * steps},
            "levelset": {"cells": cells, "order": order}, "output": {"save_every": steps}})
        marks: list[tuple[float, float]] = []

        def mark(fraction: float, marks: list[tuple[float, float]] = marks) -> None:
            marks.append((fraction, time.perf_counter()))

        run_levelset(cfg, progress=mark)
        (f0, t0), (f1, t1) = marks[0], marks[-2]  # the last mark is the final report
        per_step = (t1 - t0) / ((f1 - f0) * steps)
        rows.append((f"levelset, time per step, {cells}^2 (N {cfg.levelset.membrane_points}), "
                     f"SBDF{order}",
                     f"{per_step:.3f} s",
                     f"a strain-20 run (1000 steps): about {1000 * per_step / 60:.0f} min"))
    return rows


def _cpu() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown cpu"


def run_benchmarks(engines: tuple[str, ...] = ("theory", "bim", "levelset")) -> str:
    """All benchmarks as a Markdown table headed by the machine description."""
    with threadpool_limits(1):
        rows = []
        if "theory" in engines:
            rows += theory_rows()
        if "bim" in engines:
            rows += bim_rows() + suspension_rows() + cli_rows() + startup_rows()
        if "levelset" in engines:
            from .engines.levelset import surface_force_timings

            rows += levelset_rows() + surface_force_timings()
    lines = [
        f"machine: {platform.machine()}, {_cpu()}, {os.cpu_count()} cores, "
        f"{platform.system()} {platform.release()}, Python {platform.python_version()}, "
        f"numpy {np.__version__}, one BLAS thread",
        "",
        "| case | time | notes |",
        "| --- | ---: | --- |",
    ]
    lines += [f"| {name} | {value} | {note} |" for name, value, note in rows]
    return "\n".join(lines)
