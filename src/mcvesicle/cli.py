"""Command line: ``mcvesicle simulate | theory | config expand | plot | demo | bench``.

Every user error (bad configuration, missing file, unavailable engine) is one line on
standard error and exit status 2; nothing is written in that case.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer

from . import __version__
from .errors import McvesicleError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Two-dimensional multicomponent vesicles in viscous flow.",
)
config_app = typer.Typer(no_args_is_help=True, help="Inspect configurations.")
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
Quiet = Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")]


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
        if resume and not checkpoint.is_file() and not quiet:
            typer.echo(f"no checkpoint {checkpoint}: starting from t = 0", err=True)
        out.parent.mkdir(parents=True, exist_ok=True)
        with _progress(f"{config.engine} {config_path.name}", quiet) as progress:
            ds = run(config, progress=progress, checkpoint=checkpoint, resume=resume)
        write_trajectory(ds, out)
        checkpoint.unlink(missing_ok=True)
    status = ds.attrs["status"]
    if not quiet:
        typer.echo(f"{out}: {status}, {ds.sizes['time']} frames, "
                   f"{time.perf_counter() - start:.2f} s", err=True)
    if status != "complete":
        raise typer.Exit(1)


Resume = Annotated[
    bool, typer.Option("--resume", help="Continue from the checkpoint FILE.nc.ckpt if present.")
]


@app.command()
def simulate(config: Path, out: OutNc, quiet: Quiet = False, resume: Resume = False) -> None:
    """Run CONFIG with the engine it names and write its trajectory.

    A boundary-integral run saves a checkpoint beside the output as it goes; after a kill,
    the same command with --resume continues from it.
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


@app.command()
def plot(
    trajectory: Path,
    out: Annotated[Path, typer.Option("--out", "-o", help="Figure to write (.png or .pdf).")],
    kind: Annotated[str, typer.Option(help="angle | deformation | snapshots")] = "angle",
) -> None:
    """Plot a trajectory file."""
    from .io import read_trajectory
    from .plots import plot_deformation, plot_inclination, plot_snapshots
    from .plots.style import plt

    kinds = ("angle", "deformation", "snapshots")
    if kind not in kinds:
        _fail(f"--kind: expected one of {', '.join(kinds)}, got '{kind}'")
    if out.suffix not in (".png", ".pdf", ".svg"):
        _fail(f"--out: expected a .png, .pdf or .svg file, got '{out}'")
    with _user_errors():
        ds = read_trajectory(trajectory)
        if kind == "angle":
            fig = plot_inclination([ds], [trajectory.stem])
        elif kind == "deformation":
            fig = plot_deformation([ds], [trajectory.stem])
        else:
            t = ds["time"].values
            fractions = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)
            fig = plot_snapshots(ds, [t[0] + f * (t[-1] - t[0]) for f in fractions])
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out)
        plt.close(fig)
    typer.echo(str(out), err=True)


@app.command()
def demo(
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the results.")] = Path(
        "results"
    ),
) -> None:
    """The main job: the theory figure of the paper's Fig. 5 and a swing/tumble example."""
    from .paper.theory_figures import fig5, swing_tumble

    with _user_errors():
        start = time.perf_counter()
        typer.echo("Fig. 5 (theory) ...", err=True)
        fig5(out)
        typer.echo("swinging and tumbling (Figs. 3a/4, theory) ...", err=True)
        regimes = swing_tumble(out)
    for k, regime in regimes.items():
        typer.echo(f"kappa_bar/C = {k}: {regime}")
    typer.echo(f"results in {out}/ ({time.perf_counter() - start:.1f} s)")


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
