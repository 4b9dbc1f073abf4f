"""One semi-implicit step of the boundary-integral vesicle equations (batched).

Unknowns: the new positions X^(n+1) (stacked [x; y], 2N) and the tension sigma (N).
With the geometry frozen at X* (from the scheme), A = ((1+lam)/2) I - (1-lam) D and S the
single layer on X*, the step solves the dense (3N x 3N) linear system

    A (gamma0 X^(n+1) - X^) / dt = u_inf(X*) + S [F_b X^(n+1) + f_b0 + T sigma]
    s* . dX^(n+1)/dalpha = l0

where F_b X + f_b0 is the frozen-geometry bending force and T sigma the tension force
(:mod:`mcvesicle.membrane`). The second line is local inextensibility written for the new
positions: the length element of every material point keeps its initial value l0, which
also removes any drift of the length element left by earlier steps.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from ...geometry import Curve
from ...membrane import membrane_operators
from .flows import background_velocity
from .potentials import double_layer_matrix, single_layer_matrix
from .timestepping import Coefficients

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Physics:
    """Per-vesicle parameters, each (K,) for an ensemble of K vesicles (or scalars)."""

    viscosity_ratio: Array
    capillary: Array
    bending: Array  # b at the material points, (K, N)
    curvature: Array  # a H~ at the material points, (K, N)
    stretch0: Array  # initial length element |dX/dalpha|, (K, N)
    flow: str = "shear"
    width: float = 5.0


#: Strain over which the filter acts with its full strength exp(-36 (|k|/(N/2))^36).
FILTER_STRAIN = 0.01


def hou_li_filter(n: int, h: float = FILTER_STRAIN) -> Array:
    """Spectral filter exp(-36 (|k|/(N/2))^36 h/0.01) (Hou, Lowengrub & Shelley 1994).

    It leaves the resolved modes untouched (below 1e-15 for |k| < 0.37 N/2) and damps the
    near-Nyquist modes in which aliasing of the nonlinear terms would otherwise grow. The
    strength is proportional to the step h, so that the filter acts as a fixed high-order
    dissipation per unit strain and does not spoil the temporal order of the scheme.
    """
    k = np.arange(n // 2 + 1) / (n / 2)
    return np.exp(-36.0 * k**36 * (h / FILTER_STRAIN))


def apply_filter(xs: Array, weights: Array) -> Array:
    """Filter stacked positions (..., 2N) component-wise."""
    n = xs.shape[-1] // 2
    out = np.fft.irfft(np.fft.rfft(xs.reshape(*xs.shape[:-1], 2, n), axis=-1) * weights, n=n)
    return out.reshape(xs.shape)


@lru_cache(maxsize=16)
def _identity(n: int) -> Array:
    eye = np.eye(n)
    eye.setflags(write=False)
    return eye


def curve_of(xs: Array) -> Curve:
    n = xs.shape[-1] // 2
    return Curve.from_points(xs[..., :n], xs[..., n:])


def step(coef: Coefficients, history: list[Array], physics: Physics, dt: float
         ) -> tuple[Array, Array]:
    """Advance one step of size dt; returns (X^(n+1), sigma^(n+1)), shapes (K, 2N), (K, N)."""
    xs = coef.combine(coef.extrapolation, history)
    curve = curve_of(xs)
    k, n2 = xs.shape
    n = n2 // 2
    lam = np.asarray(physics.viscosity_ratio, dtype=float).reshape(-1)
    single = single_layer_matrix(curve)
    ops = membrane_operators(curve, physics.bending, physics.curvature, physics.capillary)

    eye = _identity(n2)
    if np.all(lam == 1.0):
        a_op = np.broadcast_to(eye, (k, n2, n2))
    else:
        a_op = (0.5 * (1.0 + lam))[:, None, None] * eye - (1.0 - lam)[:, None, None] * (
            double_layer_matrix(curve)
        )
    ux, uy = background_velocity(physics.flow, xs[:, :n], xs[:, n:], physics.width)
    u_inf = np.concatenate([ux, uy], axis=-1)

    system = np.empty((k, 3 * n, 3 * n))
    # S @ blockdiag(K, K) = [S[:, :N] K, S[:, N:] K]: half the work of the full product.
    np.matmul(single[:, :, :n], ops.bending_block, out=system[:, :n2, :n])
    np.matmul(single[:, :, n:], ops.bending_block, out=system[:, :n2, n:n2])
    system[:, :n2, :n2] *= -dt
    system[:, :n2, :n2] += coef.gamma0 * a_op
    np.matmul(single, ops.tension, out=system[:, :n2, n2:])
    system[:, :n2, n2:] *= -dt
    system[:, n2:, :n2] = ops.stretch
    system[:, n2:, n2:] = 0.0
    rhs = np.empty((k, 3 * n))
    hist = coef.combine(coef.explicit, history)
    a_hist = hist if np.all(lam == 1.0) else (a_op @ hist[..., None])[..., 0]
    rhs[:, :n2] = a_hist + dt * (
        u_inf + (single @ ops.bending_rhs[..., None])[..., 0]
    )
    rhs[:, n2:] = physics.stretch0
    sol = np.linalg.solve(system, rhs[..., None])[..., 0]
    return sol[:, :n2], sol[:, n2:] + ops.tension_shift
