"""GMRES for the step's system, preconditioned by the LU factors of an earlier step.

The step's dense system M v = b (:class:`.solver.System`) changes little from one step to
the next (the geometry moves by O(dt)), so the LU factors of M at an earlier step give a
preconditioner P ~ M^-1 under which GMRES converges in a few iterations. An iteration costs
one product with M, applied from its factors S, K, T, Sigma without forming M, and two
triangular solves (BLAS dtrsv): O(N^2) instead of the O(N^3) of a factorisation. The
factors are renewed only when the iteration count says that the geometry has moved on.

The iterations are compiled with numba: at N = 64 an iteration is a few microseconds of
arithmetic, which numpy's per-call overhead would multiply several times (see
docs/benchmarks.md). Every system is solved on its own, so that a vesicle's result does not
depend on the others in a batch (batched runs equal separate runs bitwise).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import llvmlite.binding as llvm
import numba
import numpy as np
from numba import types
from numba.extending import get_cython_function_address
from numpy.typing import NDArray
from scipy.linalg import lapack

from ...geometry import FASTMATH

Array = NDArray[np.float64]

# BLAS dtrsv (SciPy's), callable from compiled and cached code under a symbol of its own:
# the triangular solves of the preconditioner at the speed of a matrix-vector product.
llvm.add_symbol("mcvesicle_dtrsv",
                get_cython_function_address("scipy.linalg.cython_blas", "dtrsv"))
_CHARS, _INTS, _DOUBLES = (types.CPointer(t) for t in (types.uint8, types.int32, types.float64))
_dtrsv = types.ExternalFunction("mcvesicle_dtrsv", types.void(
    _CHARS, _CHARS, _CHARS, _INTS, _DOUBLES, _INTS, _DOUBLES, _INTS))


@numba.njit(cache=True)
def _blas_args(n: int) -> tuple[NDArray[np.uint8], NDArray[np.int32], NDArray[np.int32]]:
    """The flag characters 'L', 'U', 'N', the order n and the unit stride, as arrays."""
    flags = np.array([76, 85, 78], dtype=np.uint8)
    return flags, np.array([n], dtype=np.int32), np.ones(1, dtype=np.int32)


@numba.njit(cache=True)
def _lu_solve(lu_t: Array, pivots: NDArray[np.int32], b: Array, flags: NDArray[np.uint8],
              size: NDArray[np.int32], one: NDArray[np.int32]) -> Array:
    """x = M0^-1 b from getrf's factors; ``lu_t`` holds them column-major (as LAPACK does)."""
    n = b.shape[0]
    x = b.copy()
    for i in range(n):  # getrf's row interchanges, in order (0-based)
        p = pivots[i]
        if p != i:
            x[i], x[p] = x[p], x[i]
    # L y = P b (L unit lower), then U x = y.
    _dtrsv(flags[0:].ctypes, flags[2:].ctypes, flags[1:].ctypes, size.ctypes, lu_t.ctypes,
           size.ctypes, x.ctypes, one.ctypes)
    _dtrsv(flags[1:].ctypes, flags[2:].ctypes, flags[2:].ctypes, size.ctypes, lu_t.ctypes,
           size.ctypes, x.ctypes, one.ctypes)
    return x


@dataclass(frozen=True)
class BatchedGmresResult:
    """K systems solved together by :func:`gmres`."""

    solution: Array  # (K, 3N)
    iterations: NDArray[np.int64]  # (K,): iterations each system took
    converged: NDArray[np.bool_]  # (K,)


@numba.njit(cache=True, fastmath=FASTMATH)
def _apply_pair(m: Array, ax: Array, ay: Array, ox: Array, oy: Array) -> None:
    """(ox, oy) = (m ax, m ay): two products in one pass over m. Loops, not np.dot: at
    these sizes BLAS's call costs more than the arithmetic."""
    for i in range(m.shape[0]):
        sx = 0.0
        sy = 0.0
        for j in range(m.shape[1]):
            sx += m[i, j] * ax[j]
            sy += m[i, j] * ay[j]
        ox[i] = sx
        oy[i] = sy


@numba.njit(cache=True, fastmath=FASTMATH)
def _apply(m: Array, a: Array, out: Array) -> None:
    """out = m a, by loops (see :func:`_apply_pair`)."""
    for i in range(m.shape[0]):
        s = 0.0
        for j in range(m.shape[1]):
            s += m[i, j] * a[j]
        out[i] = s


@numba.njit(cache=True, fastmath=FASTMATH)
def _matvec(single: Array, d_s: Array, d_alpha: Array, b: Array, inv_ca: float, tx: Array,
            ty: Array, a_op: Array, gamma0: float, dt: float, v: Array, out: Array) -> None:
    """out = M v, M = [[gamma0 A - dt S K, -dt S T], [Sigma, 0]] (A = I if a_op is empty).

    From the factors: K X + T sigma = D_s(-(1/Ca) D_s(b D_s D_s X) + sigma s*) and
    Sigma X = s* . D_alpha X, both components at once.
    """
    n = d_s.shape[0]
    n2 = 2 * n
    x, y, sigma = v[:n], v[n:n2], v[n2:]
    px, py, qx, qy = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    _apply_pair(d_s, x, y, px, py)
    _apply_pair(d_s, px, py, qx, qy)
    for i in range(n):
        qx[i] *= b[i]
        qy[i] *= b[i]
    _apply_pair(d_s, qx, qy, px, py)
    for i in range(n):
        px[i] = sigma[i] * tx[i] - inv_ca * px[i]
        py[i] = sigma[i] * ty[i] - inv_ca * py[i]
    force = np.empty(n2)
    _apply_pair(d_s, px, py, force[:n], force[n:])
    u = np.empty(n2)
    _apply(single, force, u)
    if a_op.shape[0] == 0:
        for i in range(n2):
            out[i] = gamma0 * v[i] - dt * u[i]
    else:
        _apply(a_op, v[:n2], out[:n2])
        for i in range(n2):
            out[i] = gamma0 * out[i] - dt * u[i]
    _apply_pair(d_alpha, x, y, px, py)
    for i in range(n):
        out[n2 + i] = tx[i] * px[i] + ty[i] * py[i]


@numba.njit(cache=True)
def apply_system(single: Array, d_s: Array, d_alpha: Array, b: Array, inv_ca: Array,
                 tx: Array, ty: Array, a_op: Array, gamma0: float, dt: float, v: Array,
                 out: Array) -> None:
    """out[k] = M_k v[k] for a batch (the factors as in :func:`gmres`)."""
    empty = np.empty((0, 0))
    for k in range(v.shape[0]):
        a_k = empty if a_op.shape[0] == 0 else a_op[k]
        _matvec(single[k], d_s[k], d_alpha, b[k], inv_ca[k], tx[k], ty[k], a_k, gamma0, dt,
                v[k], out[k])


@numba.njit(cache=True, fastmath=FASTMATH)
def _gmres_one(single: Array, d_s: Array, d_alpha: Array, b: Array, inv_ca: float,
               tx: Array, ty: Array, a_op: Array, gamma0: float, dt: float, lu_t: Array,
               pivots: NDArray[np.int32], rhs: Array, guess: Array, tol: float, maxiter: int,
               solution: Array) -> tuple[int, bool]:
    n3 = rhs.shape[0]
    flags, size, one = _blas_args(n3)
    mv = np.empty(n3)
    _matvec(single, d_s, d_alpha, b, inv_ca, tx, ty, a_op, gamma0, dt, guess, mv)
    residual = rhs - mv
    target = tol * np.sqrt(np.dot(rhs, rhs))
    beta = np.sqrt(np.dot(residual, residual))
    solution[:] = guess
    if beta <= target:
        return 0, True
    basis = np.zeros((maxiter + 1, n3))
    hess = np.zeros((maxiter + 1, maxiter))
    cos = np.zeros(maxiter)
    sin = np.zeros(maxiter)
    g = np.zeros(maxiter + 1)
    g[0] = beta
    basis[0] = residual / beta
    j = 0
    converged = False
    while j < maxiter and not converged:
        w = np.empty(n3)
        _matvec(single, d_s, d_alpha, b, inv_ca, tx, ty, a_op, gamma0, dt,
                _lu_solve(lu_t, pivots, basis[j], flags, size, one), w)
        for _ in range(2):  # classical Gram-Schmidt, twice
            h = np.dot(basis[: j + 1], w)
            for i in range(j + 1):
                hi = h[i]
                for m in range(n3):
                    w[m] -= hi * basis[i, m]
                hess[i, j] += hi
        norm = np.sqrt(np.dot(w, w))
        hess[j + 1, j] = norm
        if norm > 0.0:
            basis[j + 1] = w / norm
        for i in range(j):  # earlier Givens rotations on the new column
            upper, lower = hess[i, j], hess[i + 1, j]
            hess[i, j] = cos[i] * upper + sin[i] * lower
            hess[i + 1, j] = cos[i] * lower - sin[i] * upper
        r = np.hypot(hess[j, j], hess[j + 1, j])
        if r == 0.0:
            r = 1.0
        cos[j], sin[j] = hess[j, j] / r, hess[j + 1, j] / r
        hess[j, j], hess[j + 1, j] = r, 0.0
        g[j + 1] = -sin[j] * g[j]
        g[j] *= cos[j]
        j += 1
        converged = abs(g[j]) <= target or norm == 0.0
    y = np.zeros(j)
    for i in range(j - 1, -1, -1):
        s = g[i]
        for m in range(i + 1, j):
            s -= hess[i, m] * y[m]
        y[i] = s / hess[i, i]
    solution += _lu_solve(lu_t, pivots, np.dot(y, basis[:j]), flags, size, one)
    return j, converged


@numba.njit(cache=True)
def _gmres_batch(single: Array, d_s: Array, d_alpha: Array, b: Array, inv_ca: Array,
                 tx: Array, ty: Array, a_op: Array, gamma0: float, dt: float, lu_t: Array,
                 pivots: NDArray[np.int32], rhs: Array, guess: Array, tol: float, maxiter: int,
                 active: NDArray[np.bool_],
                 solution: Array, iterations: NDArray[np.int64],
                 converged: NDArray[np.bool_]) -> None:
    empty = np.empty((0, 0))
    for k in range(rhs.shape[0]):
        if not active[k]:
            solution[k] = guess[k]
            iterations[k] = 0
            converged[k] = True
            continue
        a_k = empty if a_op.shape[0] == 0 else a_op[k]
        iterations[k], converged[k] = _gmres_one(
            single[k], d_s[k], d_alpha, b[k], inv_ca[k], tx[k], ty[k], a_k, gamma0, dt,
            lu_t[k], pivots[k], rhs[k], guess[k], tol, maxiter, solution[k])


@dataclass
class FrozenLU:
    """LU factors (getrf) of each system matrix at the step it was last renewed.

    ``keys`` records, per system, the step size and the scheme coefficient of that step:
    another step (start-up, last step) changes M by O(1), so the factors are renewed.
    ``fresh`` records the iterations of the first coupled solve with these factors
    (:mod:`.coupling`; NaN before one); ``inverse`` the inverses :meth:`solve` makes from
    the factors, not checkpointed.
    """

    lu_t: Array  # (K, n, n): per system, getrf's column-major array, transposed
    pivots: NDArray[np.int32]  # (K, n)
    keys: Array  # (K, 2)
    fresh: Array  # (K,)
    inverse: Array | None = field(default=None, metadata={"checkpoint": False})

    @classmethod
    def empty(cls, k: int, n: int) -> FrozenLU:
        """No factors yet for K systems of size n: every system is stale."""
        return cls(np.zeros((k, n, n)), np.zeros((k, n), dtype=np.int32),
                   np.full((k, 2), np.nan), np.full(k, np.nan))

    def stale(self, key: tuple[float, float]) -> NDArray[np.bool_]:
        """Systems whose factors were made for another step (or not yet at all)."""
        return (self.keys[:, 0] != key[0]) | (self.keys[:, 1] != key[1])

    def solve(self, b: Array) -> Array:
        """Each system's solve with its factors, M0_k^-1 b[k], for b (K, n): by the inverses
        (made from the factors at the first solve after a renewal, and kept outside the
        checkpoint), one batched product instead of K pairs of triangular solves."""
        if self.inverse is None:
            self.inverse = np.stack([lapack.dgetri(lu.T, piv)[0] for lu, piv in
                                     zip(self.lu_t, self.pivots, strict=True)])
        return np.asarray(np.matmul(self.inverse, b[..., None])[..., 0], dtype=np.float64)

    def renew(self, matrices: Array, key: tuple[float, float], which: NDArray[np.bool_]
              ) -> None:
        """New factors for the systems selected by ``which``; ``matrices`` holds just those.

        A singular matrix leaves factors with a zero pivot: GMRES then does not converge
        and the monitor stops that vesicle.
        """
        self.inverse = None
        for i, matrix in zip(np.flatnonzero(which), matrices, strict=True):
            lu, self.pivots[i], _ = lapack.dgetrf(matrix)
            self.lu_t[i] = lu.T
            self.keys[i] = key
            self.fresh[i] = np.nan


def gmres(factors: tuple[Array, ...], gamma0: float, dt: float, frozen: FrozenLU,
          rhs: Array, guess: Array, tol: float, maxiter: int, active: NDArray[np.bool_]
          ) -> BatchedGmresResult:
    """Solve the K systems M v = rhs by GMRES(maxiter), right-preconditioned by ``frozen``.

    ``factors`` = (S, D_s, D_alpha, b, 1/Ca, t_x, t_y, A or an empty array) describe M as in
    :func:`apply_system`. Arnoldi with classical Gram-Schmidt applied twice, Givens
    rotations for the residual, and the stopping test ||rhs - M v|| <= tol ||rhs|| on the
    true residual (right preconditioning leaves it unscaled). Inactive systems return their
    guess.
    """
    k = rhs.shape[0]
    solution = np.empty_like(rhs)
    iterations = np.zeros(k, dtype=np.int64)
    converged = np.zeros(k, dtype=bool)
    _gmres_batch(*factors, float(gamma0), float(dt), frozen.lu_t, frozen.pivots, rhs, guess,
                 float(tol), int(maxiter), active, solution, iterations, converged)
    return BatchedGmresResult(solution, iterations, converged)
