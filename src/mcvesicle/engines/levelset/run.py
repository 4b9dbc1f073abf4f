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

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from ...config import Config
from ...errors import DegenerateShapeError
from ...geometry import Curve, interpolate_periodic, resample_equal_arclength
from ...initial import initial_points
from ...io import CheckpointError, load_arrays, membrane_trajectory, save_arrays_atomically
from ...membrane import material_fields
from .contour import zero_contour
from .coupling import coupled_step
from .fluid import FlowSolver, FlowState, Grid, velocity_at
from .jet import Jet, NodeGrid, advect_all, hermite, trace_back
from .material import extend, label_jets
from .reinit import ClosedCurve, distance_jet, reinitialise
from .surface_force import DELTA_HALF_WIDTH, SurfaceForce, smoothed_heaviside

Array = NDArray[np.float64]
Progress = Callable[[float], None]

_JETS = ("phi", "cos", "sin")


@dataclass
class _Frames:
    time: list[float] = field(default_factory=list)
    positions: list[Array] = field(default_factory=list)
    tension: list[Array] = field(default_factory=list)
    labels: list[Array] = field(default_factory=list)
    correction: list[float] = field(default_factory=list)  # area correction, per frame
    field_time: list[float] = field(default_factory=list)
    phi: list[Array] = field(default_factory=list)
    u: list[Array] = field(default_factory=list)
    v: list[Array] = field(default_factory=list)


@dataclass
class _State:
    jets: dict[str, Jet]
    flow: FlowState
    multiplier: Array
    tension: Array  # of the last step (NaN before the first)
    drift: FlowState | None = None  # SBDF2: the last step's transport velocity w^n
    previous: FlowState | None = None  # SBDF2: the flow u^(n-1) before the last step
    shift: int = 0  # cells the grid fields were rolled by in x to keep the vesicle centred
    step: int = 0
    status: str = "complete"
    correction: float = 0.0  # area added by the corrections since the last frame
    frames: _Frames = field(default_factory=_Frames)

    def save(self, path: Path) -> None:
        """Write atomically (temporary file, fsync, rename)."""
        arrays: dict[str, Any] = {}
        for name, jet in self.jets.items():
            for part in ("phi", "phi_x", "phi_y", "phi_xy"):
                arrays[f"jet_{name}_{part}"] = getattr(jet, part)
        f = self.frames
        for name in ("time", "correction", "field_time"):
            arrays[f"frames_{name}"] = np.array(getattr(f, name))
        for name in ("positions", "tension", "labels", "phi", "u", "v"):
            values = getattr(f, name)
            arrays[f"frames_{name}"] = np.stack(values) if values else np.zeros((0,))
        p_force = np.zeros_like(self.flow.p) if self.flow.p_force is None else self.flow.p_force
        if self.drift is not None and self.previous is not None:
            arrays.update(drift_u=self.drift.u, drift_v=self.drift.v,
                          previous_u=self.previous.u, previous_v=self.previous.v)
        save_arrays_atomically(path, **arrays, u=self.flow.u, v=self.flow.v, p=self.flow.p,
                               p_force=p_force, multiplier=self.multiplier,
                               tension=self.tension, shift=self.shift, step=self.step,
                               status=self.status,
                               correction=self.correction)

    @classmethod
    def load(cls, path: Path, grid: Grid, n: int) -> _State:
        d = load_arrays(path)
        if "u" not in d:
            raise CheckpointError(f"checkpoint {path} is not a level-set run's")
        if d["u"].shape != (grid.ny, grid.nx) or d["multiplier"].shape != (n,):
            raise CheckpointError(f"checkpoint {path} does not match this configuration")
        jets = {name: Jet(*(d[f"jet_{name}_{part}"].copy()
                            for part in ("phi", "phi_x", "phi_y", "phi_xy")))
                for name in _JETS}
        frames = _Frames(*(list(d[f"frames_{name}"]) for name in (
            "time", "positions", "tension", "labels", "correction", "field_time", "phi",
            "u", "v")))
        frames.time = [float(t) for t in frames.time]
        frames.correction = [float(c) for c in frames.correction]
        frames.field_time = [float(t) for t in frames.field_time]
        flow = FlowState(d["u"].copy(), d["v"].copy(), d["p"].copy(), d["p_force"].copy())
        drift, previous = (
            (FlowState(d[f"{name}_u"].copy(), d[f"{name}_v"].copy(), flow.p)
             for name in ("drift", "previous")) if "previous_u" in d else (None, None))
        return cls(jets, flow, d["multiplier"].copy(), d["tension"].copy(), drift,
                   previous, int(d["shift"]) if "shift" in d else 0, int(d["step"]),
                   str(d["status"]), float(d["correction"]), frames)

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
        return _run(config, progress, checkpoint, resume)


def _run(config: Config, progress: Progress | None, checkpoint: Path | None,
         resume: bool) -> xr.Dataset:
    setup, jets0 = _setup(config)
    grid, nodes, flow, n = setup.grid, setup.nodes, setup.flow, setup.n
    num, ls, phys = config.numerics, config.levelset, config.physics
    dt = num.dt
    n_steps = round(num.t_end / dt)
    eps = DELTA_HALF_WIDTH * grid.h
    xc, yc = grid.centres
    lam = phys.viscosity_ratio
    if resume and checkpoint is not None and checkpoint.is_file():
        state = _State.load(checkpoint, grid, n)
    else:
        state = _State(jets0, flow.undisturbed(), np.zeros(n), np.full(n, np.nan))
    frames = state.frames

    def membrane() -> tuple[Array, Array, Array, float]:
        """Points, labels and the area error before correction, with the correction made."""
        phi = state.jets["phi"]
        x, y = zero_contour(nodes, phi, n)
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

    def save_frame(t: float, x: Array, y: Array, labels: Array, sigma: Array) -> None:
        frames.time.append(t)
        frames.positions.append(np.concatenate([x - state.shift * grid.h, y]))
        frames.tension.append(sigma.copy())
        frames.labels.append(labels.copy())
        frames.correction.append(state.correction)
        state.correction = 0.0

    def save_fields(t: float) -> None:
        back = partial(np.roll, shift=-state.shift, axis=1)  # to the box's own frame
        uc, vc = _centres_velocity(state.flow)
        frames.field_time.append(t)
        frames.phi.append(back(state.jets["phi"].phi))
        frames.u.append(back(uc))
        frames.v.append(back(vc))

    while state.status == "complete":
        t = state.step * dt
        state.recentre(nodes)
        try:
            x, y, labels, area_err = membrane()
        except DegenerateShapeError as err:
            state.status = f"failed: {err} at t = {t:.6g}"
            break
        curve = Curve.from_points(x, y)
        length_err = float(curve.length) / setup.length0 - 1.0
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            state.status = f"failed: non-finite membrane at t = {t:.6g}"
        elif abs(area_err) > num.area_tol:
            state.status = (f"failed: area error {abs(area_err):.3g} exceeds numerics.area_tol "
                            f"at t = {t:.6g}")
        elif abs(length_err) > num.length_tol:
            state.status = (f"failed: length error {abs(length_err):.3g} exceeds "
                            f"numerics.length_tol at t = {t:.6g}")
        if state.status != "complete":
            break
        if state.step % config.output.save_every == 0 or state.step == n_steps:
            save_frame(t, x, y, labels, state.tension)
        if ls.fields_every and state.step % ls.fields_every == 0:
            save_fields(t)
        if state.step == n_steps:
            break
        if state.drift is None:  # SBDF1 (and the first step of SBDF2)
            gamma, drift, phi_at, previous = dt, None, (xc, yc), None
        else:
            # SBDF2: the geometry extrapolated by the last transport velocity w^n; the points
            # keep their labels, which the flow carries with them. They are not redistributed
            # in arclength: the element lengths of X* carry the stretching of the last step,
            # which the inextensibility constraint on X^(n+1) then undoes. (Redistributed,
            # the constraint only asked the new velocity to stretch the membrane as w^n did,
            # and the steady angle drifted with dt: docs/levelset.md, "Time scheme".)
            wx, wy = SurfaceForce.on(grid, x, y).read(state.drift.u, state.drift.v[1:-1])
            x, y = x + dt * wx, y + dt * wy
            curve = Curve.from_points(x, y)
            gamma, drift, previous = 2.0 * dt / 3.0, (state.drift.u, state.drift.v), state.previous
            # The viscosity of the level set carried on by w^n: its value at the feet.
            w = partial(velocity_at, grid, state.drift, wall_speed=flow.wall_speed)
            phi_at = trace_back(w, xc, yc, dt)[:2] if lam != 1.0 else (xc, yc)
        b, h = material_fields([config], labels[None], curve.speed[None])
        mu = lam + (1.0 - lam) * smoothed_heaviside(hermite(nodes, state.jets["phi"],
                                                            *phi_at)[0], eps)
        result = coupled_step(flow, state.flow, mu, x, y, b[0], h[0], phys.capillary, lam,
                              setup.length0, dt, state.multiplier, ls.linear_tol,
                              gamma=gamma, drift=drift, previous=previous)
        if not result.converged:
            state.status = (f"failed: the coupled solve did not reach levelset.linear_tol at "
                            f"t = {t:.6g}")
            break
        if ls.order == 2:
            state.previous = state.flow  # u^n, the inertia's u^(n-1) in the next step
        state.flow, state.multiplier, state.tension = (result.flow, result.multiplier,
                                                       result.tension)
        transport = result.flow
        if ls.order == 2:
            # w^(n+1) = w^n / 3 + 2 u^(n+1) / 3 (= u^(n+1) after an SBDF1 step)
            old = result.flow if state.drift is None else state.drift
            transport = FlowState((old.u + 2.0 * result.flow.u) / 3.0,
                                  (old.v + 2.0 * result.flow.v) / 3.0, result.flow.p)
            state.drift = transport
        velocity = partial(velocity_at, grid, transport, wall_speed=flow.wall_speed)
        state.jets = dict(zip(_JETS, advect_all(nodes, [state.jets[k] for k in _JETS],
                                                velocity, dt), strict=True))
        state.step += 1
        if state.step % ls.reinit_every == 0:
            state.jets["phi"] = reinitialise(nodes, state.jets["phi"],
                                             filter_cells=ls.filter_cells)
            for name in ("cos", "sin"):
                state.jets[name] = extend(nodes, state.jets["phi"], state.jets[name])
        if checkpoint is not None and state.step % num.checkpoint_every == 0:
            state.save(checkpoint)
        if progress is not None:
            progress(state.step / n_steps)
    if progress is not None:
        progress(1.0)
    return _trajectory(config, setup, frames, state.status)


def _trajectory(config: Config, setup: _Setup, frames: _Frames, status: str) -> xr.Dataset:
    ds = membrane_trajectory(config, frames.time, frames.positions, frames.tension,
                             frames.labels, status, engine="levelset")
    ds["area_correction"] = ("time", np.array(frames.correction))
    ds["area_correction"].attrs["long_name"] = (
        "area added by the global area correction since the previous frame")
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
