"""The particle stress of a vesicle: its contribution to the stress of a dilute suspension.

Averaging the stress over a volume V of suspension (Batchelor, J. Fluid Mech. 41 (1970)
545), the part that the particles add to the Newtonian stress of the outer fluid
(viscosity eta_0, the unit) is ``Sigma^p = (1/V) sum_k Sigma_k`` with, for a vesicle of
inner viscosity lambda eta_0 whose membrane exerts the force density f on the fluid
(the convention of :mod:`mcvesicle.stokes`) and moves with velocity u,

    Sigma_k = int_Gamma [ -f x^T - (1 - lambda) (u n^T + n u^T) ] ds.

Derivation: the stress integrated over the vesicle (membrane included) is the traction
moment on its outer side, ``int (sigma_out n) x^T ds``; the outer traction is
``sigma_in n - f``, and the inner fluid's part ``int (sigma_in n) x^T ds = int sigma_in dA``
has the deviatoric part ``lambda int (u n^T + n u^T) ds``. The outer fluid's stress inside
the vesicle, ``int (u n^T + n u^T) ds``, is subtracted because the mean rate of strain
counts the whole volume. Only the deviatoric (trace-free) part carries rheology; the
isotropic part is a pressure.

The same Sigma sets the far field of the disturbance flow, the 2D stresslet
``u(x) = (tr Sigma) x / (4 pi r^2) - x (x . Sigma x) / (2 pi r^4) + O(r^-2)``
(``tests/test_rheology.py`` checks one against the other).

In shear u = (y, 0) (unit shear rate) a dilute suspension of area fraction phi has the
effective viscosity ``1 + [eta] phi`` with the intrinsic viscosity ``[eta] = Sigma_xy / A``
(A the vesicle's area); ``(Sigma_xx - Sigma_yy) / A`` is its first normal-stress difference
per unit area fraction. A rigid disc has [eta] = 2.

Forces between vesicles (the contact force of a suspension) are part of f. The moment is
taken about each vesicle's centroid x_k, so that Sigma_k is the vesicle's stresslet; a
vesicle on which they exert the net force F_k = int f ds adds -F_k x_k^T to the stress of
the suspension (the interparticle-force stress of Batchelor, J. Fluid Mech. 83 (1977) 97),
so that the vesicles together give
``sum_k (Sigma_k - F_k x_k^T)`` (:func:`suspension_stress`), the moment of all their forces
about one origin; with sum_k F_k = 0 it does not depend on that origin.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .geometry import Curve

Array = NDArray[np.float64]

__all__ = ["force_moment", "net_force", "particle_stress", "shear_rheology", "strain_moment",
           "suspension_stress"]


def _stacked(q: Array, n: int) -> Array:
    return np.stack([q[..., :n], q[..., n:]], axis=-2)  # (..., 2, N)


def force_moment(curve: Curve, force: ArrayLike) -> Array:
    """-int f x^T ds (..., 2, 2) for f stacked (..., 2N), symmetrised, x from the centroid
    (for a force- and torque-free f it does not depend on the origin)."""
    n = curve.n_points
    cx, cy = curve.centroid
    x = np.stack([curve.x - np.asarray(cx)[..., None], curve.y - np.asarray(cy)[..., None]], -2)
    ds = curve.speed * (2.0 * np.pi / n)  # trapezoidal weights
    moment = -np.einsum("...in,...jn,...n->...ij", _stacked(np.asarray(force, float), n), x, ds)
    return 0.5 * (moment + np.swapaxes(moment, -1, -2))


def net_force(curve: Curve, force: ArrayLike) -> Array:
    """int f ds (..., 2) for f stacked (..., 2N)."""
    ds = curve.speed * (2.0 * np.pi / curve.n_points)
    return np.asarray(np.einsum("...in,...n->...i", _stacked(np.asarray(force, float),
                                                             curve.n_points), ds),
                      dtype=np.float64)


def suspension_stress(stress: ArrayLike, centroid: ArrayLike, force: ArrayLike) -> Array:
    """The stress of K vesicles together, sum_k (Sigma_k - F_k x_k^T) symmetrised (the
    module), for their Sigma_k (K, ..., 2, 2), centroids x_k (K, ..., 2) and net forces
    F_k (K, ..., 2); x_k from their mean, so that a residual sum_k F_k does not move it."""
    x = np.asarray(centroid, dtype=float)
    x = x - x.mean(axis=0)
    f = np.asarray(force, dtype=float)
    pair = -np.einsum("k...i,k...j->...ij", f, x)
    return np.asarray(np.asarray(stress, dtype=float).sum(axis=0)
                      + 0.5 * (pair + np.swapaxes(pair, -1, -2)), dtype=np.float64)


def strain_moment(curve: Curve, velocity: ArrayLike) -> Array:
    """int (u n^T + n u^T) ds (..., 2, 2) for u stacked (..., 2N): twice the rate of strain
    integrated over the inside."""
    n = curve.n_points
    nx, ny = curve.normal
    ds = curve.speed * (2.0 * np.pi / n)
    m = np.einsum("...in,...jn,...n->...ij", _stacked(np.asarray(velocity, float), n),
                  np.stack([nx, ny], axis=-2), ds)
    return np.asarray(m + np.swapaxes(m, -1, -2), dtype=np.float64)


def particle_stress(curve: Curve, force: ArrayLike, velocity: ArrayLike,
                    viscosity_ratio: ArrayLike) -> Array:
    """Sigma (..., 2, 2) of the module for force and velocity stacked (..., 2N)."""
    lam = np.asarray(viscosity_ratio, dtype=float)[..., None, None]
    return np.asarray(force_moment(curve, force) - (1.0 - lam) * strain_moment(curve, velocity),
                      dtype=np.float64)


def shear_rheology(stress: ArrayLike, area: ArrayLike) -> tuple[Array, Array]:
    """The intrinsic viscosity Sigma_xy / A and the normal-stress difference
    (Sigma_xx - Sigma_yy) / A in unit shear, for Sigma (..., 2, 2) (see the module)."""
    sigma = np.asarray(stress, dtype=float)
    area = np.asarray(area, dtype=float)
    return sigma[..., 0, 1] / area, (sigma[..., 0, 0] - sigma[..., 1, 1]) / area
