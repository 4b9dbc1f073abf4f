"""Semi-implicit multistep schemes (a Dedalus-style registry), shared by the engines.

Each scheme advances dX/dt = u where u is linear in the unknown new state (the implicit
part: bending, tension, the self-interaction, the viscous flow) and the rest is taken on a
state X* extrapolated from the history. With ``history[0] = X^n``, ``history[1] = X^(n-1)``,
the previous step k_prev and the new step k = omega k_prev, a scheme gives the coefficients
of

    gamma0 X^(n+1) - X^ = k u(X^(n+1); X*),

stated in each docstring: semi-implicit BDF (SBDF; Ascher, Ruuth & Wetton 1995, SIAM J.
Numer. Anal. 32, 797; with variable steps, Wang & Ruuth 2008, J. Comput. Math. 26, 838).
The boundary-integral engine takes variable steps (its start-up and its error-controlled
steps); the level-set engine takes constant steps (omega = 1) for the membrane and the
flow's inertia.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Coefficients:
    """The coefficients of one step: gamma0 X^(n+1) - X^ = k u(X^(n+1); X*)."""

    gamma0: float
    explicit: tuple[float, float]  # X^ = explicit[0] X^n + explicit[1] X^(n-1)
    extrapolation: tuple[float, float]  # X* = extrapolation[0] X^n + extrapolation[1] X^(n-1)

    def combine(self, weights: tuple[float, float], history: list[Array]) -> Array:
        """weights[0] history[0] + weights[1] history[1] (the second term only if its
        weight is not zero)."""
        out = weights[0] * history[0]
        if weights[1] != 0.0:
            out = out + weights[1] * history[1]
        return out


class Scheme:
    """A semi-implicit scheme: its order and its coefficients for a step ratio omega."""

    order: ClassVar[int]
    steps: ClassVar[int]  # history length needed

    @staticmethod
    def coefficients(omega: float = 1.0) -> Coefficients:
        raise NotImplementedError

    @staticmethod
    def mean_velocity(previous: Array, velocity: Array) -> Array:
        """(X^(n+1) - X^n) / k of a constant step (omega = 1), from the last step's
        w^n = (X^n - X^(n-1)) / k and the new velocity u^(n+1)."""
        raise NotImplementedError


class SBDF1(Scheme):
    """Backward Euler with lagged geometry (first order):

        (X^(n+1) - X^n) / k = u(X^(n+1); X* = X^n).
    """

    order = 1
    steps = 1

    @staticmethod
    def coefficients(omega: float = 1.0) -> Coefficients:
        return Coefficients(1.0, (1.0, 0.0), (1.0, 0.0))

    @staticmethod
    def mean_velocity(previous: Array, velocity: Array) -> Array:
        """u^(n+1) itself."""
        return velocity


class SBDF2(Scheme):
    """Second-order semi-implicit BDF with extrapolated geometry, variable step:

        [(1+2w)/(1+w) X^(n+1) - (1+w) X^n + w^2/(1+w) X^(n-1)] / k = u(X^(n+1); X*),
        X* = (1+w) X^n - w X^(n-1),   w = k / k_prev;

    for w = 1: (3 X^(n+1) - 4 X^n + X^(n-1)) / (2k) = u(X^(n+1); 2 X^n - X^(n-1)), that is
    X^(n+1) = X* + (2k/3) (u^(n+1) - w^n) with w^n = (X^n - X^(n-1)) / k.
    """

    order = 2
    steps = 2

    @staticmethod
    def coefficients(omega: float = 1.0) -> Coefficients:
        w = omega
        return Coefficients((1 + 2 * w) / (1 + w), (1 + w, -(w**2) / (1 + w)), (1 + w, -w))

    @staticmethod
    def mean_velocity(previous: Array, velocity: Array) -> Array:
        """(X^(n+1) - X^n) / k = (w^n + 2 u^(n+1)) / 3: the w = 1 equation above solved
        for X^(n+1) - X^n."""
        return (previous + 2.0 * velocity) / 3.0


SCHEMES: dict[int, type[Scheme]] = {1: SBDF1, 2: SBDF2}


def scheme_for(order: int) -> type[Scheme]:
    """The scheme of the given order; ValueError for another order."""
    try:
        return SCHEMES[order]
    except KeyError:
        raise ValueError(f"order must be one of {sorted(SCHEMES)}, got {order}") from None
