"""The flow each vesicle of a suspension induces on the others.

Vesicle j, with membrane force f_j, velocity u_j and viscosity ratio lambda_j, adds to the
velocity at x outside it the disturbance of its boundary-integral representation
(:mod:`mcvesicle.stokes`),

    v_j(x) = S_j[f_j](x) + (1 - lambda_j) D_j[u_j](x).

The interface equation of vesicle i then reads ``A_i u_i = u_inf + sum_{j != i} v_j +
S_i[f_i]``; :mod:`.coupling` solves it with the sum implicit. This module evaluates the
sum on the step's X*, in the zones of :data:`mcvesicle.close_evaluation.FAR`: targets
farther than FAR node spacings h from vesicle j take the trapezoidal sums (one compiled
pass over all pairs, O(K^2 N^2), or the matrices of :class:`PairFlow`); targets between
FAR h / FINE and FAR h the same sums on vesicle j resampled to FINE N nodes; the nearest
the close evaluation (:mod:`mcvesicle.close_evaluation`), accurate at any gap. It also
gives the contact force (:func:`contact_force`).
"""

from __future__ import annotations

import os

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.linalg import blas

from ...close_evaluation import FAR, FINE, CloseEvaluator
from ...geometry import FASTMATH, Curve, nearest_points, resample_fft, resampling_matrix
from ...stokes import off_curve_rows, off_curve_sums

Array = NDArray[np.float64]


@numba.njit(inline="always")
def _store(matrix: Array, row: int, col: int, n: int, a: int, b: int, scale: float,
           xx: float, xy: float, yy: float) -> None:
    """One 2 x 2 kernel, scaled, into node a of the rows' block and node b of the columns'
    (the stacked [x; y] layout of each)."""
    matrix[row + a, col + b] = scale * xx
    matrix[row + a, col + n + b] = scale * xy
    matrix[row + n + a, col + b] = scale * xy
    matrix[row + n + a, col + n + b] = scale * yy


@numba.njit(cache=True, fastmath=FASTMATH)
def _pair_matrices(x: Array, y: Array, dx: Array, dy: Array, with_double: NDArray[np.bool_],
                   stokeslet: Array, double: Array, nearest: Array) -> None:
    """Between the nodes of every two vesicles, on the stacked layout of each (rows
    i 2N + [x; y], columns likewise): in the blocks below the diagonal of ``stokeslet``
    (K 2N, K 2N) the Stokeslet -log r I + r r^T / r^2 (even in r and symmetric, so these
    blocks are the whole matrix); in ``double`` the trapezoidal D from every vesicle j of
    ``with_double`` to the nodes of every other; and in nearest (K N, K) the least squared
    distance from each node (i, a), row i N + a, to the nodes of each other vesicle. The
    kernels of a pair are computed once for both directions of D and written row by row."""
    k, n = x.shape
    w_d = 2.0 / n  # (2 pi / N) / pi
    xx, xy, yy = np.empty((n, n)), np.empty((n, n)), np.empty((n, n))
    rx, ry, inv = np.empty((n, n)), np.empty((n, n)), np.empty((n, n))
    to_j = np.empty(n)  # the least r^2 from each node of j to those of i
    for j in range(k):
        cj = 2 * n * j
        for i in range(j + 1, k):
            ri = 2 * n * i
            keep = with_double[i] or with_double[j]  # the kernels for D
            to_j[:] = np.inf
            for a in range(n):  # r from node b of j to node a of i
                to_i = np.inf
                for b in range(n):
                    ex, ey = x[i, a] - x[j, b], y[i, a] - y[j, b]
                    r2 = ex * ex + ey * ey
                    q = 1.0 / r2
                    kxx, kxy, kyy = ex * ex * q, ex * ey * q, ey * ey * q
                    if keep:
                        rx[a, b], ry[a, b], inv[a, b] = ex, ey, q
                        xx[a, b], xy[a, b], yy[a, b] = kxx, kxy, kyy
                    log_r = -0.5 * np.log(r2)
                    _store(stokeslet, ri, cj, n, a, b, 1.0, log_r + kxx, kxy, log_r + kyy)
                    to_i = min(to_i, r2)
                    to_j[b] = min(to_j[b], r2)
                nearest[i * n + a, j] = to_i
            for b in range(n):
                nearest[j * n + b, i] = to_j[b]
            if with_double[j]:  # j at the nodes of i
                for a in range(n):
                    for b in range(n):
                        c = w_d * (rx[a, b] * dy[j, b] - ry[a, b] * dx[j, b]) * inv[a, b]
                        _store(double, ri, cj, n, a, b, c, xx[a, b], xy[a, b], yy[a, b])
            if with_double[i]:  # i at the nodes of j: r -> -r
                for b in range(n):
                    for a in range(n):
                        c = w_d * (ry[a, b] * dx[i, a] - rx[a, b] * dy[i, a]) * inv[a, b]
                        _store(double, cj, ri, n, b, a, c, xx[a, b], xy[a, b], yy[a, b])


@numba.njit(cache=True, fastmath=FASTMATH)
def _least_distance(tx: Array, ty: Array, source: NDArray[np.intp], x: Array, y: Array,
                    least: Array) -> None:
    """In least (P,) the least squared distance from each target p (tx, ty) (P,) to the
    nodes of its source curve ``source[p]`` of the batch (x, y) (K, n)."""
    for p in range(tx.shape[0]):
        j = source[p]
        best = np.inf
        for b in range(x.shape[1]):
            best = min(best, (tx[p] - x[j, b]) ** 2 + (ty[p] - y[j, b]) ** 2)
        least[p] = best


def _pair_matrix_bytes() -> int:
    """An eighth of the machine's memory, at least 1 GiB."""
    try:
        memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, OSError, ValueError):  # no sysconf: not a POSIX system
        memory = 0
    return max(1 << 30, memory // 8)


#: The most memory (bytes) the pair matrices of a step may take; beyond, their sums are
#: evaluated anew in each iteration, about four times the cost of a step (K 184 against
#: 176 at N 32, docs/suspensions.md).
PAIR_MATRIX_BYTES = _pair_matrix_bytes()


class PairBuffers:
    """Memory for :class:`PairFlow`'s matrices, kept from step to step by a run: a few
    hundred MB allocated and faulted in anew each step cost a third of their assembly. The
    diagonal blocks are never written, so they stay zero."""

    def __init__(self) -> None:
        self._arrays: dict[str, Array] = {}

    def get(self, name: str, shape: tuple[int, int]) -> Array:
        """The buffer ``name`` of ``shape`` (zeros when new)."""
        out = self._arrays.get(name)
        if out is None or out.shape != shape:
            self._arrays.pop(name, None)
            out = self._arrays[name] = np.zeros(shape)
        return out


class PairFlow:
    """The flow between the vesicles of a step, sum_{j != i} v_j at each vesicle's nodes,
    as a linear map of the forces and velocities, applied in each iteration.

    While they fit in PAIR_MATRIX_BYTES, the trapezoidal sums of every pair are two dense
    (K 2N, K 2N) matrices on the stacked densities: S = G W, the symmetric Stokeslet
    matrix G between the nodes (one triangle stored, applied by BLAS ``dsymv``, which
    reads just that half) times the diagonal quadrature weights W = h s' / (4 pi); and D,
    applied to (1 - lambda_j) u_j. The rows of the targets nearer than FAR h_j to vesicle j
    (the zones of :meth:`Sources.at`) are corrected in :meth:`apply` by small dense blocks,
    on vesicle j's columns: the sums on j resampled to f N nodes composed with the
    resampling, less the trapezoidal sums, f the least of 2, 4 and FINE that puts the target
    FAR of their spacings away; for the targets nearer than FAR h_j / FINE, the trapezoidal
    sums removed and the close evaluation added. Beyond that size
    :meth:`apply` takes the compiled sums of :meth:`Sources.on_vesicles`."""

    def __init__(self, sources: Sources, buffers: PairBuffers | None = None):
        self.sources = sources
        c = sources.curve
        k, n = c.x.shape
        self.n = n
        with_double = sources.contrast != 0.0
        size = (k * 2 * n) ** 2 * 8 * (2 if with_double.any() else 1)
        self.stokeslet: Array | None = None
        self.double: Array | None = None
        self.close: list[tuple[int, NDArray[np.intp], NDArray[np.intp]]] = []
        if k < 2 or size > PAIR_MATRIX_BYTES:
            return
        buffers = buffers or PairBuffers()
        stokeslet = buffers.get("stokeslet", (k * 2 * n, k * 2 * n))
        double = buffers.get("double:" + "".join("1" if d else "0" for d in with_double),
                             (k * 2 * n, k * 2 * n) if with_double.any() else (1, 1))
        nearest = np.full((k * n, k), np.inf)
        _pair_matrices(c.x, c.y, c.dx, c.dy, with_double, stokeslet, double, nearest)
        self.weight = np.tile(c.speed / (2.0 * n), 2).ravel()  # (2 pi / N) s' / (4 pi)
        self.contrast = np.repeat(sources.contrast, 2 * n)
        self._correct_near_rows(nearest)
        self.stokeslet = stokeslet
        if with_double.any():
            self.double = double

    def _correct_near_rows(self, nearest: Array) -> None:
        """The corrections of the rows nearer than FAR h_j to vesicle j (class docstring),
        from the least squared distances (K N, K) of the nodes to each vesicle's: for each
        such target p of source j, rows (P, 2) of the stacked output, blocks (P, 2, 2N) on
        the densities of j, and the close zone's targets grouped by source."""
        src, c = self.sources, self.sources.curve
        n = c.n_points
        node, source = np.nonzero(nearest < src.thresh[None, :] ** 2)
        i, a = np.divmod(node, n)
        tx, ty, p = c.x[i, a], c.y[i, a], node.size
        contrast = bool((src.contrast != 0.0).any())  # D's rows only then

        def rows(q: int, m: int) -> tuple[Array, Array]:
            return np.empty((q, 2, 2 * m)), np.empty((q, 2, 2 * m) if contrast else (1, 1, 1))

        (single, double), least = rows(p, n), np.empty(p)
        off_curve_rows(tx, ty, source, c.x, c.y, c.dx, c.dy, c.speed, contrast, single, double,
                       least)
        single, double = -single, -double  # the trapezoidal sums removed
        fine = src.resampled(FINE)
        _least_distance(tx, ty, source, fine.x, fine.y, least)
        # each target takes the fewest nodes, f N for f = 2, 4 or FINE, that put it FAR of
        # their spacings away (their nodes are among the FINE N ones, none nearer to it);
        # nearer than FAR h / FINE, the close evaluation
        with np.errstate(divide="ignore"):
            reach = src.thresh[source] / np.sqrt(least)
        factor = np.where(reach > FINE, 0, 2 ** np.ceil(np.log2(np.maximum(reach, 2.0))))
        for f in map(int, np.unique(factor[factor > 0])):
            at = factor == f
            curve, m, q = src.resampled(f), f * n, int(at.sum())
            part_s, part_d = rows(q, m)
            off_curve_rows(tx[at], ty[at], source[at], curve.x, curve.y, curve.dx, curve.dy,
                           curve.speed, contrast, part_s, part_d, np.empty(q))
            resample_t = resampling_matrix(n, m).T  # part (2, 2m) as [part_x R^T, part_y R^T]
            single[at] += (part_s.reshape(-1, m) @ resample_t).reshape(-1, 2, 2 * n)
            if contrast:
                double[at] += (part_d.reshape(-1, m) @ resample_t).reshape(-1, 2, 2 * n)
        mid = factor > 0
        self.near_rows = np.stack([2 * n * i + a, 2 * n * i + n + a], axis=-1)
        self.near_source = source
        self.near_single = single
        self.near_double = double * src.contrast[source, None, None] if contrast else None
        for j in map(int, np.unique(source[~mid])):
            at = ~mid & (source == j)
            self.close.append((j, i[at], a[at]))

    def apply(self, force: Array, velocity: Array) -> Array:
        """sum_{j != i} v_j at each vesicle's nodes, (K, 2N), for forces and velocities
        (K, 2N)."""
        if self.stokeslet is None:
            if force.shape[0] < 2:
                return np.zeros_like(force)
            return self.sources.on_vesicles(force, velocity)
        # the transpose is Fortran-ordered, its upper triangle the stored lower blocks
        out = blas.dsymv(1.0, self.stokeslet.T, self.weight * force.ravel(), lower=0)
        if self.double is not None:
            out += self.double @ (self.contrast * velocity.ravel())
        near = np.einsum("pcm,pm->pc", self.near_single, force[self.near_source])
        if self.near_double is not None:
            near += np.einsum("pcm,pm->pc", self.near_double, velocity[self.near_source])
        out += np.bincount(self.near_rows.ravel(), near.ravel(), out.size)
        out = out.reshape(force.shape)
        src, c, n = self.sources, self.sources.curve, self.n
        for j, i, a in self.close:
            p = np.stack([c.x[i, a], c.y[i, a]], axis=-1)
            v = src.close(j).single_layer(force[j], p, "exterior")
            if src.contrast[j] != 0.0:
                v += src.close(j).double_layer(src.contrast[j] * velocity[j], p, "exterior")
            out[i, a] += v[:, 0]  # each (i, a) once for a source j
            out[i, n + a] += v[:, 1]
        return np.asarray(out, dtype=np.float64)


class Sources:
    """The vesicles of a step as sources, on their curves (K, 2N) stacked [x; y]: the
    flow of forces f and velocities u on them (each (K, 2N)) at any points,
    sum_j S_j[f_j] + (1 - lambda_j) D_j[u_j]. What depends on the curves alone (the
    resampled curves, the close evaluators) is built once and kept."""

    def __init__(self, positions: Array, viscosity_ratio: Array):
        n = positions.shape[-1] // 2
        self.curve = Curve.from_points(positions[:, :n], positions[:, n:])
        self.contrast = np.ascontiguousarray(1.0 - viscosity_ratio)
        self.thresh = FAR * self.curve.speed.max(axis=1) * 2.0 * np.pi / n
        self._close: dict[int, CloseEvaluator] = {}
        self._resampled: dict[int, Curve] = {}
        self._one: dict[int, Curve] = {}

    def at(self, points: Array, owner: NDArray[np.int64], force: Array, velocity: Array
           ) -> Array:
        """sum_j v_j at points (M, 2), leaving out each point's own vesicle (owner, -1:
        none)."""
        c, n = self.curve, self.curve.n_points
        k = c.x.shape[0]
        force = np.ascontiguousarray(force)
        q = np.ascontiguousarray(self.contrast[:, None] * velocity)
        out = np.zeros(points.shape)
        near = np.zeros((k, points.shape[0]), dtype=bool)
        off_curve_sums(np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1]),
                  owner, c.x, c.y, c.dx, c.dy, c.speed, force, q, self.thresh, out, near)
        for j in map(int, np.flatnonzero(near.any(axis=1))):
            idx = np.flatnonzero(near[j])
            fine = self.fine(j)
            p = points[idx]
            part = np.zeros(p.shape)
            nearest = np.zeros((1, idx.size), dtype=bool)
            off_curve_sums(np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1]),
                      np.full(idx.size, -1), fine.x[None], fine.y[None], fine.dx[None],
                      fine.dy[None], fine.speed[None],
                      _resampled(force[j], FINE * n), _resampled(q[j], FINE * n),
                      self.thresh[j:j + 1] / FINE, part, nearest)
            out[idx] += part
            if nearest.any():
                at = idx[nearest[0]]
                close = self.close(j)
                out[at] += close.single_layer(force[j], points[at], "exterior")
                if q[j].any():
                    out[at] += close.double_layer(q[j], points[at], "exterior")
        return out

    def resampled(self, factor: int) -> Curve:
        """Every vesicle resampled to factor N nodes, (K, factor N) (made once)."""
        if factor not in self._resampled:
            m = factor * self.curve.n_points
            self._resampled[factor] = Curve.from_points(resample_fft(self.curve.x, m),
                                                        resample_fft(self.curve.y, m))
        return self._resampled[factor]

    def fine(self, j: int) -> Curve:
        """Vesicle j resampled to FINE N nodes."""
        f = self.resampled(FINE)
        return Curve(f.x[j], f.y[j], f.dx[j], f.dy[j], f.speed[j], f.curvature[j])

    def one(self, j: int) -> Curve:
        """Vesicle j alone."""
        if j not in self._one:
            self._one[j] = Curve.from_points(self.curve.x[j], self.curve.y[j])
        return self._one[j]

    def close(self, j: int) -> CloseEvaluator:
        """The close evaluation of vesicle j."""
        if j not in self._close:
            self._close[j] = CloseEvaluator(self.one(j))
        return self._close[j]

    def on_vesicles(self, force: Array, velocity: Array) -> Array:
        """sum_{j != i} v_j at each vesicle's own nodes, (K, 2N)."""
        k, n = self.curve.x.shape
        points = np.stack([self.curve.x.ravel(), self.curve.y.ravel()], axis=-1)
        u = self.at(points, np.repeat(np.arange(k), n), force, velocity)
        return np.concatenate([u[:, 0].reshape(k, n), u[:, 1].reshape(k, n)], axis=-1)


def _resampled(f: Array, m: int) -> Array:
    """A stacked density (2N,) resampled to (1, 2m)."""
    n = f.shape[-1] // 2
    return (f.reshape(2, n) @ resampling_matrix(n, m)).reshape(1, 2 * m)


def induced_velocity(sources: Array, force: Array, velocity: Array,
                     viscosity_ratio: Array) -> Array:
    """sum_{j != i} v_j at each vesicle's nodes: sources, force, velocity (K, 2N) stacked
    [x; y], viscosity ratios (K,); returns (K, 2N)."""
    return Sources(sources, viscosity_ratio).on_vesicles(force, velocity)


def contact_force(positions: Array, walls: list[Array], reach: float, strength: float
                  ) -> Array:
    """The short-range repulsion on each membrane point, (K, 2N) stacked [x; y]:

        f(x) = strength (reach / d - 1) e   for d < reach, 0 beyond,

    with d the distance from x to the nearest point q of another membrane or of a wall
    (``walls``: (N_k, 2) point arrays; distances to their chords,
    :func:`mcvesicle.geometry.nearest_points`) and e = (x - q) / d. It diverges as d -> 0,
    so that a membrane cannot reach another or a wall in a resolved step."""
    k, n = positions.shape[0], positions.shape[-1] // 2
    polygons = [np.stack([x[:n], x[n:]], axis=-1) for x in positions] + list(walls)
    points = np.concatenate(polygons[:k])
    d, q = nearest_points(points, np.repeat(np.arange(k), n), polygons)
    out = np.zeros((k, 2 * n))
    close = d < reach
    if not close.any():
        return out
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(close, strength * (reach / d - 1.0) / d, 0.0)
    f = scale[:, None] * (points - q)
    out[:, :n] = f[:, 0].reshape(k, n)
    out[:, n:] = f[:, 1].reshape(k, n)
    return out
