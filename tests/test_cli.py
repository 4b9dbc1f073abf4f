"""Command line: outputs that read back, and user errors as one line with exit status 2."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from mcvesicle.cli import app
from mcvesicle.config import load_config, parse_config
from mcvesicle.io import read_trajectory

runner = CliRunner()  # keeps stdout and stderr apart (typer >= 0.15)

THEORY_TOML = """\
engine = "theory"
[physics]
reduced_area = 0.99865
viscosity_ratio = 1.0
capillary = 0.01
[membrane]
bending = [{mode = 2, amplitude = 0.008, phase = 0.0}]
[numerics]
t_end = 1.0
dt = 0.01
"""
REDUCED_AREA = 0.99865
BIM_TOML = THEORY_TOML.replace('"theory"', '"bim"')

PAPER_TOML = """\
[paper]
eps = 0.01
Q = 3.0
C = 1.0
lambda = 1.0
kappa_bar = 0.8
[numerics]
t_end = 1.0
dt = 0.01
"""

# Each bad file is THEORY_TOML with one line replaced (or a file that does not parse).
BAD_EDITS = {
    "reduced_area_zero": ("reduced_area = 0.99865", "reduced_area = 0.0"),
    "reduced_area_nan": ("reduced_area = 0.99865", "reduced_area = nan"),
    "capillary_inf": ("capillary = 0.01", "capillary = inf"),
    "viscosity_negative": ("viscosity_ratio = 1.0", "viscosity_ratio = -1.0"),
    "bending_negative": ("amplitude = 0.008", "amplitude = 1.2"),
    "unknown_key": ("dt = 0.01", "dt = 0.01\nsteps = 4"),
    "dt_exceeds_t_end": ("dt = 0.01", "dt = 2.0"),
    "points_odd": ("dt = 0.01", "dt = 0.01\npoints = 63"),
    "string_for_float": ("capillary = 0.01", 'capillary = "0.01"'),
    "extensional_theory": ("capillary = 0.01", 'capillary = 0.01\nflow = "extensional"'),
    "malformed": ("[numerics]", "[numerics"),
}


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def assert_user_error(exit_code: int, stdout: str, stderr: str, *needles: str) -> None:
    """Exit status 2, nothing on stdout, exactly one stderr line 'error: ...', no traceback."""
    assert exit_code == 2, (exit_code, stdout, stderr)
    assert stdout == ""
    lines = stderr.splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("error: ")
    assert "Traceback" not in stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


@pytest.fixture(scope="module")
def trajectory(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short theory run written by ``mcvesicle simulate``."""
    folder = tmp_path_factory.mktemp("run")
    config = write(folder / "theory.toml", THEORY_TOML)
    out = folder / "theory.nc"
    result = runner.invoke(app, ["simulate", str(config), "--out", str(out), "--quiet"])
    assert result.exit_code == 0, result.stderr
    return out


def test_simulate_writes_a_complete_readable_trajectory(trajectory: Path, tmp_path: Path) -> None:
    ds = read_trajectory(trajectory)
    assert ds.attrs["status"] == "complete"
    assert ds.attrs["engine"] == "theory"
    assert np.max(np.abs(ds["reduced_area"].values - REDUCED_AREA)) <= 1e-9
    # Output every dt = 0.01 from 0 to t_end = 1 (strain units).
    time = ds["time"].values
    assert time.size == 101
    assert np.max(np.abs(time - np.linspace(0.0, 1.0, 101))) <= 1e-12
    # The stored configuration is the canonical form of the input file.
    config = write(tmp_path / "theory.toml", THEORY_TOML)
    assert parse_config(tomllib.loads(ds.attrs["config"])) == load_config(config)
    # Length 2 pi (lengths by a = L / (2 pi)).
    assert np.max(np.abs(ds["length"].values - 2 * np.pi)) <= 1e-9


def test_config_expand_prints_canonical_toml(tmp_path: Path) -> None:
    path = write(tmp_path / "paper.toml", PAPER_TOML)
    result = runner.invoke(app, ["config", "expand", str(path)])
    assert result.exit_code == 0, result.stderr
    data = tomllib.loads(result.stdout)
    assert "paper" not in data
    config = parse_config(data)
    assert config == load_config(path)
    assert config.physics.reduced_area == pytest.approx(1 - 1.5 * (0.01 * 3.0) ** 2, rel=1e-15)
    assert config.physics.capillary == pytest.approx(0.01, rel=1e-15)
    assert config.membrane.bending[0].amplitude == pytest.approx(0.008, rel=1e-15)
    # Expanding the expansion changes nothing.
    again = runner.invoke(app, ["config", "expand", str(write(tmp_path / "c.toml", result.stdout))])
    assert again.exit_code == 0 and again.stdout == result.stdout


@pytest.mark.parametrize("case", sorted(BAD_EDITS))
def test_bad_config_is_one_error_line_and_no_file(case: str, tmp_path: Path) -> None:
    old, new = BAD_EDITS[case]
    assert old in THEORY_TOML
    path = write(tmp_path / "bad.toml", THEORY_TOML.replace(old, new))
    out = tmp_path / "out.nc"
    result = runner.invoke(app, ["simulate", str(path), "--out", str(out)])
    assert_user_error(result.exit_code, result.stdout, result.stderr)
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]  # no stray temp files
    # config expand reports the same single line.
    expand = runner.invoke(app, ["config", "expand", str(path)])
    assert_user_error(expand.exit_code, expand.stdout, expand.stderr)
    assert expand.stderr == result.stderr


def test_bad_config_messages_name_the_field(tmp_path: Path) -> None:
    cases = {
        "reduced_area_nan": ("physics.reduced_area", "finite"),
        "unknown_key": ("numerics.steps", "unknown key"),
        "string_for_float": ("physics.capillary", "number"),
        "malformed": ("bad.toml", "malformed TOML"),
    }
    for case, needles in cases.items():
        old, new = BAD_EDITS[case]
        path = write(tmp_path / "bad.toml", THEORY_TOML.replace(old, new))
        result = runner.invoke(app, ["simulate", str(path), "-o", str(tmp_path / "o.nc")])
        assert_user_error(result.exit_code, result.stdout, result.stderr, *needles)


def test_missing_config_file(tmp_path: Path) -> None:
    out = tmp_path / "out.nc"
    result = runner.invoke(app, ["simulate", str(tmp_path / "nope.toml"), "--out", str(out)])
    assert_user_error(result.exit_code, result.stdout, result.stderr, "nope.toml", "no such")
    assert not out.exists()


def test_out_with_wrong_suffix(tmp_path: Path) -> None:
    config = write(tmp_path / "theory.toml", THEORY_TOML)
    out = tmp_path / "run.txt"
    result = runner.invoke(app, ["simulate", str(config), "--out", str(out)])
    assert_user_error(result.exit_code, result.stdout, result.stderr, "--out", ".nc")
    assert not out.exists()


def test_simulate_bim_writes_a_trajectory(tmp_path: Path) -> None:
    text = BIM_TOML.replace("t_end = 1.0", "t_end = 0.1")
    config = write(tmp_path / "bim.toml", text + "points = 32\n")
    out = tmp_path / "bim.nc"
    result = runner.invoke(app, ["simulate", str(config), "--out", str(out), "-q"])
    assert result.exit_code == 0, result.stderr
    ds = read_trajectory(out)
    assert ds.attrs["engine"] == "bim" and ds.attrs["status"] == "complete"
    assert ds.sizes["point"] == 32 and ds.sizes["time"] == 11
    assert abs(float(ds["reduced_area"][0]) - REDUCED_AREA) < 1e-9
    assert not (tmp_path / "bim.nc.ckpt").exists()  # removed once the trajectory is written
    # --quiet drops the progress bar, not the summary line
    assert result.stderr.splitlines()[-1].startswith(f"{out}: complete, 11 frames, ")


def test_resume_from_a_damaged_checkpoint_starts_afresh(tmp_path: Path) -> None:
    """A checkpoint cut in half: one line, a fresh start, the uninterrupted run's result; a
    checkpoint of another engine: exit 2 naming the file."""
    from mcvesicle.simulate import run

    text = BIM_TOML.replace("t_end = 1.0", "t_end = 0.2") + "points = 32\ncheckpoint_every = 5\n"
    config = write(tmp_path / "bim.toml", text)
    out, ckpt = tmp_path / "cut.nc", tmp_path / "cut.nc.ckpt"
    run(load_config(config), checkpoint=ckpt)  # leaves its last checkpoint behind
    data = ckpt.read_bytes()
    ckpt.write_bytes(data[: len(data) // 2])
    resumed = runner.invoke(app, ["simulate", str(config), "--out", str(out), "--resume"])
    assert resumed.exit_code == 0, resumed.stderr
    lines = resumed.stderr.splitlines()
    assert len(lines) == 2 and "Traceback" not in resumed.stderr
    assert lines[0].startswith(f"checkpoint {ckpt} is damaged (")
    assert lines[0].endswith("): starting from t = 0")
    straight = tmp_path / "straight.nc"
    assert runner.invoke(app, ["simulate", str(config), "--out", str(straight)]).exit_code == 0
    a, b = read_trajectory(out), read_trajectory(straight)
    for name in ("x", "y", "tension", "inclination_angle"):
        assert np.array_equal(a[name].values, b[name].values, equal_nan=True)
    with open(ckpt, "wb") as fh:  # a readable file, but not this engine's
        np.savez(fh, u=np.zeros((2, 2)))
    foreign = runner.invoke(app, ["simulate", str(config), "--out", str(out), "--resume"])
    assert_user_error(foreign.exit_code, foreign.stdout, foreign.stderr, str(ckpt),
                      "not a boundary-integral run's")


def test_simulate_says_when_n_was_refined(tmp_path: Path) -> None:
    config = write(tmp_path / "coarse.toml", """engine = "bim"
[physics]
reduced_area = 0.7
capillary = 1.0
[numerics]
points = 16
max_points = 32
t_end = 1.5
""")
    out = tmp_path / "coarse.nc"
    result = runner.invoke(app, ["simulate", str(config), "--out", str(out)])
    assert result.exit_code == 0, result.stderr
    assert "N refined 16 -> 32" in result.stderr.splitlines()[-1]
    assert read_trajectory(out).sizes["point"] == 32
    held = write(tmp_path / "held.toml", config.read_text().replace("max_points = 32",
                                                                   "max_points = 16"))
    result = runner.invoke(app, ["simulate", str(held), "--out", str(tmp_path / "held.nc")])
    assert result.exit_code == 0, result.stderr  # complete, and it says N is too small
    assert "unresolved at N 16 from t = 1" in result.stderr.splitlines()[-1]
    assert "raise numerics.max_points" in result.stderr.splitlines()[-1]


@pytest.mark.parametrize(("reduced_area", "extra", "needles"), [
    ("1.0", "", ("reduced_area", "circle")),  # an exact circle
    ("0.5", '[initial]\nkind = "modes"\n', ("initial.kind", "ellipse")),  # unreachable shape
])
def test_simulate_bim_refuses_an_impossible_shape_up_front(
        reduced_area: str, extra: str, needles: tuple[str, ...], tmp_path: Path) -> None:
    config = write(tmp_path / "shape.toml", BIM_TOML.replace("0.99865", reduced_area) + extra)
    out = tmp_path / "shape.nc"
    result = runner.invoke(app, ["simulate", str(config), "--out", str(out)])
    assert_user_error(result.exit_code, result.stdout, result.stderr, *needles)
    assert not out.exists()


def test_theory_of_an_elongated_ellipse_runs_and_warns_once(tmp_path: Path) -> None:
    text = BIM_TOML.replace("0.99865", "0.7") + '[initial]\nkind = "ellipse"\n'
    config = write(tmp_path / "ellipse.toml", text)
    out = tmp_path / "theory.nc"
    result = runner.invoke(app, ["theory", str(config), "--out", str(out), "-q"])
    assert result.exit_code == 0, result.stderr
    warnings = [line for line in result.stderr.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1 and "nearly circular" in warnings[0]
    assert read_trajectory(out).attrs["status"] == "complete"


def test_theory_command_runs_a_bim_config(tmp_path: Path) -> None:
    config = write(tmp_path / "bim.toml", BIM_TOML)
    out = tmp_path / "theory.nc"
    result = runner.invoke(app, ["theory", str(config), "--out", str(out), "-q"])
    assert result.exit_code == 0, result.stderr
    ds = read_trajectory(out)
    assert ds.attrs["status"] == "complete" and ds.attrs["engine"] == "theory"
    assert tomllib.loads(ds.attrs["config"])["engine"] == "theory"
    assert np.max(np.abs(ds["reduced_area"].values - REDUCED_AREA)) <= 1e-9


PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("kind", ["angle", "snapshots"])
def test_plot_writes_png(trajectory: Path, tmp_path: Path, kind: str) -> None:
    out = tmp_path / "figures" / f"{kind}.png"
    result = runner.invoke(app, ["plot", str(trajectory), "--out", str(out), "--kind", kind])
    assert result.exit_code == 0, result.stderr
    data = out.read_bytes()
    assert data[:8] == PNG_SIGNATURE
    assert len(data) > 1000  # more than an empty header
    assert result.stderr.strip() == str(out)


def test_a_failed_run_is_marked_in_its_figures(trajectory: Path) -> None:
    from mcvesicle.plots import plot_deformation, plot_inclination, plot_snapshots

    ds = read_trajectory(trajectory)
    ds.attrs["status"] = "failed: area error 0.02 exceeds numerics.area_tol at t = 1.005"
    for plot in (plot_inclination, plot_deformation):
        ax = plot([ds], ["run"]).axes[0]
        assert [t.get_text() for t in ax.get_legend().get_texts()] == ["run (failed at t = 1)"]
        cross = [line for line in ax.get_lines() if line.get_marker() == "x"]
        assert len(cross) == 1 and cross[0].get_xdata()[0] == ds["time"].values[-1]
    title = plot_snapshots(ds, [0.0, 1.0])._suptitle
    assert title is not None and title.get_text() == "(run failed at t = 1)"
    ds.attrs["status"] = "complete"
    assert [t.get_text() for t in plot_inclination([ds], ["run"]).axes[0].get_legend(
        ).get_texts()] == ["run"]


def test_help_shows_table_names(tmp_path: Path) -> None:
    result = runner.invoke(app, ["config", "expand", "--help"])
    assert result.exit_code == 0 and "with a [paper] table expanded" in " ".join(
        result.stdout.split())


def test_plot_user_errors(trajectory: Path, tmp_path: Path) -> None:
    bad_suffix = runner.invoke(app, ["plot", str(trajectory), "--out", str(tmp_path / "a.jpg")])
    assert_user_error(bad_suffix.exit_code, bad_suffix.stdout, bad_suffix.stderr, "--out")
    bad_kind = runner.invoke(
        app, ["plot", str(trajectory), "-o", str(tmp_path / "a.png"), "--kind", "pie"]
    )
    assert_user_error(bad_kind.exit_code, bad_kind.stdout, bad_kind.stderr, "--kind", "pie")
    missing = runner.invoke(app, ["plot", str(tmp_path / "none.nc"), "-o", str(tmp_path / "b.png")])
    assert_user_error(missing.exit_code, missing.stdout, missing.stderr, "none.nc")
    assert not any(p.suffix in (".png", ".jpg") for p in tmp_path.iterdir())


# --------------------------------------------------------------------------------------------
# A real process: `python -m mcvesicle`, with real stderr
# --------------------------------------------------------------------------------------------
def run_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "mcvesicle", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def test_process_bad_config(tmp_path: Path) -> None:
    old, new = BAD_EDITS["reduced_area_nan"]
    write(tmp_path / "bad.toml", THEORY_TOML.replace(old, new))
    proc = run_cli("simulate", "bad.toml", "--out", "out.nc", cwd=tmp_path)
    assert_user_error(
        proc.returncode, proc.stdout, proc.stderr, "physics.reduced_area", "finite number"
    )
    assert not (tmp_path / "out.nc").exists()


def test_process_version_and_expand(tmp_path: Path) -> None:
    from mcvesicle import __version__

    proc = run_cli("--version", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stdout.strip() == f"mcvesicle {__version__}"
    write(tmp_path / "paper.toml", PAPER_TOML)
    proc = run_cli("config", "expand", "paper.toml", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert parse_config(tomllib.loads(proc.stdout)) == load_config(tmp_path / "paper.toml")


def test_killed_bim_run_resumes_bitwise(tmp_path: Path) -> None:
    """SIGKILL mid-run, then the same command with --resume: the final state equals that of
    an uninterrupted run, bit for bit."""
    import os
    import signal
    import time

    text = BIM_TOML.replace("t_end = 1.0", "t_end = 3.0")
    config = write(tmp_path / "bim.toml", text + "points = 32\ncheckpoint_every = 40\n")
    out = tmp_path / "killed.nc"
    ckpt = tmp_path / "killed.nc.ckpt"
    cmd = [sys.executable, "-m", "mcvesicle", "simulate", str(config), "--out", str(out), "-q"]
    proc = subprocess.Popen(cmd)
    deadline = time.monotonic() + 60
    while not ckpt.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
    time.sleep(0.1)
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert ckpt.exists() and not out.exists(), "the run finished before it could be killed"
    resumed = subprocess.run([*cmd, "--resume"], capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    straight = tmp_path / "straight.nc"
    done = subprocess.run([sys.executable, "-m", "mcvesicle", "simulate", str(config),
                           "--out", str(straight), "-q"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    a, b = read_trajectory(out), read_trajectory(straight)
    for name in ("x", "y", "tension", "inclination_angle"):
        assert np.array_equal(a[name].values, b[name].values, equal_nan=True)
    assert not ckpt.exists()
