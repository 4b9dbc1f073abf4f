"""Command line: ``mcvesicle simulate | theory | config expand | plot | movie | sweep |
infer | reproduce | demo | bench``.

Every user error (bad configuration, missing file, unavailable engine) is one line on
standard error and exit status 2; nothing is written in that case.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from . import __version__
from .errors import McvesicleError

if TYPE_CHECKING:
    import xarray as xr

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help text is plain: "[paper]" is a table name, not markup
    help="Two-dimensional multicomponent vesicles in viscous flow.",
)
config_app = typer.Typer(no_args_is_help=True, rich_markup_mode=None,
                         help="Inspect configurations.")
app.add_typer(config_app, name="config")


def _fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(2)


@contextmanager
def _user_errors() -> Iterator[None]:
    try:
        yield
    except McvesicleError as err:
        _fail(str(err))


@contextmanager
def _progress(label: str, quiet: bool) -> Iterator[Callable[[float], None]]:
    """A progress bar on a terminal; silent when piped or ``--quiet``."""
    if quiet or not sys.stderr.isatty():
        yield lambda fraction: None
        return
    with typer.progressbar(length=1000, label=label, file=sys.stderr) as bar:
        done = [0]

        def update(fraction: float) -> None:
            target = int(1000 * min(max(fraction, 0.0), 1.0))
            bar.update(target - done[0])
            done[0] = target

        yield update


def _check_out(out: Path, suffix: str) -> None:
    if out.suffix != suffix:
        _fail(f"--out: expected a file name ending in {suffix}, got '{out}'")


OutNc = Annotated[Path, typer.Option("--out", "-o", help="Trajectory file to write (.nc).")]
Quiet = Annotated[bool, typer.Option("--quiet", "-q",
                                     help="No progress bar or notes; the summary line stays.")]


def _simulate(
    config_path: Path, out: Path, quiet: bool, engine: str | None, resume: bool = False
) -> None:
    from .config import load_config
    from .io import write_trajectory
    from .simulate import run

    _check_out(out, ".nc")
    with _user_errors():
        config = load_config(config_path)
        if engine is not None and config.engine != engine:
            config = config.replace({"engine": engine})
        start = time.perf_counter()
        checkpoint = out.with_name(out.name + ".ckpt")
        if config.engine == "theory":
            from .engines.theory import regime_warning

            warning = regime_warning(config)
            if warning is not None:
                typer.echo(warning, err=True)
        if resume and not checkpoint.is_file() and not quiet:
            typer.echo(f"no checkpoint {checkpoint}: starting from t = 0", err=True)
        with _progress(f"{config.engine} {config_path.name}", quiet) as progress:
            ds = run(config, progress=progress, checkpoint=checkpoint, resume=resume,
                     notify=lambda line: typer.echo(line, err=True))
        write_trajectory(ds, out)
        checkpoint.unlink(missing_ok=True)
    status = ds.attrs["status"]
    refined = ""
    if "points" in ds and ds["points"].values[0] != ds["points"].values[-1]:
        refined = (f", N refined {ds['points'].values[0]:.0f} -> "
                   f"{ds['points'].values[-1]:.0f}")
    if "unresolved_from" in ds.attrs:
        refined += (f", unresolved at N {ds.sizes['point']} from t = "
                    f"{ds.attrs['unresolved_from']:.4g} (raise numerics.max_points)")
    if "ended" in ds.attrs:
        refined += f", ended {ds.attrs['ended']}"
    typer.echo(f"{out}: {status}, {ds.sizes['time']} frames{refined}, "
               f"{time.perf_counter() - start:.2f} s", err=True)
    if status != "complete":
        raise typer.Exit(1)


Resume = Annotated[
    bool, typer.Option("--resume", help="Continue from the checkpoint FILE.nc.ckpt if present.")
]


@app.command()
def simulate(config: Path, out: OutNc, quiet: Quiet = False, resume: Resume = False) -> None:
    """Run CONFIG with the engine it names and write its trajectory.

    A boundary-integral or level-set run saves a checkpoint beside the output as it goes
    (every numerics.checkpoint_every steps); after a kill, the same command with --resume
    continues from it.
    """
    _simulate(config, out, quiet, None, resume)


@app.command()
def theory(config: Path, out: OutNc, quiet: Quiet = False) -> None:
    """Run CONFIG through the reduced-order theory, whatever its engine key says."""
    _simulate(config, out, quiet, "theory")


@config_app.command("expand")
def config_expand(config: Path) -> None:
    """Print the canonical (physical) form of CONFIG, with a [paper] table expanded."""
    from .config import load_config

    with _user_errors():
        typer.echo(load_config(config).to_toml(), nl=False)


def _theory_of(ds: xr.Dataset) -> xr.Dataset:
    """The theory engine's run of a trajectory's own configuration."""
    import tomllib

    from .config import parse_config
    from .simulate import run

    return run(parse_config(tomllib.loads(ds.attrs["config"])).replace({"engine": "theory"}))


@app.command()
def plot(
    trajectory: Annotated[
        Path,
        typer.Argument(help="Trajectory FILE.nc; for phase, histories, steady a sweep DIR."),
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="Figure to write (.png or .pdf).")],
    kind: Annotated[
        str, typer.Option(help="angle | deformation | snapshots | viscosity | phase | "
                               "histories | steady")
    ] = "angle",
    x: Annotated[
        str | None,
        typer.Option("--x", help="phase: horizontal axis (default: first); histories: the M "
                     "axis (paper.M); steady: the eps axis (paper.eps)."),
    ] = None,
    y: Annotated[
        str | None, typer.Option("--y", help="phase: vertical sweep axis (default: second).")
    ] = None,
    value: Annotated[
        str, typer.Option("--value", help="phase: summary variable to colour by.")
    ] = "min_inclination_angle",
    theory: Annotated[
        bool, typer.Option("--theory", help="angle: overlay the theory for the same config.")
    ] = False,
) -> None:
    """Plot a trajectory file, or a sweep folder (phase diagram, Fig. 6, Fig. 2).

    A suspension's file gives one curve per vesicle (angle, deformation), every vesicle and
    the walls (snapshots), and the suspension's viscosity (viscosity).
    """
    from .io import read_trajectory, vesicles_of
    from .plots import (
        plot_deformation,
        plot_inclination,
        plot_snapshots,
        plot_suspension_snapshots,
        plot_viscosity,
    )
    from .plots.phase import plot_sweep_phase
    from .plots.style import plt
    from .plots.sweep_figures import plot_sweep_histories, plot_sweep_steady

    kinds = ("angle", "deformation", "snapshots", "viscosity", "phase", "histories", "steady")
    if kind not in kinds:
        _fail(f"--kind: expected one of {', '.join(kinds)}, got '{kind}'")
    if out.suffix not in (".png", ".pdf", ".svg"):
        _fail(f"--out: expected a .png, .pdf or .svg file, got '{out}'")
    if kind not in ("phase", "histories", "steady") and (x is not None or y is not None):
        _fail("--x/--y: only for --kind phase, histories or steady")
    if theory and kind != "angle":
        _fail("--theory: only for --kind angle")
    with _user_errors():
        if kind == "phase":
            fig = plot_sweep_phase(trajectory, x, y, value)
        elif kind == "histories":
            fig = plot_sweep_histories(trajectory, x or "paper.M")
        elif kind == "steady":
            fig = plot_sweep_steady(trajectory, x or "paper.eps")
        else:
            ds = read_trajectory(trajectory)
            members = vesicles_of(ds)
            labels = ([trajectory.stem] if "vesicle" not in ds.dims else
                      [f"vesicle {i}" if len(members) <= 8 else "" for i in range(len(members))])
            t = ds["time"].values
            fractions = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)
            times = [t[0] + f * (t[-1] - t[0]) for f in fractions]
            if theory and "vesicle" in ds.dims:
                _fail("--theory: only for one vesicle's trajectory")
            if kind == "angle" and theory:
                fig = plot_inclination([ds, _theory_of(ds)],
                                       [f"{trajectory.stem} ({ds.attrs['engine']})", "theory"],
                                       styles=["o", "-"])
            elif kind == "angle":
                fig = plot_inclination(members, labels)
            elif kind == "deformation":
                fig = plot_deformation(members, labels)
            elif kind == "viscosity":
                try:
                    fig = plot_viscosity(ds)
                except ValueError as err:
                    _fail(f"--kind viscosity: {err}")
            elif "vesicle" in ds.dims:
                fig = plot_suspension_snapshots(ds, times)
            else:
                fig = plot_snapshots(ds, times)
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out)
        plt.close(fig)
    typer.echo(str(out), err=True)


@app.command()
def movie(
    trajectory: Annotated[Path, typer.Argument(help="Trajectory file (.nc).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Movie to write (.mp4 or .gif).")],
    fps: Annotated[float, typer.Option(help="Frames per second.")] = 20.0,
    every: Annotated[int, typer.Option(help="Use every n-th saved time.")] = 1,
    magnify: Annotated[
        float, typer.Option(help="Magnify the radius deviation from 1 (nearly round shapes).")
    ] = 1.0,
    title: Annotated[str | None, typer.Option(help="Title above the frames.")] = None,
    quiet: Quiet = False,
) -> None:
    """Render a trajectory as a movie: membrane coloured by B/<B>, a marked material point.

    An .mp4 needs ffmpeg (from imageio-ffmpeg); without it a .gif is written beside it.
    """
    from .io import read_trajectory
    from .plots.movie import MOVIE_SUFFIXES, write_movie

    if out.suffix.lower() not in MOVIE_SUFFIXES:
        _fail(f"--out: expected a .mp4 or .gif file, got '{out}'")
    if not fps > 0 or fps == float("inf"):
        _fail(f"--fps: must be a positive number, got {fps}")
    if every < 1:
        _fail(f"--every: must be at least 1, got {every}")
    if not magnify > 0 or magnify == float("inf"):
        _fail(f"--magnify: must be a positive number, got {magnify}")
    with _user_errors():
        ds = read_trajectory(trajectory)
        with _progress(f"movie {out.name}", quiet) as progress:
            written = write_movie(ds, out, fps=fps, every=every, magnify=magnify, title=title,
                                  progress=progress)
    note = "" if written.suffix == out.suffix else " (no ffmpeg found: wrote a GIF instead)"
    typer.echo(f"{written}{note}", err=True)


OutDir = Annotated[Path, typer.Option("--out", "-o", help="Folder for the results.")]


@app.command()
def reproduce(
    out: OutDir = Path("results"),
    quick: Annotated[bool, typer.Option("--quick", help="Coarser, a few minutes.")] = False,
) -> None:
    """Recompute every figure of the paper (theory and simulation) and write report.html."""
    from .paper.reproduce import reproduce as build

    errata = Path(__file__).resolve().parents[2] / "docs" / "errata.md"
    with _user_errors():
        start = time.perf_counter()
        report = build(out, quick=quick, errata=errata,
                       progress=lambda message: typer.echo(message + " ...", err=True))
    typer.echo(f"{report} ({time.perf_counter() - start:.0f} s)")


@app.command()
def demo(out: OutDir = Path("results")) -> None:
    """The main job: the paper reproduced in quick mode (reproduce --quick)."""
    reproduce(out=out, quick=True)


@app.command()
def bench(
    out: Annotated[Path | None, typer.Option("--out", help="Also write the table here.")] = None,
) -> None:
    """Measure the engines' speed on this machine and print a Markdown table."""
    from .bench import run_benchmarks

    table = run_benchmarks()
    typer.echo(table)
    if out is not None:
        out.write_text(table + "\n", encoding="utf-8")


@app.command()
def infer(
    data: Annotated[Path, typer.Argument(metavar="DATA", help="CSV (time, then "
                                         "inclination_angle or pressure or both[, "
                                         "deformation]) or a trajectory (.nc).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Fit to write (.json); the plot "
                                      "goes beside it (.png).")],
    shear_rate: Annotated[float | None, typer.Option(
        "--shear-rate", help="Shear rate (1/s): the CSV time is then in seconds.")] = None,
    time_unit: Annotated[str | None, typer.Option(
        "--time-unit", help="CSV time in 'seconds' or 'strain' (default: seconds if "
        "--shear-rate is given, else strain).")] = None,
    viscosity_ratio: Annotated[float | None, typer.Option(
        "--viscosity-ratio", help="lambda, if known (else fitted).")] = None,
    model: Annotated[str, typer.Option(
        "--model", help="auto (theory, then full simulations if needed), theory or bim.")
    ] = "auto",
    c: Annotated[float, typer.Option("--C", help="The paper's C = Ca/eps for the full "
                                     "simulations.")] = 1.0,
    h0: Annotated[float, typer.Option("--H0", help="Mean spontaneous curvature a H~ (for "
                                      "the spontaneous-curvature twin).")] = 0.0,
    radius: Annotated[float | None, typer.Option(
        "--radius", help="Vesicle size a = L/(2 pi) in m (with --viscosity, --shear-rate: "
        "the bending contrast in J and kT).")] = None,
    viscosity: Annotated[float | None, typer.Option(
        "--viscosity", help="Outer viscosity in Pa s.")] = None,
    temperature: Annotated[float, typer.Option("--temperature", help="For k_B T, in K.")
                           ] = 296.0,
    probe: Annotated[tuple[float, float] | None, typer.Option(
        "--probe", metavar="X Y", help="Where the pressure was measured, from the vesicle's "
        "centre in units of a (x along the flow); needed with a pressure series.")] = None,
    bim_points: Annotated[int, typer.Option(
        "--bim-points", help="Points of the full simulations (even, >= 16).")] = 32,
    bim_dt: Annotated[float | None, typer.Option(
        "--bim-dt", help="Their time step (strain; default 0.01, 0.0025 with a pressure "
        "series).")] = None,
    quiet: Quiet = False,
) -> None:
    """Infer the membrane's material variation from an inclination-angle or pressure
    series."""
    import io
    import json

    from .inference.data import read_observation
    from .inference.fit import Options
    from .inference.fit import infer as run_inference
    from .inference.models import BimResolution
    from .io import write_bytes_atomically
    from .plots.inference import plot_fit

    _check_out(out, ".json")
    unit = time_unit or ("seconds" if shear_rate is not None else "strain")
    if unit not in ("seconds", "strain"):
        _fail(f"--time-unit: expected 'seconds' or 'strain', got '{unit}'")
    if model not in ("auto", "theory", "bim"):
        _fail(f"--model: expected auto, theory or bim, got '{model}'")
    for name, value in (("--shear-rate", shear_rate), ("--viscosity-ratio", viscosity_ratio),
                        ("--C", c), ("--radius", radius), ("--viscosity", viscosity),
                        ("--temperature", temperature)):
        if value is not None and not value > 0:
            _fail(f"{name}: must be > 0, got {value}")
    if bim_points < 16 or bim_points % 2:
        _fail(f"--bim-points: must be even and >= 16, got {bim_points}")
    if bim_dt is not None and not 0 < bim_dt <= 0.1:
        _fail(f"--bim-dt: must lie in (0, 0.1], got {bim_dt}")
    physical = (radius, viscosity, shear_rate)
    if (radius is not None or viscosity is not None) and None in physical:
        _fail("give --radius, --viscosity and --shear-rate together for the bending "
              "contrast in physical units")
    with _user_errors():
        obs = read_observation(data, shear_rate, unit, probe)  # type: ignore[arg-type]
        default = Options().resolution_for(obs)  # the step depends on the series
        resolution = BimResolution(bim_points, bim_dt if bim_dt is not None else default.dt)
        options = Options(viscosity_ratio=viscosity_ratio, model=model,  # type: ignore[arg-type]
                          c=c, h0=h0, resolution=resolution)
        start = time.perf_counter()

        def say(message: str) -> None:
            if not quiet:
                typer.echo(f"[{time.perf_counter() - start:6.1f} s] {message}", err=True)

        fit = run_inference(obs, options, progress=say)
    result = fit.to_json(radius, viscosity, shear_rate, temperature)
    k, m = fit.kappa_bar_over_c, int(fit.mode.value)
    unit_name = "rad" if fit.series == "inclination_angle" else "mu shear_rate"
    fig = plot_fit(fit.tau, fit.data, fit.fitted, title=f"{data.name}: {fit.model} fit",
                   summary=f"M = {m}, kappa_bar/C = {k.value:.3g}, {fit.regime}, "
                           f"rms {fit.rms:.3g} {unit_name}", series=fit.series)
    png = io.BytesIO()
    fig.savefig(png, format="png")
    write_bytes_atomically(png.getvalue(), out.with_suffix(".png"))
    write_bytes_atomically((json.dumps(result, indent=2) + "\n").encode(), out)
    if not quiet:
        typer.echo(f"{out}: M = {m}, kappa_bar/C = {k.value:.4g} +- {k.stderr or float('nan'):.2g}"
                   f", {fit.regime} ({fit.model}, {time.perf_counter() - start:.1f} s)",
                   err=True)


@app.command()
def sweep(
    sweep_file: Annotated[Path, typer.Argument(metavar="SWEEP.toml", help="The sweep file.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Sweep folder (runs/, summary.nc).")],
    scheduler: Annotated[
        str | None,
        typer.Option(help="Address of a running Dask scheduler, e.g. tcp://HOST:8786."),
    ] = None,
    workers: Annotated[
        int | None, typer.Option(help="Workers of the local cluster (default: cores).")
    ] = None,
    quiet: Quiet = False,
) -> None:
    """Run every configuration of a sweep grid and write its summary table.

    Complete runs in --out are skipped and failed ones retried, so an interrupted sweep
    continues where it stopped when the same command is run again. Exit status 1 if any
    run failed.
    """
    from .sweep import format_progress, load_sweep, run_sweep

    if workers is not None and workers < 1:
        _fail(f"--workers: need at least 1, got {workers}")
    if workers is not None and scheduler is not None:
        _fail("--workers: applies only to the local cluster, not with --scheduler")
    with _user_errors():
        spec = load_sweep(sweep_file)
    live = not quiet and sys.stderr.isatty()
    shown = [0]  # length of the line on screen, to blank what a shorter line leaves

    def show(done: int, failed: int, remaining: int) -> None:
        if live:
            line = format_progress(done, failed, remaining)
            sys.stderr.write("\r" + line.ljust(shown[0]))
            sys.stderr.flush()
            shown[0] = len(line)

    start = time.perf_counter()
    try:
        with _user_errors():
            summary = run_sweep(spec, out, scheduler=scheduler, workers=workers, progress=show)
    finally:
        if live:
            sys.stderr.write("\n")
    status = [str(s) for s in summary["status"].values]
    failed = [i for i, s in enumerate(status) if s != "complete"]
    if not quiet:
        for i in failed:
            typer.echo(f"{summary['file'].values[i]}: {status[i]}", err=True)
        typer.echo(f"{out / 'summary.nc'}: {len(status)} runs, {len(status) - len(failed)} "
                   f"complete, {len(failed)} failed, {time.perf_counter() - start:.1f} s",
                   err=True)
    if failed:
        raise typer.Exit(1)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"mcvesicle {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Show the version.")
    ] = False,
) -> None:
    """Two-dimensional multicomponent vesicles in viscous flow."""


def main() -> None:
    app()
