"""The step of interacting vesicles, with the flow they induce on each other implicit.

Each vesicle's step system (:mod:`.solver`), M_i v_i = r_i for v_i = [X_i^(n+1); sigma_i],
gains the flow the other vesicles induce at its nodes X*_i with their new force and
velocity:

    M_i v_i - dt sum_{j != i} ( S_j[f_j] + (1 - lambda_j) D_j[u_j] )(X*_i) = r_i,
    f_j = F_b X_j^(n+1) + f_b0 + T sigma_j,
    u_j = (gamma0 X_j^(n+1) - X^_j) / dt + c_j s*_j,

the frozen-geometry force and the membrane velocity of the single-vesicle step, on every
vesicle's X*. The flow between the vesicles is assembled once per step as dense matrices
while they fit in ``interactions.PAIR_MATRIX_BYTES`` (:class:`.interactions.PairFlow`: the
trapezoidal sums, on the resampled source near it, the nodes nearest another membrane
left to the close evaluation in each iteration), else evaluated by the compiled sums in
each iteration. The coupled system of all K vesicles is solved by
GMRES (:func:`scipy.sparse.linalg.gmres`) for the correction to the extrapolated guess,
right-preconditioned by each vesicle's frozen LU (block Jacobi: the single-vesicle systems
are solved exactly, the interactions iterated), to the residual ``numerics.linear_tol``
relative to the right-hand side of the uncoupled systems.

Why implicit, every pair: a membrane's tension is a Lagrange multiplier that answers the
flow of its neighbours within the step, so an explicit coupling (the others' force and
velocity extrapolated from the last steps) iterates tension against tension from step to
step, with a gain that does not shrink with the step. Two vesicles (R_A 0.9, Ca 10, N 32)
squeezed together by an extensional flow grew a perturbation that way once their gap fell
below 0.30, 0.49, 0.51 and 0.62 at lambda 1, 5, 10 and 30; and 16 and 25 vesicles on a
lattice of pitch 3 in shear (gaps of 0.9 and more) stopped within the first steps, where 9
did not: the neighbours' gains add up (``benchmarks/explicit_coupling.py``). Implicit,
both run (``tests/test_suspension.py``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.sparse.linalg import LinearOperator, gmres

from ...schemes import Coefficients
from .interactions import PairBuffers, PairFlow, Sources
from .krylov import FrozenLU
from .solver import LinearSolver, Physics, StepResult, System, assemble, finish

Array = NDArray[np.float64]

#: GMRES restarts after this many iterations, and gives up after RESTARTS restarts.
RESTART = 60
RESTARTS = 4
#: The frozen factors are renewed after a solve that took more than this many iterations
#: beyond the first solve with them: the coupling takes its own iterations (about ten at
#: gaps of 0.9), which fresh factors do not remove.
STALE_ITERATIONS = 2


def coupled_step(coef: Coefficients, history: list[Array], physics: Physics, dt: float,
                 solver: LinearSolver, frozen: FrozenLU, guess_tension: Array,
                 sources: Sources, slide: Array | None = None,
                 external: Array | None = None, push: Array | None = None,
                 buffers: PairBuffers | None = None,
                 guess_velocity: Array | None = None) -> StepResult:
    """One step of size dt for every vesicle together (module docstring); ``sources`` the
    vesicles on X*; ``external`` (K, 2N) a further velocity at X* (walls, contact), as in
    :func:`.solver.step`; ``push`` (K, 2N) a further force on each membrane, whose flow on
    the others is added; ``buffers`` the run's memory for the pair matrices. GMRES starts
    from ``guess_tension`` and the positions of the membrane velocity ``guess_velocity``
    (K, 2N) (those of X* without it)."""
    system = assemble(coef, history, physics, dt, slide, external)
    sol, converged = _solve_coupled(system, PairFlow(sources, buffers), coef, history, dt, solver,
                                    frozen, guess_tension, slide, push, guess_velocity)
    return finish(system, sol, np.full(system.rhs.shape[0], converged), coef.gamma0, dt,
                  physics, slide)


def _solve_coupled(system: System, pairs: PairFlow, coef: Coefficients,
                   history: list[Array], dt: float, solver: LinearSolver, frozen: FrozenLU,
                   guess_tension: Array, slide: Array | None, push: Array | None,
                   guess_velocity: Array | None = None) -> tuple[Array, bool]:
    """The solution (K, 3N) of the systems with the flow between the vesicles (``pairs``),
    by GMRES (module docstring); and whether it converged. The frozen factors are renewed
    for the next step after a solve that did not converge or took more than
    STALE_ITERATIONS iterations beyond the first solve with them."""
    k, n3 = system.rhs.shape
    n2 = 2 * n3 // 3
    n = n2 // 2
    key = (coef.gamma0, dt)
    stale = frozen.stale(key)
    if stale.any():
        frozen.renew(system.matrix(stale), key, stale)
    ops = system.ops
    bending, tension = ops.bending_block, ops.tension
    drift = -system.explicit / dt  # u's affine part: - X^/dt + c s*
    if slide is not None:
        tx, ty = ops.tangent
        drift = drift + np.concatenate([slide[:, None] * tx, slide[:, None] * ty], axis=-1)

    def induced(v: Array, affine: bool) -> Array:
        """dt sum_j v_j at every vesicle's nodes for the unknowns v (K, 3N), (K, 3N)."""
        x, sigma = v[:, :n2], v[:, n2:]
        force = np.concatenate([np.einsum("kij,kj->ki", bending, x[:, :n]),
                                np.einsum("kij,kj->ki", bending, x[:, n:])], axis=-1)
        force += np.einsum("kij,kj->ki", tension, sigma)
        velocity = (coef.gamma0 / dt) * x
        if affine:
            force += ops.bending_rhs
            velocity += drift
            if push is not None:
                force += push
        out = np.zeros((k, n3))
        out[:, :n2] = dt * pairs.apply(force, velocity)
        return out

    def apply(y: Array) -> Array:
        z = frozen.solve(y.reshape(k, n3))
        return np.asarray(system.matvec(z) - induced(z, affine=False)).ravel()

    guess = np.empty((k, n3))
    guess[:, :n2] = (coef.combine(coef.extrapolation, history) if guess_velocity is None
                     else (guess_velocity - drift) * (dt / coef.gamma0))
    guess[:, n2:] = guess_tension
    residual = system.rhs - system.matvec(guess) + induced(guess, affine=True)
    iterations = [0]

    def count(_: float) -> None:
        iterations[0] += 1

    y, info = gmres(LinearOperator((k * n3, k * n3), matvec=apply, dtype=float),
                    residual.ravel(), rtol=0.0,
                    atol=solver.tol * float(np.linalg.norm(system.rhs)), restart=RESTART,
                    maxiter=RESTARTS, callback=count, callback_type="pr_norm")
    if np.isnan(frozen.fresh).any():
        frozen.fresh[:] = iterations[0]
    elif info != 0 or iterations[0] > frozen.fresh.max() + STALE_ITERATIONS:
        frozen.keys[:] = np.nan
    return guess + frozen.solve(y.reshape(k, n3)), info == 0  # info: on the true residual
