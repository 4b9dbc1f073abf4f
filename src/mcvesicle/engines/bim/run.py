"""Run the boundary-integral engine: one vesicle or an ensemble advanced together.

The loop takes steps dt 2^-level chosen by the error control
(:class:`.timestepping.StepControl`; with ``numerics.adaptive = false``, geometrically
growing start-up steps over [0, dt], then constant steps dt). When a membrane drifts by more
than twice the tolerance within a strain unit, N doubles, up to ``numerics.max_points``,
and the state and the saved frames are resampled. After every step a monitor checks the
area and length against their initial values; a non-finite value or a drift past
``numerics.area_tol`` / ``length_tol`` stops that vesicle with status ``failed: <reason>``,
and everything computed before is kept; so does a linear solve that misses
``numerics.linear_tol``. A checkpoint file holding the whole state (history, step, saved
frames, the linear solver's factors) is written atomically every
``numerics.checkpoint_every`` steps, so that a killed run resumes and ends bitwise as an
uninterrupted one.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numba
import numpy as np
import xarray as xr
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from ...config import Config
from ...driver import Failure, Frames, check, drive, from_arrays, to_arrays
from ...errors import ConfigError
from ...geometry import Curve, crossed, gaps, upsample_periodic
from ...initial import initial_points
from ...io import CheckpointError, add_probes, membrane_trajectory
from ...membrane import MaterialFields, elastic_force
from ...probes import layer_flow
from ...rheology import (
    force_moment,
    net_force,
    shear_rheology,
    strain_moment,
    suspension_stress,
)
from ...schemes import SBDF1, Coefficients, scheme_for
from ...stokes import apply_single_layer
from ...suspension import check_placement
from ...walls import WallFlow, Walls
from .coupling import coupled_step
from .flows import add_background_velocity, background_pressure
from .interactions import PairBuffers, Sources, contact_force
from .krylov import FrozenLU
from .points import (
    SlidingLabels,
    labels_at,
    parameter,
    positions_at,
    reparametrize,
    spectrum_turns_up,
)
from .rheology import stress_series
from .solver import (
    LinearSolver,
    Physics,
    area_and_length,
    curve_of,
    filter_positions,
    step,
)
from .timestepping import FINEST, StepControl

Array = NDArray[np.float64]
Progress = Callable[[float], None]

_UNSOLVED = "GMRES did not reach numerics.linear_tol"

#: Configuration fields that must agree across an ensemble (one batched step for all).
SHARED_NUMERICS = ("points", "max_points", "dt", "t_end", "order", "startup", "filter",
                   "checkpoint_every", "reparametrize_every", "linear_solver", "linear_tol",
                   "tangential_velocity", "adaptive", "tolerance")


@dataclass
class _Frames(Frames):
    """Saved states: positions, tension, labels, and the step counts at each frame."""

    positions: list[Array] = field(default_factory=list)  # (K, 2N) each
    tension: list[Array] = field(default_factory=list)  # (K, N) each
    labels: list[Array] = field(default_factory=list)  # (K, N) each: material label per point
    step_size: list[float] = field(default_factory=list)  # smallest step since the last frame
    steps: list[int] = field(default_factory=list)  # steps accepted since t = 0
    rejected: list[int] = field(default_factory=list)  # attempts rejected since t = 0
    points: list[int] = field(default_factory=list)  # N of the run at the frame
    # int (u n^T + n u^T) ds of the step's membrane velocity, (K, 2, 2) each (rheology.py);
    # zero when lambda = 1, where the stress does not need it
    strain: list[Array] = field(default_factory=list)
    # the step's contact force: -int f x^T ds about each centroid (K, 2, 2) symmetrised, and
    # int f ds (K, 2), at X* (rheology.py); zero without one
    contact_moment: list[Array] = field(default_factory=list)
    contact_force: list[Array] = field(default_factory=list)
    gap: list[Array] = field(default_factory=list)  # (K,) each: to the nearest other vesicle
    torque: list[Array] = field(default_factory=list)  # (inner walls,): on each, by the fluid
    probe: list[Array] = field(default_factory=list)  # (K, probes, 3): u_x, u_y, p at each

    def upsample(self, m: int) -> None:
        """Resample every saved frame to m points (exact for band-limited data)."""
        alpha = parameter(m)
        self.positions = list(positions_at(np.stack(self.positions), alpha))
        self.tension = list(upsample_periodic(np.stack(self.tension), m))
        self.labels = list(labels_at(np.stack(self.labels), alpha))


@dataclass
class _State:
    """Everything a run needs to continue: the history [X^n, X^(n-1)] (K, 2N), the last step
    size, the step index, the material labels and length elements of the points, the status
    of each vesicle and the frame count at which it stopped, the saved frames, and the
    linear solver's state (the last two multipliers, whose extrapolation is GMRES's initial
    guess, and its frozen preconditioner). With ALE points
    (``numerics.tangential_velocity = "ale"``) also the history [Phi^n, Phi^(n-1)] of the
    arclength by which the material has slid past the points, and the sliding speed c of
    the next step, (K,) each. The step controller's
    state: the level, the time in ticks, the area and length of the last accepted step, and
    what it knows of the step being tried (:class:`.timestepping.StepControl`); and the
    reference from which the drift that doubles N is measured. N is that of the history.
    A checkpoint holds all of it (:func:`..driver.to_arrays`)."""

    history: list[Array]
    labels: Array
    stretch: Array
    status: list[str]
    stopped: list[int]
    frozen: FrozenLU
    multiplier: list[Array]  # [sigma^n, sigma^(n-1)] (K, N) each, as far as solved
    solved: NDArray[np.bool_]  # did the last step's linear solve converge, (K,)
    phase: list[Array]
    slide: Array
    # area and length (K,) and time at the start of the strain unit (or the refinement of N)
    # from which the drift that decides on refinement is measured
    reference_area: Array
    reference_length: Array
    reference_time: float
    # when each membrane first outgrew N at numerics.max_points (NaN: never), (K,)
    unresolved: Array
    # before this time N is not judged: the first strain unit, and one after a refinement
    settled: float
    level: int = 0  # the step is dt 2^-level
    ticks: int = 0  # time in units of dt 2^-FINEST
    area_prev: Array | None = None  # area and length after the last accepted step, (K,)
    length_prev: Array | None = None
    rejected_error: float = 0.0  # error of the last rejected attempt at this step
    stalls: int = 0  # halvings of this step in a row that did not lower its error
    chain: int = 0  # the level this step was first tried at
    calm: int = 0  # accepted steps since the last rejection
    floor: float = 0.0  # the drift rate that halving the step did not lower
    smallest: float = np.inf  # the smallest step accepted since the last frame
    probe: float = 0.0  # the error of the step before a doubling, until the doubled step
    growth: float = 0.0  # by how much doubling the step raised its error (0: not measured)
    h_prev: float = 0.0
    step: int = 0
    # when a membrane came within contact.range of an outlet, which ends the run (NaN: not)
    outlet_time: float = np.nan
    outlet_vesicle: int = -1
    rejected: int = 0  # attempts rejected so far
    frames: _Frames = field(default_factory=_Frames)
    # the membrane velocity and, between walls, the force (K, 2N) of the last accepted
    # steps, newest first (at most two: what the scheme extrapolates from)
    velocity: list[Array] = field(default_factory=list)
    force: list[Array] = field(default_factory=list)


@numba.njit(cache=True)
def _attempt_kernel(area: Array, length: Array, area_prev: Array, length_prev: Array,
                    h: float, sound: NDArray[np.bool_], live: NDArray[np.bool_]
                    ) -> tuple[float, bool]:
    """The largest drift rate max(|A/A_prev - 1|, |L/L_prev - 1|) / h over the live
    vesicles that did not fail, and whether any live one failed: its solve or positions
    were not ``sound``, or its drift is not finite."""
    error, failed = 0.0, False
    for c in range(area.shape[0]):
        drift = max(abs(area[c] / area_prev[c] - 1.0), abs(length[c] / length_prev[c] - 1.0)) / h
        if not live[c]:
            continue
        if sound[c] and np.isfinite(drift):
            error = max(error, drift)
        else:
            failed = True
    return error, failed


def _aligned_level(ticks: int, level: int) -> int:
    """The coarsest level <= ``level`` whose steps start at ``ticks``."""
    while level > 0 and ticks % (1 << (FINEST - level + 1)) == 0:
        level -= 1
    return level


def ensemble_key(config: Config) -> tuple[Any, ...]:
    """What configurations must share to advance in one batched step: the numerics named
    in SHARED_NUMERICS, the flow and the output."""
    num = tuple(getattr(config.numerics, name) for name in SHARED_NUMERICS)
    return (*num, config.physics.flow, config.physics.channel_width, config.output)


def _check_ensemble(configs: Sequence[Config]) -> None:
    first = configs[0].numerics
    for c in configs[1:]:
        for name in SHARED_NUMERICS:
            if getattr(c.numerics, name) != getattr(first, name):
                raise ValueError(f"ensemble members differ in numerics.{name}")
        for name in ("flow", "channel_width"):
            if getattr(c.physics, name) != getattr(configs[0].physics, name):
                raise ValueError(f"ensemble members differ in physics.{name}")
        if c.output != configs[0].output:
            raise ValueError("ensemble members differ in [output]")
        if c.probes != configs[0].probes:
            raise ValueError("ensemble members differ in [probes]")


def _add_azimuthal_inclination(ds: xr.Dataset, centre: Array) -> None:
    """The inclination to the azimuthal direction about an inner wall's centre (a Couette
    cell's local flow direction), unwrapped, starting in (-pi/2, pi/2]."""
    cx, cy = Curve.from_points(ds["x"].values, ds["y"].values).centroid
    theta = np.unwrap(np.arctan2(cy - centre[1], cx - centre[0]))
    local = ds["inclination_angle"].values - (theta - 0.5 * np.pi)
    local -= np.pi * np.ceil(local[0] / np.pi - 0.5)
    ds["azimuthal_inclination_angle"] = ("time", local, {
        "long_name": "inclination angle to the azimuthal direction about the inner wall's "
                     "centre, counter-clockwise (a clockwise cell's tank-treading angle is "
                     "positive)", "units": "rad"})


def _add_shear_rheology(ds: xr.Dataset, stress: Array, area: Array, prefix: str = "",
                        of: str = "") -> None:
    """The intrinsic viscosity and normal-stress difference of each frame from the stress
    (frames, 2, 2) and area (frames,) (:mod:`mcvesicle.rheology`): ``prefix`` names them,
    ``of`` says whose they are."""
    eta, n1 = shear_rheology(stress, area)
    ds[prefix + "intrinsic_viscosity"] = ("time", eta, {
        "long_name": f"intrinsic viscosity [eta] = Sigma_xy / (eta_0 shear_rate A){of}",
        "units": "1"})
    ds[prefix + "normal_stress_difference"] = ("time", n1, {
        "long_name": f"first normal-stress difference (Sigma_xx - Sigma_yy) / "
                     f"(eta_0 shear_rate A){of}", "units": "1"})


def run_bim_ensemble(
    configs: Sequence[Config],
    progress: Progress | None = None,
    checkpoint: Path | None = None,
    resume: bool = False,
) -> list[xr.Dataset]:
    """Advance K vesicles with the same discretisation in one batched step each.

    BLAS runs on one thread: the matrices are small (threads cost more than they save), a
    sweep runs one process per core, and results are then bitwise reproducible on resume.
    """
    _check_ensemble(configs)
    with threadpool_limits(1):
        stepper = _Stepper(configs)
        state = drive(stepper, checkpoint, resume, progress, configs[0].numerics.checkpoint_every)
    return stepper.trajectories(state)


def run_bim_suspension(
    configs: Sequence[Config],
    progress: Progress | None = None,
    checkpoint: Path | None = None,
    resume: bool = False,
    walls: Walls | None = None,
    wall_velocity: Sequence[Array] = (),
) -> list[xr.Dataset]:
    """Advance K interacting vesicles in one fluid: as :func:`run_bim_ensemble`, with the
    flow each induces on the others, implicit (:mod:`.coupling`). Each vesicle's
    ``initial.center`` places it; a vesicle whose membrane crosses another's stops
    (``failed: its membrane crossed another vesicle's``), and with it the whole suspension
    (the others: ``failed: vesicle i stopped the suspension ...``). Membranes closer than
    ``contact.range`` to another or to a wall feel the repulsion of
    :func:`.interactions.contact_force`. Each Trajectory carries ``minimum_gap``, the
    distance from its membrane to the nearest other membrane or wall.

    With ``walls`` (:class:`mcvesicle.walls.Walls`, moving at ``wall_velocity``, one
    (N_k, 2) array per wall) the walls drive the flow (``physics.flow`` must be "none") and
    hold against the vesicles' flow, explicitly: the vesicles' force and velocity are
    extrapolated to the new time as X* is. Each Trajectory then carries ``wall_torque``
    (and, with one inner wall, ``azimuthal_inclination_angle`` and
    ``relative_viscosity``); one vesicle will do."""
    _check_ensemble(configs)
    if len(configs) < (1 if walls is not None else 2):
        raise ValueError("a suspension needs at least two vesicles, or walls")
    if any(c.contact != configs[0].contact for c in configs):
        raise ValueError("suspension members differ in [contact]")
    if walls is not None and configs[0].physics.flow != "none":
        raise ConfigError("physics.flow", "with walls the walls drive the flow: set 'none'")
    check_placement([np.stack(initial_points(c)[:2], axis=-1) for c in configs], walls,
                    configs[0].contact.range)
    if walls is not None:
        walls.solve(wall_velocity)  # refuses data with a net flux, before anything runs
    with threadpool_limits(1):
        stepper = _Stepper(configs, interacting=len(configs) > 1, walls=walls,
                           wall_velocity=wall_velocity)
        state = drive(stepper, checkpoint, resume, progress, configs[0].numerics.checkpoint_every)
    return stepper.trajectories(state)


#: Wall nodes through which the fluid leaves faster than this fraction of the walls'
#: fastest speed make up the outlets.
OUTLET_FRACTION = 1e-3


def _outlets(walls: Walls | None, velocity: Sequence[Array]) -> Array | None:
    """The wall nodes (M, 2) through which the fluid leaves the domain (U . n > 0, n the
    normal out of the fluid), or None: a vesicle carried there would be pressed against
    the wall, so the run ends as it arrives (a closed channel's outlet)."""
    if walls is None:
        return None
    outflow = []
    for k, (curve, u) in enumerate(zip(walls.curves, velocity, strict=True)):
        nx, ny = curve.normal  # out of an outer wall's fluid, into an inner wall's
        sign = 1.0 if k == 0 and walls.has_outer else -1.0
        outflow.append(sign * (u[:, 0] * nx + u[:, 1] * ny))
    fastest = max(float(np.hypot(u[:, 0], u[:, 1]).max()) for u in velocity)
    nodes = np.concatenate([p[f > OUTLET_FRACTION * fastest]
                            for p, f in zip(walls.polygons, outflow, strict=True)])
    return nodes if nodes.size else None


class _Stepper:
    """The boundary-integral engine's steps for :func:`..driver.drive` (module docstring).

    Holds what the configurations fix (the initial shapes, the material fields, the
    scheme, the step controller) and what follows from the state's N: the physics of the
    points and, with ALE points, their sliding labels.
    """

    report_every = 10

    def __init__(self, configs: Sequence[Config], interacting: bool = False,
                 walls: Walls | None = None, wall_velocity: Sequence[Array] = ()) -> None:
        self.configs = configs
        self.interacting = interacting
        self.walls = walls
        self.wall_velocity = [np.asarray(u, dtype=float) for u in wall_velocity]
        self.wall_flow: WallFlow | None = None  # the last attempt's
        self.contact_moment: tuple[Array, Array] | None = None  # the last attempt's contact
        # force's moment and net force (_Frames)
        self.outlet = _outlets(walls, self.wall_velocity)
        self.pair_buffers = PairBuffers()
        self.coupled = interacting or walls is not None  # one failure stops all
        self.contact = configs[0].contact
        probes = configs[0].probes
        self.probe_points = np.array(probes.points if probes else np.zeros((0, 2)), dtype=float)
        num = self.numerics = configs[0].numerics
        self.k, self.n, self.dt = len(configs), num.points, num.dt
        pts = [initial_points(c) for c in configs]
        self.x0 = np.stack([np.concatenate([p[0], p[1]]) for p in pts])
        self.labels0 = np.stack([p[2] for p in pts])
        self.curve0 = curve_of(self.x0)
        self.fields = MaterialFields.of(configs)
        self.uniform = self.fields.uniform  # asked at every step
        self.area0, self.length0 = self.curve0.area, self.curve0.length
        self.solver = LinearSolver(num.linear_solver, num.linear_tol)
        self.scheme = scheme_for(num.order)
        self.control = StepControl(num.tolerance if num.adaptive else 0.0, self.scheme.order)
        # N doubles when the membrane outgrows it, up to max_points
        self.refining = self.control.tolerance > 0.0
        self.allowed = [self.n << j for j in range(16) if self.n << j <= num.points_limit]
        self.end = round(num.t_end / self.dt) << FINEST
        self.out_every = configs[0].output.save_every << FINEST
        self.physics: Physics
        self.sliding: SlidingLabels | None

    # -- the driver's interface

    def init(self) -> _State:
        k, n, x0, labels0 = self.k, self.n, self.x0, self.labels0
        state = _State([x0, x0], labels=labels0, stretch=self.curve0.speed,
                       status=["complete"] * k, stopped=[-1] * k,
                       frozen=FrozenLU.empty(k, 3 * n), multiplier=[],
                       solved=np.ones(k, dtype=bool), phase=[np.zeros(k), np.zeros(k)],
                       slide=np.zeros(k), reference_area=self.area0.copy(),
                       reference_length=self.length0.copy(), reference_time=0.0,
                       unresolved=np.full(k, np.nan), settled=1.0)
        state.frames.add(time=0.0, positions=x0, tension=np.full((k, n), np.nan),  # no
                         labels=labels0, step_size=0.0, steps=0, rejected=0, points=n,  # tension
                         strain=np.full((k, 2, 2), np.nan),  # nor velocity yet
                         **self._contact_frame(), gap=self._gaps(x0), torque=self._torque(),
                         probe=np.full((k, len(self.probe_points), 3), np.nan))
        state.level = self.numerics.startup if self.scheme.order > 1 else 0
        state.area_prev, state.length_prev = self.area0.copy(), self.length0.copy()
        self._follow(state)
        return state

    def resume(self, arrays: Mapping[str, np.ndarray], path: Path) -> _State:
        if "history" not in arrays:
            raise CheckpointError(f"checkpoint {path} is not a boundary-integral run's "
                                  "(or another version's)")
        shape = arrays["history"].shape
        if shape[1] != self.k or shape[2] // 2 not in self.allowed or shape[2] % 2:
            raise CheckpointError(f"checkpoint {path} does not match this configuration")
        try:
            state = from_arrays(_State, arrays)
        except KeyError as err:
            raise CheckpointError(f"checkpoint {path} lacks {err}: another version's") from None
        self.n = state.history[0].shape[-1] // 2
        self._follow(state)
        return state

    def running(self, state: _State) -> bool:
        done = [s == "complete" for s in state.status]
        return (state.ticks < self.end and np.isnan(state.outlet_time)
                and (all(done) if self.coupled else any(done)))

    def fraction(self, state: _State) -> float:
        return state.ticks / self.end

    def arrays(self, state: _State) -> dict[str, np.ndarray]:
        self._sync_labels(state)
        return to_arrays(state)

    def step(self, state: _State) -> None:
        """One accepted step: attempts at dt 2^-level until the controller accepts one,
        then the monitor, the frame, the refinement of N, the next step's level."""
        control, dt = self.control, self.dt
        live = self._running(state)
        while True:
            h = dt * 2.0**-state.level
            if state.rejected_error == 0.0:
                state.chain = state.level
            before = (state.history, state.multiplier, state.solved, state.h_prev,
                      state.phase, state.slide, state.labels, self.physics, state.velocity,
                      state.force)
            sigma = self._advance(state, h, live, first=(state.step == 0))
            error, failed, area, length, finite = self._attempt_error(state, h, live)
            if state.probe > 0.0:  # the first attempt at a doubled step: what doubling cost
                state.growth = error / state.probe if not failed else np.inf
                state.probe = 0.0
            stalled = not failed and control.stalled(error, state.rejected_error)
            state.stalls = state.stalls + 1 if stalled else 0
            if not control.reject(error, state.level, failed, state.stalls, state.floor):
                break
            (state.history, state.multiplier, state.solved, state.h_prev, state.phase,
             state.slide, state.labels, self.physics, state.velocity, state.force) = before
            state.rejected_error = np.inf if failed else error
            state.rejected += 1
            state.level += 1
            state.calm = 0
        state.floor = control.forget(state.floor, error, state.stalls, state.level)
        spatial = state.stalls >= 2  # halving did not help: go back to where the chain began
        state.rejected_error, state.stalls = 0.0, 0
        state.calm += 1
        state.ticks += 1 << (FINEST - state.level)
        state.step += 1
        state.smallest = min(state.smallest, h)
        t = state.ticks * dt / 2.0**FINEST
        self._monitor(state, t, area, length, finite, live)
        self._reach_outlet(state, t)
        state.area_prev, state.length_prev = area, length  # a stopped vesicle's no longer counts
        if (state.ticks % self.out_every == 0 or state.ticks == self.end
                or not np.isnan(state.outlet_time)):
            self._sync_labels(state)
            state.frames.add(time=t, positions=state.history[0], tension=sigma,
                             labels=state.labels, step_size=state.smallest, steps=state.step,
                             rejected=state.rejected, points=self.n,
                             strain=self._strain(state), **self._contact_frame(),
                             gap=self._gaps(state.history[0]), torque=self._torque(),
                             probe=self._probe(state, sigma))
            state.smallest = np.inf
        outgrew = self._outgrown(state, t, area, length, live) if self.refining else (
            np.zeros(self.k, dtype=bool))
        if outgrew.any() and self.n < self.allowed[-1]:
            self._refine(state, t)
        elif outgrew.any():  # at max_points: say so in the output
            state.unresolved = np.where(outgrew & np.isnan(state.unresolved), t,
                                        state.unresolved)
        if t >= state.reference_time + 1.0:  # a new strain unit
            state.reference_area, state.reference_length = area, length
            state.reference_time = t
        if spatial:
            state.level = max(state.chain, _aligned_level(state.ticks, state.level))
        elif control.coarser(error, state.level, state.ticks, state.floor, state.calm,
                             state.growth):
            state.level -= 1
            state.probe = error
        every = self.numerics.reparametrize_every
        if every and state.step % every == 0:
            state.history, state.labels = reparametrize(state.history, state.labels)
            state.stretch = curve_of(state.history[0]).speed
            state.frozen = FrozenLU.empty(self.k, 3 * self.n)  # made for the old points
            self.physics = self._physics_for(state.labels, state.stretch)

    def trajectories(self, state: _State) -> list[xr.Dataset]:
        """One Trajectory per vesicle, from the saved frames."""
        frames = state.frames
        series = {
            "time_step": (frames.step_size,
                          "smallest time step since the previous frame (0 at t = 0)"),
            "steps": (frames.steps, "time steps accepted since t = 0"),
            "rejected_steps": (frames.rejected,
                               "step attempts rejected by the error control since t = 0"),
            "points": (frames.points,
                       "points N of the run at the frame (frames are saved at the last N)"),
        }
        extra = {name: xr.DataArray(np.array(values, dtype=float),
                                    attrs={"long_name": long_name, "units": "1"})
                 for name, (values, long_name) in series.items()}
        out = [membrane_trajectory(self.configs[i], frames.time,
                                   [p[i] for p in frames.positions],
                                   [s[i] for s in frames.tension],
                                   [lab[i] for lab in frames.labels], state.status[i],
                                   state.stopped[i], extra=extra)
               for i in range(self.k)]
        empty = 0.0  # the torque on the one inner wall of the cell without vesicles
        if self.walls is not None and len(self.walls.inner) == 1:
            empty = float(self.walls.solve(self.wall_velocity).torque_on_walls[0])
        stresses: list[tuple[Array, Array]] = []
        for i, (ds, config) in enumerate(zip(out, self.configs, strict=True)):
            end = ds.sizes["time"]
            if len(self.probe_points):
                add_probes(ds, self.probe_points, np.stack([p[i] for p in frames.probe])[:end])
            if self.coupled:
                ds["minimum_gap"] = ("time", np.array([g[i] for g in frames.gap])[:end], {
                    "long_name": "distance from the membrane to the nearest other membrane "
                                 "or wall (-1: crossed)", "units": "a"})
                centre = Curve.from_points(ds["x"].values, ds["y"].values).centroid
                for name, value in zip(("center_x", "center_y"), centre, strict=True):
                    ds[name] = ("time", value, {"long_name": f"{name[-1]} of the centroid",
                                                "units": "a"})
            if self.walls is not None and self.walls.inner:
                ds["wall_torque"] = (("time", "inner_wall"), np.stack(frames.torque)[:end], {
                    "long_name": "torque (counter-clockwise positive) of the fluid on each "
                                 "inner wall about its centre", "units": "mu a^2 shear_rate"})
                if len(self.walls.inner) == 1:
                    _add_azimuthal_inclination(ds, self.walls.centres[0])
                    if empty != 0.0:
                        ds["relative_viscosity"] = ("time", ds["wall_torque"].values[:, 0]
                                                    / empty, {
                            "long_name": "torque on the inner wall over that of the cell "
                                         "without vesicles: the suspension's relative "
                                         "viscosity in a Couette cell", "units": "1"})
            if config.physics.flow == "shear":
                stress, area = stress_series(
                    config, ds["x"].values, ds["y"].values, ds["tension"].values,
                    ds["bending"].values, ds["spontaneous_curvature"].values,
                    np.stack([s[i] for s in frames.strain])[:end],
                    np.stack([c[i] for c in frames.contact_moment])[:end])
                _add_shear_rheology(ds, stress, area)
                stresses.append((stress, area))
        if self.interacting and len(stresses) == self.k:
            self._add_total_rheology(out, stresses, frames)
        if not np.isnan(state.outlet_time):
            for ds in out:
                ds.attrs["ended"] = (f"at t = {state.outlet_time:.6g}: vesicle "
                                     f"{state.outlet_vesicle} reached an outlet")
        for ds, since in zip(out, state.unresolved, strict=True):
            if np.isfinite(since):
                ds.attrs["unresolved_from"] = float(since)
                ds.attrs["unresolved"] = (
                    f"from t = {since:.4g} the membrane outgrew N = {self.n} "
                    f"(numerics.max_points): its spectrum turned up at its end or its area "
                    f"or length drifted beyond the tolerance; a larger max_points resolves it")
        return out

    @staticmethod
    def _add_total_rheology(out: list[xr.Dataset], stresses: list[tuple[Array, Array]],
                            frames: _Frames) -> None:
        """The suspension's intrinsic viscosity and normal-stress difference, the stress of
        all vesicles together (:func:`mcvesicle.rheology.suspension_stress`) over their
        area, in every Trajectory (NaN where a vesicle has no frame)."""
        m = len(frames.time)
        stress, area, centroid = np.full((len(out), m, 2, 2), np.nan), np.full(
            (len(out), m), np.nan), np.full((len(out), m, 2), np.nan)
        for i, (ds, (s, a)) in enumerate(zip(out, stresses, strict=True)):
            end = ds.sizes["time"]
            stress[i, :end], area[i, :end] = s, a
            centroid[i, :end] = np.stack([ds["center_x"].values, ds["center_y"].values], -1)
        force = np.stack(frames.contact_force, axis=1)
        total = suspension_stress(stress, centroid, force)
        for ds in out:
            end = ds.sizes["time"]
            _add_shear_rheology(ds, total[:end], area.sum(axis=0)[:end], "total_",
                                " of all vesicles together, A their total area")

    # -- the parts of a step

    def _physics_for(self, labels: Array, speed: Array) -> Physics:
        b, h = self.fields.at(labels, speed)
        configs = self.configs
        return Physics(
            viscosity_ratio=np.array([c.physics.viscosity_ratio for c in configs]),
            capillary=np.array([c.physics.capillary for c in configs]),
            bending=b,
            curvature=h,
            stretch0=speed,
            flow=configs[0].physics.flow,
            width=configs[0].physics.channel_width,
        )

    def _sliding_labels(self, m: int) -> SlidingLabels | None:
        """The ALE labels of m points, built from the initial curve resampled to m."""
        if self.numerics.tangential_velocity != "ale":
            return None
        if m == self.numerics.points:
            return SlidingLabels.build(self.curve0, self.labels0)
        alpha = parameter(m)
        return SlidingLabels.build(curve_of(positions_at(self.x0, alpha)),
                                   labels_at(self.labels0, alpha))

    def _follow(self, state: _State) -> None:
        """The physics and the sliding labels of the state's points."""
        self.sliding = self._sliding_labels(self.n)
        self.physics = self._physics_for(state.labels, state.stretch)

    def _refine(self, state: _State, t: float) -> None:
        """Double N at time t: resample the state and the saved frames spectrally; the
        solver and the step controller start afresh at the new resolution, and the drift
        is measured afresh from here."""
        self.n *= 2
        n, k = self.n, self.k
        alpha = parameter(n)
        state.history = [positions_at(x, alpha) for x in state.history]
        state.stretch = upsample_periodic(state.stretch, n)
        state.labels = labels_at(state.labels, alpha)
        state.multiplier = [upsample_periodic(m, n) for m in state.multiplier]
        state.velocity = [positions_at(u, alpha) for u in state.velocity]
        state.force = [positions_at(f, alpha) for f in state.force]
        state.frozen = FrozenLU.empty(k, 3 * n)
        state.area_prev, state.length_prev = area_and_length(state.history[0])
        state.reference_area, state.reference_length = state.area_prev, state.length_prev
        state.reference_time = t
        state.settled = t + 1.0
        state.floor, state.stalls, state.rejected_error, state.probe = 0.0, 0, 0.0, 0.0
        state.frames.upsample(n)
        self._follow(state)

    def _running(self, state: _State) -> NDArray[np.bool_]:
        """The vesicles still running, (K,)."""
        return np.array([s == "complete" for s in state.status])

    def _advance(self, state: _State, h: float, active: NDArray[np.bool_], first: bool
                 ) -> Array:
        """One attempt at a step of size h for the ``active`` vesicles; the new tension."""
        scheme = self.scheme
        coef = SBDF1.coefficients() if first or scheme.order == 1 else (
            scheme.coefficients(h / state.h_prev))
        sliding = self.sliding
        if sliding is not None:  # the slid arclength Phi by the scheme's own BDF,
            # gamma0 Phi^(n+1) - Phi^ = h c, known before the solve: b and h at t^(n+1)
            phase = (coef.combine(coef.explicit, state.phase) + h * state.slide) / coef.gamma0
            if not self.uniform:  # uniform fields need the labels only for the output
                labels = sliding.at(phase)
                self.physics = self._physics_for(labels, state.stretch)
        sources = Sources(coef.combine(coef.extrapolation, state.history),
                          self.physics.viscosity_ratio) if self.coupled else None
        external, push = (self._external(state, coef, sources) if sources is not None
                          else (None, None))
        slide = None if sliding is None else state.slide
        # GMRES starts from the last multiplier; coupled, from its linear extrapolation to
        # t^(n+1), and from the positions the extrapolated velocity gives, O(h^3) off where
        # X* is O(h^2): the coupling's iterations fall 13 -> 9 by the first at K 64, a
        # further 6 % by the second; one vesicle's solve from its frozen factors takes a few
        # either way (6.6 -> 6.4 iterations)
        guess = state.multiplier[0] if state.multiplier else np.zeros((self.k, self.n))
        if self.interacting and len(state.multiplier) == 2:
            guess = guess + (h / state.h_prev) * (guess - state.multiplier[1])
        if sources is not None and self.interacting:
            velocity = (coef.combine(coef.extrapolation, state.velocity)
                        if len(state.velocity) == 2 else None)
            result = coupled_step(coef, state.history, self.physics, h, self.solver,
                                  state.frozen, guess, sources, slide, external,
                                  push, self.pair_buffers, velocity)
        else:
            result = step(coef, state.history, self.physics, h, self.solver, state.frozen,
                          guess, active, slide, external)
        x_new, sigma = result.positions, result.tension
        state.velocity = [result.velocity, *state.velocity[:1]]
        if self.walls is not None:
            state.force = [elastic_force(curve_of(x_new), self.physics.bending,
                                         self.physics.curvature, sigma, self.physics.capillary),
                           *state.force[:1]]
        state.multiplier = [result.multiplier, *state.multiplier[:1]]
        state.solved = result.converged
        if self.numerics.filter:
            x_new = filter_positions(x_new, h)
        for i, s in enumerate(state.status):  # failed vesicles keep their last state
            if s != "complete":
                x_new[i] = state.history[0][i]
                sigma[i] = 0.0
        state.history = [x_new, state.history[0]]
        state.h_prev = h
        if sliding is not None:
            live = active[:, None]
            slide = np.where(active, state.slide + result.sliding, state.slide)  # the
            # material's mean tangential velocity
            state.phase = [np.where(active, phase, state.phase[0]), state.phase[0]]
            state.slide = slide
            if not self.uniform:
                state.labels = np.where(live, labels, state.labels)
        return sigma

    def _contact_frame(self) -> dict[str, Array]:
        """The frame's record of the last attempt's contact force (_Frames)."""
        moment, force = self.contact_moment or (np.zeros((self.k, 2, 2)), np.zeros((self.k, 2)))
        return {"contact_moment": moment, "contact_force": force}

    def _strain(self, state: _State) -> Array:
        """The strain moment of the accepted step's velocity, (K, 2, 2)."""
        if self.physics.unit_viscosity or not state.velocity:
            return np.zeros((self.k, 2, 2))
        return strain_moment(curve_of(state.history[0]), state.velocity[0])

    def _gaps(self, positions: Array) -> Array:
        """The gap of each vesicle to the nearest other membrane or wall
        (:func:`mcvesicle.geometry.gaps`, :meth:`mcvesicle.walls.Walls.clearance`; -1 for
        one that crossed); inf with neither."""
        out = gaps(positions) if self.interacting else np.full(self.k, np.inf)
        if self.walls is not None:
            clear = self.walls.clearance(positions)
            out = np.where((out < 0.0) | (clear < 0.0), -1.0, np.minimum(out, clear))
        return out

    def _probe(self, state: _State, sigma: Array) -> Array:
        """The flow at the probes, (K, probes, 3): velocity and pressure
        (:func:`mcvesicle.probes.layer_flow` and the background flow's), from the accepted
        step's positions, tension (with the contact force) and membrane velocity; in a
        suspension that of all vesicles, the same for each, else each vesicle's own."""
        points, k = self.probe_points, self.k
        out = np.full((k, len(points), 3), np.nan)
        if not len(points):
            return out
        x = state.history[0]
        curve = curve_of(x)
        physics = self.physics
        force = elastic_force(curve, physics.bending, physics.curvature, sigma,
                              physics.capillary)
        push = self._contact(x) if self.interacting else None
        if push is not None:
            force = force + push
        q = (1.0 - physics.viscosity_ratio)[:, None] * state.velocity[0]
        background = np.zeros((1, 2 * len(points)))
        add_background_velocity(physics.flow, points[None, :, 0], points[None, :, 1],
                                physics.width, 1.0, background)
        groups = [np.arange(k)] if self.coupled else [np.array([i]) for i in range(k)]
        for rows in groups:
            velocity, pressure = layer_flow(curve if self.coupled else curve_of(x[rows]),
                                            force[rows], q[rows], points)
            out[rows, :, 0] = velocity[:, 0] + background[0, :len(points)]
            out[rows, :, 1] = velocity[:, 1] + background[0, len(points):]
            out[rows, :, 2] = pressure + background_pressure(physics.flow, points[:, 0],
                                                             physics.width)
        return out

    def _torque(self) -> Array:
        """The torque on each inner wall in the last attempt's wall solve (NaN before)."""
        m = 0 if self.walls is None else len(self.walls.centres)
        if self.wall_flow is None:
            return np.full(m, np.nan)
        return self.wall_flow.torque_on_walls

    def _external(self, state: _State, coef: Coefficients, sources: Sources
                  ) -> tuple[Array, Array | None]:
        """The explicit parts of a suspension's step at X*: the flow the walls add and the
        contact force's on its own membrane, and the contact force (whose flow on the other
        vesicles :func:`.coupling.coupled_step` adds). The walls hold against the
        vesicles' flow from their force and velocity extrapolated to t^(n+1) as the scheme
        extrapolates X* (from the last step alone while only one is known; none before),
        ``sources`` being the vesicles on X*."""
        curve = sources.curve
        xs = np.concatenate([curve.x, curve.y], axis=-1)
        out = np.zeros_like(xs)
        push = self._contact(xs)
        self.contact_moment = None
        if push is not None:
            out += apply_single_layer(curve, push)
            self.contact_moment = force_moment(curve, push), net_force(curve, push)
        if self.walls is not None:
            data = [u.copy() for u in self.wall_velocity]
            if state.force:  # the walls hold against the vesicles' flow too
                force = self._extrapolated(coef, state.force)
                velocity = self._extrapolated(coef, state.velocity)
                if push is not None:
                    force = force + push
                points = np.concatenate(self.walls.polygons)
                flow = sources.at(points, np.full(len(points), -1), force, velocity)
                for u, part in zip(data, np.split(flow, np.cumsum(
                        [len(w) for w in self.walls.polygons])[:-1]), strict=True):
                    u -= part
            self.wall_flow = self.walls.solve(data, check_flux=False)
            n = self.n
            u = self.wall_flow.velocity(np.stack([xs[:, :n].ravel(), xs[:, n:].ravel()], -1))
            out[:, :n] += u[:, 0].reshape(self.k, n)
            out[:, n:] += u[:, 1].reshape(self.k, n)
        return out, push

    @staticmethod
    def _extrapolated(coef: Coefficients, levels: list[Array]) -> Array:
        """The scheme's extrapolation to t^(n+1) of the kept levels (the last alone while
        only one is known)."""
        if len(levels) < 2:
            return levels[0]
        return coef.combine(coef.extrapolation, levels)

    def _contact(self, xs: Array) -> Array | None:
        """The contact force at X* (:func:`.interactions.contact_force`); None where no
        membrane is within ``contact.range`` of another or of a wall."""
        if self.contact.strength == 0.0:
            return None
        walls = [] if self.walls is None else self.walls.polygons
        push = contact_force(xs, walls, self.contact.range, self.contact.strength)
        return push if push.any() else None

    def _sync_labels(self, state: _State) -> None:
        """The labels of uniform ALE membranes, from the slid arclength (before output)."""
        if self.sliding is not None and self.uniform:
            state.labels = self.sliding.at(state.phase[0])

    def _monitor(self, state: _State, t: float, area: Array, length: Array,
                 finite: NDArray[np.bool_], live: NDArray[np.bool_]) -> None:
        """Stop each running vesicle whose solve, positions (``finite``), area or length
        failed (:func:`..driver.check`); it keeps its last good state and frames, and
        leaves ``live``."""
        x = state.history[0]
        area_err = np.abs(area / self.area0 - 1.0)
        length_err = np.abs(length / self.length0 - 1.0)
        crossing = crossed(x) if self.interacting else np.zeros(self.k, dtype=bool)
        outside = (self.walls.clearance(x) < 0.0 if self.walls is not None
                   else np.zeros(self.k, dtype=bool))
        for i in range(self.k):
            if not live[i]:
                continue
            if not state.solved[i]:
                failure: Failure | None = Failure("unsolved", t, detail=_UNSOLVED)
            elif crossing[i]:
                failure = Failure("contact", t, detail="its membrane crossed another vesicle's")
            elif outside[i]:
                failure = Failure("contact", t, detail="its membrane crossed a wall")
            else:
                failure = check(t, bool(finite[i]), float(area_err[i]), float(length_err[i]),
                                self.configs[i].numerics)
            if failure is not None:
                state.status[i] = failure.status
                live[i] = False
                x[i] = state.history[1][i]
                state.stopped[i] = len(state.frames.time)
        failed = [i for i, s in enumerate(state.status) if s != "complete"]
        if self.coupled and failed:  # the others stop with it, at their last good state
            first = failed[0]
            for i in map(int, np.flatnonzero(live)):
                state.status[i] = (f"failed: vesicle {first} stopped the suspension "
                                   f"({state.status[first].removeprefix('failed: ')})")
                live[i] = False
                state.stopped[i] = len(state.frames.time)

    def _reach_outlet(self, state: _State, t: float) -> None:
        """End the run once a membrane of a complete suspension comes within
        ``contact.range`` of an outlet (:func:`_outlets`): it would be pressed against the
        wall where the fluid leaves."""
        if self.outlet is None or any(s != "complete" for s in state.status):
            return
        x, n = state.history[0], self.n
        points = np.stack([x[:, :n], x[:, n:]], axis=-1)  # (K, N, 2)
        d2 = ((points[:, :, None, :] - self.outlet[None, None]) ** 2).sum(-1)
        near = d2.min(axis=(1, 2)) < self.contact.range**2
        if near.any():
            state.outlet_time, state.outlet_vesicle = t, int(np.flatnonzero(near)[0])

    def _attempt_error(self, state: _State, h: float, live: NDArray[np.bool_]
                       ) -> tuple[float, bool, Array, Array, NDArray[np.bool_]]:
        """The step's error estimate (StepControl) and whether it failed, over the ``live``
        vesicles, with the new area and length and whether the positions are finite."""
        x = state.history[0]
        area, length = area_and_length(x)
        assert state.area_prev is not None and state.length_prev is not None
        finite = np.asarray(np.isfinite(x).all(axis=1))
        error, failed = _attempt_kernel(area, length, state.area_prev, state.length_prev, h,
                                        finite & state.solved, live)
        return error, failed, area, length, finite

    def _outgrown(self, state: _State, t: float, area: Array, length: Array,
                  live: NDArray[np.bool_]) -> NDArray[np.bool_]:
        """Which ``live`` membranes outgrew N, (K,): the spectrum turns up at its end
        (:func:`spectrum_turns_up`, above the tolerance), or it drifted, since the start
        of the current strain unit (or the last refinement), by more than twice what the
        tolerance allows per unit (the step controller keeps the time error within that,
        so the rest is spatial). Never in the first unit, nor in the unit after a
        refinement: the relaxation of a shape that N does not resolve (the R_A 0.6 dumbbell
        at the start, the interpolated shape after a refinement) smooths that shape, it
        does not outgrow N."""
        if t < state.settled:
            return np.zeros(self.k, dtype=bool)
        drift = np.maximum(np.abs(area / state.reference_area - 1.0),
                           np.abs(length / state.reference_length - 1.0))
        tail = spectrum_turns_up(state.history[0], length, self.control.tolerance)
        return live & ((drift > 2.0 * self.control.tolerance) | tail)


def run_bim(
    config: Config,
    progress: Progress | None = None,
    checkpoint: Path | None = None,
    resume: bool = False,
) -> xr.Dataset:
    """One vesicle: an ensemble of one."""
    return run_bim_ensemble([config], progress, checkpoint, resume)[0]
