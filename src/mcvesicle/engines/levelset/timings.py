"""Timings of the level-set engine's parts for ``mcvesicle bench`` (rows: case, time,
notes), measured here because they need the engine's internals."""

from __future__ import annotations

import time

import numpy as np

from ...config import LevelSet
from ...geometry import Curve, interpolate_periodic, resample_equal_arclength
from .fluid import Grid
from .surface_force import SurfaceForce


def surface_force_timings() -> list[tuple[str, str, str]]:
    """One construction of the level-set engine's surface force for an ellipse of semi-axes
    1.4 and 0.7 in the 8 x 8 box, at the engine's point count, best of five (SBDF2 makes one
    more per step)."""

    rows = []
    theta = 2 * np.pi * np.arange(512) / 512
    x, y = 4.0 + 1.4 * np.cos(theta), 0.7 * np.sin(theta)
    for cells in (128, 256):
        n = LevelSet(cells=cells).membrane_points
        alpha = resample_equal_arclength(Curve.from_points(x, y), n)
        px, py = interpolate_periodic(x, alpha), interpolate_periodic(y, alpha)
        grid = Grid(cells, cells, 8.0)
        times = []
        for _ in range(6):  # the first warms up
            start = time.perf_counter()
            SurfaceForce.on(grid, px, py)
            times.append(time.perf_counter() - start)
        rows.append((f"levelset, surface-force construction, {cells}^2 (N {n})",
                     f"{min(times[1:]) * 1e3:.0f} ms", "best of 5"))
    return rows
