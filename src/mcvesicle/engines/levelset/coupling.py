"""One semi-implicit step of the membrane coupled to the grid flow.

The membrane is sampled at N points X* on the zero set of the level set, equally spaced in
arclength, with b = B/<B> and h = a H~ from their material labels. With the geometry frozen
at X*, the step solves for the new point positions X^(n+1) and the tension multiplier sigma
together with the flow:

    Re (u* - u^n)/dt + Re (u^n . grad) u^n = -grad p_rest^n + div(mu (grad u* + grad u*^T))
                                               + CSF[F] - grad q,   lap q = div CSF[F],
    F = K X* + f_b0 + K Q (X^(n+1) - X*) + T sigma,
    u^(n+1) = P_div u*,  p^(n+1) = p_rest^(n+1) + q   (the projection of :mod:`.fluid`;
                                                       q balances the gradient part of
                                                       the force at once, FlowSolver.balance),
    X^(n+1) = X* + dt R u^(n+1),                      (the points move with the fluid)
    s* . dX^(n+1)/dalpha = L0 / (2 pi),               (local inextensibility)

where K X + f_b0 is the frozen-geometry bending force and T sigma the tension force of
:mod:`mcvesicle.membrane` (the operators of the boundary-integral engine), CSF the
continuum surface force and R its adjoint (:mod:`.surface_force`). Bending is implicit, so
the step is not limited by the h^3 stiffness of the fourth-order bending flow. Q removes
the mean tangential component of the displacement (:func:`slide_remover`): the points are
not material (they are placed anew on the contour every step) and a tank-treading membrane
slides along itself, which does not change its shape; the frozen-geometry K would turn the
force with the sliding points and exert a spurious torque of order dt/Ca, which halved the
tank-treading rate at Ca = 0.01, dt = 0.02 (the boundary-integral engine's first-order
scheme has the same error, its default second-order one not). Removing the whole tangential
displacement instead (K P or P K P, P = n n^T) was unstable at Ca = 0.01. The last line
keeps every length element at the value of the initial membrane length L0; for points
equally spaced in arclength it also corrects any drift of the total length left by the
transport (a Lagrange multiplier's constraint, not a penalty).

That is SBDF1. The SBDF2 step of :mod:`.run` solves the same system on an extrapolated
geometry X* with X^(n+1) = X* + (2 dt/3) R (u^(n+1) - w^n), w^n the last step's transport
velocity (the ``gamma`` and ``drift`` arguments of :func:`coupled_step`), and the flow's
inertia by BDF2 from u^n and u^(n-1) (the ``previous`` argument; :mod:`.fluid`).

The flow is affine in the membrane force F, u^(n+1) = u_0 + G F (G is one viscous solve
and one projection at rest). The 3N unknowns (X^(n+1), sigma) are found by GMRES, each
iteration one application of G, whose viscous solve is asked for less accuracy as the
residual falls (:mod:`.krylov`). The preconditioner is the same step with the
boundary-integral engine's free-space mobility A^-1 S in place of R G CSF, factorised once:
the two mobilities agree on the modes the grid resolves, which keeps the iteration count
small.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lu_factor, lu_solve

from ...geometry import Curve
from ...membrane import membrane_operators
from ...stokes import interface_operator, single_layer_matrix
from .fluid import FlowSolver, FlowState, step_of
from .krylov import relaxed_gmres
from .surface_force import SurfaceForce

Array = NDArray[np.float64]


@dataclass(frozen=True)
class CoupledResult:
    flow: FlowState  # u^(n+1), p^(n+1)
    positions: Array  # X^(n+1), stacked (2N,)
    multiplier: Array  # sigma (N,)
    tension: Array  # the paper's tension sigma + b H^2 / Ca (N,)
    iterations: int  # applications of the step's operator (viscous solves) by GMRES
    converged: bool


def _mobility(curve: Curve, viscosity_ratio: float) -> Array:
    """The free-space membrane mobility A^-1 S of the boundary-integral engine (2N, 2N)."""
    single = single_layer_matrix(curve)[0]
    a_op = interface_operator(curve, viscosity_ratio)
    if a_op is None:
        return single
    return np.asarray(np.linalg.solve(a_op[0], single), dtype=np.float64)


def slide_remover(curve: Curve) -> Array:
    """I - t t^T / N on stacked displacements (2N, 2N): the displacement less its mean
    component along the unit tangent t (the mean slide of the points along the membrane)."""
    tx, ty = (c.reshape(-1) for c in curve.tangent)
    t = np.concatenate([tx, ty])
    return np.eye(t.size) - np.outer(t, t) / tx.size


def coupled_step(flow: FlowSolver, state: FlowState, mu: Array, x: Array, y: Array,
                 bending: Array, curvature: Array, capillary: float, viscosity_ratio: float,
                 length0: float, dt: float, guess_multiplier: Array | None = None,
                 tol: float = 1e-9, max_products: int = 80, gamma: float | None = None,
                 drift: tuple[Array, Array] | None = None, previous: FlowState | None = None,
                 relax: bool = True) -> CoupledResult:
    """Advance the flow by dt and the membrane points by X^(n+1) = X* + gamma R (u^(n+1) - w)
    (module docstring): SBDF1 with gamma = dt, no drift w and no ``previous`` flow (the
    defaults); SBDF2 with gamma = 2 dt / 3, w the last step's transport velocity (u faces,
    v faces with the wall rows), both read with the surface force's adjoint R, and the flow
    u^(n-1) of the step before for the BDF2 inertia."""
    gamma = dt if gamma is None else gamma
    n = x.size
    curve = Curve.from_points(x[None], y[None])
    ops = membrane_operators(curve, bending[None], curvature[None], capillary)
    force = SurfaceForce.on(flow.grid, x, y)
    step = step_of(dt, previous)  # the implicit part's step: dt, or 2 dt/3 for BDF2
    viscous = flow.viscous_solver(mu, step)
    explicit_u, explicit_v = flow.explicit_terms(state, dt, previous)
    xs = np.concatenate([x, y])
    # Bending is implicit in the displacement less its mean slide along the membrane.
    k_full = ops.bending[0]
    k_op = k_full @ slide_remover(curve)
    f_0 = ops.bending_rhs[0] + k_full @ xs - k_op @ xs
    t_op, stretch = ops.tension[0], ops.stretch[0]

    def velocity_of(f: Array, data: bool, accuracy: float | None = None
                    ) -> tuple[Array, Array, Array, Array]:
        """u, v, the increment of p_rest and the force's pressure q for a membrane force
        (the viscous solve to the relative residual ``accuracy``, by default its own)."""
        fu, fv, q = flow.balance(*force.spread(f[:n], f[n:]))
        if data:
            u, v, dp = flow.project(viscous, explicit_u + fu, explicit_v + fv, step, mu, True,
                                    (state.u, state.v[1:-1]))
        else:
            u, v, dp = flow.project(viscous, fu, fv, step, mu, False, tol=accuracy)
        return u, v, dp, q

    def read(u: Array, v: Array) -> Array:
        """R: the membrane velocity (2N,) of a face field (v with its wall rows)."""
        return np.concatenate(force.read(u, v[1:-1]))

    def membrane_velocity(f: Array, data: bool, accuracy: float | None = None) -> Array:
        u, v, _, _ = velocity_of(f, data, accuracy)
        return read(u, v)

    u0 = membrane_velocity(f_0, True)
    if drift is not None:
        u0 = u0 - read(*drift)
    rhs = np.concatenate([xs + gamma * u0, np.full(n, length0 / (2 * np.pi))])

    def apply(vec: Array, accuracy: float) -> Array:
        pos, sigma = vec[:2 * n], vec[2 * n:]
        f = k_op @ pos + t_op @ sigma
        return np.concatenate([pos - gamma * membrane_velocity(f, False, accuracy),
                               stretch @ pos])

    # The preconditioner: the same step with the boundary-integral engine's mobility.
    mobility = _mobility(curve, viscosity_ratio)
    matrix = np.zeros((3 * n, 3 * n))
    matrix[:2 * n, :2 * n] = np.eye(2 * n) - gamma * mobility @ k_op
    matrix[:2 * n, 2 * n:] = -gamma * mobility @ t_op
    matrix[2 * n:, :2 * n] = stretch
    # A circle's uniform tension moves nothing (its force is a pressure): the matrix is then
    # singular in that direction. A relative 1e-10 on the tension block keeps its factors
    # finite; it changes only the preconditioner, not the system GMRES solves.
    matrix[2 * n:, 2 * n:] = 1e-10 * np.max(np.abs(matrix)) * np.eye(n)
    factors = lu_factor(matrix)
    guess = np.concatenate([xs, np.zeros(n) if guess_multiplier is None else guess_multiplier])

    def right(w: Array, accuracy: float) -> Array:
        return apply(lu_solve(factors, w), accuracy if relax else viscous.tol)

    solved = relaxed_gmres(right, rhs, matrix @ guess, tol, viscous.tol, max_products)
    sol = lu_solve(factors, solved.solution)
    pos, sigma = sol[:2 * n], sol[2 * n:]
    f = k_op @ pos + f_0 + t_op @ sigma
    u, v, dp, q = velocity_of(f, True)
    p_rest = state.p_rest + dp
    return CoupledResult(FlowState(u, v, p_rest + q, q), pos, sigma,
                         sigma + ops.tension_shift[0], solved.products, solved.converged)
