"""The inclination-angle equation for a mode-2 material variation, and its asymptotics.

With the shape in mode 2 only, (a^_2, b^_2) = delta (cos 2 phi, sin 2 phi) with
delta = eps Q, and a mode-2 forcing advected with the mean tangential velocity, the modal
system reduces exactly to (eq. (4.39) ``eqn:phitO1M=2``, eq. (4.40) ``po2``, in strain time tau)

    d phi / d tau = (1/mu) [cos(2 phi) + k sin(2 phi + tau + psi)],   mu = 2 (1 + lam) delta,

with k = kappa_bar/C (the forcing amplitude over Ca) and psi the material phase. In the
paper's variables mu = eps/beta; the paper prints beta = 1/((1 + lam) Q), which drops the
factor 1/2 of phi = arg(a_2 + i b_2)/2 (docs/errata.md, erratum E2): the derived value is
beta = 1/(2 (1 + lam) Q). ``prefactor="paper"`` keeps the printed one.

Every asymptotic solution of the paper depends on eps and beta only through mu and k, so
they are written here in those split-free terms:

* small k (eq. (4.41) ``posol``): phi = pi/4 + (k/2) cos tau;
* large k (the expansion after eq. (4.41) ``posol``): phi = pi/2 - tau/2 - (2 cos tau - mu)/(4 k);
* near k = 1 (eq. (4.50) ``po_left``, eq. (4.51) ``po_right``, eq. (4.49) ``PARAM``,
  appendix F), with s = (tau - 3 pi/2)/sqrt(mu) and
  Y = sqrt(eps) Upsilon = sqrt(pi mu) (1 - 4 (k-1)/mu)/8,
  phi = 3 pi/8 - tau/4 + Y erfcx(-s)                                  (tau <= 3 pi/2),
  phi = 3 pi/8 - tau/4 + atan(tan(2 Y) exp(s^2)) - Y erfcx(s)           (tau >= 3 pi/2),
  continued periodically (period 2 pi, with a shift of -pi per period when tumbling);
* the swing/tumble threshold k_c = 1 + mu/4 + o(mu), from the sign of 1 - 4 beta alpha.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp
from scipy.special import erfcx

from ...parameters import deformation_amplitude

Array = NDArray[np.float64]


@dataclass(frozen=True)
class AngleEquation:
    """d phi/d tau = (cos 2 phi + k sin(2 phi + tau + psi)) / mu."""

    mu: float
    k: float
    psi: float = 0.0

    @classmethod
    def from_physics(
        cls,
        reduced_area: float,
        viscosity_ratio: float,
        kappa_bar_over_c: float,
        psi: float = 0.0,
        prefactor: Literal["derived", "paper"] = "derived",
    ) -> AngleEquation:
        delta = deformation_amplitude(reduced_area)
        factor = 2.0 if prefactor == "derived" else 1.0
        return cls(factor * (1.0 + viscosity_ratio) * delta, kappa_bar_over_c, psi)

    def rhs(self, tau: float, phi: Array) -> Array:
        return (np.cos(2 * phi) + self.k * np.sin(2 * phi + tau + self.psi)) / self.mu

    def solve(self, tau: ArrayLike, phi0: float, rtol: float = 1e-11) -> Array:
        """phi at the times ``tau`` (tau[0] is the initial time), by an adaptive RK method."""
        tau = np.asarray(tau, dtype=float)
        sol = solve_ivp(
            self.rhs,
            (tau[0], tau[-1]),
            [phi0],
            method="DOP853",
            t_eval=tau,
            rtol=rtol,
            atol=rtol * 1e-2,
            max_step=0.05 * min(1.0, self.mu**0.5),
        )
        if not sol.success:
            raise RuntimeError(f"angle equation integration failed: {sol.message}")
        return sol.y[0]


def small_k_solution(
    tau: ArrayLike, mu: float, k: float, form: Literal["paper", "linear"] = "paper"
) -> Array:
    """Periodic solution as k -> 0.

    ``paper``: pi/4 + (k/2) cos tau (eq. (4.41) ``posol``, error O(k^2, mu k));
    ``linear``: the exact periodic solution of the equation linearised in k,
    pi/4 + k (2 cos tau + mu sin tau)/(4 + mu^2) (error O(k^2) at any mu).
    """
    tau = np.asarray(tau, dtype=float)
    if form == "paper":
        return np.pi / 4 + 0.5 * k * np.cos(tau)
    return np.pi / 4 + k * (2 * np.cos(tau) + mu * np.sin(tau)) / (4 + mu**2)


def large_k_solution(tau: ArrayLike, mu: float, k: float) -> Array:
    """Rigid-body tumbling as k -> infinity: pi/2 - tau/2 - (2 cos tau - mu)/(4 k).

    The paper prints eps (1 + lam) Q for mu, i.e. eps/beta with its beta (erratum E2).
    """
    tau = np.asarray(tau, dtype=float)
    return np.pi / 2 - tau / 2 - (2 * np.cos(tau) - mu) / (4 * k)


def critical_kappa_bar_over_c(mu: float) -> float:
    """Leading-order swing/tumble threshold k_c = 1 + mu/4 (1 - 4 beta alpha = 0)."""
    return 1.0 + mu / 4.0


def composite_solution(tau: ArrayLike, mu: float, k: float) -> Array:
    """Matched-asymptotic composite solution for k = 1 + O(mu) (labels po_left, po_right).

    Valid away from the initial layer tau = O(mu). The exponential of the inner solution is
    exp(s^2) with s = (tau - 3 pi/2)/sqrt(mu); the paper's eq. (4.51) ``po_right`` prints
    exp(s sqrt(mu) /mu) without the square (erratum E4).
    """
    tau = np.asarray(tau, dtype=float)
    y = np.sqrt(np.pi * mu) * (1.0 - 4.0 * (k - 1.0) / mu) / 8.0
    shift = 0.0 if y > 0 else -np.pi  # a swing returns; a tumble loses pi per period
    t0 = 1.5 * np.pi
    period = np.floor(np.maximum(tau - t0, 0.0) / (2 * np.pi))
    local = tau - 2 * np.pi * period
    s = (local - t0) / np.sqrt(mu)
    outer = 3 * np.pi / 8 - local / 4
    with np.errstate(over="ignore", invalid="ignore"):
        growth = np.exp(np.minimum(s, 26.0) ** 2)  # saturates the atan; exp(676) is finite
        right = outer + np.arctan(np.tan(2 * y) * growth) - y * erfcx(np.maximum(s, 0.0))
        left = outer + y * erfcx(-np.minimum(s, 0.0))
    return np.where(local <= t0, left, right) + shift * period
