"""Speed measurements (``mcvesicle bench``): wall times on this machine, never asserted."""

from __future__ import annotations

import platform
import time
from collections.abc import Callable

import numpy as np


def _best_of(fn: Callable[[], object], repeat: int = 5) -> float:
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return float(best)


def theory_rows() -> list[tuple[str, float, str]]:
    """One Fig. 3a-length theory run (tau in [0, 4 pi]) in several settings."""
    from .config import parse_config
    from .engines.theory import AngleEquation, run_theory

    base = {"eps": 0.01, "Q": 3.0, "C": 1.0, "lambda": 1.0, "M": 2, "kappa_bar_over_C": 1.2}
    rows = []
    for label, numerics in (
        ("theory, Fig. 3a run, mean advection", {}),
        ("theory, Fig. 3a run, 8 modes, full advection (64 points)",
         {"modes": 8, "advection": "full"}),
    ):
        numerics = {"t_end": 4 * np.pi, "dt": 0.01, **numerics}
        cfg = parse_config({"paper": base, "numerics": numerics})
        rows.append((label, _best_of(lambda cfg=cfg: run_theory(cfg, chunks=1)), "s per run"))
    eq = AngleEquation.from_physics(1 - 1.5 * 0.03**2, 1.0, 1.2)
    tau = np.linspace(0, 4 * np.pi, 1257)
    rows.append(("angle equation alone, same run", _best_of(lambda: eq.solve(tau, np.pi / 4)),
                 "s per run"))
    return rows


def run_benchmarks() -> str:
    """All benchmarks as a Markdown table headed by the machine description."""
    rows = theory_rows()
    lines = [
        f"machine: {platform.machine()}, {platform.processor() or 'unknown cpu'}, "
        f"Python {platform.python_version()}, numpy {np.__version__}",
        "",
        "| case | time | unit |",
        "| --- | ---: | --- |",
    ]
    lines += [f"| {name} | {value:.4g} | {unit} |" for name, value, unit in rows]
    return "\n".join(lines)
