"""Closed forms of the theory (uniform membranes, and the M != 2 periodic state).

All in physical, eps-free terms: delta = eps Q = sqrt(2 (1 - R_A)/3) is the mode-2
amplitude, and second-order amplitudes are eps^2 times the paper's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ...parameters import deformation_amplitude


def steady_deformation(reduced_area: float) -> float:
    """Taylor deformation D = delta + O(eps^3) (eq. (3.25) ``eqn:rstwoeqRA``, eq. (3.31)
    ``eqn:TaylorDeformConstB``)."""
    return deformation_amplitude(reduced_area)


def steady_inclination(reduced_area: float, viscosity_ratio: float) -> float:
    """phi = pi/4 - (1 + lam) sqrt((1 - R_A)/6) + O(eps^2) (eq. (3.33) ``phieq``)."""
    return np.pi / 4 - (1.0 + viscosity_ratio) * np.sqrt((1.0 - reduced_area) / 6.0)


def steady_tension(reduced_area: float, capillary: float) -> float:
    """Mean tension of the tank-treading state, P = 1/delta - 3/Ca (the paper's P_0)."""
    return 1.0 / deformation_amplitude(reduced_area) - 3.0 / capillary


@dataclass(frozen=True)
class SecondOrderShape:
    """Steady second-order shape eps^2 rho^(2) = a0 + a2 cos 2 theta + a4 cos 4 theta."""

    a0: float
    a2: float
    a4: float


def second_order_shape(
    reduced_area: float, viscosity_ratio: float, capillary: float
) -> SecondOrderShape:
    """Eq. (3.27) ``eqn:rhotwoeq`` with d = delta (b~_2/C = delta/Ca is split-free):

    a0 = -d^2,  a2 = (1 + lam) d^2,  a4 = -(3/4) d^2 (1 + 7 d/Ca) / (1 + 12 d/Ca).
    """
    d = deformation_amplitude(reduced_area)
    r = d / capillary
    return SecondOrderShape(-(d**2), (1.0 + viscosity_ratio) * d**2,
                            -0.75 * d**2 * (1.0 + 7.0 * r) / (1.0 + 12.0 * r))


def critical_viscosity_ratio(reduced_area: float) -> float:
    """lam_c = pi sqrt(3) / (2 sqrt(2) sqrt(1 - R_A)) - 1, where eq. (3.33) ``phieq`` reaches zero.

    This extrapolates an O(eps) formula to lam = O(1/eps); see docs/theory.md.
    """
    return np.pi * np.sqrt(3.0) / (2.0 * np.sqrt(2.0) * np.sqrt(1.0 - reduced_area)) - 1.0


def deformation_from_modes(a2: float, b2: float, a2_2: float = 0.0, b2_2: float = 0.0) -> float:
    """Eq. (3.30) ``eqn:TaylorDeform`` in physical amplitudes (first and second order)."""
    r = np.hypot(a2, b2)
    return float(r + (a2_2 * a2 + b2_2 * b2) / r)


def inclination_from_modes(a2: float, b2: float, a2_2: float = 0.0, b2_2: float = 0.0) -> float:
    """Eq. (3.32) ``eqn:incAngle``: arctan((-a2 + |.|)/b2) + (b2^(2) a2 - a2^(2) b2)/(2 |.|^2)."""
    r2 = a2**2 + b2**2
    return float(0.5 * np.arctan2(b2, a2) + (b2_2 * a2 - a2_2 * b2) / (2.0 * r2))


@dataclass(frozen=True)
class PeriodicState:
    """The M != 2 periodic state of the modal system (mean advection, one mode M).

    b^_2 = Ca/alpha_2 is steady and a^_2 = 0; the mode-M shape follows the rotating material,
    a^_M - i b^_M = S exp(i M tau/2) with S = -gamma G/(gamma alpha_M + i M/2),
    gamma = M/(2 (1 + lam) Ca); the tension P is fixed by the area form
    3 b^_2^2 + (M^2 - 1)|S|^2 = 2 (1 - R_A).
    """

    tension: float
    b2: float
    mode: int
    response: complex  # S

    def modes(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = self.response * np.exp(0.5j * self.mode * np.asarray(tau))
        return z.real, -z.imag


def periodic_state(
    reduced_area: float,
    viscosity_ratio: float,
    capillary: float,
    mode: int,
    forcing: complex,
) -> PeriodicState:
    """Exact periodic state for forcing g^c - i g^d = forcing * exp(i M tau / 2), M >= 3.

    The paper's quasi-steady form (eq. (4.52) ``eqn:ambmnot2``) is its limit Ca -> 0 with
    b^_2 = delta; here the mode-M response takes its share of the area form.
    """
    if mode < 3:
        raise ValueError("the periodic state is for M >= 3 (M = 2 couples to the flow)")
    target = 2.0 * (1.0 - reduced_area)
    gamma = mode / (2.0 * (1.0 + viscosity_ratio) * capillary)
    omega = 0.5 * mode

    def residual(alpha2: float) -> float:
        alpha_m = alpha2 + mode**2 - 4.0
        s2 = gamma**2 * abs(forcing) ** 2 / (gamma**2 * alpha_m**2 + omega**2)
        return 3.0 * (capillary / alpha2) ** 2 + (mode**2 - 1.0) * s2 - target

    hi = 1.0
    while residual(hi) > 0:
        hi *= 2.0
    alpha2 = brentq(residual, 1e-14, hi, xtol=1e-15, rtol=1e-15)
    alpha_m = alpha2 + mode**2 - 4.0
    s = -gamma * forcing / (gamma * alpha_m + 1j * omega)
    return PeriodicState((alpha2 - 3.0) / capillary, capillary / alpha2, mode, complex(s))
