"""The theory figure of the paper: Fig. 5, with the matched asymptotics overlaid."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from ..config import Config, parse_config
from ..engines.theory import AngleEquation, composite_solution, critical_kappa_bar_over_c
from ..io import write_trajectory
from ..plots import plot_inclination
from ..plots.style import plt
from ..simulate import run

#: The paper's Fig. 3a / Fig. 5 parameters (lambda = 1, eps = 0.01, Q = 3, M = 2).
FIG5_PAPER = {"eps": 0.01, "Q": 3.0, "C": 1.0, "lambda": 1.0, "M": 2}
FIG5_KAPPA = (0.8, 0.9, 1.0, 1.05, 1.1, 1.2)


def paper_case(kappa_bar_over_c: float, t_end: float = 4 * np.pi, **paper: float) -> Config:
    """A theory configuration for the paper's M = 2 case at the given kappa_bar/C."""
    table = {**FIG5_PAPER, **paper, "kappa_bar_over_C": kappa_bar_over_c}
    return parse_config(
        {"engine": "theory", "paper": table, "numerics": {"t_end": t_end, "dt": 0.005}}
    )


def fig5(out: Path) -> dict[float, xr.Dataset]:
    """Fig. 5: theoretical inclination angle for a range of kappa_bar/C, with the
    matched-asymptotic composite solution overlaid for the cases near the threshold."""
    out.mkdir(parents=True, exist_ok=True)
    runs = {k: run(paper_case(k)) for k in FIG5_KAPPA}
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    plot_inclination(list(runs.values()), [f"{k:g}" for k in runs], ax=ax)
    cfg = paper_case(1.0)
    mu = AngleEquation.from_physics(cfg.physics.reduced_area, 1.0, 1.0).mu
    tau = np.linspace(0.05, 4 * np.pi, 2000)
    for k in (1.0, 1.05):
        ax.plot(tau, composite_solution(tau, mu, k) / np.pi, "k:", lw=1.0)
    ax.plot([], [], "k:", label="composite asymptotics")
    ax.legend(title=r"$\bar\kappa/\mathcal{C}$", ncol=2, fontsize=8, loc="lower left")
    kc = critical_kappa_bar_over_c(mu)
    ax.set_title(
        rf"Fig. 5: $M=2$, $\lambda=1$, $\epsilon=0.01$, $Q=3$ (threshold $\approx$ {kc:.3f})",
        fontsize=10,
    )
    fig.savefig(out / "fig5_theory.png")
    plt.close(fig)
    for k, ds in runs.items():
        write_trajectory(ds, out / f"fig5_kappa{k:g}.nc")
    return runs
