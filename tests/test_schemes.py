"""The shared SBDF schemes: their order with variable steps, against a refined solution."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mcvesicle.schemes import SBDF1, SBDF2, scheme_for

A = -3.0  # the implicit part: a X; the explicit part g(X) = sin X, taken on X*


def _solve(scheme, steps: np.ndarray) -> float:
    """X(T) of dX/dt = a X + sin X, X(0) = 1, with the given steps: a X^(n+1) implicit,
    sin taken on the extrapolated X* (the first step SBDF1, as the engines start)."""
    history = [np.array(1.0), np.array(1.0)]
    k_prev = steps[0]
    for i, k in enumerate(steps):
        c = (SBDF1 if i == 0 else scheme).coefficients(k / k_prev)
        star = c.combine(c.extrapolation, history)
        x_new = (c.combine(c.explicit, history) + k * np.sin(star)) / (c.gamma0 - k * A)
        history, k_prev = [x_new, history[0]], k
    return float(history[0])


@pytest.mark.parametrize(("scheme", "order"), [(SBDF1, 1), (SBDF2, 2)])
def test_order_with_variable_steps(scheme, order):
    """Steps of ratios in [0.6, 1.6] (random, fixed seed) to T = 1, refined by halving each
    step: the error falls as 2^-order. Measured: SBDF1 0.99, 1.00, 1.00; SBDF2 1.82, 1.92,
    1.97 (the step ratios jump where two halves meet, which the coarsest levels feel)."""
    exact = solve_ivp(lambda t, x: A * x + np.sin(x), (0.0, 1.0), [1.0], rtol=1e-13,
                      atol=1e-15).y[0, -1]
    base = np.random.default_rng(3).uniform(0.6, 1.6, 40)
    base /= base.sum()
    errors = []
    for level in range(4):
        steps = np.repeat(base / 2**level, 2**level)
        errors.append(abs(_solve(scheme, steps) - exact))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert abs(orders[-1] - order) < 0.05 and np.all(orders > order - 0.2), orders


@pytest.mark.parametrize("scheme", [SBDF1, SBDF2])
def test_mean_velocity_is_the_step_the_coefficients_take(scheme):
    """(X^(n+1) - X^n)/k from gamma0 X^(n+1) - X^ = k u (constant step) equals
    mean_velocity((X^n - X^(n-1))/k, u)."""
    rng = np.random.default_rng(0)
    x_now, x_before, u = rng.standard_normal((3, 50))
    k = 0.01
    c = scheme.coefficients()
    x_new = (c.combine(c.explicit, [x_now, x_before]) + k * u) / c.gamma0
    w = (x_now - x_before) / k if scheme.steps == 2 else np.zeros(50)
    assert np.allclose((x_new - x_now) / k, scheme.mean_velocity(w, u), rtol=0, atol=1e-10)


def test_an_unknown_order_is_refused():
    assert scheme_for(2) is SBDF2
    with pytest.raises(ValueError, match="order must be one of"):
        scheme_for(3)
