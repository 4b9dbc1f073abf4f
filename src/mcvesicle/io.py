"""Trajectory files: an :class:`xarray.Dataset` stored as NetCDF4 through the h5netcdf engine.

Dimensions are ``time`` (coordinate in strain units), ``point`` (membrane points) and ``mode``
(integer Fourier mode numbers). Lengths are in units of a = L/(2 pi), stresses of
mu_out * shear_rate; the bending rigidity is relative to its membrane average ``<B>``.
Files are written
atomically, so a target path either holds a complete, readable file or is left untouched.
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import os
import tomllib
import uuid
import zipfile
from collections.abc import Callable, Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray

from .errors import DegenerateShapeError, McvesicleError
from .geometry import Curve, unwrap_inclination
from .membrane import material_fields

if TYPE_CHECKING:
    from .config import Config

Array = NDArray[np.float64]

__all__ = [
    "POINT_VARIABLES",
    "REQUIRED_ATTRS",
    "REQUIRED_VARIABLES",
    "SCALAR_VARIABLES",
    "VARIABLE_ATTRS",
    "CheckpointError",
    "DamagedCheckpoint",
    "TrajectoryError",
    "is_complete",
    "load_arrays",
    "make_trajectory",
    "membrane_trajectory",
    "read_trajectory",
    "save_arrays_atomically",
    "suspension_trajectory",
    "vesicles_of",
    "write_trajectory",
]

TIME_UNITS = "strain (shear rate x time)"

POINT_VARIABLES: tuple[str, ...] = ("x", "y", "bending", "spontaneous_curvature", "tension")
"""Variables on (time, point)."""

SCALAR_VARIABLES: tuple[str, ...] = (
    "area",
    "length",
    "reduced_area",
    "inclination_angle",
    "deformation",
    "material_phase",
)
"""Variables on (time,)."""

MODE_VARIABLES: tuple[str, ...] = ("a", "b")
"""Variables on (time, mode)."""

REQUIRED_VARIABLES: tuple[str, ...] = POINT_VARIABLES + SCALAR_VARIABLES + MODE_VARIABLES
"""Data variables every trajectory holds (besides the coordinates ``time`` and ``mode``)."""

REQUIRED_ATTRS: tuple[str, ...] = ("config", "version", "engine", "status", "created")
"""Global attributes every trajectory holds."""

_DIMS: dict[str, tuple[str, ...]] = {
    **dict.fromkeys(POINT_VARIABLES, ("time", "point")),
    **dict.fromkeys(SCALAR_VARIABLES, ("time",)),
    **dict.fromkeys(MODE_VARIABLES, ("time", "mode")),
    "time": ("time",),
    "mode": ("mode",),
}

VARIABLE_ATTRS: dict[str, dict[str, str]] = {
    "time": {"long_name": "time", "units": TIME_UNITS},
    "mode": {"long_name": "Fourier mode number", "units": "1"},
    "x": {"long_name": "membrane x coordinate (flow direction)", "units": "a"},
    "y": {"long_name": "membrane y coordinate (shear gradient direction)", "units": "a"},
    "bending": {"long_name": "bending rigidity relative to its mean, B/<B>", "units": "1"},
    "spontaneous_curvature": {"long_name": "spontaneous curvature a*H~", "units": "1/a"},
    "tension": {"long_name": "membrane tension", "units": "mu_out a shear_rate"},
    "area": {"long_name": "enclosed area", "units": "a^2"},
    "length": {"long_name": "membrane length", "units": "a"},
    "reduced_area": {"long_name": "reduced area, 4 pi area / length^2", "units": "1"},
    "inclination_angle": {
        "long_name": "inclination angle from the flow direction, counter-clockwise, unwrapped",
        "units": "rad",
    },
    "deformation": {"long_name": "deformation parameter", "units": "1"},
    "material_phase": {"long_name": "polar angle of the marked material point", "units": "rad"},
    "a": {"long_name": "cosine mode of r(theta)/a - 1 about the centroid", "units": "1"},
    "b": {"long_name": "sine mode of r(theta)/a - 1 about the centroid", "units": "1"},
}
"""Default ``long_name`` and ``units`` of each variable and coordinate."""


class TrajectoryError(McvesicleError, ValueError):
    """A trajectory file is missing, unreadable, truncated or lacks required content."""


class CheckpointError(McvesicleError, ValueError):
    """A checkpoint that cannot be read (damaged, truncated) or belongs to another run."""


class DamagedCheckpoint(CheckpointError):
    """A checkpoint that cannot be read whole (cut short, not an archive)."""


def _package_version() -> str:
    try:
        from . import __version__

        return str(__version__)
    except ImportError:
        pass
    try:
        return importlib.metadata.version("mcvesicle")
    except importlib.metadata.PackageNotFoundError:
        return "0+unknown"


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def _check_status(status: str) -> None:
    if status != "complete" and not status.startswith("failed:"):
        raise ValueError(f"status must be 'complete' or 'failed: <reason>', got {status!r}")


def _as_float(name: str, value: ArrayLike, shape: tuple[int, ...], dims: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape ({dims}) = {shape}, got {arr.shape}")
    return arr


def make_trajectory(
    time: ArrayLike,
    *,
    x: ArrayLike,
    y: ArrayLike,
    bending: ArrayLike,
    spontaneous_curvature: ArrayLike,
    tension: ArrayLike,
    area: ArrayLike,
    length: ArrayLike,
    reduced_area: ArrayLike,
    inclination_angle: ArrayLike,
    deformation: ArrayLike,
    material_phase: ArrayLike,
    modes: ArrayLike,
    a: ArrayLike,
    b: ArrayLike,
    config_toml: str,
    engine: str,
    status: str = "complete",
    extra: Mapping[str, ArrayLike] | None = None,
) -> xr.Dataset:
    """Build a validated trajectory dataset.

    ``time`` is 1-D and strictly increasing (strain units); the number of points is taken from
    ``x``. ``extra`` maps further names to (time,) arrays; an ``xarray.DataArray`` value keeps its
    ``long_name``/``units`` attrs (defaults: the name and ``"1"``). Raises ``ValueError`` naming
    the offending variable and the expected shape.
    """
    t = np.asarray(time, dtype=np.float64)
    if t.ndim != 1:
        raise ValueError(f"time must be 1-D (time,), got shape {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError("time must be finite and strictly increasing")
    nt = t.size
    xa = np.asarray(x, dtype=np.float64)
    if xa.ndim != 2 or xa.shape[0] != nt:
        raise ValueError(f"x must have shape (time, point) = ({nt}, npoint), got {xa.shape}")
    npt = xa.shape[1]
    m = np.asarray(modes)
    if m.ndim != 1 or (m.size and not np.all(np.isfinite(m.astype(np.float64)))):
        raise ValueError(f"modes must be a 1-D array of integers, got shape {m.shape}")
    mi = m.astype(np.int64)
    if not np.array_equal(mi, m):
        raise ValueError("modes must hold integer mode numbers")
    if not isinstance(config_toml, str):
        raise ValueError("config_toml must be a TOML string")
    try:
        tomllib.loads(config_toml)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"config_toml is not valid TOML: {_one_line(exc)}") from None
    if not isinstance(engine, str) or not engine:
        raise ValueError("engine must be a non-empty string")
    _check_status(status)

    point = {"x": xa, "y": y, "bending": bending}
    point |= {"spontaneous_curvature": spontaneous_curvature, "tension": tension}
    scalar = {"area": area, "length": length, "reduced_area": reduced_area}
    scalar |= {"inclination_angle": inclination_angle, "deformation": deformation}
    scalar |= {"material_phase": material_phase}
    data: dict[str, xr.Variable] = {}
    for name, value in point.items():
        arr = _as_float(name, value, (nt, npt), "time, point")
        data[name] = xr.Variable(("time", "point"), arr, VARIABLE_ATTRS[name])
    for name, value in scalar.items():
        data[name] = xr.Variable(
            ("time",), _as_float(name, value, (nt,), "time"), VARIABLE_ATTRS[name]
        )
    for name, value in {"a": a, "b": b}.items():
        arr = _as_float(name, value, (nt, mi.size), "time, mode")
        data[name] = xr.Variable(("time", "mode"), arr, VARIABLE_ATTRS[name])
    for name, value in (extra or {}).items():
        if not isinstance(name, str) or not name or name in data or name in _DIMS:
            raise ValueError(f"extra variable name {name!r} is empty or clashes with a built-in")
        attrs = {"long_name": name, "units": "1"}
        if isinstance(value, xr.DataArray):
            attrs |= {k: str(v) for k, v in value.attrs.items() if k in ("long_name", "units")}
        data[name] = xr.Variable(("time",), _as_float(name, value, (nt,), "time"), attrs)

    coords = {
        "time": xr.Variable(("time",), t, VARIABLE_ATTRS["time"]),
        "mode": xr.Variable(("mode",), mi, VARIABLE_ATTRS["mode"]),
    }
    attrs = {
        "config": config_toml,
        "version": _package_version(),
        "engine": engine,
        "status": status,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _radius_modes(curve: Curve, n_modes: int) -> tuple[Array, Array]:
    """Shape modes per frame; NaN for a frame that is not star-shaped about its centroid."""
    try:
        return curve.radius_modes(n_modes)
    except DegenerateShapeError:
        a = np.full((curve.x.shape[0], n_modes + 1), np.nan)
        b = a.copy()
        for j in range(curve.x.shape[0]):
            with contextlib.suppress(DegenerateShapeError):
                a[j], b[j] = Curve.from_points(curve.x[j], curve.y[j]).radius_modes(n_modes)
        return a, b


def _marked_point(pos: Array, labels: Array, cx: Array, cy: Array) -> Array:
    """Polar angle of the material point with label 0 (mod 2 pi), unwrapped in time.

    Linear between the two points whose labels bracket it; while the points are material
    this is simply the point that started at polar angle 0.
    """
    n = labels.shape[-1]
    frame = np.arange(labels.shape[0])
    folded = np.mod(labels + np.pi, 2 * np.pi) - np.pi
    i = np.argmin(np.abs(folded), axis=-1)
    near = folded[frame, i]
    i2 = np.where(near < 0, (i + 1) % n, (i - 1) % n)
    gap = np.mod(folded[frame, i2] - near + np.pi, 2 * np.pi) - np.pi
    ratio = np.divide(-near, gap, out=np.zeros_like(gap), where=(near != 0.0) & (gap != 0.0))
    w = np.clip(ratio, 0.0, 1.0)
    x = (1 - w) * pos[frame, i] + w * pos[frame, i2]
    y = (1 - w) * pos[frame, n + i] + w * pos[frame, n + i2]
    phase = np.arctan2(y - cy, x - cx)
    return np.unwrap(phase)


def membrane_trajectory(config: Config, time: Sequence[float], positions: Sequence[Array],
                        tension: Sequence[Array], labels: Sequence[Array], status: str,
                        stopped: int = -1, engine: str = "bim",
                        extra: dict[str, xr.DataArray] | None = None) -> xr.Dataset:
    """The Trajectory of a membrane's saved frames (either engine): stacked positions (2N,),
    tension and material labels (N,) each, and ``extra`` (time,) series; frames from
    ``stopped`` on (if >= 0) are dropped. The shape, the material fields at the labels and
    the marked material point are computed from the frames."""
    end = len(time) if stopped < 0 else stopped
    pos = np.stack(positions[:end])
    labs = np.stack(labels[:end])
    n = pos.shape[-1] // 2
    curve = Curve.from_points(pos[:, :n], pos[:, n:])
    n_modes = min(16, n // 2 - 1)
    a, b = _radius_modes(curve, n_modes)
    cx, cy = curve.centroid
    nt = pos.shape[0]
    bending, curvature = material_fields([config] * nt, labs, curve.speed)
    return make_trajectory(
        np.array(time[:end]),
        x=pos[:, :n],
        y=pos[:, n:],
        bending=bending,
        spontaneous_curvature=curvature,
        tension=np.stack(tension[:end]),
        area=curve.area,
        length=curve.length,
        reduced_area=curve.reduced_area,
        inclination_angle=unwrap_inclination(curve.inclination_angle()),
        deformation=curve.deformation(),
        material_phase=_marked_point(pos, labs, cx, cy),
        modes=np.arange(n_modes + 1),
        a=a,
        b=b,
        config_toml=config.to_toml(),
        engine=engine,
        status=status,
        extra={name: v[:end] for name, v in (extra or {}).items()},
    )


def add_probes(ds: xr.Dataset, points: NDArray[np.float64], values: NDArray[np.float64],
               missing: str = "inside a membrane or too near one, and at t = 0") -> None:
    """The flow at the probes (``[probes]``), values (time, probe, 3): u_x, u_y, p;
    ``missing`` says where a value is NaN."""
    ds["probe_x"] = ("probe", points[:, 0], {"long_name": "x of each probe", "units": "a"})
    ds["probe_y"] = ("probe", points[:, 1], {"long_name": "y of each probe", "units": "a"})
    for c, name, long_name, units in ((0, "probe_velocity_x", "x velocity", "a shear_rate"),
                                      (1, "probe_velocity_y", "y velocity", "a shear_rate"),
                                      (2, "probe_pressure", "pressure", "mu shear_rate")):
        ds[name] = (("time", "probe"), values[:, :, c], {
            "long_name": f"{long_name} of the fluid at each probe (NaN {missing})",
            "units": units})


#: Variables of a suspension's members that every member shares (the run's, not a vesicle's).
SHARED_VARIABLES: tuple[str, ...] = ("time_step", "steps", "rejected_steps", "points",
                                     "wall_torque", "relative_viscosity",
                                     "total_intrinsic_viscosity",
                                     "total_normal_stress_difference", "probe_x",
                                     "probe_y", "probe_velocity_x", "probe_velocity_y",
                                     "probe_pressure")


def suspension_trajectory(members: Sequence[xr.Dataset], config_toml: str,
                          walls: Sequence[Array] = ()) -> xr.Dataset:
    """One Trajectory of a suspension from its members' (one per vesicle, equal times): the
    vesicle variables gain a leading ``vesicle`` dimension, the run's own
    (:data:`SHARED_VARIABLES`) stay as they are, and the walls' points are ``wall_x``,
    ``wall_y`` (wall, wall_point), NaN-padded. ``status`` is "complete" if every member
    is, else the first failed member's with "(vesicle i)"; each member's is in
    ``vesicle_status`` and its own configuration in ``vesicle_config``. Members that
    stopped early are cut to the shortest."""
    end = min(ds.sizes["time"] for ds in members)
    cut = [ds.isel(time=slice(0, end)) for ds in members]
    shared = [name for name in SHARED_VARIABLES if name in cut[0]]
    own = [ds.drop_vars(shared) for ds in cut]
    out = xr.concat(own, dim="vesicle", data_vars="all", coords="minimal",
                    compat="override", combine_attrs="drop_conflicts")
    for name in shared:
        out[name] = cut[0][name]
    statuses = [str(ds.attrs["status"]) for ds in members]
    failed = [i for i, status in enumerate(statuses) if status != "complete"]
    out["vesicle_status"] = ("vesicle", np.array(statuses, dtype=object),
                             {"long_name": "status of each vesicle"})
    out["vesicle_config"] = ("vesicle", np.array([ds.attrs["config"] for ds in members],
                                                 dtype=object),
                             {"long_name": "each vesicle's own configuration (TOML)"})
    if walls:
        size = max(len(w) for w in walls)
        padded = np.full((len(walls), size, 2), np.nan)
        for k, w in enumerate(walls):
            padded[k, :len(w)] = w
        for axis, name in enumerate(("wall_x", "wall_y")):
            out[name] = (("wall", "wall_point"), padded[..., axis], {
                "long_name": f"wall {name[-1]} coordinate (outer wall first, NaN-padded)",
                "units": "a"})
    unresolved = [ds.attrs["unresolved"] for ds in members if "unresolved" in ds.attrs]
    out.attrs = {
        "config": config_toml,
        "version": _package_version(),
        "engine": str(members[0].attrs["engine"]),
        "status": f"{statuses[failed[0]]} (vesicle {failed[0]})" if failed else "complete",
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    if "ended" in members[0].attrs:
        out.attrs["ended"] = members[0].attrs["ended"]
    if unresolved:
        out.attrs["unresolved"] = unresolved[0]
        out.attrs["unresolved_from"] = min(float(ds.attrs["unresolved_from"])
                                           for ds in members if "unresolved_from" in ds.attrs)
    return out


def vesicles_of(ds: xr.Dataset) -> list[xr.Dataset]:
    """A suspension's Trajectory as one single-vesicle Trajectory per vesicle (each with its
    own ``config`` and ``status``, and the run's shared variables); ``[ds]`` for one
    vesicle's."""
    if "vesicle" not in ds.dims:
        return [ds]
    drop = [v for v in ("vesicle_status", "vesicle_config", "wall_x", "wall_y") if v in ds]
    out = []
    for i in range(ds.sizes["vesicle"]):
        one = ds.isel(vesicle=i).drop_vars(drop)
        one.attrs = {**ds.attrs, "config": str(ds["vesicle_config"].values[i]),
                     "status": str(ds["vesicle_status"].values[i])}
        out.append(one)
    return out


def _check_dataset(ds: xr.Dataset, where: str) -> None:
    """Raise TrajectoryError unless ``ds`` has every required variable, dim and attr (a
    suspension's vesicle variables with a leading ``vesicle`` dimension)."""
    missing = [n for n in (*REQUIRED_VARIABLES, "time", "mode") if n not in ds.variables]
    if missing:
        raise TrajectoryError(f"{where}: missing required variables {', '.join(missing)}")
    lead = ("vesicle",) if "vesicle" in ds.dims else ()
    for name, dims in _DIMS.items():
        if name not in ("time", "mode"):
            dims = (*lead, *dims)
        if ds[name].dims != dims:
            raise TrajectoryError(f"{where}: {name} has dims {ds[name].dims}, expected {dims}")
    absent = [k for k in REQUIRED_ATTRS if k not in ds.attrs]
    if absent:
        raise TrajectoryError(f"{where}: missing required attributes {', '.join(absent)}")
    try:
        _check_status(str(ds.attrs["status"]))
    except ValueError as exc:
        raise TrajectoryError(f"{where}: {exc}") from None


def write_trajectory(ds: xr.Dataset, path: str | os.PathLike[str]) -> Path:
    """Write ``ds`` atomically to ``path`` and return the path.

    The data go to a temporary ``*.nc.tmp`` file in the target directory, which is fsynced and then
    renamed over the target; on any error the temporary file is removed and the error re-raised.
    Parent directories are created.
    """
    target = Path(path)
    _check_dataset(ds, f"cannot write {target}")
    return write_netcdf_atomically(ds, target)


def write_netcdf_atomically(ds: xr.Dataset, path: str | os.PathLike[str]) -> Path:
    """Write any dataset to ``path`` through a fsynced temporary file and a rename.

    A reader sees either the old file or the complete new one, never a partial file.
    """
    return _write_atomically(path, lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf"), ".nc.tmp")


def write_bytes_atomically(data: bytes, path: str | os.PathLike[str]) -> Path:
    """Write ``data`` to ``path`` atomically, as :func:`write_netcdf_atomically` does."""
    return _write_atomically(path, lambda tmp: tmp.write_bytes(data), ".tmp")


def save_arrays_atomically(path: str | os.PathLike[str], **arrays: Any) -> Path:
    """``numpy.savez`` of the arrays to ``path`` atomically (the engines' checkpoints)."""
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    return _write_atomically(path, write, ".tmp")


def load_arrays(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Every array of a file :func:`save_arrays_atomically` wrote, read in full;
    :class:`DamagedCheckpoint` (one line naming the file) if it cannot be read whole."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return {name: data[name] for name in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise DamagedCheckpoint(f"checkpoint {path} is damaged ({_one_line(err)})") from None


def _write_atomically(path: str | os.PathLike[str], write: Callable[[Path], object],
                      suffix: str) -> Path:
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    # O_EXCL with mode 0o666 gives a fresh file whose permissions honour the umask.
    tmp = target.parent / f".{target.name}.{uuid.uuid4().hex}{suffix}"
    os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
    try:
        write(tmp)
        with open(tmp, "r+b") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    _fsync_directory(target.parent)
    return target


def _fsync_directory(directory: Path) -> None:
    """Best effort: make the rename durable (not possible on every platform)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def read_trajectory(path: str | os.PathLike[str]) -> xr.Dataset:
    """Read a trajectory fully into memory (the file is closed on return).

    Raises :class:`TrajectoryError` with a one-line message if the file is missing, truncated or
    corrupt, or lacks required variables or attributes.

    >>> import tempfile
    >>> from mcvesicle.config import parse_config
    >>> from mcvesicle.simulate import run
    >>> ds = run(parse_config({"physics": {"reduced_area": 0.99, "capillary": 0.01},
    ...                        "numerics": {"t_end": 1.0}}))
    >>> path = write_trajectory(ds, Path(tempfile.mkdtemp()) / "theory.nc")
    >>> again = read_trajectory(path)
    >>> again.attrs["status"], bool((again["inclination_angle"] == ds["inclination_angle"]).all())
    ('complete', True)
    """
    source = Path(path)
    if not source.exists():
        raise TrajectoryError(f"trajectory file not found: {source}")
    if not source.is_file():
        raise TrajectoryError(f"trajectory path is not a regular file: {source}")
    try:
        ds = xr.load_dataset(source, engine="h5netcdf")
    except Exception as exc:
        raise TrajectoryError(
            f"cannot read trajectory {source} (truncated or corrupt?): {_one_line(exc)}"
        ) from None
    _check_dataset(ds, f"invalid trajectory {source}")
    return ds


def is_complete(path: str | os.PathLike[str]) -> bool:
    """True only if ``path`` reads as a valid trajectory whose status is ``"complete"``."""
    try:
        return read_trajectory(path).attrs["status"] == "complete"
    except TrajectoryError:
        return False
