"""The reduced-order Fourier-mode system of the paper, in physical (eps-free) variables.

The paper writes r/a = 1 + eps*rho, rho = sum a_n cos(n theta) + b_n sin(n theta), and
evolves a_n, b_n in t_paper (eq. (2.23) ``eqn:angen``, eq. (2.24) ``eqn:bngen``). With the physical
amplitudes a^_n = eps a_n, material variations c^_n = eps c_n (bending, B/<B> = 1 + kappa^)
and e^_n = eps e_n (spontaneous curvature), Ca = eps C and strain time tau = eps t_paper,
eps drops out exactly:

    d a^_n/d tau = -2 n A_n,            A_n = (alpha_n a^_n + g^c_n) / (4 (1 + lam) Ca),
    d b^_n/d tau = delta_n2/(1 + lam) - 2 n B_n,  B_n = (alpha_n b^_n + g^d_n) / (4 (1+lam) Ca),
    alpha_n = Ca P + n^2 - 1                                       (eq. (2.18) ``eq:alphan``),

with the material forcing g_n = (1 - H0)(c^_n, d^_n) - (e^_n, f^_n) (eq. (2.17) ``eqn:JnKn``).
The mean tension P (the paper's P_0, eq. (2.19) ``eqn:pressure``) is the Lagrange multiplier that
keeps the area form sum_n (n^2-1)(a^_n^2 + b^_n^2) = 2 (1 - R_A) constant:

    P = [6 b^_2 - Ca^-1 sum_n n (n^2-1) C_n] / sum_n n (n^2-1) (a^_n^2 + b^_n^2),
    C_n = (n^2 - 1)(a^_n^2 + b^_n^2) + a^_n g^c_n + b^_n g^d_n         (eq. (2.20) ``eqcn``).

The paper prints the weights n(2n^2 - 1) and 14 b_2 instead (``closure="paper"``), which
keeps sum (2n^2 - 1)(a_n^2 + b_n^2) constant: the same when only mode 2 is active, wrong
otherwise (docs/errata.md, erratum E1).

Mode n = 1 is a translation and stays frozen. The material rides on the membrane with the
mean tangential velocity -1/2 (the paper's approximation, ``advection="mean"``), or with
the full leading-order tangential velocity (eq. (2.16) ``eqn:us``, ``advection="full"``):

    u_s(theta) = -1/2 + cos(2 theta)/(2 (1 + lam)) - 2 sum_n (B_n cos n theta - A_n sin n theta),

tracked on N Lagrangian material points theta_j(tau) with the Jacobian J_j = d theta/d theta0
(d log J/d tau = d u_s/d theta = -u_n), so that the forcing modes are spectrally accurate
trapezoidal sums over the labels.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

Array = NDArray[np.float64]
FieldFn = Callable[[Array], Array]


@dataclass(frozen=True)
class ModalSystem:
    """Right-hand side of the modal ODE for the shape modes ``modes`` (which include 2).

    With mean advection a mode with no forcing and no initial amplitude stays zero, so the
    caller may carry only the active modes; the result is the same, exactly.

    ``forcing0`` is g0(theta0) = (1 - H0) kappa^(theta0) - zeta^(theta0), the combined
    material forcing as a function of the material label (only its variation matters).
    """

    viscosity_ratio: float
    capillary: float
    modes: tuple[int, ...]
    forcing0: FieldFn
    closure: Literal["area", "paper"] = "area"
    advection: Literal["mean", "full"] = "mean"
    points: int = 64
    _n: Array = field(init=False, repr=False)
    _g0_modes: tuple[Array, Array] = field(init=False, repr=False)
    _g0_points: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if 2 not in self.modes or min(self.modes) < 2 or len(set(self.modes)) != len(self.modes):
            raise ValueError("modes must be distinct, >= 2, and include 2")
        n = np.array(sorted(self.modes), dtype=float)
        object.__setattr__(self, "_n", n)
        # Fourier coefficients of g0 over the label by a fine trapezoidal rule.
        fine = max(4 * int(n[-1]) + 16, 256)
        th = 2.0 * np.pi * np.arange(fine) / fine
        g = self.forcing0(th)
        gc = (np.cos(np.outer(n, th)) @ g) * (2.0 / fine)
        gd = (np.sin(np.outer(n, th)) @ g) * (2.0 / fine)
        object.__setattr__(self, "_g0_modes", (gc, gd))
        labels = 2.0 * np.pi * np.arange(self.points) / self.points
        object.__setattr__(self, "_g0_points", self.forcing0(labels))

    # --- state layout: [a_2..a_N, b_2..b_N] (+ [theta_j, log J_j] for full advection)
    @property
    def mode_numbers(self) -> NDArray[np.int_]:
        return self._n.astype(int)

    @property
    def n_shape(self) -> int:
        return self._n.size

    @property
    def labels(self) -> Array:
        return 2.0 * np.pi * np.arange(self.points) / self.points

    def initial_state(self, a: Array, b: Array) -> Array:
        """State vector from the amplitudes a, b of ``mode_numbers``."""
        y = [np.asarray(a, float), np.asarray(b, float)]
        if self.advection == "full":
            y += [self.labels.copy(), np.zeros(self.points)]
        return np.concatenate(y)

    def split(self, y: Array) -> tuple[Array, Array]:
        m = self.n_shape
        return y[:m], y[m : 2 * m]

    def material_positions(self, tau: Array, y: Array) -> Array:
        """Polar angle theta_j of each material point, (..., points)."""
        if self.advection == "full":
            m = 2 * self.n_shape
            return y[..., m : m + self.points]
        return self.labels - 0.5 * np.asarray(tau)[..., None]

    def forcing(self, tau: float, y: Array) -> tuple[Array, Array]:
        """Modes (g^c_n, g^d_n) of the material forcing at time tau, for ``mode_numbers``."""
        n = self._n
        if self.advection == "mean":
            # g(theta, tau) = g0(theta + tau/2): c - i d rotates as exp(i n tau / 2).
            gc0, gd0 = self._g0_modes
            c, s = np.cos(0.5 * n * tau), np.sin(0.5 * n * tau)
            return gc0 * c + gd0 * s, gd0 * c - gc0 * s
        m = 2 * self.n_shape
        theta = y[m : m + self.points]
        jac = np.exp(y[m + self.points :])
        w = self._g0_points * jac * (2.0 / self.points)
        return np.cos(np.outer(n, theta)) @ w, np.sin(np.outer(n, theta)) @ w

    def tension(self, a: Array, b: Array, gc: Array, gd: Array) -> float:
        """Mean tension P (the paper's P_0 in physical scaling) from the closure."""
        n = self._n
        ca = self.capillary
        amp2 = a**2 + b**2
        cn = (n**2 - 1.0) * amp2 + a * gc + b * gd
        if self.closure == "area":
            w, drive = n * (n**2 - 1.0), 6.0
        else:
            w, drive = n * (2.0 * n**2 - 1.0), 14.0
        return float((drive * b[0] - np.dot(w, cn) / ca) / np.dot(w, amp2))  # b[0] is mode 2

    def velocity_modes(self, y: Array, tau: float) -> tuple[Array, Array, float]:
        """(A_n, B_n, P) of eq. (2.17) ``eqn:JnKn`` and eq. (2.19) ``eqn:pressure`` at state y."""
        a, b = self.split(y)
        gc, gd = self.forcing(tau, y)
        p = self.tension(a, b, gc, gd)
        alpha = self.capillary * p + self._n**2 - 1.0
        k = 1.0 / (4.0 * (1.0 + self.viscosity_ratio) * self.capillary)
        return k * (alpha * a + gc), k * (alpha * b + gd), p

    def rhs(self, tau: float, y: Array) -> Array:
        n = self._n
        big_a, big_b, _ = self.velocity_modes(y, tau)
        da = -2.0 * n * big_a
        db = -2.0 * n * big_b
        db[0] += 1.0 / (1.0 + self.viscosity_ratio)
        if self.advection == "mean":
            return np.concatenate([da, db])
        theta = y[2 * self.n_shape : 2 * self.n_shape + self.points]
        lam = self.viscosity_ratio
        cos_nt, sin_nt = np.cos(np.outer(theta, n)), np.sin(np.outer(theta, n))
        u_s = -0.5 + np.cos(2 * theta) / (2 * (1 + lam)) - 2 * (cos_nt @ big_b - sin_nt @ big_a)
        u_n = np.sin(2 * theta) / (1 + lam) - 2 * (cos_nt @ (n * big_a) + sin_nt @ (n * big_b))
        return np.concatenate([da, db, u_s, -u_n])

    def area_form(self, y: Array) -> Array:
        """sum_n (n^2 - 1)(a_n^2 + b_n^2) = 2 (1 - R_A) along the last axis of y's shape part."""
        m = self.n_shape
        a, b = y[..., :m], y[..., m : 2 * m]
        return ((self._n**2 - 1.0) * (a**2 + b**2)).sum(axis=-1)

    def integrate(self, y0: Array, t_eval: Array, rtol: float = 1e-10) -> Array:
        """Integrate with LSODA (switches to BDF when the bending modes make the system stiff).

        Returns the states at ``t_eval``, shape (len(t_eval), len(y0)).
        """
        sol = solve_ivp(
            self.rhs,
            (float(t_eval[0]), float(t_eval[-1])),
            y0,
            method="LSODA",
            t_eval=t_eval,
            rtol=rtol,
            atol=rtol * 1e-3,
        )
        if not sol.success:
            raise RuntimeError(f"theory integration failed: {sol.message}")
        return sol.y.T
