"""Sweeps: the grid of a sweep file, the run store, and runs on a real local Dask cluster.

The cluster tests start a LocalCluster of 2 single-threaded worker processes (dashboard
off) and run short theory runs (dt 0.01; t_end 10 with mean advection, ~0.1 s a run, or
t_end 4 with full advection, ~1 s a run, so that the fault tests can kill a worker, and the
``mcvesicle sweep`` command itself, with SIGKILL while runs are in progress).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from mcvesicle.config import parse_config
from mcvesicle.errors import ConfigError
from mcvesicle.io import is_complete, read_trajectory, write_trajectory
from mcvesicle.regimes import classify
from mcvesicle.simulate import run
from mcvesicle.sweep import (
    as_grid,
    build_summary,
    format_progress,
    load_sweep,
    parse_sweep,
    read_summary,
    run_id,
    run_path,
    run_sweep,
)
from mcvesicle.sweep.axes import RangeAxis
from mcvesicle.sweep.store import write_summary

distributed = pytest.importorskip("distributed")

CLI = [sys.executable, "-m", "mcvesicle"]

PAPER_BASE = {
    "engine": "theory",
    "paper": {"C": 1.0, "Q": 3.0, "kappa_bar_over_C": 1.0, "eps": 0.01},
    "numerics": {"t_end": 4.0, "dt": 0.01},
}

SMALL_TOML = """\
[sweep]
name = "small"

[base]
engine = "theory"
[base.paper]
C = 1.0
Q = 3.0
eps = 0.01
[base.numerics]
t_end = {t_end}
dt = 0.01
advection = "{advection}"

[axes]
"paper.eps" = [0.01, 0.04]
"paper.kappa_bar_over_C" = {{start = 0.8, stop = 1.6, num = 3}}
"""


def _spec(axes: dict, base: dict | None = None, **sweep) -> dict:
    data = {"base": base if base is not None else PAPER_BASE, "axes": axes}
    return data | ({"sweep": sweep} if sweep else {})


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def _nc_files(out: Path) -> list[str]:
    return sorted(p.name for p in (out / "runs").iterdir() if p.suffix == ".nc")


def _leftovers(out: Path) -> list[str]:
    return sorted(p.name for p in (out / "runs").iterdir() if p.name.endswith(".tmp"))


def _mtimes(out: Path) -> dict[str, int]:
    return {name: (out / "runs" / name).stat().st_mtime_ns for name in _nc_files(out)}


def _without_wall_time(ds: xr.Dataset) -> xr.Dataset:
    return ds.drop_vars("wall_time")


class Recorder:
    """A progress callback that keeps every (done, failed, remaining) it is given.

    It also notes the addresses that this process and its children listen on.
    """

    def __init__(self) -> None:
        self.calls: list[tuple[int, int, int]] = []
        self.listening: set[str] = set()

    def __call__(self, done: int, failed: int, remaining: int) -> None:
        self.calls.append((done, failed, remaining))
        if len(self.calls) == 1:
            import psutil

            me = psutil.Process()
            for proc in [me, *me.children(recursive=True)]:
                for conn in proc.net_connections(kind="inet"):
                    if conn.status == psutil.CONN_LISTEN:
                        self.listening.add(conn.laddr.ip)


# --- the grid --------------------------------------------------------------------------------


def test_grid_is_the_product_of_the_axes_in_order():
    spec = parse_sweep(_spec({"paper.eps": [0.01, 0.02], "physics.viscosity_ratio": [1, 2, 5]}))
    assert spec.shape == (2, 3)
    params = [p for p, _ in spec.points()]
    assert [(p["paper.eps"], p["physics.viscosity_ratio"]) for p in params] == [
        (0.01, 1), (0.01, 2), (0.01, 5), (0.02, 1), (0.02, 2), (0.02, 5)
    ]
    # the second axis overrides the viscosity ratio the [paper] table expands to
    assert [c.physics.viscosity_ratio for _, c in spec.points()] == [1.0, 2.0, 5.0] * 2
    assert [c.physics.capillary for _, c in spec.points()] == [0.01] * 3 + [0.02] * 3


def test_linear_and_log_ranges_are_exact_decimals():
    assert RangeAxis(start=0.6, stop=1.6, num=6).values() == (0.6, 0.8, 1.0, 1.2, 1.4, 1.6)
    assert RangeAxis(start=1.0, stop=0.0, num=5).values() == (1.0, 0.75, 0.5, 0.25, 0.0)
    log = RangeAxis(start=0.01, stop=100.0, num=5, scale="log").values()
    assert log == (0.01, 0.1, 1.0, 10.0, 100.0)
    assert RangeAxis(start=1.0, stop=1000.0, num=4, scale="log").values() == (1, 10, 100, 1000)
    # interior log points: start * (stop/start)**(i/(num-1)), 10**0.5 correctly rounded
    assert RangeAxis(start=1.0, stop=10.0, num=3, scale="log").values()[1] == 3.1622776601683795
    assert RangeAxis(start=0.25, stop=7.0, num=1).values() == (0.25,)


def test_paper_axes_expand_like_a_hand_written_configuration():
    spec = parse_sweep(_spec({"paper.eps": [0.02], "paper.kappa_bar_over_C": {
        "start": 0.6, "stop": 1.6, "num": 6}}))
    params, config = spec.points()[1]
    assert params == {"paper.eps": 0.02, "paper.kappa_bar_over_C": 0.8}
    by_hand = parse_config({
        "engine": "theory",
        "paper": {"C": 1.0, "Q": 3.0, "kappa_bar_over_C": 0.8, "eps": 0.02},
        "numerics": {"t_end": 4.0, "dt": 0.01},
    })
    assert config == by_hand
    assert run_id(config) == run_id(by_hand)  # same numbers, same file
    assert config.physics.reduced_area == pytest.approx(1 - 1.5 * (0.02 * 3.0) ** 2, rel=1e-15)
    assert config.physics.capillary == pytest.approx(0.02, rel=1e-15)
    assert config.membrane.bending[0].mode == 2
    assert config.membrane.bending[0].amplitude == pytest.approx(0.02 * 0.8, rel=1e-15)
    # the base table itself is not modified by building the grid
    assert PAPER_BASE["paper"]["eps"] == 0.01


def test_run_id_is_sha256_of_the_canonical_toml():
    import hashlib

    _, config = parse_sweep(_spec({"paper.eps": [0.03]})).points()[0]
    expected = hashlib.sha256(config.to_toml().encode()).hexdigest()[:16]
    assert run_id(config) == expected and len(expected) == 16
    assert run_path("out", expected) == Path("out") / "runs" / f"{expected}.nc"


BAD_SWEEPS = {
    "unknown_top_key": (_spec({"paper.eps": [0.01]}) | {"axis": {}}, r"^axis: unknown key"),
    "unknown_sweep_key": (_spec({"paper.eps": [0.01]}, workers=2), r"^sweep\.workers: unknown"),
    "batch_zero": (_spec({"paper.eps": [0.01]}, batch=0), r"^sweep\.batch: .*greater than"),
    "no_axes_table": ({"base": PAPER_BASE}, r"^axes: required field is missing"),
    "no_axis": (_spec({}), r"^axes: give at least one axis"),
    "not_in_schema": (_spec({"physics.viscosity": [1.0]}), r"^axes\.physics\.viscosity: not a"),
    "not_in_paper": (_spec({"paper.epsilon": [0.1]}), r"^axes\.paper\.epsilon: not a"),
    "inside_a_value": (_spec({"numerics.t_end.x": [1.0]}), r"^axes\.numerics\.t_end\.x: not"),
    "empty_list": (_spec({"paper.eps": []}), r"^axes\.paper\.eps: an axis needs at least one"),
    "scalar_axis": (_spec({"paper.eps": 0.01}), r"^axes\.paper\.eps: expected a list"),
    "num_zero": (_spec({"paper.eps": {"start": 0.01, "stop": 0.1, "num": 0}}),
                 r"^axes\.paper\.eps\.num: .*greater than or equal to 1"),
    "num_string": (_spec({"paper.eps": {"start": 0.01, "stop": 0.1, "num": "4"}}),
                   r"^axes\.paper\.eps\.num: expected a number"),
    "range_unknown_key": (_spec({"paper.eps": {"start": 0.01, "stop": 0.1, "num": 3,
                                               "step": 1}}), r"^axes\.paper\.eps\.step: unknown"),
    "log_non_positive": (_spec({"paper.eps": {"start": 0.0, "stop": 0.1, "num": 3,
                                              "scale": "log"}}),
                         r"^axes\.paper\.eps: a log scale needs positive start and stop"),
    "bad_scale": (_spec({"paper.eps": {"start": 0.01, "stop": 0.1, "num": 3, "scale": "exp"}}),
                  r"^axes\.paper\.eps\.scale: "),
    "empty_range": (_spec({"paper.eps": {"start": 0.02, "stop": 0.02, "num": 3}}),
                    r"^axes\.paper\.eps: start and stop are both 0\.02: num must be 1"),
    "grid_too_large": (_spec({"paper.eps": {"start": 0.01, "stop": 0.1, "num": 400},
                              "paper.C": {"start": 1.0, "stop": 2.0, "num": 400}}),
                       r"^axes: the grid has 160000 points, more than 100000"),
    "duplicate_number": (_spec({"physics.viscosity_ratio": [1, 2.0, 1.0]}),
                         r"^axes\.physics\.viscosity_ratio: value 1\.0 is given twice"),
    "duplicate_value": (_spec({"paper.eps": [0.01, 0.02, 0.01]}),
                        r"^axes\.paper\.eps: value 0.01 is given twice"),
    "value_out_of_range": (_spec({"paper.eps": [0.01, 0.9]}),
                           r"^axes\.paper\.eps: Input should be less than 0\.8 \(got 0\.9\)"),
    "paper_axis_without_paper_base": (
        _spec({"paper.eps": [0.01]}, base={"physics": {"reduced_area": 0.9, "capillary": 1.0}}),
        r"^axes\.paper\.eps: the base configuration has no \[paper\] table"),
    "bad_base": (_spec({"paper.eps": [0.01]}, base=PAPER_BASE | {"numerics": {"steps": 3}}),
                 r"^grid point \(paper\.eps = 0\.01\): numerics\.steps: unknown key"),
}


@pytest.mark.parametrize("case", list(BAD_SWEEPS))
def test_bad_sweeps_name_the_field(case):
    data, pattern = BAD_SWEEPS[case]
    with pytest.raises(ConfigError, match=pattern):
        parse_sweep(data)


def test_load_sweep_file_errors(tmp_path):
    with pytest.raises(ConfigError, match="no such sweep file"):
        load_sweep(tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match="malformed TOML"):
        load_sweep(_write(tmp_path / "bad.toml", "[axes\n"))
    spec = load_sweep(_write(tmp_path / "s.toml", SMALL_TOML.format(advection="mean", t_end=10.0)))
    assert spec.name == "small" and spec.batch == 1
    assert spec.axes == {"paper.eps": (0.01, 0.04), "paper.kappa_bar_over_C": (0.8, 1.2, 1.6)}


def test_example_sweep_file():
    spec = load_sweep(Path(__file__).parents[1] / "examples" / "sweeps" / "fig3b_quick.toml")
    assert spec.shape == (4, 6)
    assert spec.axes["paper.kappa_bar_over_C"] == (0.6, 0.8, 1.0, 1.2, 1.4, 1.6)
    assert {c.engine for _, c in spec.points()} == {"theory"}
    assert spec.points()[0][1].numerics.t_end == pytest.approx(4 * np.pi, rel=1e-15)


def test_progress_line():
    assert format_progress(3, 1, 8, width=12) == (
        "[###x........]  4/12 runs: 3 done, 1 failed, 8 remaining")
    assert format_progress(0, 1, 0, width=4) == "[xxxx] 1/1 runs: 0 done, 1 failed, 0 remaining"


def test_summary_stores_every_kind_of_axis_value(tmp_path):
    base = {"engine": "theory", "physics": {"reduced_area": 0.99, "capillary": 0.1}}
    spec = parse_sweep(_spec({
        "numerics.closure": ["area", "paper"],
        "membrane.bending": [[], [{"mode": 2, "amplitude": 0.1}]],
        "numerics.points": [32, 64],
        "numerics.filter": [True],
    }, base=base))
    summary = build_summary(spec, tmp_path)  # no run files yet
    assert summary["numerics.points"].dtype == np.int64
    stiff = '[{"amplitude": 0.1, "mode": 2}]'  # tables and lists are stored as JSON text
    assert list(summary["membrane.bending"].values) == ["[]", "[]", stiff, stiff] * 2
    assert list(summary["numerics.filter"].values) == [True] * 8
    assert set(summary["status"].values) == {"failed: no readable run file"}
    write_summary(summary, tmp_path / "summary.nc")
    xr.testing.assert_identical(read_summary(tmp_path / "summary.nc"), summary)
    grid = as_grid(summary)
    assert grid["status"].shape == (2, 2, 2, 1) == spec.shape
    assert list(grid["numerics.points"].values) == [32, 64]


# --- runs on a cluster -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address="127.0.0.1:0",
    ) as c:
        yield c


@pytest.fixture(scope="module")
def client(cluster):
    with distributed.Client(cluster) as c:
        yield c


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """The 2 x 3 theory sweep, on its own LocalCluster (the default executor)."""
    root = tmp_path_factory.mktemp("small")
    spec = load_sweep(_write(root / "small.toml", SMALL_TOML.format(advection="mean", t_end=10.0)))
    progress = Recorder()
    summary = run_sweep(spec, root / "out", workers=2, progress=progress)
    return spec, root / "out", summary, progress


@pytest.fixture(scope="module")
def slow(tmp_path_factory, cluster):
    """A sweep of longer runs (full advection, ~1 s each) and its uninterrupted summary."""
    root = tmp_path_factory.mktemp("slow")
    path = _write(root / "slow.toml", SMALL_TOML.format(advection="full", t_end=4.0))
    summary = run_sweep(load_sweep(path), root / "reference", scheduler=cluster.scheduler_address)
    return path, summary


def test_small_sweep_matches_direct_runs(small):
    spec, out, summary, progress = small
    points = spec.points()
    ids = [run_id(c) for _, c in points]
    assert len(set(ids)) == 6
    assert _nc_files(out) == sorted(f"{i}.nc" for i in ids)
    assert _leftovers(out) == []
    assert progress.calls[0] == (0, 0, 6) and progress.calls[-1] == (6, 0, 0)
    assert [c[0] for c in progress.calls] == list(range(7))
    assert progress.listening == {"127.0.0.1"}  # scheduler, workers and HTTP: loopback only
    xr.testing.assert_identical(read_summary(out / "summary.nc"), summary)
    assert summary.sizes == {"run": 6}
    assert list(summary["file"].values) == [f"runs/{i}.nc" for i in ids]
    assert list(summary["status"].values) == ["complete"] * 6
    for row, (params, config) in enumerate(points):
        for key, value in params.items():
            assert summary[key].values[row] == value
        direct = run(config)
        expected = classify(direct["time"].values, direct["inclination_angle"].values,
                            direct["deformation"].values, discard=0.2)
        assert summary["regime"].values[row] == expected.regime
        assert summary["min_inclination_angle"].values[row] == expected.min_inclination_angle
        np.testing.assert_equal(summary["period"].values[row], expected.period)
        area = direct["area"].values
        assert summary["area_error"].values[row] == np.max(np.abs(area / area[0] - 1))
        stored = read_trajectory(out / "runs" / f"{ids[row]}.nc")
        assert summary["wall_time"].values[row] == stored.attrs["wall_time"] > 0
    # the grid spans both regimes: swinging at kappa_bar/C = 0.8, tumbling at 1.6
    grid = as_grid(summary)
    assert grid["regime"].dims == ("paper.eps", "paper.kappa_bar_over_C")
    assert list(grid["regime"].sel({"paper.kappa_bar_over_C": 0.8}).values) == ["swinging"] * 2
    assert list(grid["regime"].sel({"paper.kappa_bar_over_C": 1.6}).values) == ["tumbling"] * 2


def test_rerun_skips_complete_runs(small):
    spec, out, summary, _ = small
    before = _mtimes(out)
    progress = Recorder()
    again = run_sweep(spec, out, scheduler="tcp://127.0.0.1:9", progress=progress)
    assert progress.calls == [(6, 0, 0)]  # nothing submitted (the scheduler is never contacted)
    assert _mtimes(out) == before
    xr.testing.assert_identical(again, summary)  # wall_time too: it is read from the files


def test_rerun_recomputes_truncated_and_failed_runs(small, cluster, tmp_path):
    spec, src, summary, _ = small
    out = tmp_path / "out"
    shutil.copytree(src, out)
    ids = [run_id(c) for _, c in spec.points()]
    truncated, failed = run_path(out, ids[1]), run_path(out, ids[4])
    data = truncated.read_bytes()
    truncated.write_bytes(data[: len(data) // 2])
    ds = read_trajectory(failed)
    ds.attrs["status"] = "failed: injected"
    write_trajectory(ds, failed)
    assert not is_complete(truncated) and not is_complete(failed)
    before = _mtimes(out)
    progress = Recorder()
    again = run_sweep(spec, out, scheduler=cluster.scheduler_address, progress=progress)
    assert progress.calls[0] == (4, 0, 2) and progress.calls[-1] == (6, 0, 0)
    after = _mtimes(out)
    changed = {name for name in before if after[name] != before[name]}
    assert changed == {truncated.name, failed.name}
    assert is_complete(truncated) and is_complete(failed)
    xr.testing.assert_identical(_without_wall_time(again), _without_wall_time(summary))
    assert _leftovers(out) == []


BIM_BASE = {
    "engine": "bim",
    "physics": {"reduced_area": 0.9, "capillary": 1.0},
    "membrane": {"bending": [{"mode": 2, "amplitude": 0.3}]},
    "numerics": {"t_end": 0.3, "dt": 0.01, "points": 16},
}


@pytest.mark.parametrize("batch", [1, 3])
def test_a_run_that_raises_fails_alone(cluster, tmp_path, batch):
    # reduced area 1e-4 is below the thinnest ellipse the initial sampler builds (the
    # default initial kind there): the engine raises. With batch = 3 the tasks are
    # [0.9/1, 0.9/4, 0.85/1] and [0.85/4, 1e-4/1, 1e-4/4]; the second raises as a whole,
    # so its members are run again one by one.
    spec = parse_sweep(_spec({"physics.reduced_area": [0.9, 0.85, 1e-4],
                              "physics.viscosity_ratio": [1.0, 4.0]}, base=BIM_BASE,
                             batch=batch))
    progress = Recorder()
    summary = run_sweep(spec, tmp_path, scheduler=cluster.scheduler_address, progress=progress)
    assert progress.calls[0] == (0, 0, 6) and progress.calls[-1] == (4, 2, 0)
    status = list(summary["status"].values)
    assert status[:4] == ["complete"] * 4
    for s in status[4:]:
        assert s.startswith("failed: ValueError: reduced_area 0.0001 is below that of the")
    assert list(summary["regime"].values[4:]) == ["", ""]
    assert np.isnan(summary["min_inclination_angle"].values[4:]).all()
    assert list(summary["regime"].values[:4]) != [""] * 4
    batches = [read_trajectory(tmp_path / f).attrs["batch"] for f in summary["file"].values]
    assert batches == ([3, 3, 3, 1, 1, 1] if batch == 3 else [1] * 6)
    for row, (_, config) in enumerate(spec.points()[:4]):  # as if each had run alone
        direct = run(config)
        stored = read_trajectory(tmp_path / summary["file"].values[row])
        if batch == 1:
            np.testing.assert_array_equal(stored["x"].values, direct["x"].values)
        else:  # a batch shares the error-controlled steps: the same shape to the scheme's
            # error (ALE points sit where the steps put them, so compare the shape)
            for name in ("inclination_angle", "deformation"):
                np.testing.assert_allclose(stored[name].values, direct[name].values, rtol=0,
                                           atol=1e-4)
    # the failed runs are retried by the next invocation (and fail again), the others kept
    progress = Recorder()
    run_sweep(spec, tmp_path, scheduler=cluster.scheduler_address, progress=progress)
    assert progress.calls[0] == (4, 0, 2) and progress.calls[-1] == (4, 2, 0)


def _kill_task_after_its_first_checkpoint(config, tmp_path, wait: float) -> Path:
    """Run one sweep task in a subprocess and SIGKILL it once its checkpoint exists;
    return the run's file path (not written)."""
    target = run_path(tmp_path, run_id(config))
    code = (
        "import sys, json\n"
        "from mcvesicle.sweep.tasks import Task, run_task\n"
        "run_task(Task(*json.loads(sys.argv[1])))\n"
    )
    task = [[config.to_toml()], [str(target)], str(target.with_suffix(".ckpt"))]
    target.parent.mkdir(parents=True)
    proc = subprocess.Popen([sys.executable, "-c", code, json.dumps(task)])
    deadline = time.monotonic() + wait
    while not target.with_suffix(".ckpt").exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert target.with_suffix(".ckpt").exists() and not target.exists()
    return target


def test_killed_bim_task_resumes_from_its_checkpoint(cluster, tmp_path):
    """A BIM task killed mid-run leaves a checkpoint; the next invocation continues from it
    and stores a trajectory bitwise equal to an uninterrupted run."""
    base = {"engine": "bim", "physics": {"reduced_area": 0.9, "capillary": 1.0},
            "numerics": {"t_end": 8.0, "dt": 0.01, "points": 64, "checkpoint_every": 50}}
    spec = parse_sweep(_spec({"physics.viscosity_ratio": [2.0]}, base=base))
    config = spec.points()[0][1]
    target = _kill_task_after_its_first_checkpoint(config, tmp_path, 60)
    summary = run_sweep(spec, tmp_path, scheduler=cluster.scheduler_address)
    assert list(summary["status"].values) == ["complete"]
    direct = run(config)
    stored = read_trajectory(target)
    for name in ("x", "y", "tension", "inclination_angle"):
        np.testing.assert_array_equal(stored[name].values, direct[name].values)
    assert sorted(p.name for p in target.parent.iterdir()) == [target.name]  # no checkpoint


def test_levelset_sweep_resumes_a_killed_run_bitwise(cluster, tmp_path):
    """A level-set sweep on the cluster: a run killed (SIGKILL) mid-way resumes from its
    checkpoint; both runs equal direct runs bit for bit, and no checkpoint is left."""
    base = {"engine": "levelset", "physics": {"reduced_area": 0.9, "capillary": 10.0},
            "initial": {"kind": "ellipse"},
            "numerics": {"t_end": 0.5, "dt": 0.02, "checkpoint_every": 2}}
    spec = parse_sweep(_spec({"physics.viscosity_ratio": [1.0, 2.0]}, base=base))
    config = spec.points()[0][1]
    target = _kill_task_after_its_first_checkpoint(config, tmp_path, 120)
    summary = run_sweep(spec, tmp_path, scheduler=cluster.scheduler_address)
    assert list(summary["status"].values) == ["complete"] * 2
    for row, (_, cfg) in enumerate(spec.points()):
        stored = read_trajectory(tmp_path / summary["file"].values[row])
        direct = run(cfg)
        assert stored.attrs["engine"] == "levelset"
        for name in ("x", "y", "tension", "inclination_angle"):
            np.testing.assert_array_equal(stored[name].values, direct[name].values)
    assert not list(target.parent.glob("*.ckpt"))


def test_worker_killed_mid_sweep(slow, cluster, client, tmp_path):
    path, reference = slow
    before = client.run(os.getpid)
    killed: dict[str, object] = {}

    def kill_once(done: int, failed: int, remaining: int) -> None:
        if done >= 1 and not killed:
            busy = {w: ts for w, ts in client.processing().items() if ts}
            assert busy, "no task is running when the worker is killed"
            worker = sorted(busy)[0]
            killed.update(worker=worker, tasks=list(busy[worker]), remaining=remaining)
            os.kill(before[worker], signal.SIGKILL)

    summary = run_sweep(load_sweep(path), tmp_path, scheduler=cluster.scheduler_address,
                        progress=kill_once)
    assert killed and killed["tasks"] and killed["remaining"] >= 1
    client.wait_for_workers(2, timeout=30)
    assert before[killed["worker"]] not in client.run(os.getpid).values()  # it was replaced
    assert _nc_files(tmp_path) == sorted(f"{run_id(c)}.nc" for _, c in load_sweep(path).points())
    assert _leftovers(tmp_path) == []
    assert list(summary["status"].values) == ["complete"] * 6
    xr.testing.assert_identical(_without_wall_time(summary), _without_wall_time(reference))


def _finished_results(dask_scheduler) -> dict[str, list[str]]:
    """Keys held in memory (finished, not yet gathered) and the workers holding them."""
    return {str(k): [w.address for w in ts.who_has] for k, ts in dask_scheduler.tasks.items()
            if ts.state == "memory"}


def test_finished_result_lost_with_its_worker_is_recomputed(slow, cluster, client, tmp_path):
    """A finished task whose worker dies before its result is gathered is run again.

    Another client is the current one here (the ``client`` fixture's ``with`` block), as in
    a notebook that has a Client open: the sweep's futures must still be waited on by the
    sweep's own client, or gathering the recomputed result fails on a foreign event loop.
    """
    path, reference = slow
    before = client.run(os.getpid)
    killed: dict[str, object] = {}

    def kill_a_holder(done: int, failed: int, remaining: int) -> None:
        if done < 1 or killed or remaining < 1:
            return
        deadline = time.monotonic() + 60
        while not (held := client.run_on_scheduler(_finished_results)):
            assert time.monotonic() < deadline, "no finished result waits to be gathered"
            time.sleep(0.01)
        key, workers = next(iter(held.items()))
        killed.update(key=key, worker=workers[0])
        os.kill(before[workers[0]], signal.SIGKILL)

    summary = run_sweep(load_sweep(path), tmp_path, scheduler=cluster.scheduler_address,
                        progress=kill_a_holder)
    assert killed
    client.wait_for_workers(2, timeout=30)
    assert list(summary["status"].values) == ["complete"] * 6
    xr.testing.assert_identical(_without_wall_time(summary), _without_wall_time(reference))


def test_run_lost_with_its_workers_is_failed_then_retried(slow, cluster, tmp_path):
    """With allowed-failures = 0 a killed worker's task is given up: it is stored as failed."""
    import dask

    path, reference = slow
    text = path.read_text(encoding="utf-8").replace("num = 3", "num = 2")  # 0.8, 1.6
    spec = load_sweep(_write(tmp_path / "two.toml", text.replace("[0.01, 0.04]", "[0.04]")))
    assert spec.shape == (1, 2)
    with (
        dask.config.set({"distributed.scheduler.allowed-failures": 0}),
        distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                 host="127.0.0.1", dashboard_address="127.0.0.1:0") as strict,
        distributed.Client(strict) as client,
    ):
        pid = next(iter(client.run(os.getpid).values()))

        def kill_when_running() -> None:
            while not any(client.processing().values()):
                time.sleep(0.02)
            time.sleep(0.3)
            os.kill(pid, signal.SIGKILL)

        killer = threading.Thread(target=kill_when_running)
        killer.start()
        summary = run_sweep(spec, tmp_path / "out", scheduler=strict.scheduler_address)
        killer.join()
    status = list(summary["status"].values)
    lost = [s for s in status if s != "complete"]
    assert lost and all(s.startswith("failed: KilledWorker: ") for s in lost)
    assert all(s.count("\n") == 0 for s in lost)
    progress = Recorder()
    again = run_sweep(spec, tmp_path / "out", scheduler=cluster.scheduler_address,
                      progress=progress)
    assert progress.calls[0] == (2 - len(lost), 0, len(lost))
    assert progress.calls[-1] == (2, 0, 0)
    rows = [list(reference["file"].values).index(f) for f in again["file"].values]
    assert rows == [3, 5]  # the same runs as in the 2 x 3 sweep: same files, same numbers
    for name in ("status", "regime", "min_inclination_angle", "period", "area_error"):
        np.testing.assert_array_equal(again[name].values, reference[name].values[rows])


def test_cli_killed_and_rerun(slow, tmp_path):
    path, reference = slow
    out = tmp_path / "out"
    command = [*CLI, "sweep", str(path), "--out", str(out), "--workers", "2", "--quiet"]
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "runs").is_dir() and _nc_files(out):
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    assert proc.wait(timeout=30) == -signal.SIGKILL
    kept = _mtimes(out)
    assert 1 <= len(kept) < 6, "the command was not killed in the middle of the sweep"
    time.sleep(1.0)  # let its orphaned workers notice and exit
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert {name: t for name, t in _mtimes(out).items() if name in kept} == kept
    assert len(_nc_files(out)) == 6
    assert _leftovers(out) == []
    summary = read_summary(out / "summary.nc")
    xr.testing.assert_identical(_without_wall_time(summary), _without_wall_time(reference))


def test_cli_on_a_running_scheduler(small, cluster, tmp_path):
    _, _, reference, _ = small
    path = _write(tmp_path / "small.toml", SMALL_TOML.format(advection="mean", t_end=10.0))
    out = tmp_path / "out"
    done = subprocess.run(
        [*CLI, "sweep", str(path), "--out", str(out), "--scheduler", cluster.scheduler_address],
        capture_output=True, text=True, timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "6 runs, 6 complete, 0 failed" in done.stderr
    summary = read_summary(out / "summary.nc")
    xr.testing.assert_identical(_without_wall_time(summary), _without_wall_time(reference))
    assert len(cluster.scheduler_info["workers"]) == 2  # the cluster is left running


def test_cli_failed_runs_and_user_errors(cluster, tmp_path):
    bad = _write(tmp_path / "bad.toml", '[base]\nengine = "theory"\n[axes]\n"paper.eps" = []\n')
    done = subprocess.run([*CLI, "sweep", str(bad), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, timeout=60)
    assert (done.returncode, done.stderr) == (
        2, "error: axes.paper.eps: an axis needs at least one value\n")
    assert not (tmp_path / "o").exists()
    done = subprocess.run([*CLI, "sweep", str(bad), "--out", "o", "--workers", "0"],
                          capture_output=True, text=True, timeout=60)
    assert (done.returncode, done.stderr) == (2, "error: --workers: need at least 1, got 0\n")
    good = _write(tmp_path / "good.toml", SMALL_TOML.format(advection="mean", t_end=10.0))
    done = subprocess.run([*CLI, "sweep", str(good), "--out", str(tmp_path / "o"),
                           "--scheduler", "127.0.0.1"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and done.stderr.startswith("error: scheduler: cannot connect")
    assert done.stderr.count("\n") == 1 and not (tmp_path / "o").exists()
    failing = _write(tmp_path / "failing.toml", """\
[base]
engine = "bim"
[base.physics]
reduced_area = 0.9
capillary = 1.0
[base.numerics]
t_end = 0.1
points = 16
[axes]
"physics.reduced_area" = [0.9, 1e-4]
""")
    done = subprocess.run(
        [*CLI, "sweep", str(failing), "--out", str(tmp_path / "f"), "--scheduler",
         cluster.scheduler_address], capture_output=True, text=True, timeout=60)
    assert done.returncode == 1
    assert "1 complete, 1 failed" in done.stderr and "failed: ValueError" in done.stderr


@pytest.mark.parametrize(("name", "reduced_area", "builder"), [
    ("tumbling_thresholds_ra099", 0.99, "threshold"),
    ("tumbling_thresholds_ra09", 0.9, "threshold"),
    ("tumbling_thresholds_ra08", 0.8, "threshold"),
    ("trembling_map", 0.9, "trembling"),
])
def test_the_study_sweep_files_run_what_the_studies_run(name, reduced_area, builder):
    """Every point of a study's sweep file is one of the study's runs, and every run of the
    study is a point (docs/studies.md: the sweep files reproduce its tables)."""
    from mcvesicle.paper.studies import (
        THRESHOLD_SCAN,
        TREMBLING_RATIOS,
        TREMBLING_SCAN,
        family_config,
    )
    from mcvesicle.parameters import eps_from_reduced_area

    spec = load_sweep(Path(__file__).parents[1] / "examples" / "sweeps" / f"{name}.toml")
    eps = float(eps_from_reduced_area(reduced_area))
    if builder == "threshold":
        keys = [(lam, m, k) for lam in (1.0, 3.0) for m in (2, 3, 4, 5, 6, 8)
                for k in THRESHOLD_SCAN if eps * k < 0.95]
    else:
        keys = [(lam, m, k) for m in (2, 3, 4) for lam in TREMBLING_RATIOS
                for k in TREMBLING_SCAN if eps * k < 0.95]
    study = sorted(run_id(family_config(eps, lam, m, k)) for lam, m, k in keys)
    assert sorted(run_id(config) for _, config in spec.points()) == study
    assert spec.discard == 0.3  # the studies classify over the last 70 %


def test_the_fig6_sweep_file_runs_the_benchmarks_runs():
    from mcvesicle.paper.studies import FIG6_SCAN, fig6_config

    spec = load_sweep(Path(__file__).parents[1] / "examples" / "sweeps" / "fig6_mode4.toml")
    study = sorted(run_id(fig6_config(c, k)) for c in (0.1, 0.3, 1.0, 1.5, 2.0, 2.4)
                   for k in FIG6_SCAN)
    assert sorted(run_id(config) for _, config in spec.points()) == study
