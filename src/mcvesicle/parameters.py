"""The one place where paper parameters and physical (simulation) parameters meet.

The paper (Gera, Salac & Spagnolie, section 2.4) writes the shape as r/a = 1 + eps*rho with
rho = O(1), the bending stiffness as B/<B> = 1 + eps*kappa, the spontaneous curvature as
a*H~ = H0 + eps*zeta, the capillary number as Ca = eps*C, and measures time t_paper in
units of eps/gamma_dot. The small parameter is tied to the reduced area by
eps = sqrt(2/3) sqrt(1 - R_A) / Q (eq. (2.4) ``eq: A`` and the definition of Q).

The physical (canonical) description used by every engine has no eps: amplitudes are the
products eps*kappa_bar and eps*zeta_bar, Ca = eps*C, and time is in strain units
t = gamma_dot * t_dim = eps * t_paper = tau. Any split of eps*Q into eps and Q gives the
same physical problem.
"""

from __future__ import annotations

import math


def deformation_amplitude(reduced_area: float) -> float:
    """delta = eps*Q = sqrt(2 (1 - R_A) / 3), the physical mode-2 amplitude (eq. (3.25)
    ``eqn:rstwoeqRA``)."""
    return math.sqrt(2.0 * (1.0 - reduced_area) / 3.0)


def reduced_area_from_eps(eps: float, q: float = 3.0) -> float:
    """R_A = 1 - (3/2) (eps Q)^2, the inverse of eps = sqrt(2/3) sqrt(1 - R_A)/Q."""
    return 1.0 - 1.5 * (eps * q) ** 2


def eps_from_reduced_area(reduced_area: float, q: float = 3.0) -> float:
    """eps = sqrt(2/3) sqrt(1 - R_A) / Q."""
    return math.sqrt(2.0 / 3.0) * math.sqrt(1.0 - reduced_area) / q


def capillary_from_paper(eps: float, c: float) -> float:
    """Ca = eps * C."""
    return eps * c


def amplitude_from_paper(eps: float, bar: float) -> float:
    """Physical amplitude of a material variation, eps * kappa_bar (or eps * zeta_bar)."""
    return eps * bar


def kappa_bar_over_c(amplitude: float, capillary: float) -> float:
    """kappa_bar / C = (eps kappa_bar) / (eps C): the M = 2 control parameter, split-free."""
    return amplitude / capillary
