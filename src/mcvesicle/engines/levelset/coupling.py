"""One semi-implicit step of the membrane coupled to the grid flow.

The membrane is sampled at N points X* on the zero set of the level set, equally spaced in
arclength, with b = B/<B> and h = a H~ from their material labels. With the geometry frozen
at X* (as in the boundary-integral engine, :mod:`..bim.solver`), the step solves for the new
point positions X^(n+1) and the tension multiplier sigma together with the flow:

    Re (u* - u^n)/dt + Re (u^n . grad) u^n = -grad p^n + div(mu (grad u* + grad u*^T))
                                               + CSF[K X^(n+1) + f_b0 + T sigma],
    u^(n+1) = P u*                                    (the projection of :mod:`.fluid`),
    X^(n+1) = X* + dt R u^(n+1),                      (the points move with the fluid)
    s* . dX^(n+1)/dalpha = L0 / (2 pi),               (local inextensibility)

where K X + f_b0 is the frozen-geometry bending force and T sigma the tension force of
:mod:`mcvesicle.membrane` (the same operators as the boundary-integral engine), CSF the
continuum surface force and R its adjoint (:mod:`.surface_force`). The last line keeps
every length element at the value of the initial membrane length L0; for points equally
spaced in arclength it also corrects any drift of the total length left by the transport
(a Lagrange multiplier's constraint, not a penalty). Bending is implicit, so the step is
not limited by the h^3 stiffness of the fourth-order bending flow.

The flow is affine in the membrane force F, u^(n+1) = u_0 + G F (G is one viscous solve
and one projection at rest). The 3N unknowns (X^(n+1), sigma) are found by GMRES, each
iteration one application of G. The preconditioner is the boundary-integral engine's step
matrix on the same points (free-space Stokes mobility instead of the grid's), factorised
once: the grid and free-space mobilities agree on the resolved modes, which keeps the
iteration count small.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lu_factor, lu_solve
from scipy.sparse.linalg import LinearOperator, gmres

from ...geometry import Curve
from ...membrane import MembraneOperators, membrane_operators
from ..bim.potentials import double_layer_matrix, single_layer_matrix
from ..bim.solver import System
from .fluid import FlowSolver, FlowState
from .surface_force import SurfaceForce

Array = NDArray[np.float64]


@dataclass(frozen=True)
class CoupledResult:
    flow: FlowState  # u^(n+1), p^(n+1)
    positions: Array  # X^(n+1), stacked (2N,)
    multiplier: Array  # sigma (N,)
    tension: Array  # the paper's tension sigma + b H^2 / Ca (N,)
    iterations: int
    converged: bool


def _preconditioner(curve: Curve, ops: MembraneOperators, viscosity_ratio: float, dt: float
                    ) -> Array:
    """The boundary-integral step matrix on the same points (one vesicle, SBDF1)."""
    single = single_layer_matrix(curve)
    n = curve.n_points
    if viscosity_ratio != 1.0:
        a_op = (0.5 * (1.0 + viscosity_ratio) * np.eye(2 * n)
                - (1.0 - viscosity_ratio) * double_layer_matrix(curve))
        single = np.asarray(np.linalg.solve(a_op, single), dtype=np.float64)
    system = System(1.0, dt, single, None, ops, np.zeros((1, 3 * n)))
    return system.matrix()[0]


def coupled_step(flow: FlowSolver, state: FlowState, mu: Array, x: Array, y: Array,
                 bending: Array, curvature: Array, capillary: float, viscosity_ratio: float,
                 length0: float, dt: float, guess_multiplier: Array | None = None,
                 tol: float = 1e-9, maxiter: int = 60) -> CoupledResult:
    """Advance the flow and the membrane points by dt (module docstring)."""
    n = x.size
    curve = Curve.from_points(x[None], y[None])
    ops = membrane_operators(curve, bending[None], curvature[None], capillary)
    force = SurfaceForce.on(flow.grid, x, y)
    viscous = flow.viscous_solver(mu, dt)
    explicit_u, explicit_v = flow.explicit_terms(state, dt)
    k_op, t_op, stretch = ops.bending[0], ops.tension[0], ops.stretch[0]
    f_b0 = ops.bending_rhs[0]

    def velocity_of(f: Array, data: bool) -> tuple[Array, Array, Array]:
        fu, fv = force.spread(f[:n], f[n:])
        if data:
            u, v, dp = flow.project(viscous, explicit_u + fu, explicit_v + fv, dt, mu, True,
                                    (state.u, state.v[1:-1]))
        else:
            u, v, dp = flow.project(viscous, fu, fv, dt, mu, False)
        return u, v, dp

    def membrane_velocity(f: Array, data: bool) -> Array:
        u, v, _ = velocity_of(f, data)
        return np.concatenate(force.read(u, v[1:-1]))

    xs = np.concatenate([x, y])
    u0 = membrane_velocity(f_b0, True)
    rhs = np.concatenate([xs + dt * u0, np.full(n, length0 / (2 * np.pi))])

    def apply(vec: Array) -> Array:
        pos, sigma = vec[:2 * n], vec[2 * n:]
        f = k_op @ pos + t_op @ sigma
        return np.concatenate([pos - dt * membrane_velocity(f, False), stretch @ pos])

    matrix = _preconditioner(curve, ops, viscosity_ratio, dt)
    # A circle's uniform tension moves nothing (its force is a pressure): the matrix is then
    # singular in that direction. A relative 1e-10 on the tension block keeps its factors
    # finite; it changes only the preconditioner, not the system GMRES solves.
    matrix[2 * n:, 2 * n:] += 1e-10 * np.max(np.abs(matrix)) * np.eye(n)
    factors = lu_factor(matrix)
    guess = np.concatenate([xs, np.zeros(n) if guess_multiplier is None else guess_multiplier])
    count = [0]

    def right(w: Array) -> Array:
        count[0] += 1
        return apply(lu_solve(factors, w))

    op = LinearOperator((3 * n, 3 * n), matvec=right, dtype=np.float64)
    w, info = gmres(op, rhs, x0=matrix @ guess, rtol=tol, atol=0.0, restart=maxiter,
                    maxiter=1)
    sol = lu_solve(factors, w)
    pos, sigma = sol[:2 * n], sol[2 * n:]
    f = k_op @ pos + f_b0 + t_op @ sigma
    u, v, dp = velocity_of(f, True)
    return CoupledResult(FlowState(u, v, state.p + dp), pos, sigma,
                         sigma + ops.tension_shift[0], count[0], info == 0)
