"""Trajectory file format: round trip, atomic writes, corrupt files, validation."""

from __future__ import annotations

import json
import os
import re
import tempfile
from datetime import datetime
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

import mcvesicle
from mcvesicle import io
from mcvesicle.io import TrajectoryError

CONFIG = '[flow]\nshear_rate = 1.0\n\n[membrane]\nname = "DOPC–DPPC"\nreduced_area = 0.8\n'


def _arrays(nt: int = 6, npt: int = 32, nmode: int = 5, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    kw: dict = {name: rng.normal(size=(nt, npt)) for name in io.POINT_VARIABLES}
    kw |= {name: rng.normal(size=nt) for name in io.SCALAR_VARIABLES}
    kw |= {"modes": np.arange(nmode), "a": rng.normal(size=(nt, nmode))}
    kw |= {"b": rng.normal(size=(nt, nmode))}
    return {"time": np.linspace(0.0, 2.5, nt), **kw}


def _traj(status: str = "complete", **overrides) -> xr.Dataset:
    kw = _arrays() | overrides
    return io.make_trajectory(
        kw.pop("time"), **kw, config_toml=CONFIG, engine="theory", status=status
    )


@pytest.fixture
def traj() -> xr.Dataset:
    return _traj()


def _tmp_files(directory: Path) -> list[Path]:
    return sorted(directory.glob("*.tmp")) + sorted(directory.glob(".*.tmp"))


# --- building -------------------------------------------------------------------------------


def test_make_trajectory_layout(traj: xr.Dataset) -> None:
    assert dict(traj.sizes) == {"time": 6, "point": 32, "mode": 5}
    for name in io.REQUIRED_VARIABLES:
        assert name in traj.data_vars
        assert set(traj[name].attrs) >= {"long_name", "units"}
    assert traj["x"].dims == ("time", "point")
    assert traj["a"].dims == ("time", "mode")
    assert traj["area"].dims == ("time",)
    assert traj["time"].attrs["units"] == "strain (shear rate x time)"
    assert traj["mode"].dtype.kind == "i"
    np.testing.assert_array_equal(traj["mode"], np.arange(5))
    assert set(io.REQUIRED_ATTRS) <= set(traj.attrs)
    assert traj.attrs["config"] == CONFIG
    assert traj.attrs["engine"] == "theory"
    assert traj.attrs["status"] == "complete"
    assert traj.attrs["version"] == mcvesicle.__version__
    assert datetime.fromisoformat(traj.attrs["created"]).tzinfo is not None


def test_extra_variables() -> None:
    kw = _arrays()
    energy = xr.DataArray(np.arange(6.0), dims="time", attrs={"long_name": "energy", "units": "B"})
    ds = io.make_trajectory(
        kw.pop("time"),
        **kw,
        config_toml=CONFIG,
        engine="sim",
        extra={"energy": energy, "residual": np.zeros(6)},
    )
    assert ds["energy"].dims == ("time",)
    assert ds["energy"].attrs == {"long_name": "energy", "units": "B"}
    assert set(ds["residual"].attrs) == {"long_name", "units"}


@pytest.mark.parametrize(
    ("name", "bad", "expected"),
    [
        ("y", np.zeros((6, 31)), "(6, 32)"),
        ("tension", np.zeros((5, 32)), "(6, 32)"),
        ("bending", np.zeros(6), "(6, 32)"),
        ("area", np.zeros(5), "(6,)"),
        ("material_phase", np.zeros((6, 1)), "(6,)"),
        ("a", np.zeros((6, 4)), "(6, 5)"),
        ("b", np.zeros((7, 5)), "(6, 5)"),
        ("x", np.zeros((5, 32)), "(6, npoint)"),
    ],
)
def test_shape_validation(name: str, bad: np.ndarray, expected: str) -> None:
    with pytest.raises(ValueError, match=rf"^{name} must have shape .*{re.escape(expected)}"):
        _traj(**{name: bad})


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"time": np.zeros((6, 1))}, "time must be 1-D"),
        ({"time": np.array([0, 1, 1, 2, 3, 4.0])}, "strictly increasing"),
        ({"time": np.array([0, 1, 2, 3, 4, np.nan])}, "strictly increasing"),
        ({"modes": np.array([0, 1, 2.5, 3, 4])}, "integer"),
        ({"modes": np.zeros((5, 1))}, "modes must be a 1-D"),
    ],
)
def test_other_validation(overrides: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        _traj(**overrides)


def test_extra_validation() -> None:
    kw = _arrays()
    time = kw.pop("time")
    common = {"config_toml": CONFIG, "engine": "e"}
    with pytest.raises(ValueError, match=r"^energy must have shape \(time\) = \(6,\)"):
        io.make_trajectory(time, **kw, **common, extra={"energy": np.zeros(5)})
    with pytest.raises(ValueError, match="clashes"):
        io.make_trajectory(time, **kw, **common, extra={"area": np.zeros(6)})


def test_config_status_engine_validation() -> None:
    kw = _arrays()
    time = kw.pop("time")
    with pytest.raises(ValueError, match="not valid TOML"):
        io.make_trajectory(time, **kw, config_toml="a = = 1", engine="e")
    with pytest.raises(ValueError, match="engine"):
        io.make_trajectory(time, **kw, config_toml=CONFIG, engine="")
    for status in ("done", "failed", "Failed: x", "Complete", " complete"):
        with pytest.raises(ValueError, match="status"):
            io.make_trajectory(time, **kw, config_toml=CONFIG, engine="e", status=status)


# --- round trip -----------------------------------------------------------------------------


def test_round_trip(traj: xr.Dataset, tmp_path: Path) -> None:
    path = io.write_trajectory(traj, tmp_path / "run.nc")
    assert path == tmp_path / "run.nc"
    back = io.read_trajectory(path)
    assert back.identical(traj)
    for name in traj.variables:
        np.testing.assert_array_equal(back[name].values, traj[name].values)
        assert back[name].dtype == traj[name].dtype
        assert back[name].attrs == traj[name].attrs
    assert back.attrs == traj.attrs
    assert io.is_complete(path)
    assert _tmp_files(tmp_path) == []


def test_read_closes_file_and_rewrites(traj: xr.Dataset, tmp_path: Path) -> None:
    path = io.write_trajectory(traj, tmp_path / "run.nc")
    back = io.read_trajectory(path)
    os.remove(path)  # data are in memory
    assert float(back["x"][0, 0]) == float(traj["x"][0, 0])
    again = io.read_trajectory(io.write_trajectory(back, path))
    assert again.identical(traj)


def test_write_creates_parents_and_overwrites(traj: xr.Dataset, tmp_path: Path) -> None:
    path = tmp_path / "a" / "b" / "run.nc"
    io.write_trajectory(_traj(status="failed: diverged"), str(path))
    assert not io.is_complete(path)
    io.write_trajectory(traj, path)
    assert io.is_complete(path)


def test_nan_values_and_empty_time(tmp_path: Path) -> None:
    kw = _arrays(nt=0)
    ds = io.make_trajectory(
        kw.pop("time"), **kw, config_toml="", engine="e", status="failed: no step converged"
    )
    back = io.read_trajectory(io.write_trajectory(ds, tmp_path / "empty.nc"))
    assert back.sizes["time"] == 0 and back.sizes["point"] == 32
    tension = np.full((6, 32), np.nan)
    back = io.read_trajectory(io.write_trajectory(_traj(tension=tension), tmp_path / "nan.nc"))
    assert np.isnan(back["tension"]).all()


@settings(max_examples=15, deadline=None)
@given(
    nt=st.integers(1, 8),
    npt=st.integers(1, 9),
    nmode=st.integers(0, 4),
    seed=st.integers(0, 2**16),
    note=st.text(st.characters(blacklist_categories=("Cs", "Cc")), max_size=30),
)
def test_round_trip_property(nt: int, npt: int, nmode: int, seed: int, note: str) -> None:
    kw = _arrays(nt, npt, nmode, seed)
    config = f"note = {json.dumps(note, ensure_ascii=False)}\n"
    ds = io.make_trajectory(kw.pop("time"), **kw, config_toml=config, engine="e")
    with tempfile.TemporaryDirectory() as tmp:
        back = io.read_trajectory(io.write_trajectory(ds, Path(tmp) / "t.nc"))
    assert back.identical(ds)
    assert back.attrs == ds.attrs


# --- atomicity ------------------------------------------------------------------------------


def _failing_to_netcdf(original):
    """A to_netcdf that writes a partial file, then fails."""

    def fake(self, path=None, *args, **kwargs):
        original(self, path, *args, **kwargs)
        with open(path, "r+b") as fh:
            fh.truncate(os.path.getsize(path) // 3)
        raise RuntimeError("disk full")

    return fake


@pytest.mark.parametrize("existing", [False, True])
def test_failure_during_write_leaves_target(
    traj: xr.Dataset, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, existing: bool
) -> None:
    path = tmp_path / "run.nc"
    if existing:
        io.write_trajectory(_traj(status="failed: old"), path)
    before = path.read_bytes() if existing else None
    monkeypatch.setattr(xr.Dataset, "to_netcdf", _failing_to_netcdf(xr.Dataset.to_netcdf))
    with pytest.raises(RuntimeError, match="disk full"):
        io.write_trajectory(traj, path)
    assert _tmp_files(tmp_path) == []
    if existing:
        assert path.read_bytes() == before
        assert io.read_trajectory(path).attrs["status"] == "failed: old"
    else:
        assert not path.exists()
        assert sorted(tmp_path.iterdir()) == []


@pytest.mark.parametrize("target", ["fsync", "replace"])
def test_failure_after_write_leaves_target(
    traj: xr.Dataset, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, target: str
) -> None:
    path = tmp_path / "run.nc"
    io.write_trajectory(_traj(status="failed: old"), path)
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise OSError(f"{target} failed")

    monkeypatch.setattr(io.os, target, boom)
    with pytest.raises(OSError, match=f"{target} failed"):
        io.write_trajectory(traj, path)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert _tmp_files(tmp_path) == []


def test_interrupt_during_write_cleans_up(
    traj: xr.Dataset, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def interrupted(self, *args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(xr.Dataset, "to_netcdf", interrupted)
    with pytest.raises(KeyboardInterrupt):
        io.write_trajectory(traj, tmp_path / "run.nc")
    assert sorted(tmp_path.iterdir()) == []


def test_write_rejects_incomplete_dataset(traj: xr.Dataset, tmp_path: Path) -> None:
    with pytest.raises(TrajectoryError, match="tension"):
        io.write_trajectory(traj.drop_vars("tension"), tmp_path / "run.nc")
    assert sorted(tmp_path.iterdir()) == []


# --- corrupt, missing, invalid --------------------------------------------------------------


def _assert_one_line(exc: pytest.ExceptionInfo) -> None:
    assert "\n" not in str(exc.value)


def test_truncated_file(traj: xr.Dataset, tmp_path: Path) -> None:
    path = io.write_trajectory(traj, tmp_path / "run.nc")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(TrajectoryError, match="corrupt") as exc:
        io.read_trajectory(path)
    _assert_one_line(exc)
    assert not io.is_complete(path)


@pytest.mark.parametrize("content", [b"", b"not a netcdf file\n" * 10])
def test_garbage_file(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "run.nc"
    path.write_bytes(content)
    with pytest.raises(TrajectoryError) as exc:
        io.read_trajectory(path)
    _assert_one_line(exc)
    assert not io.is_complete(path)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(TrajectoryError, match="not found"):
        io.read_trajectory(tmp_path / "nope.nc")
    with pytest.raises(TrajectoryError, match="not a regular file"):
        io.read_trajectory(tmp_path)
    assert not io.is_complete(tmp_path / "nope.nc")
    assert isinstance(TrajectoryError("x"), ValueError)


def test_missing_variable_or_attribute(traj: xr.Dataset, tmp_path: Path) -> None:
    path = tmp_path / "run.nc"
    traj.drop_vars(["tension", "b"]).to_netcdf(path, engine="h5netcdf")
    with pytest.raises(TrajectoryError, match="missing required variables tension, b"):
        io.read_trajectory(path)
    assert not io.is_complete(path)
    stripped = traj.copy()
    del stripped.attrs["status"]
    stripped.to_netcdf(path, engine="h5netcdf")
    with pytest.raises(TrajectoryError, match="missing required attributes status"):
        io.read_trajectory(path)
    wrong = traj.copy()
    wrong.attrs["status"] = "running"
    wrong.to_netcdf(path, engine="h5netcdf")
    with pytest.raises(TrajectoryError, match="status"):
        io.read_trajectory(path)


def test_failed_status(tmp_path: Path) -> None:
    path = io.write_trajectory(_traj(status="failed: time step collapsed"), tmp_path / "f.nc")
    back = io.read_trajectory(path)
    assert back.attrs["status"] == "failed: time step collapsed"
    assert not io.is_complete(path)
