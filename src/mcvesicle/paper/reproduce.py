"""Every figure of the paper, recomputed from theory and full simulation side by side.

``reproduce(out, quick)`` writes the figures, the trajectories behind them and
``out/report.html`` (figures embedded, the parameters of every panel, the errata table,
a validation table of simulation against theory, and run times). ``quick`` uses coarser
resolutions and a coarse Fig. 3b grid so that the whole report takes a few minutes on two
cores; full mode uses resolutions a referee would accept.
"""

from __future__ import annotations

import base64
import html
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import xarray as xr

from ..config import Config, parse_config
from ..engines.theory import steady_deformation, steady_inclination
from ..io import write_trajectory
from ..parameters import reduced_area_from_eps
from ..plots import (
    plot_angle_histories,
    plot_inclination,
    plot_phase_diagram,
    plot_snapshots,
    plot_steady_comparison,
    write_movie,
)
from ..plots.style import plt
from ..regimes import classify
from ..simulate import run, run_ensemble
from .studies import PROBE_CASES, PROBE_DISTANCES, plot_pressure_probe, pressure_probe
from .theory_figures import fig5

Progress = Callable[[str], None]


@dataclass
class Panel:
    """One figure of the report with what it shows and how it was made."""

    name: str
    title: str
    images: list[Path]
    parameters: str
    findings: list[str] = field(default_factory=list)
    seconds: float = 0.0
    movies: list[str] = field(default_factory=list)


@dataclass
class Resolution:
    points: int
    dt: float
    fig2_eps: tuple[float, ...]
    fig6_t_end: float
    fig3b_eps: tuple[float, ...]
    fig3b_kappa: tuple[float, ...]
    movies: bool
    sweep_points: int = 32  # Fig. 3b: min angle converged to ~1e-3 rad at N 32, dt 0.01
    sweep_dt: float = 0.01


QUICK = Resolution(32, 0.01, (0.01, 0.03, 0.06, 0.1, 0.15), 20.0,
                   (0.01, 0.03, 0.06, 0.1), (0.6, 0.8, 1.0, 1.2, 1.4), True)
FULL = Resolution(64, 0.005, (0.005, 0.01, 0.02, 0.04, 0.06, 0.08, 0.1, 0.125, 0.15), 20.0,
                  tuple(np.round(np.linspace(0.005, 0.1, 20), 4)),
                  tuple(np.round(np.linspace(0.4, 2.0, 20), 3)), True)


def _bim(paper: dict, res: Resolution, t_end: float, save_every: int = 5, **numerics) -> Config:
    eps = paper["eps"]
    q = paper.get("Q", 3.0)
    elongated = reduced_area_from_eps(eps, q) < 0.9
    return parse_config({
        "engine": "bim",
        "paper": paper,
        "initial": {"kind": "ellipse" if elongated else "modes"},
        # fixed steps at the resolution stated in the report: the figures' ensembles would
        # otherwise all take the steps their stiffest member needs
        "numerics": {"points": max(res.points, 64) if elongated else res.points, "dt": res.dt,
                     "t_end": t_end, "spacing": "parameter" if elongated else "arclength",
                     "adaptive": False, **numerics},
        "output": {"save_every": save_every},
    })


def _theory(paper: dict, t_end: float, dt: float, save_every: int = 5) -> Config:
    return parse_config({"engine": "theory", "paper": paper,
                         "numerics": {"t_end": t_end, "dt": dt},
                         "output": {"save_every": save_every}})


def _save(fig, path: Path) -> Path:
    fig.savefig(path)
    plt.close(fig)
    return path


def fig2(out: Path, res: Resolution) -> Panel:
    """Fig. 2: steady deformation and inclination angle against eps (lambda 1, uniform)."""
    start = time.perf_counter()
    configs = [_bim({"eps": e, "Q": 3.0, "C": 1.0, "lambda": 1.0, "kappa_bar": 0.0}, res,
                    t_end=8.0, save_every=100) for e in res.fig2_eps]
    groups: dict[int, list[int]] = {}
    for i, c in enumerate(configs):
        groups.setdefault(c.numerics.points, []).append(i)
    by_index: dict[int, xr.Dataset] = {}
    for idx in groups.values():  # one ensemble per resolution
        by_index.update(zip(idx, run_ensemble([configs[i] for i in idx]), strict=True))
    runs = [by_index[i] for i in range(len(configs))]
    eps = np.array(res.fig2_eps)
    d_sim = np.array([float(ds["deformation"][-1]) for ds in runs])
    phi_sim = np.array([float(ds["inclination_angle"][-1]) for ds in runs])
    fine = np.linspace(0.0, max(eps) * 1.02, 200)
    ra = np.array([reduced_area_from_eps(e, 3.0) for e in fine])
    d_th = np.array([steady_deformation(r) for r in ra])
    phi_th = np.array([steady_inclination(r, 1.0) for r in ra])
    fig = plot_steady_comparison(eps, d_sim, phi_sim, d_th, phi_th, theory_eps=fine,
                                 title=r"Fig. 2: uniform membrane, $\lambda = 1$, "
                                 r"$\mathcal{C} = 1$ (symbols: boundary integrals)")
    image = _save(fig, out / "fig2.png")
    th_d = np.array([steady_deformation(reduced_area_from_eps(e, 3.0)) for e in eps])
    th_phi = np.array([steady_inclination(reduced_area_from_eps(e, 3.0), 1.0) for e in eps])
    findings = [f"eps = {e:g}: D {ds:.4f} vs {td:.4f}, phi {ps:.4f} vs {tp:.4f} rad"
                for e, ds, td, ps, tp in zip(eps, d_sim, th_d, phi_sim, th_phi, strict=True)]
    gap = f"{np.max(d_sim - th_d):.3f} in D and {np.max(np.abs(phi_sim - th_phi)):.3f} rad"
    findings.append("paper: simulation and theory in close agreement even for substantial "
                    f"deformations; here the largest differences are {gap}, growing with eps")
    return Panel("fig2", "Fig. 2: steady deformation and inclination angle", [image],
                 f"lambda = 1, Q = 3, C = 1 (Ca = eps), kappa = 0; N = {res.points} "
                 f"(64 and an ellipse below R_A 0.9), dt = {res.dt}, t_end = 8",
                 findings, time.perf_counter() - start)


def fig3a_fig4(out: Path, res: Resolution) -> tuple[Panel, Panel, dict[float, xr.Dataset]]:
    """Fig. 3a (angle, simulation and theory) and Fig. 4 (snapshots) for 0.8 and 1.2."""
    start = time.perf_counter()
    t_end = 4 * np.pi
    paper = {"eps": 0.01, "Q": 3.0, "C": 1.0, "lambda": 1.0, "M": 2}
    sims, theories, findings = {}, {}, []
    for k in (0.8, 1.2):
        p = {**paper, "kappa_bar_over_C": k}
        sims[k] = run(_bim(p, res, t_end))
        theories[k] = run(_theory(p, t_end, res.dt))
        write_trajectory(sims[k], out / f"fig3a_bim_kappa{k:g}.nc")
        s = classify(sims[k]["time"].values, sims[k]["inclination_angle"].values, discard=0.1)
        rms = float(np.sqrt(np.mean((sims[k]["inclination_angle"].values
                                     - theories[k]["inclination_angle"].values) ** 2)))
        findings.append(f"kappa_bar/C = {k:g}: {s.regime} (paper: "
                        f"{'swinging' if k < 1 else 'tumbling'}), min angle "
                        f"{s.min_inclination_angle:.3f} rad, RMS difference from the theory "
                        f"over tau in [0, 4 pi]: {rms:.3f} rad")
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    plot_inclination([theories[0.8], theories[1.2]], ["theory 0.8", "theory 1.2"], ax=ax)
    ax.plot(sims[0.8]["time"].values[::4], sims[0.8]["inclination_angle"].values[::4] / np.pi,
            "o", ms=3, label="simulation 0.8")
    ax.plot(sims[1.2]["time"].values[::4], sims[1.2]["inclination_angle"].values[::4] / np.pi,
            "s", ms=3, label="simulation 1.2")
    ax.legend(title=r"$\bar\kappa/\mathcal{C}$", fontsize=8)
    ax.set_title(r"Fig. 3a: $\epsilon = 0.01$, $Q = 3$, $\lambda = 1$, $M = 2$", fontsize=10)
    image = _save(fig, out / "fig3a.png")
    params = (f"eps = 0.01, Q = 3 (R_A = 0.99865), lambda = 1, C = 1, M = 2; "
              f"N = {res.points}, dt = {res.dt}")
    p3a = Panel("fig3a", "Fig. 3a: inclination angle, simulation and theory", [image], params,
                findings, time.perf_counter() - start)
    start = time.perf_counter()
    images = []
    for k, name in ((0.8, "swinging"), (1.2, "tumbling")):
        f = plot_snapshots(sims[k], np.linspace(0, 2 * np.pi, 7), magnify=8.0,
                           title=rf"$\bar\kappa/\mathcal{{C}}$ = {k:g} ({name}), simulation")
        images.append(_save(f, out / f"fig4_{name}.png"))
    p4 = Panel("fig4", "Fig. 4: snapshots coloured by bending stiffness", images,
               params + "; the line joins the two softest points", [],
               time.perf_counter() - start)
    p4.findings.insert(0, "softer (lighter) regions sit at the ends of the long axis")
    return p3a, p4, sims


def _values(values: tuple[float, ...]) -> str:
    return "[" + ", ".join(f"{v:g}" for v in values) + "]"


def fig3b(out: Path, res: Resolution, scheduler: str | None = None) -> Panel:
    """Fig. 3b: minimum inclination angle over (eps, kappa_bar/C), simulation sweep on Dask."""
    from ..sweep import parse_sweep, run_sweep

    start = time.perf_counter()
    spec = parse_sweep({
        "base": {
            "engine": "bim",
            "paper": {"eps": 0.01, "Q": 3.0, "C": 1.0, "lambda": 1.0, "M": 2,
                      "kappa_bar_over_C": 1.0},
            "initial": {"kind": "ellipse"},
            "numerics": {"points": res.sweep_points, "dt": res.sweep_dt, "t_end": 4 * np.pi,
                         "adaptive": False},  # the stated resolution, as _bim
            "output": {"save_every": 10},
        },
        "sweep": {"name": "fig3b", "batch": 4},
        "axes": {"paper.eps": list(res.fig3b_eps),
                 "paper.kappa_bar_over_C": list(res.fig3b_kappa)},
    })
    summary = run_sweep(spec, out / "fig3b_sweep", scheduler=scheduler)
    fig = plot_phase_diagram(summary, "paper.eps", "paper.kappa_bar_over_C",
                             title=r"Fig. 3b: $\phi_{\min}/\pi$ from boundary integrals, "
                             r"$\lambda = 1$, $Q = 3$, $M = 2$")
    image = _save(fig, out / "fig3b.png")
    findings = []
    regime = summary["regime"].values.astype(str)
    eps = summary["paper.eps"].values
    kap = summary["paper.kappa_bar_over_C"].values
    for e in res.fig3b_eps:
        rows = np.isclose(eps, e)
        tumbling = kap[rows & (regime == "tumbling")]
        swinging = kap[rows & (regime != "tumbling")]
        edge = (f"swings up to {swinging.max():g}, tumbles from {tumbling.min():g}"
                if tumbling.size and swinging.size else
                ("tumbles throughout" if tumbling.size else "never tumbles"))
        findings.append(f"eps = {e:g}: {edge}")
    failed = int(np.sum(summary["status"].values.astype(str) != "complete"))
    findings.append(f"{summary.sizes['run']} runs, {failed} failed; paper: the tumbling region "
                    "starts near kappa_bar/C = 1 for small eps and lower for larger eps")
    return Panel("fig3b", "Fig. 3b: minimum inclination angle (phase diagram)", [image],
                 f"eps in {_values(res.fig3b_eps)}, kappa_bar/C in {_values(res.fig3b_kappa)}, "
                 f"lambda = 1, Q = 3, C = 1, M = 2, N = {res.sweep_points}, dt = {res.sweep_dt}, "
                 "t_end = 4 pi, initial ellipse at pi/4; local Dask cluster",
                 findings, time.perf_counter() - start)


def fig6(out: Path, res: Resolution) -> tuple[Panel, dict[float, dict[int, xr.Dataset]]]:
    """Fig. 6: angle histories for M = 1..8, eps = 0.1, lambda 1, three amplitudes."""
    start = time.perf_counter()
    amplitudes = (0.75, 2.0, 4.0)
    configs = []
    for k in amplitudes:
        for m in range(1, 9):
            paper = {"eps": 0.1, "Q": 3.0, "C": 1.0, "lambda": 1.0, "M": m,
                     "kappa_bar_over_C": k}
            every = max(1, round(res.fig6_t_end / res.dt / 200))  # ~200 frames per run
            configs.append(_bim(paper, res, res.fig6_t_end, save_every=every, points=64))
    runs = run_ensemble(configs)
    by_k: dict[float, dict[int, xr.Dataset]] = {k: {} for k in amplitudes}
    for i, ds in enumerate(runs):
        by_k[amplitudes[i // 8]][i % 8 + 1] = ds
    findings, images = [], []
    outcome: dict[tuple[float, int], str] = {}
    swing: dict[tuple[float, int], float] = {}
    for label, k in zip("abc", amplitudes, strict=True):
        regimes = []
        for m, ds in by_k[k].items():
            c = classify(ds["time"].values, ds["inclination_angle"].values, discard=0.3)
            amp = "" if c.regime == "tumbling" else f" ({c.amplitude:.2f} rad)"
            regimes.append(f"M{m} {c.regime}{amp}")
            outcome[(k, m)] = c.regime
            swing[(k, m)] = c.amplitude
        findings.append(f"kappa_bar/C = {k:g}: " + ", ".join(regimes)
                        + " (in brackets: half the peak-to-peak swing)")
        fig = plot_angle_histories(
            by_k[k], title=rf"Fig. 6({label}): $\bar\kappa/\mathcal{{C}}$ = {k:g}, "
            r"$\epsilon = 0.1$ ($R_A = 0.865$), $\lambda = 1$, simulation")
        images.append(_save(fig, out / f"fig6{label}.png"))
    m2 = all(outcome[(k, 2)] == "tumbling" for k in amplitudes)
    m4 = outcome[(2.0, 4)] != "tumbling" and outcome[(4.0, 4)] == "tumbling"
    odd = [(k, m) for k in amplitudes for m in (1, 3, 5, 7)]
    odd_tumbles = any(outcome[km] == "tumbling" for km in odd)
    odd_swing = max(swing[km] for km in odd if outcome[km] != "tumbling")
    findings.append(
        f"paper: M = 2 tumbles at all three amplitudes - {'reproduced' if m2 else 'NOT reproduced'}"
        f"; M = 4 swings at 2 and tumbles at 4 - {'reproduced' if m4 else 'NOT reproduced'}"
        "; odd M do not swing - here odd M "
        f"{'tumble in some case' if odd_tumbles else 'never tumble'} and oscillate about a "
        f"fixed angle by at most {odd_swing:.2f} rad (half peak-to-peak; the classifier calls "
        "anything above 1e-3 rad a swing). The paper does not give C, which sets the bending "
        "amplitude eps kappa_bar = eps C (kappa_bar/C) and so the mode mixing at "
        "eps = 0.1; these runs take C = 1 (Ca = 0.1).")
    return Panel("fig6", "Fig. 6: inclination angle for M = 1..8", images,
                 f"eps = 0.1, Q = 3, lambda = 1, C = 1, N = 64, dt = {res.dt}, "
                 f"t_end = {res.fig6_t_end}", findings, time.perf_counter() - start), by_k


#: Where each erratum is shown (docs/errata.md has the derivations).
ERRATA_TESTS = {
    "E1": "tests/test_errata.py::test_E1_*, test_theory.py::test_area_form_is_conserved_*, "
          "test_bim_engine.py::test_m3_bending_supports_the_area_closure",
    "E2": "tests/test_errata.py::test_E2_*, test_theory.py::test_modal_system_and_angle_*",
    "E3": "tests/test_errata.py::test_E3_sign_of_alpha2_b2_in_section_4_1",
    "E4": "tests/test_errata.py::test_E4_*, test_theory.py::test_composite_solution_converges",
    "E5": "tests/test_errata.py::test_E5_inner_equation_sign_and_its_solution",
    "E7": "tests/test_theory.py::test_periodic_state_for_m_not_2",
    "E8": "benchmarks/bim_validation.py (tumbling threshold), test_bim_engine.py::"
          "test_angle_decreases_with_viscosity_ratio_and_tumbles_beyond_critical",
}


def errata_evidence() -> list[tuple[str, str]]:
    """Numbers recomputed now for the errata that change results (theory runs, fast)."""
    from ..engines.theory import AngleEquation

    rows = []
    base = {"physics": {"reduced_area": 0.99, "viscosity_ratio": 1.0, "capillary": 0.05},
            "membrane": {"bending": [{"mode": 3, "amplitude": 0.05}]},
            "initial": {"inclination": 0.5, "shape": [{"mode": 3, "amplitude": 0.3},
                                                      {"mode": 4, "amplitude": 0.2, "phase": 1.0},
                                                      {"mode": 5, "amplitude": 0.1}]}}
    drift = {}
    for closure in ("area", "paper"):
        cfg = parse_config({**base, "numerics": {"t_end": 10.0, "modes": 5, "closure": closure}})
        excess = 1.0 - run(cfg)["reduced_area"].values
        drift[closure] = float(np.max(np.abs(excess / excess[0] - 1)))
    rows.append(("E1", f"excess-area drift over strain 10 (mode-3 bending, modes 3-5): "
                       f"{drift['area']:.1e} with the derived closure, {drift['paper']:.1e} "
                       "with the printed one"))
    paper = {"eps": 0.01, "Q": 3.0, "C": 1.0, "lambda": 1.0, "M": 2, "kappa_bar_over_C": 0.8}
    cfg = _theory(paper, 4 * np.pi, 0.01, save_every=1)
    ds = run(cfg)
    tau, phi = ds["time"].values, ds["inclination_angle"].values
    errs = {}
    for prefactor in ("derived", "paper"):
        eq = AngleEquation.from_physics(cfg.physics.reduced_area, 1.0, 0.8, prefactor=prefactor)
        errs[prefactor] = float(np.max(np.abs(eq.solve(tau, np.pi / 4) - phi)))
    rows.append(("E2", f"Fig. 3a case, modal equations against the angle equation: "
                       f"{errs['derived']:.1e} rad with beta = 1/(2(1+lambda)Q), "
                       f"{errs['paper']:.2f} rad with the printed beta"))
    return rows


def _embed(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img src="data:image/png;base64,{data}" alt="{html.escape(path.name)}">'


def errata_rows(errata: Path) -> list[list[str]]:
    """The summary table of docs/errata.md, if it is there."""
    if not errata.is_file():
        return []
    rows = []
    for line in errata.read_text(encoding="utf-8").splitlines():
        if line.startswith("| E"):
            rows.append([c.strip() for c in line.strip("|").split("|")])
    return rows


def write_report(out: Path, panels: list[Panel], validation: list[tuple[str, str, str]],
                 errata: list[list[str]], mode: str, seconds: float,
                 evidence: list[tuple[str, str]] | None = None) -> Path:
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>mcvesicle: the paper "
        "reproduced</title><style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
        "img{max-width:100%}table{border-collapse:collapse}td,th{border:1px solid #ccc;"
        "padding:3px 6px;font-size:90%}</style></head><body>",
        "<h1>Swinging and tumbling of multicomponent vesicles: the paper reproduced</h1>",
        f"<p>Mode: <b>{html.escape(mode)}</b>; total time {seconds:.0f} s. Theory: "
        "reduced-order modal equations (errata fixed). Simulation: boundary integrals.</p>",
    ]
    for p in panels:
        parts.append(f"<h2>{html.escape(p.title)}</h2>" + "".join(_embed(i) for i in p.images))
        parts.append(f"<p><b>Parameters:</b> {html.escape(p.parameters)}. "
                     f"<b>Time:</b> {p.seconds:.1f} s.</p>")
        if p.movies:
            parts.append("<p><b>Movies:</b> " + ", ".join(
                f'<a href="{html.escape(m)}">{html.escape(m)}</a>' for m in p.movies) + "</p>")
        if p.findings:
            parts.append("<ul>" + "".join(f"<li>{html.escape(f)}</li>" for f in p.findings)
                         + "</ul>")
    parts.append("<h2>Validation: simulation against theory</h2><table><tr><th>case</th>"
                 "<th>simulation</th><th>theory</th></tr>")
    parts += [f"<tr><td>{html.escape(a)}</td><td>{html.escape(b)}</td><td>{html.escape(c)}"
              "</td></tr>" for a, b, c in validation]
    parts.append("</table>")
    if errata:
        measured = dict(evidence or [])
        parts.append("<h2>Errata of the paper</h2><p>Derivations: docs/errata.md. The last "
                     "column is recomputed for this report where it is cheap, otherwise it "
                     "names the tests that show the erratum.</p><table><tr><th>#</th>"
                     "<th>where</th><th>kind</th><th>effect</th><th>evidence</th></tr>")
        for r in errata:
            proof = measured.get(r[0], ERRATA_TESTS.get(r[0], "docs/errata.md"))
            parts.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in [*r, proof])
                         + "</tr>")
        parts.append("</table>")
    parts.append("</body></html>")
    path = out / "report.html"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("\n".join(parts), encoding="utf-8")
    tmp.replace(path)
    return path


def reproduce(out: Path, quick: bool = True, progress: Progress | None = None,
              errata: Path | None = None, scheduler: str | None = None,
              resolution: Resolution | None = None) -> Path:
    """Recompute the paper's figures into ``out`` and write ``out/report.html``.

    ``resolution`` overrides the quick/full presets (the tests use a tiny one).
    """
    res = resolution or (QUICK if quick else FULL)
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda message: None)
    start = time.perf_counter()
    panels: list[Panel] = []
    validation: list[tuple[str, str, str]] = []

    say("Fig. 2 (steady states, simulation and theory)")
    p2 = fig2(out, res)
    panels.append(p2)
    validation += [(f"Fig. 2, {f.split(':')[0]}", f.split(": ", 1)[1], "closed forms")
                   for f in p2.findings]

    say("Figs. 3a and 4 (M = 2 swinging and tumbling)")
    p3a, p4, sims = fig3a_fig4(out, res)
    panels += [p3a, p4]
    validation += [("Fig. 3a", f, "modal equations") for f in p3a.findings]

    say("Fig. 3b (phase diagram: a sweep of simulations on a local Dask cluster)")
    panels.append(fig3b(out, res, scheduler))

    say("Fig. 5 (theory)")
    t5 = time.perf_counter()
    fig5(out)
    panels.append(Panel("fig5", "Fig. 5: the theory across the threshold",
                        [out / "fig5_theory.png"],
                        "eps = 0.01, Q = 3, lambda = 1, M = 2, kappa_bar/C from 0.8 to 1.2",
                        ["the threshold 1 + mu/4 = 1.03 uses the corrected prefactor "
                         "(erratum E2)"], time.perf_counter() - t5))

    say("Fig. 6 (M = 1..8, simulation)")
    p6, by_k = fig6(out, res)
    panels.append(p6)

    if res.movies:
        say("movies (Fig. 3a cases; M = 4 at the three Fig. 6 amplitudes)")
        _movies(out, sims, p3a)
        for k, runs in by_k.items():
            path = write_movie(runs[4], out / f"movie_fig6_M4_kappa{k:g}.mp4",
                               title=rf"$M = 4$, $\bar\kappa/\mathcal{{C}}$ = {k:g}")
            p6.movies.append(Path(path).name)

    say("beyond the paper: the pressure probe")
    panels.append(pressure_probe_panel(out, res))

    rows = errata_rows(errata) if errata is not None else []
    say("errata evidence")
    return write_report(out, panels, validation, rows, "quick" if quick else "full",
                        time.perf_counter() - start, errata_evidence())


def pressure_probe_panel(out: Path, res: Resolution) -> Panel:
    """The pressure probe the paper's conclusion proposes (docs/studies.md): the pressure
    at a fixed point across the flow, its decay with distance and its harmonics."""
    start = time.perf_counter()
    study = pressure_probe(res.points, 16 * np.pi)
    image = plot_pressure_probe(study, out / "pressure_probe.png")
    findings = [f"uniform membrane: steady pressure at the probes (rms "
                f"{float(np.std(study.pressure['uniform'][study.tau >= 1.0])):.1g})"]
    for label, _, _ in PROBE_CASES[:-1]:
        a = study.harmonics(label)
        findings.append(f"{label}: the material's signal at r = 2 is "
                        f"{study.signal(label)[1]:.3g}, decaying as "
                        f"r^{study.decay_exponent(label):.2f}; harmonics h = 2 and 4 of "
                        f"1/(4 pi): {a[1]:.2g} and {a[3]:.2g}")
    return Panel("probe", "Beyond the paper: the pressure probe", [image],
                 f"eps = 0.01, Q = 3, C = 1, lambda = 1, probes at (0, r) for r = "
                 f"{', '.join(f'{d:g}' for d in PROBE_DISTANCES)}, N = {res.points}, defaults",
                 findings, time.perf_counter() - start)


def _movies(out: Path, sims: dict[float, xr.Dataset], panel: Panel) -> None:
    """Movies M1-M3: the Fig. 3a simulations, membrane coloured by stiffness."""
    for k, ds in sims.items():
        path = write_movie(ds, out / f"movie_fig3a_kappa{k:g}.mp4", magnify=8.0,
                           title=rf"$\bar\kappa/\mathcal{{C}}$ = {k:g}")
        panel.movies.append(Path(path).name)
