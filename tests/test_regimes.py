"""Regime classifier on synthetic analytic signals whose answers are known."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mcvesicle.regimes import REGIMES, RegimeSummary, classify, flip_or_settle, fold_angle

PI = np.pi
T = np.linspace(0.0, 30.0, 30001)  # fine sampling, 10 swinging periods of 3
T_LONG = np.linspace(0.0, 40.0, 4001)


def test_constant_angle_is_tank_treading() -> None:
    s = classify(T, np.full_like(T, 0.3))
    assert s.regime == "tank-treading"
    assert math.isnan(s.period)
    assert s.amplitude == 0.0
    assert s.min_inclination_angle == s.max_inclination_angle == pytest.approx(0.3)
    assert s.mean_inclination_angle == pytest.approx(0.3)


def test_offset_by_multiple_of_pi_is_folded() -> None:
    s = classify(T, np.full_like(T, 0.3 - 3 * PI))
    assert s.regime == "tank-treading"
    assert s.mean_inclination_angle == pytest.approx(0.3)
    assert s.min_inclination_angle == pytest.approx(0.3)


def test_swinging() -> None:
    s = classify(T, PI / 4 + 0.2 * np.cos(2 * PI * T / 3))
    assert s.regime == "swinging"
    assert s.period == pytest.approx(3.0, rel=1e-3)
    assert s.amplitude == pytest.approx(0.2, rel=1e-3)
    assert s.mean_inclination_angle == pytest.approx(PI / 4, abs=1e-6)
    assert s.min_inclination_angle == pytest.approx(PI / 4 - 0.2, abs=1e-6)
    assert s.max_inclination_angle == pytest.approx(PI / 4 + 0.2, abs=1e-6)


def test_swinging_near_vertical_stays_continuous() -> None:
    s = classify(T, 1.5 + 0.2 * np.sin(2 * PI * T / 3) + 2 * PI)
    assert s.regime == "swinging"
    assert s.mean_inclination_angle == pytest.approx(1.5, abs=1e-6)
    assert s.max_inclination_angle == pytest.approx(1.7, abs=1e-6)  # not folded across pi/2


def test_swinging_non_uniform_noisy_sampling() -> None:
    rng = np.random.default_rng(1)
    t = np.sort(rng.uniform(0.0, 60.0, 6000))
    phi = 0.4 + 0.3 * np.sin(2 * PI * t / 5) + 1e-3 * rng.normal(size=t.size)
    s = classify(t, phi, discard=0.2)
    assert s.regime == "swinging"
    assert s.period == pytest.approx(5.0, rel=1e-3)
    assert s.mean_inclination_angle == pytest.approx(0.4, abs=2e-3)


def test_an_angle_moving_without_a_whole_cycle_is_unsettled() -> None:
    # A third of a swing, and the slow fall before a flip near the tumbling threshold (the
    # boundary-integral engine at R_A 0.8, lambda 4.5: 0.08 to -0.017 over t 10-40, a flip
    # near t = 70), decide no regime; a whole cycle in the window does.
    t = np.linspace(0.0, 2.0, 200)
    s = classify(t, 0.3 + 0.1 * np.sin(t))
    assert s.regime == "unsettled"
    assert math.isnan(s.period)
    t = np.linspace(10.0, 40.0, 301)
    assert classify(t, 0.08 * np.exp(-(t - 10) / 12) - 0.03 * (t - 10) / 30).regime == (
        "unsettled")
    t = np.linspace(0.0, 8.0, 800)
    assert classify(t, 0.3 + 0.1 * np.sin(t)).regime == "swinging"


def test_tumbling() -> None:
    s = classify(T_LONG, PI / 2 - T_LONG / 2 + 0.1 * np.cos(T_LONG))
    assert s.regime == "tumbling"
    assert s.period == pytest.approx(2 * PI, rel=1e-2)
    assert s.period == pytest.approx(2 * PI, rel=1e-6)  # first passages are exact here
    assert math.isnan(s.amplitude)
    assert s.min_inclination_angle == -PI / 2
    assert s.max_inclination_angle == PI / 2
    # slowest rotation (most time spent) where sin(2 phi) = -1
    assert s.mean_inclination_angle == pytest.approx(-PI / 4, abs=1e-3)


def test_uniform_tumbling_has_no_mean_angle() -> None:
    s = classify(T_LONG, 1.0 - 0.25 * T_LONG)
    assert s.regime == "tumbling"
    assert s.period == pytest.approx(4 * PI, rel=1e-9)
    assert math.isnan(s.mean_inclination_angle)


def test_counter_clockwise_rotation_is_tumbling() -> None:
    s = classify(T_LONG, -(PI / 2 - T_LONG / 2 + 0.1 * np.cos(T_LONG)))
    assert s.regime == "tumbling"
    assert s.period == pytest.approx(2 * PI, rel=1e-6)
    assert s.mean_inclination_angle == pytest.approx(PI / 4, abs=1e-3)


def test_rotation_less_than_pi_is_not_tumbling() -> None:
    t = np.linspace(0.0, 10.0, 1001)
    s = classify(t, 1.0 - 0.3 * t)  # decreases by 3 < pi
    assert s.regime != "tumbling"


def test_trembling() -> None:
    s = classify(T_LONG, np.full_like(T_LONG, 0.3), 0.1 + 0.01 * np.sin(T_LONG))
    assert s.regime == "trembling"
    assert s.period == pytest.approx(2 * PI, rel=1e-3)
    assert s.mean_inclination_angle == pytest.approx(0.3)


def test_constant_deformation_is_tank_treading() -> None:
    phi = np.full_like(T_LONG, 0.3)
    assert classify(T_LONG, phi, np.full_like(T_LONG, 0.1)).regime == "tank-treading"
    small = 0.1 + 0.4e-4 * np.sin(T_LONG)  # relative peak-to-peak 8e-4 < 1e-3
    assert classify(T_LONG, phi, small).regime == "tank-treading"
    assert classify(T_LONG, phi, small, tremble_tol=5e-4).regime == "trembling"


def test_swinging_wins_over_trembling() -> None:
    s = classify(T, 0.3 + 0.1 * np.cos(T), 0.1 + 0.01 * np.sin(T))
    assert s.regime == "swinging"
    assert s.period == pytest.approx(2 * PI, rel=1e-3)


@pytest.mark.parametrize(
    ("peak_to_peak", "tol", "regime"),
    [
        (1.05e-3, 1e-3, "swinging"),
        (0.95e-3, 1e-3, "tank-treading"),
        (1.05e-2, 1e-2, "swinging"),
        (0.95e-2, 1e-2, "tank-treading"),
    ],
)
def test_swing_threshold(peak_to_peak: float, tol: float, regime: str) -> None:
    s = classify(T, 0.3 + 0.5 * peak_to_peak * np.cos(2 * PI * T / 3), swing_tol=tol)
    assert s.regime == regime
    assert s.amplitude == pytest.approx(0.5 * peak_to_peak, rel=1e-6)
    if regime == "swinging":
        assert s.period == pytest.approx(3.0, rel=1e-3)


def test_discard_removes_transient() -> None:
    t = np.linspace(0.0, 10.0, 1001)
    phi = 0.3 + 0.5 * np.exp(-5 * t)
    assert classify(t, phi).regime == "unsettled"
    s = classify(t, phi, discard=0.3)
    assert s.regime == "tank-treading"
    assert s.mean_inclination_angle == pytest.approx(0.3)


def test_summary_is_frozen() -> None:
    s = classify(T, np.full_like(T, 0.3))
    assert isinstance(s, RegimeSummary)
    assert s.regime in REGIMES
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.regime = "swinging"  # type: ignore[misc]


T8 = np.arange(8.0)


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        ((T8, np.zeros(7)), {}, "inclination_angle has 7 samples but time has 8"),
        ((T8, np.zeros(8), np.zeros(9)), {}, "deformation has 9 samples"),
        ((T8[::-1], np.zeros(8)), {}, "strictly increasing"),
        ((np.r_[0.0, T8[:-1]], np.zeros(8)), {}, "strictly increasing"),
        ((T8, np.r_[np.nan, np.zeros(7)]), {}, "inclination_angle contains non-finite"),
        ((T8, np.zeros(8), np.r_[np.inf, np.zeros(7)]), {}, "deformation contains non-finite"),
        ((np.r_[T8[:-1], np.inf], np.zeros(8)), {}, "time contains non-finite"),
        ((T8[:7], np.zeros(7)), {}, "at least 8 samples, got 7"),
        ((np.zeros((8, 2)), np.zeros(8)), {}, "time must be 1-D"),
        ((T8, np.zeros(8)), {"discard": 1.0}, "discard must be a fraction"),
        ((T8, np.zeros(8)), {"discard": -0.1}, "discard must be a fraction"),
        ((np.arange(10.0), np.zeros(10)), {"discard": 0.5}, "remain after discard"),
        ((T8, np.zeros(8)), {"swing_tol": 0.0}, "swing_tol must be positive"),
        ((T8, np.zeros(8)), {"tremble_tol": np.nan}, "tremble_tol must be positive"),
    ],
)
def test_bad_inputs(args: tuple, kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match) as exc:
        classify(*args, **kwargs)
    assert "\n" not in str(exc.value)


def test_minimum_length_is_accepted() -> None:
    assert classify(T8, np.zeros(8)).regime == "tank-treading"


# --- fold_angle -----------------------------------------------------------------------------


def test_fold_angle_values() -> None:
    phi = np.array([0.0, PI / 2, -PI / 2, PI, 3 * PI / 2, -3 * PI / 2, 0.1 - 5 * PI])
    expected = np.array([0.0, PI / 2, PI / 2, 0.0, PI / 2, PI / 2, 0.1])
    np.testing.assert_allclose(fold_angle(phi), expected, atol=1e-12)
    assert isinstance(fold_angle(2.0), float)
    assert fold_angle(2.0) == pytest.approx(2.0 - PI)


@given(st.floats(-1e6, 1e6, allow_nan=False))
def test_fold_angle_range_and_congruence(phi: float) -> None:
    f = fold_angle(phi)
    assert -PI / 2 < f <= PI / 2
    k = (phi - f) / PI
    assert abs(k - round(k)) < 1e-6


@settings(max_examples=40, deadline=None)
@given(
    center=st.floats(-1.5, 1.5),
    amplitude=st.floats(0.01, 0.5),
    period=st.floats(0.5, 5.0),
    phase=st.floats(0.0, 2 * PI),
)
def test_swinging_property(center: float, amplitude: float, period: float, phase: float) -> None:
    t = np.linspace(0.0, 12 * period, 12001)
    s = classify(t, center + amplitude * np.sin(2 * PI * t / period + phase))
    assert s.regime == "swinging"
    assert s.period == pytest.approx(period, rel=1e-3)
    assert s.amplitude == pytest.approx(amplitude, rel=1e-3)
    assert s.mean_inclination_angle == pytest.approx(float(fold_angle(center)), abs=1e-3)


def test_flip_or_settle_tells_a_slow_fall_from_a_settled_angle_and_a_flip() -> None:
    t = np.linspace(0.0, 40.0, 401)
    settled = 0.12 + 0.05 * np.exp(-t / 3)
    assert flip_or_settle(t, settled)[0] == "tank-treading"
    falling = 0.08 - 0.0025 * t  # moves 0.0125 over the last 5
    motion, drift = flip_or_settle(t, falling)
    assert motion == "unsettled" and drift == pytest.approx(-0.0125)
    flip = np.where(t < 30, 0.1, 0.1 - 3.0 * (t - 30))  # passes -pi/2 at t = 30.557
    motion, when = flip_or_settle(t, flip)
    assert motion == "tumbling" and when == pytest.approx(30.6)
