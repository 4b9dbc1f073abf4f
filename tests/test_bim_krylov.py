"""The BIM step's linear solver: matrix-free products, preconditioned GMRES, direct LU."""

from __future__ import annotations

import numpy as np
import pytest

from mcvesicle.config import parse_config
from mcvesicle.engines.bim import solver
from mcvesicle.engines.bim.krylov import FrozenLU
from mcvesicle.engines.bim.run import run_bim
from mcvesicle.schemes import SBDF2


def _config(points=32, t_end=0.5, **numerics):
    return parse_config({
        "engine": "bim",
        "physics": {"reduced_area": 0.7, "capillary": 2.0},
        "initial": {"kind": "ellipse"},
        "numerics": {"points": points, "dt": 0.01, "t_end": t_end, "spacing": "parameter",
                     **numerics},
        "output": {"save_every": 10},
    })


def _systems(lam=(1.0, 1.0), n=32, shift=0.0):
    """Two vesicles (an ellipse and a wavier shape) and their step system, batched."""
    t = 2 * np.pi * np.arange(n) / n + shift
    shapes = [(1.3 * np.cos(t), 0.7 * np.sin(t)),
              (np.cos(t) + 0.1 * np.cos(3 * t), np.sin(t) - 0.05 * np.sin(4 * t))]
    xs = np.stack([np.concatenate(s) for s in shapes])
    physics = solver.Physics(
        viscosity_ratio=np.array(lam), capillary=np.array([1.0, 0.1]),
        bending=1.0 + 0.3 * np.cos(np.stack([t, 2 * t])), curvature=np.zeros((2, n)),
        stretch0=solver.curve_of(xs).speed)
    return solver.assemble(SBDF2.coefficients(), [xs, xs], physics, 0.01), xs


@pytest.mark.parametrize("lam", [(1.0, 1.0), (0.2, 5.0)])
def test_matrix_free_product_equals_the_dense_matrix(lam):
    system, _ = _systems(lam)
    v = np.random.default_rng(1).standard_normal(system.rhs.shape)
    dense = np.einsum("kij,kj->ki", system.matrix(), v)
    assert np.max(np.abs(system.matvec(v) - dense)) < 1e-13 * np.max(np.abs(dense))


@pytest.mark.parametrize("lam", [(1.0, 1.0), (0.2, 5.0)])
def test_gmres_with_stale_factors_reaches_the_direct_solution(lam):
    system, xs = _systems(lam)
    stale, _ = _systems(lam, shift=0.02)  # the points have slid along the shapes
    frozen = FrozenLU.empty(2, system.rhs.shape[1])
    key = (system.gamma0, system.dt)
    frozen.renew(stale.matrix(), key, np.ones(2, dtype=bool))
    guess = np.concatenate([xs, np.zeros((2, xs.shape[1] // 2))], axis=1)
    result = system.gmres(frozen, guess, 1e-12, 30, np.ones(2, dtype=bool))
    direct = np.linalg.solve(system.matrix(), system.rhs[..., None])[..., 0]
    assert np.all(result.converged)
    assert np.all(result.iterations >= 2)  # the factors really are stale
    residual = system.rhs - system.matvec(result.solution)
    assert np.all(np.linalg.norm(residual, axis=1) <= 1e-12 * np.linalg.norm(system.rhs, axis=1))
    scale = np.max(np.abs(direct), axis=1)
    assert np.all(np.max(np.abs(result.solution - direct), axis=1) < 1e-8 * scale)
    # With the exact factors one iteration is enough.
    frozen.renew(system.matrix(), key, np.ones(2, dtype=bool))
    exact = system.gmres(frozen, guess, 1e-12, 30, np.ones(2, dtype=bool))
    assert np.all(exact.iterations == 1)


def test_gmres_leaves_inactive_systems_and_reports_failure():
    system, xs = _systems()
    frozen = FrozenLU.empty(2, system.rhs.shape[1])
    frozen.renew(system.matrix(), (system.gamma0, system.dt), np.ones(2, dtype=bool))
    guess = np.concatenate([xs, np.zeros((2, xs.shape[1] // 2))], axis=1)
    result = system.gmres(frozen, guess, 1e-12, 30, np.array([False, True]))
    assert np.array_equal(result.solution[0], guess[0]) and result.iterations[0] == 0
    # Too few iterations for a zero-information preconditioner: not converged, and said so.
    frozen.lu_t[:] = np.eye(frozen.lu_t.shape[1])
    frozen.pivots[:] = np.arange(frozen.lu_t.shape[1])
    weak = system.gmres(frozen, guess, 1e-12, 3, np.ones(2, dtype=bool))
    assert not np.any(weak.converged)


def test_gmres_and_direct_runs_agree():
    """Fixed steps: under the error control the start-up's drifts (6e-13 in a step of
    2.4e-6) lie near the solvers' tolerance, so the two may take different steps, and then
    agree only to the scheme's error (6e-7 here)."""
    cfg = _config(points=64, t_end=2.0, adaptive=False)
    a = run_bim(cfg)
    b = run_bim(cfg.replace({"numerics.linear_solver": "direct"}))
    assert a.attrs["status"] == b.attrs["status"] == "complete"
    for name in ("x", "y"):
        assert np.max(np.abs(a[name].values - b[name].values)) < 1e-9
    tension = np.nan_to_num(a["tension"].values - b["tension"].values)
    assert np.max(np.abs(tension)) < 1e-6 * np.nanmax(np.abs(b["tension"].values))


def test_linear_solver_options_are_validated():
    from mcvesicle.errors import ConfigError

    with pytest.raises(ConfigError, match="linear_solver"):
        _config(linear_solver="lu")
    with pytest.raises(ConfigError, match="linear_tol"):
        _config(linear_tol=1e-3)


@pytest.mark.parametrize("flow", ["shear", "extensional", "poiseuille"])
@pytest.mark.parametrize("lam", [(1.0, 1.0), (0.2, 5.0)])
def test_the_compiled_assembly_equals_the_numpy_building_blocks(lam, flow):
    """The step's system from one compiled call equals the one built from the public
    numpy-facing functions (interface operator, single layer, membrane operators, the
    flow): the right-hand side A (X^ - dt c s*) + dt (u_inf + S f_b0) with spontaneous
    curvature and ALE sliding, and every operator, to round-off."""
    n, dt = 32, 0.01
    t = 2 * np.pi * np.arange(n) / n
    xs = np.stack([np.concatenate([1.3 * np.cos(t), 0.7 * np.sin(t) + 0.4]),
                   np.concatenate([np.cos(t) + 0.1 * np.cos(3 * t), np.sin(t)])])
    history = [xs, xs + 1e-3 * np.roll(xs, 1, axis=1)]
    physics = solver.Physics(
        viscosity_ratio=np.array(lam), capillary=np.array([1.0, 0.1]),
        bending=1.0 + 0.3 * np.cos(np.stack([t, 2 * t])),
        curvature=np.stack([0.5 * np.sin(t), np.cos(2 * t)]),
        stretch0=solver.curve_of(xs).speed, flow=flow, width=3.0)
    slide = np.array([0.3, -0.2])
    coef = SBDF2.coefficients(1.0)
    system = solver.assemble(coef, history, physics, dt, slide)

    from mcvesicle.membrane import membrane_operators
    from mcvesicle.stokes import interface_operator, single_layer_matrix

    star = coef.combine(coef.extrapolation, history)
    curve = solver.curve_of(star)
    single = single_layer_matrix(curve)
    ops = membrane_operators(curve, physics.bending, physics.curvature, physics.capillary)
    a_op = interface_operator(curve, physics.viscosity_ratio)
    a_op = np.broadcast_to(np.eye(2 * n), single.shape) if a_op is None else a_op
    x, y = star[:, :n], star[:, n:]
    u = {"shear": np.concatenate([y, 0 * y], axis=1),
         "extensional": 0.5 * np.concatenate([x, -y], axis=1),
         "poiseuille": np.concatenate([1.5 * (1 - (y / 3.0) ** 2), 0 * y], axis=1)}[flow]
    moved = coef.combine(coef.explicit, history) - dt * slide[:, None] * np.concatenate(
        ops.tangent, axis=1)
    rhs = (np.einsum("kij,kj->ki", a_op, moved)
           + dt * (u + np.einsum("kij,kj->ki", single, ops.bending_rhs)))
    scale = np.abs(rhs).max()
    assert np.abs(system.rhs[:, :2 * n] - rhs).max() <= 1e-14 * scale
    assert np.array_equal(system.rhs[:, 2 * n:], physics.stretch0)
    assert np.abs(system.single - single).max() <= 1e-14 * np.abs(single).max()
    if system.a_op is not None:
        assert np.abs(system.a_op - a_op).max() <= 1e-14
    assert np.abs(system.ops.bending_rhs - ops.bending_rhs).max() <= (
        1e-12 * np.abs(ops.bending_rhs).max())
    assert np.abs(system.ops.d_s - ops.d_s).max() <= 1e-14 * np.abs(ops.d_s).max()
