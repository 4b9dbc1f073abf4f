"""The on-disk store of a sweep: one trajectory file per run and a summary table.

Layout of a sweep directory ``DIR``:

* ``DIR/runs/<id>.nc``: the trajectory of one run (:mod:`mcvesicle.io` format), where ``id``
  is the first 16 hex digits of the SHA-256 of the run's canonical ``config.to_toml()``.
  The global attribute ``wall_time`` holds the seconds the run took (a run advanced in a
  batch of K holds 1/K of the batch's time, and ``batch = K``). A run that raised holds no
  frames and the status ``failed: <reason>``.
* ``DIR/summary.nc``: one row per grid point (dimension ``run``), built from the run files
  only, so it does not depend on how often the sweep was interrupted (``wall_time`` aside).

Every file is written atomically (a temporary file renamed over the target).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ..config import Config
from ..io import (
    TrajectoryError,
    make_trajectory,
    read_trajectory,
    vesicles_of,
    write_netcdf_atomically,
    write_trajectory,
)
from ..regimes import classify
from .spec import SweepSpec

__all__ = [
    "DISCARD",
    "SUMMARY_VARIABLES",
    "as_grid",
    "build_summary",
    "failed_trajectory",
    "read_summary",
    "remove_checkpoints",
    "remove_temporaries",
    "run_id",
    "run_path",
    "summary_path",
    "write_run",
    "write_summary",
]

DISCARD = 0.2
"""Fraction of each run dropped as transient before classifying its regime, unless the
sweep file's ``[sweep] discard`` says otherwise."""

SUMMARY_VARIABLES: tuple[str, ...] = (
    "status",
    "regime",
    "min_inclination_angle",
    "mean_inclination_angle",
    "period",
    "area_error",
    "viscosity",
    "wall_time",
    "file",
)
"""Variables of the summary besides the axes (one per axis, named by its dotted key)."""

_ATTRS: dict[str, dict[str, str]] = {
    "status": {"long_name": "run status: complete or failed: <reason>"},
    "regime": {"long_name": "regime of motion (mcvesicle.regimes.classify)"},
    "min_inclination_angle": {"long_name": "minimum inclination angle", "units": "rad"},
    "mean_inclination_angle": {"long_name": "mean inclination angle", "units": "rad"},
    "period": {"long_name": "period of the motion", "units": "strain"},
    "area_error": {"long_name": "maximum relative drift of the enclosed area (of any "
                   "vesicle)", "units": "1"},
    "viscosity": {"long_name": "time mean after the discarded transient of "
                  "relative_viscosity (a Couette cell), total_intrinsic_viscosity (a "
                  "suspension in shear) or intrinsic_viscosity (one vesicle in shear)",
                  "units": "1"},
    "wall_time": {"long_name": "wall-clock time of the run", "units": "s"},
    "file": {"long_name": "run file, relative to the sweep directory"},
}
_NO_FILE = "failed: no readable run file"


def run_id(config: Config) -> str:
    """First 16 hex digits of the SHA-256 of the canonical TOML of ``config``."""
    return hashlib.sha256(config.to_toml().encode("utf-8")).hexdigest()[:16]


def run_path(out_dir: str | os.PathLike[str], rid: str) -> Path:
    """The trajectory file of run ``rid`` in the sweep directory ``out_dir``."""
    return Path(out_dir) / "runs" / f"{rid}.nc"


def summary_path(out_dir: str | os.PathLike[str]) -> Path:
    return Path(out_dir) / "summary.nc"


def failed_trajectory(config: Config, reason: str) -> xr.Dataset:
    """A trajectory with no frames and status ``failed: <reason>`` (a run that raised)."""
    npt, empty = config.numerics.points, np.empty((0,))
    point = np.empty((0, npt))
    return make_trajectory(
        empty, x=point, y=point, bending=point, spontaneous_curvature=point, tension=point,
        area=empty, length=empty, reduced_area=empty, inclination_angle=empty,
        deformation=empty, material_phase=empty, modes=np.arange(0), a=np.empty((0, 0)),
        b=np.empty((0, 0)), config_toml=config.to_toml(), engine=config.engine,
        status=reason if reason.startswith("failed:") else f"failed: {reason}",
    )


def write_run(ds: xr.Dataset, path: Path, wall_time: float, batch: int = 1) -> Path:
    """Write a run's trajectory atomically, with its ``wall_time`` (s) and ``batch`` size."""
    ds = ds.copy()
    ds.attrs["wall_time"] = float(wall_time)
    ds.attrs["batch"] = int(batch)
    return write_trajectory(ds, path)


def _unlink_all(paths: Iterable[Path]) -> list[Path]:
    removed = []
    for path in paths:
        with contextlib.suppress(OSError):
            path.unlink()
            removed.append(path)
    return removed


def remove_temporaries(out_dir: str | os.PathLike[str], ids: Iterable[str]) -> list[Path]:
    """Delete the temporary files a killed writer left for the runs ``ids``.

    These are the half-written run files and checkpoints (``*.tmp``); complete files and
    checkpoints are kept.
    """
    runs = Path(out_dir) / "runs"
    found = [p for rid in ids for pattern in (f".{rid}.nc.*.tmp", f"{rid}.ckpt.tmp")
             for p in runs.glob(pattern)]
    return _unlink_all([*found, *runs.glob("batch-*.ckpt.tmp")])


def remove_checkpoints(out_dir: str | os.PathLike[str], ids: Iterable[str]) -> list[Path]:
    """Delete the checkpoints of the runs ``ids`` and every batch checkpoint.

    For a sweep whose runs are all complete: what a lost task left behind.
    """
    runs = Path(out_dir) / "runs"
    found = [runs / f"{rid}.ckpt" for rid in ids if (runs / f"{rid}.ckpt").exists()]
    return _unlink_all([*found, *runs.glob("batch-*.ckpt")])


def _viscosity(ds: xr.Dataset, discard: float = DISCARD) -> float:
    """The summary's ``viscosity`` of a run (NaN where the run has none)."""
    name = next((v for v in ("relative_viscosity", "total_intrinsic_viscosity",
                             "intrinsic_viscosity")
                 if v in ds and ds[v].dims == ("time",)), None)
    t = ds["time"].values
    if name is None or t.size < 2:
        return np.nan
    series = ds[name].values[t >= t[0] + discard * (t[-1] - t[0])]
    series = series[np.isfinite(series)]
    return float(series.mean()) if series.size else np.nan


def _row(path: Path, discard: float = DISCARD) -> dict[str, Any]:
    """Summary values of one run file (NaN and "" where a value is not defined). The regime
    and angles are those of a run with one vesicle (between walls: its inclination to the
    azimuthal direction)."""
    row: dict[str, Any] = {
        "status": _NO_FILE, "regime": "", "min_inclination_angle": np.nan,
        "mean_inclination_angle": np.nan, "period": np.nan, "area_error": np.nan,
        "viscosity": np.nan, "wall_time": np.nan,
    }
    try:
        ds = read_trajectory(path)
    except TrajectoryError:
        return row
    row["status"] = str(ds.attrs["status"])
    row["wall_time"] = float(ds.attrs.get("wall_time", np.nan))
    area = ds["area"].values
    if area.size:
        row["area_error"] = float(np.max(np.abs(area / area[..., :1] - 1.0)))
    if row["status"] != "complete":
        return row
    row["viscosity"] = _viscosity(ds, discard)
    members = vesicles_of(ds)
    if len(members) != 1:
        return row
    one = members[0]
    angle = one.get("azimuthal_inclination_angle", one["inclination_angle"])
    try:
        s = classify(one["time"].values, angle.values, one["deformation"].values,
                     discard=discard)
    except ValueError:  # too few samples, non-finite angle
        row["regime"] = "unclassified"
        return row
    row.update(regime=s.regime, min_inclination_angle=s.min_inclination_angle,
               mean_inclination_angle=s.mean_inclination_angle, period=s.period)
    return row


def _axis_array(values: Sequence[Any]) -> np.ndarray:
    """A NetCDF-storable array of one axis's values (JSON text for tables and lists)."""
    if all(isinstance(v, bool) for v in values):
        return np.array(values, dtype=bool)
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=np.int64)
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=np.float64)
    if all(isinstance(v, str) for v in values):
        return np.array(values, dtype=object)
    return np.array([json.dumps(v, sort_keys=True) for v in values], dtype=object)


def build_summary(spec: SweepSpec, out_dir: str | os.PathLike[str]) -> xr.Dataset:
    """The summary table of ``spec`` from the run files in ``out_dir``, in grid order.

    The axis variables are coordinates along ``run``, so that
    ``as_grid(summary)`` (or ``summary.set_index(run=axes).unstack("run")``) gives arrays
    shaped like the grid.
    """
    points = spec.points()
    ids = [run_id(config) for _, config in points]
    rows: dict[str, dict[str, Any]] = {}
    for rid in dict.fromkeys(ids):
        rows[rid] = _row(run_path(out_dir, rid), spec.discard)
    data: dict[str, xr.Variable] = {}
    for name in SUMMARY_VARIABLES[:-1]:
        column = [rows[rid][name] for rid in ids]
        dtype = object if isinstance(column[0], str) else np.float64
        attrs = dict(_ATTRS[name])
        if name == "regime":
            attrs["long_name"] = ("regime of motion (mcvesicle.regimes.classify, "
                                  f"discard {spec.discard:g})")
        data[name] = xr.Variable(("run",), np.array(column, dtype=dtype), attrs)
    files = [f"runs/{rid}.nc" for rid in ids]
    data["file"] = xr.Variable(("run",), np.array(files, dtype=object), _ATTRS["file"])
    coords: dict[str, Any] = {"run": np.arange(len(points))}
    for key in spec.axes:
        coords[key] = ("run", _axis_array([params[key] for params, _ in points]))
    attrs = {"name": spec.name, "axes": json.dumps(list(spec.axes)), "sweep": spec.to_toml()}
    return xr.Dataset(data, coords=coords, attrs=attrs)


def as_grid(summary: xr.Dataset) -> xr.Dataset:
    """The summary reshaped onto the grid: one dimension per axis, in sweep order."""
    axes = json.loads(summary.attrs["axes"])
    return summary.drop_vars("run").set_index(run=axes).unstack("run")


def write_summary(summary: xr.Dataset, path: str | os.PathLike[str]) -> Path:
    """Write the summary atomically (a temporary file in the same folder, then a rename)."""
    return write_netcdf_atomically(summary, path)


def read_summary(path: str | os.PathLike[str]) -> xr.Dataset:
    """Read a summary file fully into memory."""
    return xr.load_dataset(path, engine="h5netcdf")
