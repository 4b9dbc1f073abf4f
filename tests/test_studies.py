"""The studies' own measurements (docs/studies.md) against shapes of known content."""

from __future__ import annotations

import numpy as np

from mcvesicle.paper.studies import Bracket, bracket, mode_amplitude


def test_the_mode_amplitude_reads_a_known_shape():
    """r = 1 + 0.05 cos(3 theta + 0.3) on equally spaced angles, either orientation: mode 3
    reads 0.05 and mode 2 nothing (the points' mean is the centre for mode 3)."""
    theta = np.linspace(0.0, 2 * np.pi, 96, endpoint=False)
    r = 1 + 0.05 * np.cos(3 * theta + 0.3)
    x, y = (r * np.cos(theta))[None], (r * np.sin(theta))[None]
    assert abs(mode_amplitude(x, y, 3)[0] - 0.05) < 1e-12
    assert abs(mode_amplitude(x[:, ::-1], y[:, ::-1], 3)[0] - 0.05) < 1e-12
    assert mode_amplitude(x, y, 2)[0] < 1e-12


def test_a_bracket_ignores_failed_runs():
    regimes = {0.5: ("swinging", 0.1, "complete"), 1.0: ("tumbling", np.nan, "failed: x"),
               1.5: ("tumbling", np.nan, "complete")}
    assert bracket(regimes) == Bracket(0.5, 1.5, 1.5, (1.0,))
    assert bracket(regimes).text() == "(0.5, 1.5]"
