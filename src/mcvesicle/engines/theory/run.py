"""Run the reduced-order theory for a configuration and return a Trajectory."""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np
import xarray as xr

from ...config import Config
from ...geometry import unwrap_inclination
from ...initial import initial_modes
from ...io import make_trajectory
from .modal import Array, ModalSystem

Progress = Callable[[float], None]


def material_forcing(config: Config) -> Callable[[Array], Array]:
    """g0(theta0) = (1 - H0) kappa^(theta0) - zeta^(theta0) (eq. (2.17) ``eqn:JnKn``)."""
    mem = config.membrane
    h0 = mem.spontaneous_curvature.mean

    def g0(theta0: Array) -> Array:
        kappa = mem.bending_stiffness(theta0) - 1.0
        zeta = mem.spontaneous_curvature.evaluate(theta0) - h0
        return (1.0 - h0) * kappa - zeta

    return g0


#: Below this reduced area the theory is far outside its nearly circular regime: its
#: steady angle and deformation errors grow like (1 - R_A)^1.5 (docs/bim.md, validation).
NEARLY_CIRCULAR = 0.9


def regime_warning(config: Config) -> str | None:
    """One line for a theory run far outside the nearly circular regime, else None."""
    ra = config.physics.reduced_area
    if ra >= NEARLY_CIRCULAR:
        return None
    return (f"warning: reduced_area {ra:g} is far outside the theory's nearly circular regime "
            f"(>= {NEARLY_CIRCULAR}); its errors grow like (1 - R_A)^1.5, compare with engine "
            f"= \"bim\"")


def carried_modes(config: Config, a0: Array, b0: Array) -> tuple[int, ...]:
    """Shape modes to integrate: all of 2..N for full advection (modes mix), else the active."""
    n_modes = config.theory_modes
    if config.numerics.advection == "full":
        return tuple(range(2, n_modes + 1))
    forced = {m.mode for m in config.membrane.bending}
    forced |= {m.mode for m in config.membrane.spontaneous_curvature.modes}
    shaped = {n for n in range(2, n_modes + 1) if a0[n] != 0.0 or b0[n] != 0.0}
    return tuple(sorted(({2} | forced | shaped) - {1}))


def build_system(config: Config, modes: tuple[int, ...]) -> ModalSystem:
    return ModalSystem(
        viscosity_ratio=config.physics.viscosity_ratio,
        capillary=config.physics.capillary,
        modes=modes,
        forcing0=material_forcing(config),
        closure=config.numerics.closure,
        advection=config.numerics.advection,
        points=config.numerics.points,
    )


def output_times(config: Config) -> Array:
    num = config.numerics
    step = num.dt * config.output.save_every
    count = int(np.floor(num.t_end / step + 1e-9))
    times = np.asarray(step * np.arange(count + 1), dtype=np.float64)
    if num.t_end - times[-1] > 1e-9 * num.t_end:
        times = np.append(times, num.t_end)
    return times


def run_theory(config: Config, progress: Progress | None = None, chunks: int = 20) -> xr.Dataset:
    """Integrate the modal system and assemble its trajectory (:mod:`mcvesicle.io`).

    The integration proceeds in ``chunks`` segments so that ``progress(fraction)`` can be
    reported; a failure keeps everything computed before it (status ``failed: ...``).
    """
    n_modes = config.theory_modes
    a0, b0 = initial_modes(config, n_modes)
    system = build_system(config, carried_modes(config, a0, b0))
    carried = system.mode_numbers
    times = output_times(config)
    y = system.initial_state(a0[carried], b0[carried])
    states = [y[None, :]]
    status = "complete"
    edges = np.unique(np.linspace(0, times.size - 1, min(chunks, times.size - 1) + 1).astype(int))
    for i0, i1 in itertools.pairwise(edges):
        try:
            seg = system.integrate(states[-1][-1], times[i0 : i1 + 1], rtol=config.numerics.rtol)
        except RuntimeError as err:
            status = f"failed: {err}"
            break
        states.append(seg[1:])
        if progress is not None:
            progress(float(times[i1] / times[-1]))
    ys = np.concatenate(states)
    times = times[: ys.shape[0]]
    return _trajectory(config, system, times, ys, a0, b0, status)


def _trajectory(
    config: Config,
    system: ModalSystem,
    times: Array,
    ys: Array,
    a0: Array,
    b0: Array,
    status: str,
) -> xr.Dataset:
    n_modes = a0.size - 1
    carried = system.mode_numbers
    nt = times.size
    a = np.zeros((nt, n_modes + 1))
    b = np.zeros((nt, n_modes + 1))
    a[:, 1], b[:, 1] = a0[1], b0[1]  # translation mode: frozen (paper, below eqn:bngen)
    m = system.n_shape
    a[:, carried], b[:, carried] = ys[:, :m], ys[:, m : 2 * m]
    n = np.arange(n_modes + 1)
    a[:, 0] = -0.25 * np.sum(n**2 * (a**2 + b**2), axis=1)  # length 2 pi at second order

    theta = system.material_positions(times, ys)
    cos_nt = np.cos(theta[..., None] * n)
    sin_nt = np.sin(theta[..., None] * n)
    r = 1.0 + np.einsum("tpn,tn->tp", cos_nt, a) + np.einsum("tpn,tn->tp", sin_nt, b)

    labels = system.labels
    bending = np.broadcast_to(config.membrane.bending_stiffness(labels), (nt, labels.size))
    curvature = config.membrane.spontaneous_curvature.evaluate(labels)
    tension = np.empty(nt)
    for i in range(nt):  # one scalar per saved time, not a hot path
        gc, gd = system.forcing(times[i], ys[i])
        tension[i] = system.tension(ys[i, :m], ys[i, m : 2 * m], gc, gd)

    reduced_area = 1.0 - 0.5 * system.area_form(ys)
    return make_trajectory(
        times,
        x=r * np.cos(theta),
        y=r * np.sin(theta),
        bending=bending,
        spontaneous_curvature=np.broadcast_to(curvature, (nt, labels.size)),
        tension=np.broadcast_to(tension[:, None], (nt, labels.size)),
        area=np.pi * reduced_area,
        length=np.full(nt, 2.0 * np.pi),
        reduced_area=reduced_area,
        inclination_angle=unwrap_inclination(0.5 * np.arctan2(b[:, 2], a[:, 2])),
        deformation=np.hypot(a[:, 2], b[:, 2]),
        material_phase=np.unwrap(theta[:, 0]),
        modes=n,
        a=a,
        b=b,
        config_toml=config.to_toml(),
        engine="theory",
        status=status,
    )
