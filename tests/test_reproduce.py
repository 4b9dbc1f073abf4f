"""The reproduction report end to end, at a tiny resolution: structure, Fig. 3a regimes."""

from __future__ import annotations

import re
from pathlib import Path

from mcvesicle.paper.reproduce import Resolution, reproduce

TINY = Resolution(points=32, dt=0.02, fig2_eps=(0.01, 0.1), fig6_t_end=1.0,
                  fig3b_eps=(0.01, 0.05), fig3b_kappa=(0.8, 1.2), movies=True)
ERRATA = Path(__file__).resolve().parents[1] / "docs" / "errata.md"


def test_report_has_every_figure_table_and_movie(tmp_path: Path) -> None:
    report = reproduce(tmp_path, resolution=TINY, errata=ERRATA)
    text = report.read_text(encoding="utf-8")
    for title in ("Fig. 2", "Fig. 3a", "Fig. 3b", "Fig. 4", "Fig. 5", "Fig. 6"):
        assert f"<h2>{title}" in text
    # Figs. 2, 3a, 3b and 5 have one image each, Fig. 4 two, Fig. 6 three, the probe one.
    assert len(re.findall(r'<img src="data:image/png;base64,', text)) == 10
    assert "<h2>Beyond the paper: the pressure probe" in text
    # the material's pressure signal decays as a stresslet's, 1 / r^2
    exponents = [float(e) for e in re.findall(r"decaying as r\^(-?\d+\.\d+)", text)]
    assert len(exponents) == 3 and all(abs(e + 2) < 0.05 for e in exponents)
    assert text.count("<tr><td>E") >= 8  # the errata table
    assert "swinging (paper: swinging)" in text and "tumbling (paper: tumbling)" in text
    assert "with the derived closure" in text and "with the printed beta" in text  # evidence
    for movie in ("movie_fig3a_kappa0.8.mp4", "movie_fig3a_kappa1.2.mp4",
                  "movie_fig6_M4_kappa2.mp4"):
        assert (tmp_path / movie).stat().st_size > 1000
    summary = tmp_path / "fig3b_sweep" / "summary.nc"
    assert summary.is_file() and len(list((tmp_path / "fig3b_sweep" / "runs").glob("*.nc"))) == 4
