"""Semi-implicit multistep schemes for the vesicle position X (a Dedalus-style registry).

Each scheme advances dX/dt = u(X) where the velocity is linear in the unknown new state
(bending, tension and the self-interaction are implicit) on a geometry X* extrapolated
from the history. With ``history[0] = X^n``, ``history[1] = X^(n-1)``, the previous step
k_prev and the new step k = omega k_prev, a scheme gives the coefficients of

    gamma0 X^(n+1) - X^ = k u(X^(n+1); X*),

stated in each docstring. Variable steps (omega != 1) serve the start-up, where steps grow
geometrically from a small first step so that the initial relaxation is resolved.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Coefficients:
    gamma0: float
    explicit: tuple[float, float]  # X^ = explicit[0] X^n + explicit[1] X^(n-1)
    extrapolation: tuple[float, float]  # X* = extrapolation[0] X^n + extrapolation[1] X^(n-1)

    def combine(self, weights: tuple[float, float], history: list[Array]) -> Array:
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


class SBDF1(Scheme):
    """Backward Euler with lagged geometry (first order):

        (X^(n+1) - X^n) / k = u(X^(n+1); X* = X^n).
    """

    order = 1
    steps = 1

    @staticmethod
    def coefficients(omega: float = 1.0) -> Coefficients:
        return Coefficients(1.0, (1.0, 0.0), (1.0, 0.0))


class SBDF2(Scheme):
    """Second-order semi-implicit BDF with extrapolated geometry, variable step:

        [(1+2w)/(1+w) X^(n+1) - (1+w) X^n + w^2/(1+w) X^(n-1)] / k = u(X^(n+1); X*),
        X* = (1+w) X^n - w X^(n-1),   w = k / k_prev;

    for w = 1: (3 X^(n+1) - 4 X^n + X^(n-1)) / (2k) = u(X^(n+1); 2 X^n - X^(n-1)).
    """

    order = 2
    steps = 2

    @staticmethod
    def coefficients(omega: float = 1.0) -> Coefficients:
        w = omega
        return Coefficients((1 + 2 * w) / (1 + w), (1 + w, -(w**2) / (1 + w)), (1 + w, -w))


SCHEMES: dict[int, type[Scheme]] = {1: SBDF1, 2: SBDF2}


def scheme_for(order: int) -> type[Scheme]:
    try:
        return SCHEMES[order]
    except KeyError:
        raise ValueError(f"order must be one of {sorted(SCHEMES)}, got {order}") from None


def startup_steps(dt: float, levels: int) -> list[float]:
    """Steps covering [0, dt] that grow geometrically: dt 2^-L, dt 2^-L, dt 2^-(L-1), ..., dt/2.

    The first is taken with SBDF1, the rest with the variable-step scheme (omega = 1, 2, ...).
    """
    if levels <= 0:
        return [dt]
    return [dt * 2.0**-levels] + [dt * 2.0**-j for j in range(levels, 0, -1)]
