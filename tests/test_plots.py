"""Figures and movies: files that read back, values plotted equal the data, CLI exit codes."""

from __future__ import annotations

import json
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest
import xarray as xr
from matplotlib.collections import QuadMesh
from matplotlib.contour import ContourSet
from PIL import Image
from typer.testing import CliRunner, Result

from mcvesicle.cli import app
from mcvesicle.config import parse_config
from mcvesicle.io import write_trajectory
from mcvesicle.plots import (
    MovieError,
    SummaryError,
    phase_grid,
    plot_angle_histories,
    plot_phase_diagram,
    plot_steady_comparison,
    write_movie,
)
from mcvesicle.plots.movie import ffmpeg_executable, marked_points, render_frames
from mcvesicle.plots.phase import plot_sweep_phase, sweep_axes
from mcvesicle.plots.style import plt
from mcvesicle.simulate import run

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
runner = CliRunner()  # keeps stdout and stderr apart


def paper_run(m: int = 2, t_end: float = 2.0, dt: float = 0.02, k: float = 0.8) -> xr.Dataset:
    table = {"eps": 0.01, "Q": 3.0, "C": 1.0, "kappa_bar_over_C": k, "lambda": 1.0, "M": m}
    return run(
        parse_config({"engine": "theory", "paper": table, "numerics": {"t_end": t_end, "dt": dt}})
    )


@pytest.fixture(scope="module")
def traj() -> xr.Dataset:
    return paper_run()  # 101 frames, t in [0, 2]


@pytest.fixture(scope="module")
def traj_file(traj: xr.Dataset, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_trajectory(traj, tmp_path_factory.mktemp("traj") / "swinging.nc")


EPS = np.array([0.01, 0.05, 0.1, 0.15])
KAPPA = np.array([0.6, 0.8, 1.0, 1.2, 1.4])


def value_at(e: np.ndarray, k: np.ndarray) -> np.ndarray:
    """A synthetic min angle that identifies its grid point: tumbling (-pi/2) above
    kappa = 1.1 - 2 eps, so the regime boundary lies at 1.1 for eps <= 0.05, at 0.9 beyond."""
    return np.where(k > 1.1 - 2 * e + 1e-9, -0.5 * np.pi, 0.01 * np.round(100 * e) + k)


def synthetic_summary(*, as_store: bool = True, failed: tuple[int, ...] = ()) -> xr.Dataset:
    """A sweep summary over eps x kappa_bar/C, rows shuffled, some runs failed.

    ``as_store`` mimics the sweep store (axes as coordinates, JSON ``axes`` attribute);
    otherwise the axes are plain data variables and there is no attribute.
    """
    e, k = (a.ravel() for a in np.meshgrid(EPS, KAPPA, indexing="ij"))
    order = np.random.default_rng(7).permutation(e.size)
    e, k = e[order], k[order]
    phi = value_at(e, k)
    status = np.array(["complete"] * e.size, dtype=object)
    status[list(failed)] = "failed: area drift"
    regime = np.where(phi < -1.0, "tumbling", "swinging").astype(object)
    regime[list(failed)] = ""
    data = {
        "status": ("run", status),
        "regime": ("run", regime),
        "min_inclination_angle": ("run", phi, {"units": "rad"}),
    }
    if as_store:
        coords = {"run": np.arange(e.size), "paper.eps": ("run", e),
                  "paper.kappa_bar_over_C": ("run", k)}
        attrs = {"axes": json.dumps(["paper.eps", "paper.kappa_bar_over_C"])}
        return xr.Dataset(data, coords=coords, attrs=attrs)
    data |= {"paper.eps": ("run", e), "paper.kappa_bar_over_C": ("run", k)}
    return xr.Dataset(data)


# --------------------------------------------------------------------------------------------
# Phase diagram (Fig. 3b)
# --------------------------------------------------------------------------------------------
def test_phase_grid_puts_each_run_at_its_axis_values() -> None:
    summary = synthetic_summary(failed=(2, 9))
    grid = phase_grid(summary, "paper.eps", "paper.kappa_bar_over_C")
    np.testing.assert_array_equal(grid.x, EPS)
    np.testing.assert_array_equal(grid.y, KAPPA)
    assert grid.value.shape == (KAPPA.size, EPS.size)
    ex, ky = np.meshgrid(EPS, KAPPA)  # (ny, nx), value[j, i] at (x[i], y[j])
    expected = value_at(ex, ky)
    bad = set(zip(summary["paper.eps"].values[[2, 9]],
                  summary["paper.kappa_bar_over_C"].values[[2, 9]], strict=True))
    failed = np.array([[(a, b) in bad for a in EPS] for b in KAPPA])
    assert failed.sum() == 2
    np.testing.assert_array_equal(grid.failed, failed)
    np.testing.assert_array_equal(np.isnan(grid.value), failed)
    np.testing.assert_allclose(grid.value[~failed], expected[~failed])
    np.testing.assert_array_equal(grid.tumbling[~failed], (expected < -1)[~failed])
    assert np.all(np.isnan(grid.tumbling[failed]))
    assert not grid.is_full
    # The transposed request transposes the grid.
    swapped = phase_grid(summary, "paper.kappa_bar_over_C", "paper.eps")
    np.testing.assert_array_equal(swapped.value, grid.value.T)


def test_phase_grid_counts_unsettled_and_unclassified_runs_as_unknown() -> None:
    summary = synthetic_summary()
    regime = summary["regime"].values.copy()
    regime[[3, 5]] = ["unsettled", "unclassified"]
    grid = phase_grid(summary.assign(regime=("run", regime)), "paper.eps",
                      "paper.kappa_bar_over_C")
    assert np.isnan(grid.tumbling).sum() == 2 and not grid.failed.any()
    assert not np.isnan(grid.value).any()  # the angle is still plotted


def test_phase_grid_holes_select_and_errors() -> None:
    summary = synthetic_summary().isel(run=slice(1, None))  # one grid point never ran
    grid = phase_grid(summary, "paper.eps", "paper.kappa_bar_over_C")
    assert np.isnan(grid.value).sum() == 1 and not grid.failed.any()
    # A third axis: duplicates at the same (x, y) unless it is fixed with select.
    both = xr.concat(
        [synthetic_summary().assign({"paper.lambda": ("run", np.full(20, lam))})
         for lam in (1.0, 5.0)], dim="run",
    )
    with pytest.raises(SummaryError, match="share the same"):
        phase_grid(both, "paper.eps", "paper.kappa_bar_over_C")
    picked = phase_grid(both, "paper.eps", "paper.kappa_bar_over_C", select={"paper.lambda": 5})
    assert picked.is_full
    with pytest.raises(SummaryError, match=r"no variable 'paper\.nope'"):
        phase_grid(summary, "paper.nope", "paper.eps")
    with pytest.raises(SummaryError, match="different"):
        phase_grid(summary, "paper.eps", "paper.eps")
    with pytest.raises(SummaryError, match="not numeric"):
        phase_grid(summary.assign(name=("run", summary["status"].values)), "name", "paper.eps")


def test_sweep_axes_from_attribute_or_names() -> None:
    assert sweep_axes(synthetic_summary()) == ["paper.eps", "paper.kappa_bar_over_C"]
    assert sweep_axes(synthetic_summary(as_store=False)) == ["paper.eps", "paper.kappa_bar_over_C"]
    spaced = synthetic_summary().assign_attrs(axes="paper.kappa_bar_over_C, paper.eps")
    assert sweep_axes(spaced) == ["paper.kappa_bar_over_C", "paper.eps"]


def _texts(fig: plt.Figure) -> set[str]:
    out = set()
    for ax in fig.axes:
        out |= {ax.get_xlabel(), ax.get_ylabel(), ax.get_title()}
    return out


def test_phase_diagram_full_grid_is_contoured_with_boundary(tmp_path: Path) -> None:
    fig = plot_phase_diagram(synthetic_summary(), "paper.eps", "paper.kappa_bar_over_C")
    ax, cax = fig.axes
    assert ax.get_xlabel() == r"$\epsilon$" and ax.get_ylabel() == r"$\bar\kappa/\mathcal{C}$"
    assert cax.get_ylabel() == r"$\phi_{\min}/\pi$"
    contours = [c for c in ax.collections if isinstance(c, ContourSet)]
    filled = next(c for c in contours if c.filled and len(c.levels) > 2)
    finite = value_at(*np.meshgrid(EPS, KAPPA)) / np.pi
    assert filled.levels[0] <= finite.min() and filled.levels[-1] >= finite.max()
    boundary = [c for c in contours if not c.filled]
    assert len(boundary) == 1 and list(boundary[0].levels) == [0.5]
    # The boundary crosses each eps midway between the last swinging and first tumbling kappa.
    vertices = np.concatenate([p.vertices for p in boundary[0].get_paths()])
    for e, k_mid in zip(EPS, (1.1, 1.1, 0.9, 0.9), strict=True):
        at = np.isclose(vertices[:, 0], e)
        assert at.any()
        np.testing.assert_allclose(vertices[at, 1], k_mid)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["tumbling boundary", "tumbling", "run"]
    out = tmp_path / "phase.png"
    fig.savefig(out)
    plt.close(fig)
    assert out.read_bytes()[:8] == PNG_SIGNATURE


def test_phase_diagram_with_failed_runs_draws_cells() -> None:
    summary = synthetic_summary(failed=(2, 9))
    fig = plot_phase_diagram(summary, "paper.eps", "paper.kappa_bar_over_C")
    ax = fig.axes[0]
    mesh = next(c for c in ax.collections if isinstance(c, QuadMesh))
    grid = phase_grid(summary, "paper.eps", "paper.kappa_bar_over_C")
    shown = np.ma.masked_invalid(grid.value / np.pi)
    np.testing.assert_array_equal(np.ma.getmaskarray(mesh.get_array()).ravel(),
                                  shown.mask.ravel())
    np.testing.assert_allclose(mesh.get_array().compressed(), shown.compressed())
    crosses = next(ln for ln in ax.lines if ln.get_marker() == "x")
    gx, gy = np.meshgrid(grid.x, grid.y)
    np.testing.assert_allclose(crosses.get_xdata(), gx[grid.failed])
    np.testing.assert_allclose(crosses.get_ydata(), gy[grid.failed])
    assert "failed run" in [t.get_text() for t in ax.get_legend().get_texts()]
    plt.close(fig)


def test_plot_sweep_phase_reads_a_directory(tmp_path: Path) -> None:
    synthetic_summary().to_netcdf(tmp_path / "summary.nc", engine="h5netcdf")
    fig = plot_sweep_phase(tmp_path)
    assert fig.axes[0].get_xlabel() == r"$\epsilon$"
    plt.close(fig)
    fig = plot_sweep_phase(tmp_path / "summary.nc", x="paper.kappa_bar_over_C")
    assert fig.axes[0].get_ylabel() == r"$\epsilon$"
    plt.close(fig)
    with pytest.raises(SummaryError, match="not found"):
        plot_sweep_phase(tmp_path / "elsewhere")


# --------------------------------------------------------------------------------------------
# Angle histories (Fig. 6) and the steady comparison (Fig. 2)
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def by_mode() -> dict[int, xr.Dataset]:
    return {m: paper_run(m, t_end=10.0, dt=0.05, k=1.2) for m in (1, 2, 3, 4)}


def test_angle_histories_one_panel(by_mode: dict[int, xr.Dataset], tmp_path: Path) -> None:
    fig = plot_angle_histories(by_mode, title="modes")
    (ax,) = fig.axes
    assert [ln.get_label() for ln in ax.lines] == ["1", "2", "3", "4"]
    for line, m in zip(ax.lines, (1, 2, 3, 4), strict=True):
        np.testing.assert_array_equal(line.get_xdata(), by_mode[m]["time"].values)
        np.testing.assert_allclose(line.get_ydata(), by_mode[m]["inclination_angle"] / np.pi)
    colours = {tuple(np.ravel(line.get_color())) for line in ax.lines}
    assert len(colours) == 4
    assert ax.get_legend().get_title().get_text() == "$M$"
    assert r"inclination angle $\phi/\pi$" in _texts(fig)
    fig.savefig(tmp_path / "fig6.png")
    plt.close(fig)
    assert (tmp_path / "fig6.png").read_bytes()[:8] == PNG_SIGNATURE


def test_angle_histories_grid_folded(by_mode: dict[int, xr.Dataset]) -> None:
    fig = plot_angle_histories(by_mode, layout="grid", fold=True)
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title() for ax in visible] == [f"$M = {m}$" for m in (1, 2, 3, 4)]
    y2 = visible[1].lines[0].get_ydata()
    assert np.nanmin(y2) >= -0.5 and np.nanmax(y2) <= 0.5
    phi2 = by_mode[2]["inclination_angle"].values
    assert phi2[-1] - phi2[0] < -np.pi  # the M = 2 run tumbles ...
    assert np.isnan(y2).any()  # ... so the folded line is broken at the wraps
    ok = np.isfinite(y2)
    np.testing.assert_allclose(np.cos(2 * np.pi * y2[ok]), np.cos(2 * phi2[ok]), atol=1e-12)
    plt.close(fig)
    with pytest.raises(ValueError, match="layout"):
        plot_angle_histories(by_mode, layout="stack")


def test_steady_comparison_plots_the_data(tmp_path: Path) -> None:
    eps = np.array([0.02, 0.05, 0.1, 0.15])
    sim_d = np.array([0.024, 0.061, np.nan, 0.18])  # one failed run
    sim_phi = np.pi * np.array([0.249, 0.245, 0.24, 0.235])
    fine = np.linspace(0.0, 0.15, 31)
    fig = plot_steady_comparison(eps, sim_d, sim_phi, np.sqrt(1.5) * fine,
                                 np.pi * (0.25 - 0.1 * fine), theory_eps=fine)
    ax_d, ax_p = fig.axes
    theory_d, symbols_d = ax_d.lines
    np.testing.assert_allclose(theory_d.get_xdata(), fine)
    np.testing.assert_allclose(theory_d.get_ydata(), np.sqrt(1.5) * fine)
    np.testing.assert_allclose(symbols_d.get_xdata(), eps[[0, 1, 3]])
    np.testing.assert_allclose(symbols_d.get_ydata(), sim_d[[0, 1, 3]])
    np.testing.assert_allclose(ax_p.lines[1].get_ydata(), sim_phi / np.pi)
    assert ax_d.get_xlabel() == r"$\epsilon$" and "D" in ax_d.get_ylabel()
    assert [t.get_text() for t in ax_p.get_legend().get_texts()] == ["theory", "simulation"]
    fig.savefig(tmp_path / "fig2.png")
    plt.close(fig)
    assert (tmp_path / "fig2.png").read_bytes()[:8] == PNG_SIGNATURE
    with pytest.raises(ValueError, match="simulated_D"):
        plot_steady_comparison(eps, sim_d[:2], sim_phi, sim_d, sim_phi)


# --------------------------------------------------------------------------------------------
# Movies (M1-M6)
# --------------------------------------------------------------------------------------------
def test_marked_point_is_nearest_the_material_phase(traj: xr.Dataset) -> None:
    theta = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    x = np.tile(2.0 + np.cos(theta), (4, 1))  # centroid away from the origin
    y = np.tile(-1.0 + np.sin(theta), (4, 1))
    phase = np.array([0.0, 2 * np.pi + 0.9 * theta[3], -theta[1] - 0.01, 13 * np.pi])
    np.testing.assert_array_equal(marked_points(x, y, phase), [0, 3, 15, 8])
    # The theory's points are material: the marked one is the point labelled theta0 = 0.
    assert not marked_points(traj["x"].values, traj["y"].values,
                             traj["material_phase"].values).any()


def test_frames_have_even_size_and_show_the_marker(traj: xr.Dataset) -> None:
    frames = render_frames(traj, every=50, magnify=5.0, title="test")
    shots = list(frames)
    assert len(shots) == 3
    h, w, c = shots[0].shape
    assert c == 3 and h % 2 == 0 and w % 2 == 0 and shots[0].dtype == np.uint8
    red = np.all(np.abs(shots[0].astype(int) - (214, 39, 40)) < 25, axis=-1)
    assert red.sum() > 20  # the marked point (and its legend entry)
    assert not np.array_equal(shots[0], shots[-1])


@pytest.mark.skipif(ffmpeg_executable() is None, reason="no ffmpeg")
def test_mp4_reads_back_with_all_frames(traj: xr.Dataset, tmp_path: Path) -> None:
    fractions: list[float] = []
    out = write_movie(traj, tmp_path / "movies" / "swing.mp4", fps=25, every=5, magnify=8.0,
                      progress=fractions.append)
    assert out == tmp_path / "movies" / "swing.mp4"
    assert out.read_bytes()[4:8] == b"ftyp"
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    count = sum(1 for _ in reader)
    assert count == 21  # 101 saved times, every 5th
    w, h = meta["size"]
    assert (w, h) == (560, 460) and w % 2 == 0 and h % 2 == 0
    assert meta["codec"] == "h264" and meta["pix_fmt"].startswith("yuv420p")
    assert meta["fps"] == 25
    assert fractions[-1] == 1.0 and len(fractions) == 21
    assert sorted(p.name for p in out.parent.iterdir()) == ["swing.mp4"]  # no temporaries


def test_gif_reads_back_with_pillow(traj: xr.Dataset, tmp_path: Path) -> None:
    out = write_movie(traj, tmp_path / "swing.gif", fps=20, every=10)
    assert out.suffix == ".gif" and out.read_bytes()[:6] == b"GIF89a"
    with Image.open(out) as im:
        assert im.n_frames == 11 and im.size == (560, 460)
        assert im.info["duration"] == 50 and im.info["loop"] == 0
        im.seek(10)
        last = np.asarray(im.convert("RGB"))
    assert last.std() > 10  # a picture, not a blank frame


def test_gif_fallback_without_ffmpeg(
    traj: xr.Dataset, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", str(tmp_path / "no-such-ffmpeg"))
    assert ffmpeg_executable() is None
    out = write_movie(traj, tmp_path / "swing.mp4", every=25)
    assert out == tmp_path / "swing.gif" and not (tmp_path / "swing.mp4").exists()
    with Image.open(out) as im:
        assert im.n_frames == 5


def test_failed_render_leaves_nothing(traj: xr.Dataset, tmp_path: Path) -> None:
    old = tmp_path / "keep.mp4"
    old.write_bytes(b"old movie")

    def stop(fraction: float) -> None:
        if fraction > 0.1:
            raise RuntimeError("interrupted")

    for name in ("keep.mp4", "new.gif"):
        with pytest.raises(RuntimeError, match="interrupted"):
            write_movie(traj, tmp_path / name, every=2, progress=stop)
    assert old.read_bytes() == b"old movie"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.mp4"]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"fps": 0}, "fps"), ({"every": 0}, "every"), ({"every": 1.5}, "every"),
     ({"magnify": -1.0}, "magnify")],
)
def test_movie_rejects_bad_arguments(
    traj: xr.Dataset, tmp_path: Path, kwargs: dict[str, float], match: str
) -> None:
    with pytest.raises(MovieError, match=match):
        write_movie(traj, tmp_path / "a.mp4", **kwargs)  # type: ignore[arg-type]
    with pytest.raises(MovieError, match=r"\.mp4 or \.gif"):
        write_movie(traj, tmp_path / "a.avi")
    assert not any(tmp_path.iterdir())


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------
def assert_one_line_error(result: Result, *fragments: str) -> None:
    assert result.exit_code == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), result.stderr
    for fragment in fragments:
        assert fragment in lines[0]


def test_cli_plot_phase(tmp_path: Path, traj_file: Path) -> None:
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    synthetic_summary(failed=(4,)).to_netcdf(sweep / "summary.nc", engine="h5netcdf")
    out = tmp_path / "fig3b.png"
    ok = runner.invoke(app, ["plot", str(sweep), "--kind", "phase", "--out", str(out)])
    assert ok.exit_code == 0, ok.stderr
    assert out.read_bytes()[:8] == PNG_SIGNATURE
    swapped = tmp_path / "swapped.pdf"
    ok = runner.invoke(app, ["plot", str(sweep / "summary.nc"), "--kind", "phase", "-o",
                             str(swapped), "--x", "paper.kappa_bar_over_C", "--y", "paper.eps"])
    assert ok.exit_code == 0 and swapped.read_bytes()[:5] == b"%PDF-"
    bad = tmp_path / "bad.png"
    cases = [
        (["plot", str(sweep), "--kind", "phase", "-o", str(bad), "--x", "paper.Q"], "paper.Q"),
        (["plot", str(traj_file), "--kind", "phase", "-o", str(bad)], "not a sweep summary"),
        (["plot", str(tmp_path / "none"), "--kind", "phase", "-o", str(bad)], "not found"),
        (["plot", str(traj_file), "--kind", "angle", "-o", str(bad), "--x", "paper.eps"],
         "--x"),
    ]
    for args, fragment in cases:
        assert_one_line_error(runner.invoke(app, args), fragment)
    assert not bad.exists()


def test_cli_movie(tmp_path: Path, traj_file: Path) -> None:
    out = tmp_path / "m.gif"
    ok = runner.invoke(app, ["movie", str(traj_file), "--out", str(out), "--every", "20",
                             "--fps", "10", "--magnify", "4"])
    assert ok.exit_code == 0, ok.stderr
    assert ok.stderr.strip() == str(out)
    with Image.open(out) as im:
        assert im.n_frames == 6 and im.info["duration"] == 100
    cases = [
        (["-o", str(tmp_path / "m.avi")], "--out"),
        (["-o", str(tmp_path / "n.mp4"), "--every", "0"], "--every"),
        (["-o", str(tmp_path / "n.mp4"), "--fps", "-3"], "--fps"),
        (["-o", str(tmp_path / "n.mp4"), "--magnify", "0"], "--magnify"),
    ]
    for extra, fragment in cases:
        assert_one_line_error(runner.invoke(app, ["movie", str(traj_file), *extra]), fragment)
    missing = runner.invoke(
        app, ["movie", str(tmp_path / "none.nc"), "-o", str(tmp_path / "n.mp4")]
    )
    assert_one_line_error(missing, "none.nc")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.gif"]


def _sweep(tmp_path: Path, axis: str, values: list) -> Path:
    """A small theory sweep: over M with a bending variation, or over eps of a uniform one."""
    from mcvesicle.sweep import parse_sweep, run_sweep

    variation = {"kappa_bar_over_C": 0.8} if axis == "paper.M" else {"kappa_bar": 0.0}
    base = {"engine": "theory",
            "paper": {"eps": 0.01, "Q": 3.0, "C": 1.0, "lambda": 1.0, **variation},
            "numerics": {"t_end": 2.0, "dt": 0.02}}
    out = tmp_path / axis.replace(".", "_")
    run_sweep(parse_sweep({"base": base, "axes": {axis: values}}), out, workers=1)
    return out


def test_cli_sweep_figures(tmp_path: Path) -> None:
    """histories (Fig. 6) and steady (Fig. 2) kinds from sweep folders, and --theory overlay."""
    from typer.testing import CliRunner

    from mcvesicle.cli import app
    from mcvesicle.plots.sweep_figures import _runs_along

    runner = CliRunner()
    by_m = _sweep(tmp_path, "paper.M", [1, 2, 3])
    by_eps = _sweep(tmp_path, "paper.eps", [0.01, 0.02])
    assert sorted(_runs_along(by_m, "paper.M")) == [1.0, 2.0, 3.0]
    for folder, kind in ((by_m, "histories"), (by_eps, "steady")):
        out = tmp_path / f"{kind}.png"
        result = runner.invoke(app, ["plot", str(folder), "--kind", kind, "--out", str(out)])
        assert result.exit_code == 0, result.stderr
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    wrong = runner.invoke(app, ["plot", str(by_m), "--kind", "steady", "--out",
                                str(tmp_path / "x.png")])
    assert wrong.exit_code == 2 and "not an axis" in wrong.stderr
    assert not (tmp_path / "x.png").exists()
    run_file = next((by_m / "runs").glob("*.nc"))
    overlay = tmp_path / "overlay.png"
    result = runner.invoke(app, ["plot", str(run_file), "--kind", "angle", "--theory",
                                 "--out", str(overlay)])
    assert result.exit_code == 0, result.stderr
