"""Where an ensemble step of the boundary-integral engine spends its time, per vesicle.

Run: ``python benchmarks/bim_ensemble_floor.py`` (about a minute, one core). For the
ensemble of ``mcvesicle bench`` (K = 64, N = 32, 100 steps), this prints
- the mean GMRES iteration count and how often the frozen LU factors are renewed;
- the compiled cost of one product with the step matrix and of one preconditioner solve
  (two triangular solves) at N = 32, timed in a compiled loop;
- the profile of the whole ensemble run by function.
Together they bound what batching can save: the per-vesicle arithmetic of a step stays
whatever the batch size (docs/benchmarks.md, "Against the targets").
"""

from __future__ import annotations

import cProfile
import pstats
import time

import numba
import numpy as np
from threadpoolctl import threadpool_limits

from mcvesicle.bench import _shear_065
from mcvesicle.engines.bim import krylov, solver
from mcvesicle.engines.bim.run import run_bim_ensemble

K, STEPS, N = 64, 100, 32


@numba.njit
def _products(m, single, d_s, d_alpha, b, tx, ty, a_op, v, out):
    for _ in range(m):
        krylov._matvec(single, d_s, d_alpha, b, 0.1, tx, ty, a_op, 1.5, 0.01, v, out)


@numba.njit
def _preconditioner(m, lu_t, pivots, v, flags, size, one):
    for _ in range(m):
        krylov._lu_solve(lu_t, pivots, v, flags, size, one)


def kernel_costs(repeat: int = 100_000) -> tuple[float, float]:
    """Microseconds per matrix product and per preconditioner solve at N = 32."""
    rng = np.random.default_rng(0)
    n3 = 3 * N
    single, d_s, d_alpha = rng.random((2 * N, 2 * N)), rng.random((N, N)), rng.random((N, N))
    b, tx, ty, v = rng.random(N), rng.random(N), rng.random(N), rng.random(n3)
    lu_t = np.linalg.qr(rng.random((n3, n3)))[1].T.copy() + 5.0 * np.eye(n3)
    pivots = np.arange(n3, dtype=np.int32)
    flags, size, one = krylov._blas_args(n3)
    args = (single, d_s, d_alpha, b, tx, ty, np.empty((0, 0)), v, np.empty(n3))
    pre = (lu_t, pivots, v, flags, size, one)
    _products(1, *args)
    _preconditioner(1, *pre)
    start = time.perf_counter()
    _products(repeat, *args)
    product = (time.perf_counter() - start) / repeat
    start = time.perf_counter()
    _preconditioner(repeat, *pre)
    return product * 1e6, (time.perf_counter() - start) / repeat * 1e6


def main() -> None:
    configs = [_shear_065(N, STEPS * 0.01).replace({"physics.viscosity_ratio": 1.0 + 0.02 * i})
               for i in range(K)]
    run_bim_ensemble(configs[:2])  # compile
    iterations: list[np.ndarray] = []
    renewed = [0]
    original_gmres, original_renew = solver.gmres, krylov.FrozenLU.renew

    def counting_gmres(*args, **kwargs):
        result = original_gmres(*args, **kwargs)
        iterations.append(result.iterations[args[-1]])
        return result

    def counting_renew(self, matrices, key, which):
        renewed[0] += int(np.sum(which))
        return original_renew(self, matrices, key, which)

    solver.gmres, krylov.FrozenLU.renew = counting_gmres, counting_renew
    try:
        with threadpool_limits(1):
            run_bim_ensemble(configs)
    finally:
        solver.gmres, krylov.FrozenLU.renew = original_gmres, original_renew
    counts = np.concatenate(iterations)
    print(f"K = {K}, N = {N}, {STEPS} steps: {counts.mean():.2f} GMRES iterations per "
          f"solve, LU factors renewed in {renewed[0] / counts.size:.1%} of the solves")
    with threadpool_limits(1):
        product, pre = kernel_costs()
    print(f"one product with the step matrix {product:.2f} us, one preconditioner solve "
          f"{pre:.2f} us (compiled, N = {N})")
    profile = cProfile.Profile()
    with threadpool_limits(1):
        profile.runcall(run_bim_ensemble, configs)
    stats = pstats.Stats(profile)
    total = stats.total_tt
    print(f"ensemble run under the profiler: {total:.2f} s, "
          f"{total / (K * STEPS) * 1e6:.0f} us per vesicle-step; by function (cumulative):")
    wanted = ("_gmres_batch", "assemble", "renew", "matrix", "initial_points", "trajectory")
    for (path, _, name), (_, _, _, cumulative, _) in stats.stats.items():
        if name in wanted and "mcvesicle" in path:
            print(f"  {name:16s} {cumulative:.3f} s, {cumulative / (K * STEPS) * 1e6:5.1f} us "
                  "per vesicle-step")


if __name__ == "__main__":
    main()
