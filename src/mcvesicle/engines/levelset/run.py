"""Run the Eulerian level-set engine (``engine = "levelset"``).

A step from t_n to t_n + dt (after the grid fields are rolled by whole cells in x to keep
the vesicle in the middle of the periodic box, :meth:`_State.recentre`):

1. the membrane is the zero contour of the level-set jet, sampled at N points equally
   spaced in arclength (:func:`.contour.zero_contour`); their material labels theta0 come
   from the label jets (cos theta0, sin theta0), so b and a H~ take exactly the
   boundary-integral engine's functional form;
2. area correction: the level set is shifted by (A - A0)/L so that the enclosed area is
   the initial one (the transport conserves it only to its truncation error); the shift
   per step is recorded in the output (``area_correction``);
3. the viscosity is lambda inside and 1 outside, joined by a smoothed Heaviside of width
   2 eps over the band |phi| < eps (eps = 2 h);
4. :func:`.coupling.coupled_step` solves the flow, the new membrane positions and the
   tension together (bending implicit, inextensibility a Lagrange multiplier);
5. the level set and the label jets are advected by the new velocity field
   (:func:`.jet.advect_all`, semi-Lagrangian and third order in space); every
   ``levelset.reinit_every`` steps the level set is reset to the signed distance of its
   low-passed zero set (:func:`.reinit.reinitialise`, ``levelset.filter_cells``) and the
   labels are extended along normals (:func:`.material.extend`).

The membrane step is second order in time (SBDF2) with ``levelset.order = 2`` (the
default; docs/levelset.md, "Time scheme") and first order (SBDF1, steps 1-5 as written) with
``levelset.order = 1``. In SBDF2 the history is
the last step's transport velocity w^n: step 4 is taken on the geometry X* = X^n + dt R w^n
(R the surface force's reading; the points keep their labels) with
X^(n+1) = X* + (2 dt/3) R (u^(n+1) - w^n), and step 5 carries the jets with
w^(n+1) = w^n/3 + 2 u^(n+1)/3, and the flow's inertia is BDF2 in u^(n+1), u^n, u^(n-1)
(:mod:`.fluid`); the first step is SBDF1. A monitor checks the area before
correction and the length against their initial values, the finiteness of the state and
the convergence of the coupled solve; a failure stops the run with ``failed: <reason>`` and
keeps what was computed. The whole state is checkpointed atomically every
``numerics.checkpoint_every`` steps; a killed run resumes from it and ends bitwise as an
uninterrupted one.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np
import xarray as xr
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from ...config import Config
from ...driver import Failure, Frames, check, drive, from_arrays, to_arrays
from ...errors import DegenerateShapeError
from ...geometry import Curve, interpolate_periodic, points_inside, resample_equal_arclength
from ...initial import initial_points
from ...io import CheckpointError, add_probes, membrane_trajectory
from ...membrane import material_fields
from ...schemes import SBDF1, scheme_for
from .contour import zero_contour
from .coupling import coupled_step
from .fluid import FlowSolver, FlowState, Grid, pressure_at, velocity_at
from .jet import Jet, NodeGrid, advect_all, hermite, trace_back
from .material import extend, label_jets
from .reinit import ClosedCurve, distance_jet, reinitialise
from .surface_force import DELTA_HALF_WIDTH, SurfaceForce, smoothed_heaviside

Array = NDArray[np.float64]
Progress = Callable[[float], None]

_JETS = ("phi", "cos", "sin")
#: A probe within this many cells of the membrane is not read (NaN): the force is spread
#: over DELTA_HALF_WIDTH cells on each side, and the interpolation reaches one more.
PROBE_BAND = DELTA_HALF_WIDTH + 1
_UNSOLVED = "the coupled solve did not reach levelset.linear_tol"


@dataclass
class _Frames(Frames):
    positions: list[Array] = field(default_factory=list)
    tension: list[Array] = field(default_factory=list)
    labels: list[Array] = field(default_factory=list)
    correction: list[float] = field(default_factory=list)  # area correction, per frame
    field_time: list[float] = field(default_factory=list)
    phi: list[Array] = field(default_factory=list)
    u: list[Array] = field(default_factory=list)
    v: list[Array] = field(default_factory=list)
    probe: list[Array] = field(default_factory=list)  # (probes, 3): u_x, u_y, p, per frame


@dataclass
class _State:
    """The jets, the flow, the membrane of the current step (points after the area
    correction and their labels), and the SBDF2 history. A checkpoint holds all of it
    (:func:`..driver.to_arrays`)."""

    jets: dict[str, Jet]
    flow: FlowState
    multiplier: Array
    tension: Array  # of the last step (NaN before the first)
    x: Array  # the membrane points of the current step, after the area correction
    y: Array
    labels: Array
    drift: FlowState | None = None  # SBDF2: the last step's transport velocity w^n
    previous: FlowState | None = None  # SBDF2: the flow u^(n-1) before the last step
    shift: int = 0  # cells the grid fields were rolled by in x to keep the vesicle centred
    step: int = 0
    status: str = "complete"
    correction: float = 0.0  # area added by the corrections since the last frame
    frames: _Frames = field(default_factory=_Frames)

    def recentre(self, nodes: NodeGrid) -> None:
        """Roll every grid field by whole cells in x so that the vesicle's centroid is
        within half a cell of the box's middle.

        The box is periodic in x and the walls do not depend on x, so a roll by whole cells
        is an exact symmetry of the discrete problem; it keeps a vesicle that drifts (off
        the centre line of a shear flow) from straddling the periodic boundary, which the
        contour and the surface force do not handle.
        """
        x = nodes.nodes()[0]
        inside = self.jets["phi"].phi < 0
        if not np.any(inside):
            return  # the contour reports the degenerate shape
        k = round((nodes.width / 2 - float(np.mean(x[inside]))) / nodes.h)
        if k == 0:
            return
        roll = partial(np.roll, shift=k, axis=1)
        self.jets = {name: Jet(*(roll(getattr(jet, part))
                                 for part in ("phi", "phi_x", "phi_y", "phi_xy")))
                     for name, jet in self.jets.items()}
        f = self.flow
        self.flow = FlowState(roll(f.u), roll(f.v), roll(f.p),
                              None if f.p_force is None else roll(f.p_force))
        if self.drift is not None and self.previous is not None:
            self.drift, self.previous = (FlowState(roll(h.u), roll(h.v), roll(h.p))
                                         for h in (self.drift, self.previous))
        self.shift += k


@dataclass(frozen=True)
class _Setup:
    grid: Grid
    nodes: NodeGrid
    flow: FlowSolver
    n: int
    area0: float
    length0: float


def _setup(config: Config) -> tuple[_Setup, dict[str, Jet]]:
    ls = config.levelset
    width, height = ls.box
    grid = Grid(ls.cells, ls.cells_y, width)
    nodes = NodeGrid(ls.cells, ls.cells_y, width, -height / 2)
    wall = 1.0 if config.physics.flow == "shear" else 0.0
    flow = FlowSolver(grid, ls.reynolds, wall_speed=wall)
    x, y, _ = initial_points(config, 512)
    x = x + width / 2  # the centroid at (width/2, 0) + initial.center
    centre = (width / 2 + config.initial.center[0], config.initial.center[1])
    alpha = resample_equal_arclength(Curve.from_points(x, y), 512)
    curve = ClosedCurve(interpolate_periodic(x, alpha), interpolate_periodic(y, alpha))
    cos, sin = label_jets(nodes, centre)
    jets = {"phi": distance_jet(nodes, curve), "cos": cos, "sin": sin}
    # The targets of the area correction and of the length constraint are measured as every
    # step measures them, on the N-point contour of the level set: a mismatch of the two
    # representations (1e-7 at 64^2) would otherwise be "corrected" every step, and for a
    # nearly circular vesicle, whose length hardly changes at fixed area, that takes a
    # large spurious tension.
    n = ls.membrane_points
    start = Curve.from_points(*zero_contour(nodes, jets["phi"], n))
    return _Setup(grid, nodes, flow, n, float(start.area), float(start.length)), jets


def _centres_velocity(flow: FlowState) -> tuple[Array, Array]:
    """u and v averaged to the cell centres (output only)."""
    return 0.5 * (flow.u + np.roll(flow.u, -1, axis=1)), 0.5 * (flow.v[1:] + flow.v[:-1])


def run_levelset(config: Config, progress: Progress | None = None,
                 checkpoint: Path | None = None, resume: bool = False) -> xr.Dataset:
    """Simulate one vesicle with the level-set engine; return its Trajectory."""
    with threadpool_limits(1):
        stepper = _Stepper(config)
        state = drive(stepper, checkpoint, resume, progress, config.numerics.checkpoint_every)
    return _trajectory(config, stepper.setup, state.frames, state.status)


class _Stepper:
    """The level-set engine's steps for :func:`..driver.drive` (module docstring)."""

    report_every = 1

    def __init__(self, config: Config) -> None:
        self.config = config
        self.setup, self.jets0 = _setup(config)
        self.scheme = scheme_for(config.levelset.order)
        self.steps = round(config.numerics.t_end / config.numerics.dt)
        probes = config.probes
        self.probe_points = np.array(probes.points if probes else np.zeros((0, 2)), dtype=float)

    def init(self) -> _State:
        n = self.setup.n
        empty = np.zeros(0)
        state = _State(dict(self.jets0), self.setup.flow.undisturbed(), np.zeros(n),
                       np.full(n, np.nan), empty, empty, empty)
        self._observe(state)
        return state

    def resume(self, arrays: Mapping[str, np.ndarray], path: Path) -> _State:
        grid, n = self.setup.grid, self.setup.n
        if "flow.u" not in arrays:
            raise CheckpointError(f"checkpoint {path} is not a level-set run's (or another "
                                  "version's)")
        if arrays["flow.u"].shape != (grid.ny, grid.nx) or arrays["multiplier"].shape != (n,):
            raise CheckpointError(f"checkpoint {path} does not match this configuration")
        try:
            return from_arrays(_State, arrays)
        except KeyError as err:
            raise CheckpointError(f"checkpoint {path} lacks {err}: another version's") from None

    def running(self, state: _State) -> bool:
        return state.status == "complete" and state.step < self.steps

    def fraction(self, state: _State) -> float:
        return state.step / self.steps

    def arrays(self, state: _State) -> dict[str, np.ndarray]:
        return to_arrays(state)

    def step(self, state: _State) -> None:
        """Steps 3 to 5 of the module docstring from the current membrane, then steps 1
        and 2 at the new time (:meth:`_observe`)."""
        setup, config = self.setup, self.config
        grid, nodes, flow = setup.grid, setup.nodes, setup.flow
        dt, lam = config.numerics.dt, config.physics.viscosity_ratio
        xc, yc = grid.centres
        x, y, labels = state.x, state.y, state.labels
        curve = Curve.from_points(x, y)
        if state.drift is None:  # SBDF1 (and the first step of SBDF2)
            coef = SBDF1.coefficients()
            drift, phi_at, previous = None, (xc, yc), None
        else:
            # SBDF2: the geometry extrapolated by the last transport velocity w^n; the points
            # keep their labels, which the flow carries with them. They are not redistributed
            # in arclength: the element lengths of X* carry the stretching of the last step,
            # which the inextensibility constraint on X^(n+1) then undoes. (Redistributed,
            # the constraint only asked the new velocity to stretch the membrane as w^n did,
            # and the steady angle drifted with dt: docs/levelset.md, "Time scheme".)
            coef = self.scheme.coefficients()
            wx, wy = SurfaceForce.on(grid, x, y).read(state.drift.u, state.drift.v[1:-1])
            x, y = x + dt * wx, y + dt * wy
            curve = Curve.from_points(x, y)
            drift, previous = (state.drift.u, state.drift.v), state.previous
            # The viscosity of the level set carried on by w^n: its value at the feet.
            w = partial(velocity_at, grid, state.drift, wall_speed=flow.wall_speed)
            phi_at = trace_back(w, xc, yc, dt)[:2] if lam != 1.0 else (xc, yc)
        b, h = material_fields([config], labels[None], curve.speed[None])
        eps = DELTA_HALF_WIDTH * grid.h
        mu = lam + (1.0 - lam) * smoothed_heaviside(hermite(nodes, state.jets["phi"],
                                                            *phi_at)[0], eps)
        result = coupled_step(flow, state.flow, mu, x, y, b[0], h[0], config.physics.capillary,
                              lam, setup.length0, dt, state.multiplier,
                              config.levelset.linear_tol, gamma=dt / coef.gamma0, drift=drift,
                              previous=previous)
        if not result.converged:
            state.status = Failure("unsolved", state.step * dt, detail=_UNSOLVED).status
            return
        if self.scheme.steps == 2:
            state.previous = state.flow  # u^n, the inertia's u^(n-1) in the next step
        state.flow, state.multiplier, state.tension = (result.flow, result.multiplier,
                                                       result.tension)
        transport = result.flow
        if self.scheme.steps == 2:  # w^(n+1), the mean velocity of the step
            old = result.flow if state.drift is None else state.drift
            transport = FlowState(self.scheme.mean_velocity(old.u, result.flow.u),
                                  self.scheme.mean_velocity(old.v, result.flow.v),
                                  result.flow.p)
            state.drift = transport
        velocity = partial(velocity_at, grid, transport, wall_speed=flow.wall_speed)
        state.jets = dict(zip(_JETS, advect_all(nodes, [state.jets[k] for k in _JETS],
                                                velocity, dt), strict=True))
        state.step += 1
        if state.step % config.levelset.reinit_every == 0:
            state.jets["phi"] = reinitialise(nodes, state.jets["phi"],
                                             filter_cells=config.levelset.filter_cells)
            for name in ("cos", "sin"):
                state.jets[name] = extend(nodes, state.jets["phi"], state.jets[name])
        self._observe(state)

    def _observe(self, state: _State) -> None:
        """Steps 1 and 2 at the state's time: recentre the grid, sample and correct the
        membrane, monitor it, and save the frames that are due."""
        setup, config = self.setup, self.config
        t = state.step * config.numerics.dt
        state.recentre(setup.nodes)
        try:
            x, y, labels, area_err = self._membrane(state)
        except DegenerateShapeError as err:
            state.status = Failure("degenerate", t, detail=str(err)).status
            return
        length_err = float(Curve.from_points(x, y).length) / setup.length0 - 1.0
        finite = bool(np.all(np.isfinite(x)) and np.all(np.isfinite(y)))
        failure = check(t, finite, abs(area_err), abs(length_err), config.numerics)
        if failure is not None:
            state.status = failure.status
            return
        state.x, state.y, state.labels = x, y, labels
        if state.step % config.output.save_every == 0 or state.step == self.steps:
            state.frames.add(time=t, positions=np.concatenate([x - state.shift * setup.grid.h, y]),
                             tension=state.tension, labels=labels, correction=state.correction,
                             probe=self._probe(state))
            state.correction = 0.0
        every = config.levelset.fields_every
        if every and state.step % every == 0:
            back = partial(np.roll, shift=-state.shift, axis=1)  # to the box's own frame
            uc, vc = _centres_velocity(state.flow)
            state.frames.add(field_time=t, phi=back(state.jets["phi"].phi), u=back(uc),
                             v=back(vc))

    def _probe(self, state: _State) -> Array:
        """The flow at the probes (probes, 3): u_x, u_y and p of the grid's flow
        (:func:`.fluid.velocity_at`, :func:`.fluid.pressure_at`; the points given from the
        box's centre, where the vesicle starts). NaN at t = 0, whose flow is the undisturbed
        one, and inside the membrane or within PROBE_BAND cells of it."""
        points, grid = self.probe_points, self.setup.grid
        out = np.full((len(points), 3), np.nan)
        if not len(points) or state.step == 0:
            return out
        # the grid fields are rolled by shift cells: a fixed point moves with them (and
        # stays in the periodic box, where the recentred membrane lies whole)
        x = (points[:, 0] + grid.width / 2 + state.shift * grid.h) % grid.width
        y = points[:, 1]
        u, v = velocity_at(grid, state.flow, x, y, wall_speed=self.setup.flow.wall_speed)[:2]
        p = pressure_at(grid, state.flow, x, y)
        membrane = np.column_stack([state.x, state.y])
        gap = ((x[:, None] - membrane[None, :, 0] + grid.width / 2) % grid.width
               - grid.width / 2)
        distance = np.min(np.hypot(gap, y[:, None] - membrane[None, :, 1]), axis=1)
        inside = points_inside(np.column_stack([x, y]), membrane)
        read = ~inside & (distance > PROBE_BAND * grid.h)
        out[read] = np.column_stack([u, v, p])[read]
        return out

    def _membrane(self, state: _State) -> tuple[Array, Array, Array, float]:
        """Points, labels and the area error before correction, with the correction made."""
        setup, nodes = self.setup, self.setup.nodes
        phi = state.jets["phi"]
        x, y = zero_contour(nodes, phi, setup.n)
        curve = Curve.from_points(x, y)
        area, length = float(curve.area), float(curve.length)
        shift = (area - setup.area0) / length
        nx, ny = curve.normal
        x, y = x - shift * nx, y - shift * ny  # phi -> phi + shift moves the zero set inward
        state.jets["phi"] = Jet(phi.phi + shift, phi.phi_x, phi.phi_y, phi.phi_xy)
        state.correction -= shift * length
        c = hermite(nodes, state.jets["cos"], x, y)[0]
        s = hermite(nodes, state.jets["sin"], x, y)[0]
        return x, y, np.arctan2(s, c), area / setup.area0 - 1.0


def _trajectory(config: Config, setup: _Setup, frames: _Frames, status: str) -> xr.Dataset:
    ds = membrane_trajectory(config, frames.time, frames.positions, frames.tension,
                             frames.labels, status, engine="levelset")
    ds["area_correction"] = ("time", np.array(frames.correction))
    ds["area_correction"].attrs["long_name"] = (
        "area added by the global area correction since the previous frame")
    if config.probes is not None:
        add_probes(ds, np.array(config.probes.points, dtype=float), np.stack(frames.probe),
                   f"inside the membrane or within {PROBE_BAND} cells of it, and at t = 0; "
                   "the pressure's constant fixed by its zero mean over the box")
    ds.attrs["scheme"] = f"SBDF{config.levelset.order}"
    ds.attrs["grid"] = f"{setup.grid.nx} x {setup.grid.ny}, h = {setup.grid.h:.6g}"
    if frames.field_time:
        g = setup.grid
        xn, yn = setup.nodes.nodes()
        ds = ds.assign_coords(field_time=np.array(frames.field_time),
                              node_x=xn[0], node_y=yn[:, 0],
                              cell_x=g.centres[0][0], cell_y=g.centres[1][:, 0])
        ds["level_set"] = (("field_time", "node_y", "node_x"), np.stack(frames.phi))
        ds["velocity_x"] = (("field_time", "cell_y", "cell_x"), np.stack(frames.u))
        ds["velocity_y"] = (("field_time", "cell_y", "cell_x"), np.stack(frames.v))
    return ds
