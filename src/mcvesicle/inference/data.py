"""Observed series of a vesicle: reading, unit conversion and sanity checks.

An observation is, in strain time tau = shear_rate * t, the time series of a vesicle's
inclination angle (radians, the angle of its long axis from the flow direction), of the
fluid's pressure at a fixed probe (units of mu_out shear_rate, the pressure far away being
zero; the probe's position from the vesicle's centre in units of a), or of both, optionally
with its Taylor deformation D. It comes from a CSV file (columns ``time`` and
``inclination_angle`` or ``pressure`` or both, optionally ``deformation``) or from a
trajectory file of this package (its angle and D, and the pressure at a probe of its
``[probes]`` when one is asked for). Every check that fails raises :class:`DataError` with
one line that names the problem, so that bad data never turns into a silent bad fit. Only
the pressure may miss samples (empty CSV cells, NaN): they are left out of the fit.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import McvesicleError
from ..geometry import unwrap_inclination

Array = NDArray[np.float64]

#: The shortest series that can be fitted: one period of a mode-2 material pattern
#: (the membrane turns at -1/2 in strain time, a mode-M pattern repeats every 4 pi / M).
MIN_SPAN = 2.0 * np.pi
MIN_SAMPLES = 20


class DataError(McvesicleError, ValueError):
    """Observed data that cannot be fitted (CLI exit status 2)."""


@dataclass(frozen=True)
class Observation:
    """tau (strain units, from 0 at the first sample) and what was measured: the unwrapped
    angle, D, the pressure at ``probe``."""

    tau: Array
    angle: Array | None
    deformation: Array | None = None
    source: str = ""
    pressure: Array | None = None  # NaN where a sample is missing
    probe: tuple[float, float] | None = None


def observation(
    time: Array,
    angle: Array | None,
    deformation: Array | None = None,
    *,
    pressure: Array | None = None,
    probe: tuple[float, float] | None = None,
    shear_rate: float | None = None,
    time_unit: Literal["seconds", "strain"] = "strain",
    source: str = "data",
) -> Observation:
    """Check and convert a series; time in seconds needs ``shear_rate`` (1/s), a pressure
    series its ``probe``."""
    time = np.asarray(time, dtype=float)
    if angle is None and pressure is None:
        raise DataError(f"{source}: no inclination_angle and no pressure: nothing to fit")
    if pressure is not None and probe is None:
        raise DataError(f"{source}: a pressure series needs --probe X Y, the probe's position "
                        "from the vesicle's centre (units of a)")
    if probe is not None and not all(np.isfinite(probe)):
        raise DataError(f"--probe: finite coordinates, got {probe}")
    if time_unit == "seconds":
        if shear_rate is None or not np.isfinite(shear_rate) or shear_rate <= 0:
            raise DataError(f"{source}: time in seconds needs --shear-rate > 0 (1/s)")
        time = time * shear_rate
    for name, values in (("time", time), ("inclination_angle", angle),
                         ("deformation", deformation)):
        if values is None:
            continue
        bad = np.flatnonzero(~np.isfinite(np.asarray(values, dtype=float)))
        if bad.size:
            raise DataError(f"{source}: column '{name}' has {bad.size} missing or non-finite "
                            f"values (first at row {bad[0] + 1})")
    if pressure is not None:  # a probe may miss samples (a run's first frame has none)
        known = int(np.count_nonzero(np.isfinite(np.asarray(pressure, dtype=float))))
        if known < MIN_SAMPLES:
            raise DataError(f"{source}: column 'pressure' has {known} values; at least "
                            f"{MIN_SAMPLES} are needed")
    if time.size < MIN_SAMPLES:
        raise DataError(f"{source}: {time.size} samples; at least {MIN_SAMPLES} are needed")
    steps = np.diff(time)
    if np.any(steps <= 0):
        row = int(np.flatnonzero(steps <= 0)[0]) + 2
        raise DataError(f"{source}: time must increase strictly (row {row} does not)")
    span = float(time[-1] - time[0])
    # one period of the material to within half a sample: a series written as [0, 2 pi]
    # with rounded times is one period, not less
    if span + 0.5 * float(np.median(steps)) < MIN_SPAN:
        raise DataError(f"{source}: the series covers {span:.4f} strain units; at least "
                        f"2 pi = {MIN_SPAN:.4f} (one period of the material) is needed"
                        + ("" if time_unit == "seconds" else
                           " (is the time in seconds? then give --shear-rate)"))
    unwrapped = None
    if angle is not None:
        angle = np.asarray(angle, dtype=float)
        _check_radians(angle, source)
        unwrapped = unwrap_inclination(angle)
    d = None
    if deformation is not None:
        d = np.asarray(deformation, dtype=float)
        if np.any(d < 0) or np.any(d >= 1):
            raise DataError(f"{source}: deformation must lie in [0, 1) (Taylor's D)")
    p = None if pressure is None else np.asarray(pressure, dtype=float)
    return Observation(time - time[0], unwrapped, d, source, p,
                       None if probe is None or p is None else (float(probe[0]),
                                                                float(probe[1])))


def _check_radians(angle: Array, source: str) -> None:
    """Refuse an angle series that looks like degrees.

    In radians a sampled motion changes little between samples, and only tumbling (a
    steady drift of -pi per turn) takes the angle over a range wider than pi. Degrees read
    as radians either jump by many radians between samples or swing over a range of tens of
    "radians" with no drift.
    """
    wrapped = (np.diff(angle) + np.pi / 2) % np.pi - np.pi / 2
    raw = np.diff(angle)
    jumpy = np.median(np.abs(wrapped)) > 0.3
    span = float(np.max(angle) - np.min(angle))
    drift = abs(float(angle[-1] - angle[0]))
    swinging_wide = span > np.pi + 0.5 and drift < 0.5 * span and np.median(np.abs(raw)) < 1.0
    if jumpy or swinging_wide:
        raise DataError(f"{source}: inclination_angle looks like degrees (range {span:.3g}, "
                        f"median step {np.median(np.abs(raw)):.3g}); give it in radians")


def read_observation(path: Path, shear_rate: float | None = None,
                     time_unit: Literal["seconds", "strain"] = "strain",
                     probe: tuple[float, float] | None = None) -> Observation:
    """A CSV file (see the module docstring) or a trajectory (.nc, strain time; with
    ``probe``, the pressure at that probe of the run's)."""
    if not path.is_file():
        raise DataError(f"data file not found: {path}")
    if path.suffix == ".nc":
        from ..io import TrajectoryError, read_trajectory

        try:
            ds = read_trajectory(path)
        except TrajectoryError as err:
            raise DataError(str(err)) from None
        if probe is None:
            return observation(ds["time"].values, ds["inclination_angle"].values,
                               ds["deformation"].values, source=str(path))
        points = (np.column_stack([ds["probe_x"].values, ds["probe_y"].values])
                  if "probe_pressure" in ds else np.zeros((0, 2)))
        near = np.flatnonzero(np.hypot(*(points - np.asarray(probe)).T) < 1e-9)
        if not near.size:
            raise DataError(f"{path}: no probe at {probe}; the run's probes: "
                            f"{[tuple(map(float, q)) for q in points] or 'none'}")
        return observation(ds["time"].values, ds["inclination_angle"].values,
                           ds["deformation"].values,
                           pressure=ds["probe_pressure"].values[:, near[0]], probe=probe,
                           source=str(path))
    columns = _read_columns(path)
    return observation(columns["time"], columns.get("inclination_angle"),
                       columns.get("deformation"), pressure=columns.get("pressure"),
                       probe=probe, shear_rate=shear_rate, time_unit=time_unit,
                       source=str(path))


def _read_columns(path: Path) -> dict[str, Array]:
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        fields = [f.strip() for f in reader.fieldnames or []]
        if "time" not in fields or not {"inclination_angle", "pressure"} & set(fields):
            raise DataError(f"{path}: need a time column and inclination_angle or pressure "
                            f"(or both), optionally deformation; found: "
                            f"{', '.join(fields) or 'none'}")
        columns: dict[str, list[float]] = {f: [] for f in fields}
        for row_number, row in enumerate(reader, start=2):
            for key, value in row.items():
                if key is None:
                    raise DataError(f"{path}: row {row_number} has more fields than the header")
                text = value.strip() if isinstance(value, str) else ""
                try:
                    columns[key.strip()].append(float(text) if text else np.nan)
                except ValueError:
                    raise DataError(f"{path}: row {row_number}, column '{key.strip()}': "
                                    f"'{text}' is not a number") from None
    return {k: np.array(v) for k, v in columns.items()}
