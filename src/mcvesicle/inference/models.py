"""Forward models of an inclination-angle series, batched over parameter sets.

* :func:`theory_angles`: the leading-order angle equation for a mode-2 variation
  (eq. (4.39) ``eqn:phitO1M=2``, :class:`~mcvesicle.engines.theory.AngleEquation`),

      d phi/d tau = (cos 2 phi + k sin(2 phi + tau + psi)) / mu,

  integrated for B parameter sets at once by the classical Runge-Kutta method on a uniform
  grid of step h <= min(0.02, mu/10) and read at the observation times by cubic Hermite
  interpolation with the exact slopes (both O(h^4)). For M != 2 the leading-order theory
  has no angle dynamics at all (the material forces shape mode M, not the mode 2 that sets
  the angle), so those need the boundary-integral model.
* :func:`bim_series`: full simulations of the paper's parameter set, K at a time through the
  ensemble mode of the boundary-integral engine.

Parameters follow the paper (section 2.4): k = kappa_bar/C, mu = 2 (1 + lambda) delta with
delta = eps Q = sqrt(2 (1 - R_A)/3), psi the material phase (B/<B> = 1 + eps kappa_bar
cos(M theta0 + psi)), phi0 the initial inclination.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq

from ..config import Config, parse_config
from ..geometry import Curve, shape_with_reduced_area
from ..parameters import eps_from_reduced_area
from .data import DataError

Array = NDArray[np.float64]


def _angle_rhs(tau: float, phi: Array, mu: Array, k: Array, psi: Array) -> Array:
    return (np.cos(2 * phi) + k * np.sin(2 * phi + tau + psi)) / mu


def theory_angles(tau: Array, mu: Array, k: Array, psi: Array, phi0: Array) -> Array:
    """phi(tau) (B, n) for B parameter sets (each argument (B,)); tau starts at 0."""
    mu, k, psi, phi0 = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (mu, k, psi, phi0))
    span = float(tau[-1])
    h = min(0.02, 0.1 * float(np.min(mu)))
    steps = max(int(np.ceil(span / h)), 1)
    h = span / steps
    phi = np.empty((steps + 1, phi0.size))
    slope = np.empty_like(phi)
    phi[0] = phi0
    for i in range(steps):
        t, p = i * h, phi[i]
        k1 = _angle_rhs(t, p, mu, k, psi)
        slope[i] = k1
        k2 = _angle_rhs(t + h / 2, p + h / 2 * k1, mu, k, psi)
        k3 = _angle_rhs(t + h / 2, p + h / 2 * k2, mu, k, psi)
        k4 = _angle_rhs(t + h, p + h * k3, mu, k, psi)
        phi[i + 1] = p + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    slope[steps] = _angle_rhs(span, phi[steps], mu, k, psi)
    # Cubic Hermite interpolation between grid nodes, with the exact slopes.
    j = np.minimum((tau / h).astype(int), steps - 1)
    s = (tau / h - j)[:, None]
    h00, h10 = (1 + 2 * s) * (1 - s) ** 2, s * (1 - s) ** 2
    h01, h11 = s**2 * (3 - 2 * s), s**2 * (s - 1)
    out = h00 * phi[j] + h10 * h * slope[j] + h01 * phi[j + 1] + h11 * h * slope[j + 1]
    return out.T


@dataclass(frozen=True)
class BimResolution:
    """The full simulations' resolution: N points (even, >= 8) and a fixed step dt."""

    points: int = 32
    dt: float = 0.01

    def __post_init__(self) -> None:
        if self.points < 8 or self.points % 2:
            raise ValueError(f"BimResolution.points: an even number >= 8, got {self.points}")
        if not self.dt > 0.0:
            raise ValueError(f"BimResolution.dt: a positive step, got {self.dt}")


@dataclass(frozen=True)
class PaperParameters:
    """One vesicle in the paper's parameters (Q = 3 fixes the split of eps Q)."""

    kappa_bar_over_c: float
    reduced_area: float
    viscosity_ratio: float
    phase: float
    inclination: float
    mode: int
    c: float = 1.0

    @property
    def eps(self) -> float:
        return eps_from_reduced_area(self.reduced_area)

    def config(self, t_end: float, resolution: BimResolution, save_every: int,
               probe: tuple[float, float] | None = None) -> Config:
        """The boundary-integral run of this vesicle, recording the flow at ``probe`` (from
        the vesicle's centre) if given."""
        eps = self.eps
        return parse_config({
            "engine": "bim",
            "physics": {"reduced_area": self.reduced_area,
                        "viscosity_ratio": self.viscosity_ratio,
                        "capillary": eps * self.c},
            "membrane": {"bending": [{"mode": self.mode, "phase": self.phase,
                                      "amplitude": eps * self.kappa_bar_over_c * self.c}]},
            "initial": {"inclination": self.inclination},
            # fixed steps: a fit's ensemble of trial vesicles must not share the steps the
            # stiffest of them needs, and its resolution is calibrated (docs/inference.md)
            "numerics": {"points": resolution.points, "dt": resolution.dt, "t_end": t_end,
                         "adaptive": False, "area_tol": 0.05, "length_tol": 0.05},
            "output": {"save_every": save_every},
            **({"probes": {"points": [list(probe)]}} if probe is not None else {}),
        })


def bim_series(tau: Array, vesicles: Sequence[PaperParameters],
               resolution: BimResolution = BimResolution(),
               probe: tuple[float, float] | None = None) -> tuple[Array, Array, Array]:
    """(phi, D, p) at tau, each (K, n), by K boundary-integral runs advanced together; p the
    pressure at ``probe`` (NaN without one; the first frame, which has none, is left out of
    its interpolant).

    NaN rows for a vesicle whose run failed.
    """
    from ..simulate import run_ensemble

    save_every = 2
    frame = resolution.dt * save_every
    t_end = frame * np.ceil(float(tau[-1]) / frame + 1e-9)
    configs = [v.config(float(t_end), resolution, save_every, probe) for v in vesicles]
    phi = np.full((len(vesicles), tau.size), np.nan)
    deformation, pressure = phi.copy(), phi.copy()
    for i, ds in enumerate(run_ensemble(configs)):
        time, angle, d = (ds[name].values for name in ("time", "inclination_angle",
                                                         "deformation"))
        if ds.attrs["status"] == "complete" and np.all(np.isfinite(angle)):
            phi[i] = CubicSpline(time, angle)(tau)
            deformation[i] = CubicSpline(time, d)(tau)
            if probe is not None:
                p = ds["probe_pressure"].values[1:, 0]
                if np.all(np.isfinite(p)):  # NaN: the membrane passed over the probe
                    pressure[i] = CubicSpline(time[1:], p)(tau)
    return phi, deformation, pressure


#: The least reduced area of the family of shapes :func:`reduced_area_from_deformation`
#: inverts.
LEAST_REDUCED_AREA = 0.52


@cache
def _mode2_deformation(ra: float) -> float:
    x, y, _ = shape_with_reduced_area(ra, {2: (1.0, 0.0)}, 128)
    return float(Curve.from_points(x, y).deformation())


def reduced_area_from_deformation(deformation: float) -> float:
    """R_A of the mode-2 shape r = 1 + s cos 2 theta whose Taylor deformation is D.

    The inverse of ``Curve.deformation`` on the family of initial shapes used by the
    simulations (``initial.kind = "modes"``) for R_A from LEAST_REDUCED_AREA to 1 (D from
    0.489 to 0); D = delta + O(delta^2) for small D. A D outside that range is refused
    (DataError).
    """
    largest = _mode2_deformation(LEAST_REDUCED_AREA)
    if not 0.0 < deformation < largest:
        raise DataError(f"deformation: the mean {deformation:.3g} lies outside the shapes the "
                        f"fit can take, (0, {largest:.3f}) (reduced areas above "
                        f"{LEAST_REDUCED_AREA})")
    return float(brentq(lambda ra: _mode2_deformation(ra) - deformation, LEAST_REDUCED_AREA,
                        1.0 - 1e-12, xtol=1e-14))
