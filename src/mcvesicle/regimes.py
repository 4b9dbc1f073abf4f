"""Classify the regime of motion from an inclination-angle time series.

The angle ``phi`` (radians, unwrapped) is measured counter-clockwise from the flow direction;
an inclination angle is defined modulo ``pi``. The classifier knows nothing about fluids:

* ``"tumbling"``: ``phi`` changes by more than ``pi`` over the analysed window (net rotation);
* ``"swinging"``: ``phi`` is bounded, its peak-to-peak exceeds ``swing_tol`` and it
  oscillates (a period is found in the window);
* ``"trembling"``: ``phi`` is nearly constant but the given deformation oscillates (relative
  peak-to-peak above ``tremble_tol``);
* ``"tank-treading"``: ``phi`` and the deformation (if given) are nearly constant;
* ``"unsettled"``: ``phi`` is bounded and moves by more than ``swing_tol`` but completes no
  oscillation in the window (a transient: run longer or discard more).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import trapezoid

from .geometry import fold_inclination

__all__ = ["REGIMES", "RegimeSummary", "classify", "flip_or_settle", "fold_angle"]

REGIMES: tuple[str, ...] = ("tank-treading", "swinging", "trembling", "tumbling", "unsettled")
MIN_SAMPLES = 8
_HALF_PI = 0.5 * np.pi
_HYSTERESIS = 0.05  # zero-crossing dead band, as a fraction of the peak-to-peak
_MIN_RESULTANT = 1e-3  # below this the tumbling orientation has no preferred axis

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class RegimeSummary:
    """Regime and angle statistics over the analysed window (angles in radians).

    For bounded regimes the angles are shifted by a multiple of ``pi`` so that the mean lies in
    (-pi/2, pi/2]; for tumbling, min/max are those of the folded angle (-pi/2 and pi/2).
    """

    regime: str
    min_inclination_angle: float
    max_inclination_angle: float
    mean_inclination_angle: float
    period: float
    amplitude: float


def fold_angle(phi: ArrayLike) -> FloatArray | float:
    """Fold angles into (-pi/2, pi/2] (an inclination angle is defined modulo pi)."""
    f = fold_inclination(phi)
    return f if f.ndim else float(f)


def _as_series(name: str, value: ArrayLike, n: int | None) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {arr.shape}")
    if n is not None and arr.size != n:
        raise ValueError(f"{name} has {arr.size} samples but time has {n}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains non-finite values")
    return arr


def _window_mean(t: FloatArray, s: FloatArray, ta: float, tb: float) -> float:
    """Time average of the piecewise-linear ``s(t)`` over [ta, tb] (within the samples)."""
    if tb <= ta:
        return float(s.mean())
    inner = (t > ta) & (t < tb)
    tt = np.concatenate(([ta], t[inner], [tb]))
    ss = np.concatenate((np.interp([ta], t, s), s[inner], np.interp([tb], t, s)))
    return float(trapezoid(ss, tt) / (tb - ta))


def _crossings(t: FloatArray, s: FloatArray, band: float) -> tuple[FloatArray, NDArray[np.int_]]:
    """Zero crossings of ``s`` with a +-``band`` dead band: interpolated times and directions."""
    state = np.where(s > band, 1, np.where(s < -band, -1, 0))
    last = np.where(state != 0, np.arange(s.size), 0)
    filled = state[np.maximum.accumulate(last)]
    j = np.flatnonzero((filled[1:] != filled[:-1]) & (filled[:-1] != 0)) + 1
    changes = np.flatnonzero((s[1:] >= 0) != (s[:-1] >= 0))
    k = changes[np.searchsorted(changes, j, side="left") - 1]
    tc = t[k] + (t[k + 1] - t[k]) * s[k] / (s[k] - s[k + 1])
    return tc, filled[j]


def _fft_period(t: FloatArray, s: FloatArray) -> float:
    """Period of the dominant spectral peak; nan unless at least one cycle fits the window."""
    n, duration = t.size, t[-1] - t[0]
    su = np.interp(np.linspace(t[0], t[-1], n), t, s)
    su -= su.mean()
    if not np.any(su):
        return float("nan")
    npad = 8 * 2 ** int(np.ceil(np.log2(n)))
    spec = np.abs(np.fft.rfft(su * np.hanning(n), npad))
    k = int(np.argmax(spec[1:])) + 1
    if k >= spec.size - 1:
        return float("nan")
    lo, mid, hi = spec[k - 1], spec[k], spec[k + 1]
    denom = lo - 2 * mid + hi
    shift = 0.5 * (lo - hi) / denom if denom else 0.0
    freq = (k + shift) * (n - 1) / (npad * duration)
    return float(1 / freq) if freq * duration >= 1 else float("nan")


def _oscillation(t: FloatArray, s: FloatArray) -> tuple[float, float, float]:
    """Period of the dominant oscillation of ``s`` and a whole-cycle window (ta, tb).

    Zero crossings of the mean-removed signal, averaged over all full cycles (two crossings in
    the same direction); the FFT peak if there is no full cycle; nan if not determinable.
    The window is (t[0], t[-1]) when no full cycle is found.
    """
    r = s - _window_mean(t, s, t[0], t[-1])
    p2p = float(np.ptp(r))
    if p2p == 0:
        return float("nan"), t[0], t[-1]
    tc, direction = _crossings(t, r, _HYSTERESIS * p2p)
    if tc.size >= 3:
        spans = [tc[direction == d] for d in (1, -1)]
        cycles = sum(x.size - 1 for x in spans if x.size > 1)
        total = sum(x[-1] - x[0] for x in spans if x.size > 1)
        best = max(spans, key=lambda x: x[-1] - x[0] if x.size > 1 else -1.0)
        return float(total / cycles), float(best[0]), float(best[-1])
    return _fft_period(t, r), t[0], t[-1]


def _tumbling(t: FloatArray, phi: FloatArray) -> tuple[float, float]:
    """Period (time per pi of rotation) and axial mean angle of a net-decreasing ``phi``.

    Uses first-passage times of the levels phi[0] - k pi (exact for phi(t + T) = phi(t) - pi).
    """
    drop = phi[0] - np.minimum.accumulate(phi)
    turns = int(drop[-1] // np.pi)
    levels = phi[0] - np.pi * np.arange(1, turns + 1)
    i = np.searchsorted(drop, np.pi * np.arange(1, turns + 1), side="left")
    tk = t[i - 1] + (t[i] - t[i - 1]) * (phi[i - 1] - levels) / (phi[i - 1] - phi[i])
    period = float((tk[-1] - t[0]) / turns)
    tb = float(tk[-1])
    z = complex(
        _window_mean(t, np.cos(2 * phi), t[0], tb), _window_mean(t, np.sin(2 * phi), t[0], tb)
    )
    if abs(z) < _MIN_RESULTANT:
        return period, float("nan")
    return period, float(fold_angle(0.5 * np.angle(z)))


def classify(
    time: ArrayLike,
    inclination_angle: ArrayLike,
    deformation: ArrayLike | None = None,
    *,
    discard: float = 0.0,
    swing_tol: float = 1e-3,
    tremble_tol: float = 1e-3,
) -> RegimeSummary:
    """Classify the regime of an inclination-angle series ``phi(time)`` (radians, unwrapped).

    ``discard`` is the fraction of the time window dropped at the start as transient.
    ``swing_tol`` is the peak-to-peak angle (rad) above which a bounded angle swings (or, with
    no oscillation in the window, is unsettled);
    ``tremble_tol`` the relative peak-to-peak of ``deformation`` above which a nearly constant
    angle trembles. Period: time per ``pi`` of rotation when tumbling; otherwise the period of
    the angle (swinging) or the deformation (trembling), nan for tank-treading. The mean angle is
    a time average over whole cycles when found (axial mean for tumbling, nan if the rotation has
    no preferred axis). Tumbling in either sense is detected.

    >>> import numpy as np
    >>> t = np.linspace(0.0, 40.0, 2001)
    >>> swing = classify(t, 0.6 + 0.2 * np.sin(t))
    >>> swing.regime, round(swing.period, 4), round(swing.amplitude, 4)
    ('swinging', 6.2832, 0.2)
    >>> classify(t, np.pi / 4 - 0.5 * t).regime
    'tumbling'
    >>> classify(t, np.full_like(t, 0.3)).regime
    'tank-treading'
    """
    t = _as_series("time", time, None)
    phi = _as_series("inclination_angle", inclination_angle, t.size)
    d = None if deformation is None else _as_series("deformation", deformation, t.size)
    if t.size < MIN_SAMPLES:
        raise ValueError(f"need at least {MIN_SAMPLES} samples, got {t.size}")
    if np.any(np.diff(t) <= 0):
        raise ValueError("time must be strictly increasing")
    if not 0 <= discard < 1:
        raise ValueError(f"discard must be a fraction in [0, 1), got {discard}")
    for name, tol in (("swing_tol", swing_tol), ("tremble_tol", tremble_tol)):
        if not (np.isfinite(tol) and tol > 0):
            raise ValueError(f"{name} must be positive and finite, got {tol}")
    keep = t >= t[0] + discard * (t[-1] - t[0])
    if np.count_nonzero(keep) < MIN_SAMPLES:
        raise ValueError(
            f"only {np.count_nonzero(keep)} samples remain after discard={discard}; "
            f"need at least {MIN_SAMPLES}"
        )
    t, phi = t[keep], phi[keep]
    d = None if d is None else d[keep]

    net = phi[-1] - phi[0]
    if abs(net) > np.pi:
        period, mean = _tumbling(t, phi if net < 0 else -phi)
        mean = mean if net < 0 else float(fold_angle(-mean))
        return RegimeSummary("tumbling", -_HALF_PI, _HALF_PI, mean, period, float("nan"))

    p2p = float(np.ptp(phi))
    if p2p > swing_tol:
        period, ta, tb = _oscillation(t, phi)
        # A bounded angle that moves without a whole oscillation in the window (a relaxation,
        # or the slow fall before a flip near the tumbling threshold) is no regime yet.
        regime = "swinging" if np.isfinite(period) else "unsettled"
    elif d is not None and np.ptp(d) > tremble_tol * abs(_window_mean(t, d, t[0], t[-1])):
        regime = "trembling"
        period, ta, tb = _oscillation(t, d)
    else:
        regime, period, ta, tb = "tank-treading", float("nan"), t[0], t[-1]
    raw_mean = _window_mean(t, phi, ta, tb)
    offset = float(fold_angle(raw_mean)) - raw_mean
    return RegimeSummary(
        regime,
        float(phi.min() + offset),
        float(phi.max() + offset),
        raw_mean + offset,
        period,
        0.5 * p2p,
    )


def flip_or_settle(
    time: ArrayLike, inclination_angle: ArrayLike, *, window: float = 5.0, tol: float = 1e-3
) -> tuple[str, float]:
    """How a uniform-membrane run near the tumbling threshold ended.

    ``("tumbling", t)`` if the angle ever passed -pi/2 (``t`` the first time it did);
    ``("tank-treading", drift)`` if it moved by less than ``tol`` over the last ``window``;
    else ``("unsettled", drift)``, ``drift`` being that last move. Near the threshold the
    angle falls slowly for a long time before a flip, which :func:`classify` on one window
    cannot tell from a settled angle or a swing.
    """
    t = _as_series("time", time, None)
    phi = _as_series("inclination_angle", inclination_angle, t.size)
    flipped = phi < -_HALF_PI
    if flipped.any():
        return "tumbling", float(t[np.argmax(flipped)])
    drift = float(phi[-1] - np.interp(t[-1] - window, t, phi))
    return ("tank-treading" if abs(drift) < tol else "unsettled"), drift
