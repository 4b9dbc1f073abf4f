"""Incompressible flow on a staggered (MAC) grid: the fluid part of the level-set engine.

The flow part of ``engine = "levelset"`` (docs/levelset.md). Verified in
tests/test_levelset_fluid.py.

Setting. A box x in [0, L_x) (periodic) by y in [-L_y/2, L_y/2] between walls moving with
velocities ``wall_speed * (+-L_y/2)`` (simple shear of unit rate for wall_speed = 1).
Matched density, Reynolds number Re = rho shear_rate a^2 / mu_out, viscosity mu(x, y) given
at cell centres in units of mu_out. Square cells of side h; u lives on the x-faces
(x_i = i h, y_j = -L_y/2 + (j + 1/2) h), v on the y-faces (x_i + h/2, -L_y/2 + j h, with
v = 0 on the walls j = 0, N_y), p at the centres.

Scheme (incremental pressure correction), for a body force f: BDF1,

    Re (u* - u^n)/dt + Re (u^n . grad) u^n = -grad p^n + div(mu (grad u* + grad u*^T)) + f
    lap(dp) = (Re/dt) div u*,   u^(n+1) = u* - (dt/Re) grad dp,   p^(n+1) = p^n + dp,

or, given the velocity u^(n-1) of the step before, BDF2 with the inertia extrapolated,

    Re (3 u* - 4 u^n + u^(n-1))/(2 dt) + Re (2 (u^n . grad) u^n - (u^(n-1) . grad) u^(n-1))
        = -grad p^n + div(mu (grad u* + grad u*^T)) + f,

which is the BDF1 step of size 2 dt/3 from (4 u^n - u^(n-1))/3 and is projected as that
step is (with the rotational update below, second order in the velocity; Guermond, Minev &
Shen 2006).

The viscous step couples u and v through the full stress; its symmetric positive definite
matrix is solved by conjugate gradients preconditioned with smoothed-aggregation algebraic
multigrid (pyamg). The pressure Poisson problem (Neumann at the walls) has constant
coefficients and is solved exactly by an FFT in x and a DCT-II in y. Viscosities on cell
corners (where the shear stress lives) are harmonic means of the four cells around them,
which makes a layered flow exact (test_two_viscosity_couette_is_exact).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pyamg
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.fft import dct, dst, fft, idct, idst, ifft, irfft, rfft
from scipy.sparse.linalg import LinearOperator, cg

from ...schemes import SBDF1, SBDF2
from .kernels import bilinear_points

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Grid:
    """nx x ny square cells of side h = width / nx; height = ny h."""

    nx: int
    ny: int
    width: float

    def __post_init__(self) -> None:
        if self.nx < 4 or self.ny < 4:
            raise ValueError("the grid needs at least 4 x 4 cells")

    @property
    def h(self) -> float:
        return self.width / self.nx

    @property
    def height(self) -> float:
        return self.ny * self.h

    @cached_property
    def u_points(self) -> tuple[Array, Array]:
        """(x, y) of the u unknowns, each (ny, nx)."""
        x = np.arange(self.nx) * self.h
        y = -self.height / 2 + (np.arange(self.ny) + 0.5) * self.h
        return np.meshgrid(x, y)

    @cached_property
    def v_points(self) -> tuple[Array, Array]:
        """(x, y) of the v values including the walls, each (ny + 1, nx)."""
        x = (np.arange(self.nx) + 0.5) * self.h
        y = -self.height / 2 + np.arange(self.ny + 1) * self.h
        return np.meshgrid(x, y)

    @cached_property
    def centres(self) -> tuple[Array, Array]:
        x = (np.arange(self.nx) + 0.5) * self.h
        y = -self.height / 2 + (np.arange(self.ny) + 0.5) * self.h
        return np.meshgrid(x, y)


@dataclass
class FlowState:
    u: Array  # (ny, nx)
    v: Array  # (ny + 1, nx), rows 0 and ny are the walls (zero)
    p: Array  # (ny, nx), the whole pressure
    p_force: Array | None = None  # the part of p that balances the body force's gradient part

    @property
    def p_rest(self) -> Array:
        """The pressure less the part that balances the last body force (see balance)."""
        return self.p if self.p_force is None else self.p - self.p_force


def divergence(grid: Grid, u: Array, v: Array) -> Array:
    """Discrete divergence at the cell centres, (ny, nx)."""
    return ((np.roll(u, -1, axis=1) - u) + (v[1:] - v[:-1])) / grid.h


class PressureSolver:
    """Exact inverse of the 5-point Laplacian at cell centres (periodic x, Neumann y)."""

    def __init__(self, grid: Grid) -> None:
        h = grid.h
        kx = 2.0 * (np.cos(2 * np.pi * np.arange(grid.nx) / grid.nx) - 1.0) / h**2
        ky = 2.0 * (np.cos(np.pi * np.arange(grid.ny) / grid.ny) - 1.0) / h**2
        eig = ky[:, None] + kx[None, :]
        eig[0, 0] = 1.0  # the constant mode: fixed to zero mean below
        self._inverse = 1.0 / eig
        self._inverse[0, 0] = 0.0

    def solve(self, rhs: Array) -> Array:
        coef = dct(fft(rhs, axis=1), type=2, axis=0, norm="ortho")
        return np.real(idct(ifft(coef * self._inverse, axis=1), type=2, axis=0, norm="ortho"))


def _corner_viscosity(mu: Array) -> Array:
    """Harmonic mean of the four cells around each corner (x_i, y_(j+1/2)), (ny - 1, nx).

    Corners on the walls are not needed (the wall value of u enters through a ghost row).
    """
    a, b = mu[:-1], mu[1:]
    four = 1 / a + 1 / np.roll(a, 1, axis=1) + 1 / b + 1 / np.roll(b, 1, axis=1)
    return 4.0 / four


def _wall_corner_viscosity(mu_row: Array) -> Array:
    return 2.0 / (1 / mu_row + 1 / np.roll(mu_row, 1))


class LaplacianPreconditioner:
    """Exact inverse of m - mu_bar lap on each velocity component, by fast transforms.

    The component Laplacians of the MAC grid are diagonal in an FFT in x and, in y, a DST-II
    for u (Dirichlet at the walls through the ghost row, half a cell out) and a DST-I for
    the interior v (Dirichlet on the wall rows). For constant viscosity mu_bar the
    full-stress operator equals mu_bar lap on solenoidal fields and 2 mu_bar lap on
    gradients, so conjugate gradients preconditioned by this inverse converge at a rate set
    by 2 max(mu)/min(mu), independent of the grid.
    """

    def __init__(self, grid: Grid, mass: float, mu_bar: float) -> None:
        h, nx, ny = grid.h, grid.nx, grid.ny
        kx = 2.0 * (1.0 - np.cos(2 * np.pi * np.arange(nx) / nx)) / h**2
        ky_u = 2.0 * (1.0 - np.cos(np.pi * np.arange(1, ny + 1) / ny)) / h**2
        ky_v = 2.0 * (1.0 - np.cos(np.pi * np.arange(1, ny) / ny)) / h**2
        kx = kx[: nx // 2 + 1]  # real transforms in x: the half spectrum
        self._inv_u = 1.0 / (mass + mu_bar * (ky_u[:, None] + kx[None, :]))
        self._inv_v = 1.0 / (mass + mu_bar * (ky_v[:, None] + kx[None, :]))
        self._nu, self._nx = nx * ny, nx
        self._shape_u, self._shape_v = (ny, nx), (ny - 1, nx)

    def __call__(self, r: Array) -> Array:
        out = np.empty_like(r)
        for part, shape, kind, inverse in ((slice(0, self._nu), self._shape_u, 2, self._inv_u),
                                           (slice(self._nu, None), self._shape_v, 1,
                                            self._inv_v)):
            f = r[part].reshape(shape)
            spectrum = rfft(dst(f, type=kind, axis=0), axis=1) * inverse
            out[part] = idst(irfft(spectrum, n=self._nx, axis=1), type=kind, axis=0).ravel()
        return out


class ViscousSolver:
    """The implicit viscous step (Re/dt) w - div(mu (grad w + grad w^T)) = rhs for w = (u, v).

    Assembled as a sparse SPD matrix on the unknowns [u (ny nx); v interior ((ny-1) nx)];
    the wall values of u enter the right-hand side. Solved by conjugate gradients,
    preconditioned by :class:`LaplacianPreconditioner` (``"fft"``, the default) or by
    smoothed-aggregation AMG (``"amg"``, pyamg). Measured to 1e-10 on a disc of viscosity
    lambda in a 8 x 8 box: 8, 17-18, 26-27 and 41-42 iterations for lambda = 1, 2, 4 and 10 on
    every grid from 64^2 to 256^2 with the fast preconditioner, 66 to 279 growing with the grid
    with AMG (7 to 120 times slower; docs/levelset.md).
    """

    def __init__(self, grid: Grid, mu: Array, mass: float, tol: float = 1e-10,
                 preconditioner: str = "fft") -> None:
        self.grid, self.mass, self.tol = grid, mass, tol
        self.matrix, self._wall_weights = self._assemble(mu)
        if preconditioner == "fft":
            inverse = LaplacianPreconditioner(grid, mass, float(np.sqrt(np.max(mu) *
                                                                        np.min(mu))))
            n = self.matrix.shape[0]
            self._preconditioner: object = LinearOperator((n, n), matvec=inverse,
                                                          dtype=np.float64)
        elif preconditioner == "amg":
            amg = pyamg.smoothed_aggregation_solver(self.matrix, symmetry="symmetric")
            self._preconditioner = amg.aspreconditioner(cycle="V")
        else:
            raise ValueError(f"preconditioner must be 'fft' or 'amg', got {preconditioner!r}")
        self.iterations = 0

    def _assemble(self, mu: Array) -> tuple[sp.csr_matrix, tuple[Array, Array]]:
        g = self.grid
        nx, ny, h = g.nx, g.ny, g.h
        nu = ny * nx
        iu = np.arange(nu).reshape(ny, nx)
        iv = nu + np.arange((ny - 1) * nx).reshape(ny - 1, nx)  # v rows 1..ny-1
        Index = NDArray[np.intp]
        rows: list[Index] = []
        cols: list[Index] = []
        vals: list[Array] = []

        def add(r: Index, c: Index, w: Array | float) -> None:
            rows.append(r.ravel())
            cols.append(c.ravel())
            vals.append(np.broadcast_to(w, r.shape).ravel())

        mc = _corner_viscosity(mu)  # corners between u rows j and j+1, at x_i
        m_bottom = _wall_corner_viscosity(mu[0])
        m_top = _wall_corner_viscosity(mu[-1])
        # x-momentum at u_(j,i): d/dx(2 mu du/dx) + d/dy(mu (du/dy + dv/dx)).
        e = np.roll(iu, -1, axis=1)
        w = np.roll(iu, 1, axis=1)
        mu_e, mu_w = mu, np.roll(mu, 1, axis=1)  # the cells east and west of face i
        add(iu, iu, self.mass + 2 * (mu_e + mu_w) / h**2)
        add(iu, e, -2 * mu_e / h**2)
        add(iu, w, -2 * mu_w / h**2)
        # d/dy(mu du/dy): north corners j+1/2 (interior for j < ny-1), south j-1/2.
        mn = np.vstack([mc, m_top[None, :]])
        ms = np.vstack([m_bottom[None, :], mc])
        # Walls through ghost values u_ghost = 2 u_wall - u: the wall flux is
        # mu (u_wall - u)/(h/2), i.e. coefficient 2 mu / h^2.
        diag = np.zeros((ny, nx))
        diag[:-1] += mn[:-1] / h**2
        diag[1:] += ms[1:] / h**2
        diag[-1] += 2 * mn[-1] / h**2
        diag[0] += 2 * ms[0] / h**2
        add(iu, iu, diag)
        add(iu[:-1], iu[1:], -mc / h**2)
        add(iu[1:], iu[:-1], -mc / h**2)
        # d/dy(mu dv/dx) at u_(j,i): corners j+1/2 use v rows j+1 at x_i +- h/2.
        # dv/dx at corner (x_i, y_(j+1/2)) = (v_(j+1, i) - v_(j+1, i-1)) / h (v cols at
        # x_i + h/2 index i). North corner: +mu/h^2 (v_(j+1,i) - v_(j+1,i-1)); south: minus.
        for sign, corner_mu, vrow, urows in (
            (+1, mc, iv, iu[:-1]),  # north corner of u rows 0..ny-2 -> v rows 1..ny-1
            (-1, mc, iv, iu[1:]),  # south corner of u rows 1..ny-1 -> v rows 1..ny-1
        ):
            add(urows, vrow, -sign * corner_mu / h**2)
            add(urows, np.roll(vrow, 1, axis=1), sign * corner_mu / h**2)
        # y-momentum at v_(j,i), j = 1..ny-1: d/dy(2 mu dv/dy) + d/dx(mu (du/dy + dv/dx)).
        mu_n, mu_s = mu[1:], mu[:-1]  # cells above and below face j
        add(iv, iv, self.mass + 2 * (mu_n + mu_s) / h**2)
        add(iv[:-1], iv[1:], -2 * mu_n[:-1] / h**2)
        add(iv[1:], iv[:-1], -2 * mu_s[1:] / h**2)
        # d/dx(mu dv/dx): corners at x_i (west, index i) and x_(i+1) (east, index i+1).
        m_west, m_east = mc, np.roll(mc, -1, axis=1)
        add(iv, iv, (m_west + m_east) / h**2)
        add(iv, np.roll(iv, -1, axis=1), -m_east / h**2)
        add(iv, np.roll(iv, 1, axis=1), -m_west / h**2)
        # d/dx(mu du/dy): corner (x_i, y_j) has du/dy = (u_(j,i) - u_(j-1,i))/h.
        for sign, corner_mu, shift in ((+1, m_east, -1), (-1, m_west, 0)):
            add(iv, np.roll(iu[1:], shift, axis=1), -sign * corner_mu / h**2)
            add(iv, np.roll(iu[:-1], shift, axis=1), sign * corner_mu / h**2)
        n = nu + (ny - 1) * nx
        matrix = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                        np.concatenate(cols))), shape=(n, n))
        return matrix, (2 * ms[0] / h**2, 2 * mn[-1] / h**2)

    def solve(self, rhs_u: Array, rhs_v: Array, u_bottom: float, u_top: float,
              guess: tuple[Array, Array], tol: float | None = None) -> tuple[Array, Array]:
        """(u, v interior) from the right-hand sides, to the relative residual ``tol`` (the
        solver's own by default); wall speeds enter through ghosts."""
        b_u = rhs_u.copy()
        b_u[0] += self._wall_weights[0] * u_bottom
        b_u[-1] += self._wall_weights[1] * u_top
        b = np.concatenate([b_u.ravel(), rhs_v.ravel()])
        x0 = np.concatenate([guess[0].ravel(), guess[1].ravel()])
        count = [0]

        def counter(_: Array) -> None:
            count[0] += 1

        x, info = cg(self.matrix, b, x0=x0, rtol=self.tol if tol is None else tol, atol=0.0,
                     M=self._preconditioner, maxiter=500, callback=counter)
        self.iterations += count[0]
        if info != 0:
            raise RuntimeError(f"viscous solve did not converge (cg info {info})")
        nu = rhs_u.size
        return x[:nu].reshape(rhs_u.shape), x[nu:].reshape(rhs_v.shape)


@dataclass
class FlowSolver:
    """One time step of the scheme in the module docstring.

    With ``rotational`` (the default) the pressure update is the rotational form
    p^(n+1) = p^n + dp - 2 mu div u* (Timmermans, Minev & van de Vosse 1996; the factor 2
    because the viscous term is the full stress): at the small Reynolds numbers of vesicle
    flows the standard update p^n + dp moves the pressure by only O(Re/dt) per step, while
    the rotational one makes a constant-viscosity Stokes flow exact after one step.
    """

    grid: Grid
    reynolds: float = 1e-3
    wall_speed: float = 1.0  # shear rate of the walls' motion
    rotational: bool = True

    def __post_init__(self) -> None:
        self._pressure = PressureSolver(self.grid)

    def rest(self) -> FlowState:
        g = self.grid
        return FlowState(np.zeros((g.ny, g.nx)), np.zeros((g.ny + 1, g.nx)),
                         np.zeros((g.ny, g.nx)))

    def undisturbed(self) -> FlowState:
        """The flow the walls drive in an empty box, the simple shear u = wall_speed y: a
        vesicle starts in it, as in the boundary-integral engine. (From rest, the shear
        would take a time of order Re (height / 2 pi)^2 to develop: 1.6 at Re = 1 in the
        8 x 8 box.)"""
        state = self.rest()
        return FlowState(self.wall_speed * self.grid.u_points[1], state.v, state.p)

    def viscous_solver(self, mu: Array, dt: float) -> ViscousSolver:
        return ViscousSolver(self.grid, mu, self.reynolds / dt)

    def balance(self, fu: Array, fv: Array) -> tuple[Array, Array, Array]:
        """The body force (u faces, interior v faces) split as f = f_s + grad q, with
        lap q = div f (Neumann at the walls): returns f_s, which is discretely
        divergence-free, and q.

        The pressure takes q whole (p = p_rest + q), and the viscous step sees only f_s:
        the same equations, but a force that is a gradient (a circle's tension, the
        Laplace pressure jump) is balanced exactly, at once, instead of through the
        projection's lagged pressure (which near the walls leaves a flow behind).
        """
        h = self.grid.h
        v_full = np.zeros((self.grid.ny + 1, self.grid.nx))
        v_full[1:-1] = fv
        q = self._pressure.solve(divergence(self.grid, fu, v_full))
        return fu - (q - np.roll(q, 1, axis=1)) / h, fv - (q[1:] - q[:-1]) / h, q

    def explicit_terms(self, state: FlowState, dt: float, previous: FlowState | None = None
                       ) -> tuple[Array, Array]:
        """(Re/dt) u^n - Re (u^n . grad) u^n - grad p_rest^n at the u and interior v faces;
        with the velocity ``previous`` = u^(n-1), the BDF2 terms
        (Re/dt) (2 u^n - u^(n-1)/2) - Re (2 (u^n . grad) u^n - (u^(n-1) . grad) u^(n-1))
        - grad p_rest^n, to be solved and projected with the step 2 dt/3 (:func:`step_of`).

        p_rest is the pressure less its part that balanced the last force's gradient
        (:meth:`balance`); without a balanced force it is the whole pressure.
        """
        re, h = self.reynolds, self.grid.h
        p = state.p_rest
        grad_px = (p - np.roll(p, 1, axis=1)) / h
        grad_py = (p[1:] - p[:-1]) / h
        adv_u, adv_v = self._advection(state)
        u, v = state.u, state.v[1:-1]
        if previous is not None:  # SBDF2: the inertia's X^ and the advection's X*
            c = SBDF2.coefficients()
            old_u, old_v = self._advection(previous)
            adv_u = c.combine(c.extrapolation, [adv_u, old_u])
            adv_v = c.combine(c.extrapolation, [adv_v, old_v])
            u = c.combine(c.explicit, [u, previous.u])
            v = c.combine(c.explicit, [v, previous.v[1:-1]])
        return (re / dt) * u - re * adv_u - grad_px, (re / dt) * v - re * adv_v - grad_py

    def project(self, viscous: ViscousSolver, rhs_u: Array, rhs_v: Array, dt: float,
                mu: Array, walls: bool = True, guess: tuple[Array, Array] | None = None,
                tol: float | None = None) -> tuple[Array, Array, Array]:
        """u* from the viscous step with the walls moving (or at rest), then projected:
        (u^(n+1), v^(n+1) with its wall rows, the pressure increment). ``tol`` is the
        viscous solve's relative residual (the solver's own by default)."""
        g, re = self.grid, self.reynolds
        h = g.h
        top = self.wall_speed * g.height / 2 if walls else 0.0
        if guess is None:
            guess = (np.zeros((g.ny, g.nx)), np.zeros((g.ny - 1, g.nx)))
        u_star, v_in = viscous.solve(rhs_u, rhs_v, -top, top, guess, tol)
        v_star = np.zeros((g.ny + 1, g.nx))
        v_star[1:-1] = v_in
        div = divergence(g, u_star, v_star)
        dp = self._pressure.solve((re / dt) * div)
        u_new = u_star - (dt / re) * (dp - np.roll(dp, 1, axis=1)) / h
        v_new = v_star
        v_new[1:-1] -= (dt / re) * (dp[1:] - dp[:-1]) / h
        if self.rotational:
            dp = dp - 2.0 * mu * div
        return u_new, v_new, dp

    def step(self, state: FlowState, mu: Array, dt: float,
             force: tuple[Array, Array] | None = None, previous: FlowState | None = None
             ) -> FlowState:
        """u^(n+1) for a body force given at the u faces and the (interior) v faces: BDF1,
        or BDF2 given the velocity ``previous`` = u^(n-1) (module docstring)."""
        viscous = self.viscous_solver(mu, step_of(dt, previous))
        rhs_u, rhs_v = self.explicit_terms(state, dt, previous)
        if force is not None:
            fu, fv = force
            rhs_u = rhs_u + fu
            rhs_v = rhs_v + (fv[1:-1] if fv.shape[0] == self.grid.ny + 1 else fv)
        u, v, dp = self.project(viscous, rhs_u, rhs_v, step_of(dt, previous), mu, True,
                                (state.u, state.v[1:-1]))
        return FlowState(u, v, state.p + dp)

    def _advection(self, state: FlowState) -> tuple[Array, Array]:
        """(u . grad) u at the u points and at the interior v points, centred differences."""
        g = self.grid
        h = g.h
        u, v = state.u, state.v
        top = self.wall_speed * g.height / 2
        # v at u points: average of the four surrounding v values.
        v_at_u = 0.25 * (v[:-1] + v[1:] + np.roll(v[:-1], 1, axis=1) + np.roll(v[1:], 1, axis=1))
        ghost_u = np.vstack([2 * (-top) - u[:1], u, 2 * top - u[-1:]])
        dudx = (np.roll(u, -1, axis=1) - np.roll(u, 1, axis=1)) / (2 * h)
        dudy = (ghost_u[2:] - ghost_u[:-2]) / (2 * h)
        adv_u = u * dudx + v_at_u * dudy
        # u at interior v points: average of the four surrounding u values.
        u_at_v = 0.25 * (u[:-1] + u[1:] + np.roll(u[:-1], -1, axis=1) + np.roll(u[1:], -1, axis=1))
        vi = v[1:-1]
        dvdx = (np.roll(vi, -1, axis=1) - np.roll(vi, 1, axis=1)) / (2 * h)
        dvdy = (v[2:] - v[:-2]) / (2 * h)
        adv_v = u_at_v * dvdx + vi * dvdy
        return adv_u, adv_v


def step_of(dt: float, previous: FlowState | None) -> float:
    """The step the implicit part is solved with, dt / gamma0: dt for BDF1, 2 dt/3 for BDF2
    (with the velocity ``previous`` of the step before; :mod:`mcvesicle.schemes`)."""
    return dt / (SBDF1 if previous is None else SBDF2).coefficients().gamma0


def velocity_at(grid: Grid, state: FlowState, x: Array, y: Array, wall_speed: float = 1.0
                ) -> tuple[Array, Array, Array, Array, Array, Array]:
    """u, v and their first derivatives at points, by bilinear interpolation of the MAC field.

    Second order for the velocity, first order for its (cell-wise constant along one axis)
    gradient; exact for the linear fields of Couette flow. Periodic in x; u uses the wall
    values (+-wall_speed * height/2) above and below its outermost rows, v is zero on the
    walls. Returns the signature of :data:`.jet.Velocity`.
    """
    h = grid.h
    top = wall_speed * grid.height / 2
    u_ext = np.vstack([np.full((1, grid.nx), -top), state.u, np.full((1, grid.nx), top)])
    # u rows: walls at y = -+height/2, interior rows at cell-centre heights.
    u_y = np.concatenate([[-grid.height / 2], grid.u_points[1][:, 0], [grid.height / 2]])
    u_x = np.arange(grid.nx, dtype=np.float64) * h
    u_val, u_dx, u_dy = _bilinear(u_ext, u_x, u_y, x, y, grid.width)
    v_y = grid.v_points[1][:, 0]
    v_val, v_dx, v_dy = _bilinear(state.v, u_x + 0.5 * h, v_y, x, y, grid.width)
    return u_val, v_val, u_dx, u_dy, v_dx, v_dy


def pressure_at(grid: Grid, state: FlowState, x: Array, y: Array) -> Array:
    """The whole pressure at points, by bilinear interpolation between the cell centres
    (second order where p is smooth); periodic in x, constant beyond the outermost rows
    (within h/2 of a wall)."""
    xc, yc = grid.centres
    return _bilinear(state.p, xc[0], yc[:, 0], x, y, grid.width)[0]


def _bilinear(field: Array, xs: Array, ys: Array, x: Array, y: Array, width: float
              ) -> tuple[Array, Array, Array]:
    """Bilinear interpolant of field (len(ys), len(xs)) on a grid periodic in x (spacing of
    xs uniform), non-uniform rows ys; value and derivatives at the points (compiled,
    :func:`.kernels.bilinear_points`)."""
    x, y = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
    shape = x.shape
    xf, yf = np.ascontiguousarray(x).ravel(), np.ascontiguousarray(y).ravel()
    out = np.empty((3, xf.size))
    bilinear_points(np.ascontiguousarray(field), float(xs[0]), float(xs[1] - xs[0]),
                    np.ascontiguousarray(ys, dtype=np.float64), width, xf, yf, out[0], out[1],
                    out[2])
    return out[0].reshape(shape), out[1].reshape(shape), out[2].reshape(shape)
