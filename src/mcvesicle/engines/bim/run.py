"""Run the boundary-integral engine: one vesicle or an ensemble advanced together.

The loop takes geometrically growing start-up steps over [0, dt] (so that the fast initial
relaxation is resolved), then constant steps dt with the configured scheme. After every
step a monitor checks the area and length against their initial values; a non-finite
value or a drift past ``numerics.area_tol`` / ``length_tol`` stops that vesicle with
status ``failed: <reason>``, and everything computed before is kept; so does a linear
solve that misses ``numerics.linear_tol``. A checkpoint file holding the whole state
(history, step, saved frames, the linear solver's factors) is written atomically every
``numerics.checkpoint_every`` steps, so that a killed run resumes and ends bitwise as an
uninterrupted one.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from ...config import Config
from ...errors import DegenerateShapeError
from ...geometry import (
    Curve,
    interpolate_periodic,
    resample_equal_arclength,
    unwrap_inclination,
)
from ...io import make_trajectory, save_arrays_atomically
from .initial import initial_points
from .krylov import FrozenLU
from .solver import (
    LinearSolver,
    Physics,
    area_and_length,
    curve_of,
    filter_positions,
    step,
)
from .timestepping import SBDF1, scheme_for, startup_steps

Array = NDArray[np.float64]
Progress = Callable[[float], None]

#: Configuration fields that must agree across an ensemble (one batched step for all).
SHARED_NUMERICS = ("points", "dt", "t_end", "order", "startup", "filter", "checkpoint_every",
                   "reparametrize_every", "linear_solver", "linear_tol")


@dataclass
class _Frames:
    """Saved states: time, positions, tension, and which vesicles are still running."""

    time: list[float] = field(default_factory=list)
    positions: list[Array] = field(default_factory=list)  # (K, 2N) each
    tension: list[Array] = field(default_factory=list)  # (K, N) each
    labels: list[Array] = field(default_factory=list)  # (K, N) each: material label per point

    def add(self, t: float, x: Array, sigma: Array, labels: Array) -> None:
        self.time.append(t)
        self.positions.append(x.copy())
        self.tension.append(sigma.copy())
        self.labels.append(labels.copy())


@dataclass
class _State:
    """Everything a run needs to continue: the history [X^n, X^(n-1)] (K, 2N), the last step
    size, the step index, the material labels and length elements of the points, the status
    of each vesicle and the frame count at which it stopped, the saved frames, and the
    linear solver's state (the last multiplier, GMRES's initial guess, and its
    frozen preconditioner)."""

    history: list[Array]
    labels: Array
    stretch: Array
    status: list[str]
    stopped: list[int]
    frozen: FrozenLU
    multiplier: Array
    solved: NDArray[np.bool_]  # did the last step's linear solve converge, (K,)
    h_prev: float = 0.0
    step: int = 0
    frames: _Frames = field(default_factory=_Frames)

    def save(self, path: Path) -> None:
        """Write atomically (temporary file, fsync, rename)."""
        arrays: dict[str, Any] = {f"frozen_{n}": a for n, a in self.frozen.state().items()}
        save_arrays_atomically(
            path,
            **arrays,
            history0=self.history[0],
            history1=self.history[1],
            labels=self.labels,
            stretch=self.stretch,
            status=np.array(self.status),
            stopped=np.array(self.stopped),
            h_prev=self.h_prev,
            step=self.step,
            time=np.array(self.frames.time),
            positions=np.stack(self.frames.positions),
            tension=np.stack(self.frames.tension),
            frame_labels=np.stack(self.frames.labels),
            multiplier=self.multiplier,
            solved=self.solved,
        )

    @classmethod
    def load(cls, path: Path, k: int, n: int) -> _State:
        with np.load(path) as data:
            if data["history0"].shape != (k, 2 * n):
                raise ValueError(f"checkpoint {path} does not match this configuration")
            frames = _Frames(list(data["time"]), list(data["positions"]),
                             list(data["tension"]), list(data["frame_labels"]))
            frozen = FrozenLU(k, 3 * n)
            frozen.restore({name[7:]: data[name] for name in data.files
                            if name.startswith("frozen_")})
            return cls(
                history=[data["history0"].copy(), data["history1"].copy()],
                labels=data["labels"].copy(),
                stretch=data["stretch"].copy(),
                status=[str(s) for s in data["status"]],
                stopped=[int(s) for s in data["stopped"]],
                frozen=frozen,
                multiplier=data["multiplier"].copy(),
                solved=data["solved"].copy(),
                h_prev=float(data["h_prev"]),
                step=int(data["step"]),
                frames=frames,
            )


def material_fields(configs: Sequence[Config], labels: Array, speed: Array
                    ) -> tuple[Array, Array]:
    """b = B/<B> (normalised by its perimeter average) and a H~ at the labels, (K, N) each;
    ``speed`` is the length element |dX/dalpha| of the points (the average's weight)."""
    b = np.stack([c.membrane.bending_stiffness(lab) for c, lab in zip(configs, labels,
                                                                        strict=True)])
    b /= (np.sum(b * speed, axis=-1) / np.sum(speed, axis=-1))[:, None]
    h = np.stack([c.membrane.spontaneous_curvature.evaluate(lab)
                  for c, lab in zip(configs, labels, strict=True)])
    return b, h


def _reparametrize(history: list[Array], labels: Array) -> tuple[list[Array], Array]:
    """Redistribute the points equally in arclength, carrying the labels along.

    Positions (both history levels) and the periodic part label - alpha are interpolated
    spectrally at the new parameter values; the points then stop being material points
    until the next redistribution, but the material fields follow their labels.
    """
    k, n2 = history[0].shape
    n = n2 // 2
    alpha = 2.0 * np.pi * np.arange(n) / n
    new_hist = [h.copy() for h in history]
    new_labels = labels.copy()
    for i in range(k):
        curve = Curve.from_points(history[0][i, :n], history[0][i, n:])
        a_new = resample_equal_arclength(curve, n)
        for level, h in enumerate(history):
            new_hist[level][i] = np.concatenate(
                [interpolate_periodic(h[i, :n], a_new), interpolate_periodic(h[i, n:], a_new)])
        new_labels[i] = interpolate_periodic(labels[i] - alpha, a_new) + a_new
    return new_hist, new_labels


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
    with threadpool_limits(1):
        return _run(configs, progress, checkpoint, resume)


def _run(
    configs: Sequence[Config],
    progress: Progress | None,
    checkpoint: Path | None,
    resume: bool,
) -> list[xr.Dataset]:
    _check_ensemble(configs)
    num = configs[0].numerics
    k, n, dt = len(configs), num.points, num.dt
    pts = [initial_points(c) for c in configs]
    x0 = np.stack([np.concatenate([p[0], p[1]]) for p in pts])
    labels0 = np.stack([p[2] for p in pts])
    curve0 = curve_of(x0)

    def physics_for(labels: Array, speed: Array) -> Physics:
        b, h = material_fields(configs, labels, speed)
        return Physics(
            viscosity_ratio=np.array([c.physics.viscosity_ratio for c in configs]),
            capillary=np.array([c.physics.capillary for c in configs]),
            bending=b,
            curvature=h,
            stretch0=speed,
            flow=configs[0].physics.flow,
            width=configs[0].physics.channel_width,
        )

    area0, length0 = curve0.area, curve0.length
    use_filter = num.filter
    solver = LinearSolver(num.linear_solver, num.linear_tol)
    area_tol = np.array([c.numerics.area_tol for c in configs])
    length_tol = np.array([c.numerics.length_tol for c in configs])
    scheme = scheme_for(num.order)
    n_steps = round(num.t_end / dt)
    save_every = configs[0].output.save_every

    if resume and checkpoint is not None and checkpoint.is_file():
        state = _State.load(checkpoint, k, n)
    else:
        state = _State([x0, x0], labels=labels0, stretch=curve0.speed, status=["complete"] * k,
                       stopped=[-1] * k, frozen=FrozenLU(k, 3 * n),
                       multiplier=np.zeros((k, n)), solved=np.ones(k, dtype=bool))
        state.frames.add(0.0, x0, np.full((k, n), np.nan), labels0)  # no tension yet
    frames = state.frames
    physics = physics_for(state.labels, state.stretch)

    def advance(h: float, first: bool) -> Array:
        coef = SBDF1.coefficients() if first or scheme.order == 1 else (
            scheme.coefficients(h / state.h_prev))
        active = np.array([s == "complete" for s in state.status])
        result = step(coef, state.history, physics, h, solver, state.frozen, state.multiplier,
                      active)
        x_new, sigma = result.positions, result.tension
        state.multiplier = result.multiplier
        state.solved = result.converged
        if use_filter:
            x_new = filter_positions(x_new, h)
        for i, s in enumerate(state.status):  # failed vesicles keep their last state
            if s != "complete":
                x_new[i] = state.history[0][i]
                sigma[i] = 0.0
        state.history = [x_new, state.history[0]]
        state.h_prev = h
        return sigma

    def monitor(t: float) -> None:
        x = state.history[0]
        area, length = area_and_length(x)
        area_err = np.abs(area / area0 - 1.0)
        length_err = np.abs(length / length0 - 1.0)
        finite = np.all(np.isfinite(x), axis=1)
        suspect = ~finite | (area_err > area_tol) | (length_err > length_tol) | ~state.solved
        for i in map(int, np.flatnonzero(suspect)):
            if state.status[i] != "complete":
                continue
            if not state.solved[i]:
                state.status[i] = (f"failed: GMRES did not reach numerics.linear_tol at "
                                   f"t = {t:.6g}")
            elif not finite[i]:
                state.status[i] = f"failed: non-finite positions at t = {t:.6g}"
            elif area_err[i] > configs[i].numerics.area_tol:
                state.status[i] = (f"failed: area error {area_err[i]:.3g} exceeds "
                                   f"numerics.area_tol at t = {t:.6g}")
            elif length_err[i] > configs[i].numerics.length_tol:
                state.status[i] = (f"failed: length error {length_err[i]:.3g} exceeds "
                                   f"numerics.length_tol at t = {t:.6g}")
            if state.status[i] != "complete":  # keep the last good state and its frames only
                x[i] = state.history[1][i]
                state.stopped[i] = len(frames.time)

    if state.step == 0:
        substeps = startup_steps(dt, num.startup if scheme.order > 1 else 0)
        for j, h in enumerate(substeps):
            sigma = advance(h, first=(j == 0))
        monitor(dt)
        state.step = 1
        if save_every == 1:
            frames.add(dt, state.history[0], sigma, state.labels)
    while state.step < n_steps and any(s == "complete" for s in state.status):
        sigma = advance(dt, first=False)
        state.step += 1
        t = state.step * dt
        monitor(t)
        if state.step % save_every == 0 or state.step == n_steps:
            frames.add(t, state.history[0], sigma, state.labels)
        if num.reparametrize_every and state.step % num.reparametrize_every == 0:
            state.history, state.labels = _reparametrize(state.history, state.labels)
            state.stretch = curve_of(state.history[0]).speed
            state.frozen = FrozenLU(k, 3 * n)  # made for the old points: renew
            physics = physics_for(state.labels, state.stretch)
        if checkpoint is not None and state.step % num.checkpoint_every == 0:
            state.save(checkpoint)
        if progress is not None and state.step % 10 == 0:
            progress(state.step / n_steps)
    if progress is not None:
        progress(1.0)
    return [trajectory(configs[i], frames.time, [p[i] for p in frames.positions],
                       [s[i] for s in frames.tension], [lab[i] for lab in frames.labels],
                       state.status[i], state.stopped[i]) for i in range(k)]


def run_bim(
    config: Config,
    progress: Progress | None = None,
    checkpoint: Path | None = None,
    resume: bool = False,
) -> xr.Dataset:
    """One vesicle: an ensemble of one."""
    return run_bim_ensemble([config], progress, checkpoint, resume)[0]


def _radius_modes(curve: Curve, n_modes: int) -> tuple[Array, Array]:
    """Shape modes per frame; NaN for a frame that is not star-shaped about its centroid."""
    try:
        return curve.radius_modes(n_modes)
    except DegenerateShapeError:
        a = np.full((curve.x.shape[0], n_modes + 1), np.nan)
        b = a.copy()
        for j in range(curve.x.shape[0]):
            with contextlib.suppress(DegenerateShapeError):
                a[j], b[j] = Curve.from_points(curve.x[j], curve.y[j]).radius_modes(n_modes)
        return a, b


def _marked_point(pos: Array, labels: Array, cx: Array, cy: Array) -> Array:
    """Polar angle of the material point with label 0 (mod 2 pi), unwrapped in time.

    Linear between the two points whose labels bracket it; while the points are material
    this is simply the point that started at polar angle 0.
    """
    n = labels.shape[-1]
    phase = np.empty(labels.shape[0])
    for j in range(labels.shape[0]):  # one frame at a time; output only
        folded = np.mod(labels[j] + np.pi, 2 * np.pi) - np.pi
        i = int(np.argmin(np.abs(folded)))
        i2 = (i + 1) % n if folded[i] < 0 else (i - 1) % n
        gap = np.mod(folded[i2] - folded[i] + np.pi, 2 * np.pi) - np.pi
        w = 0.0 if folded[i] == 0.0 or gap == 0.0 else min(max(-folded[i] / gap, 0.0), 1.0)
        x = (1 - w) * pos[j, i] + w * pos[j, i2]
        y = (1 - w) * pos[j, n + i] + w * pos[j, n + i2]
        phase[j] = np.arctan2(y - cy[j], x - cx[j])
    return np.unwrap(phase)


def trajectory(config: Config, time: Sequence[float], positions: Sequence[Array],
               tension: Sequence[Array], labels: Sequence[Array], status: str,
               stopped: int = -1, engine: str = "bim") -> xr.Dataset:
    """The Trajectory of saved frames: stacked positions (2N,), tension and material labels
    (N,) each; frames from ``stopped`` on (if >= 0) are dropped."""
    end = len(time) if stopped < 0 else stopped
    pos = np.stack(positions[:end])
    labs = np.stack(labels[:end])
    n = pos.shape[-1] // 2
    curve = Curve.from_points(pos[:, :n], pos[:, n:])
    n_modes = min(16, n // 2 - 1)
    a, b = _radius_modes(curve, n_modes)
    cx, cy = curve.centroid
    nt = pos.shape[0]
    bending, curvature = material_fields([config] * nt, labs, curve.speed)
    return make_trajectory(
        np.array(time[:end]),
        x=pos[:, :n],
        y=pos[:, n:],
        bending=bending,
        spontaneous_curvature=curvature,
        tension=np.stack(tension[:end]),
        area=curve.area,
        length=curve.length,
        reduced_area=curve.reduced_area,
        inclination_angle=unwrap_inclination(curve.inclination_angle()),
        deformation=curve.deformation(),
        material_phase=_marked_point(pos, labs, cx, cy),
        modes=np.arange(n_modes + 1),
        a=a,
        b=b,
        config_toml=config.to_toml(),
        engine=engine,
        status=status,
    )
