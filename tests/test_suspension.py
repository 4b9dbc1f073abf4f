"""Interacting vesicles: the induced flow at any gap, its matrices, contact detection and the
contact force, the implicit coupling, and a pair in shear (its exact symmetry, its
repulsion, bitwise resume)."""

from __future__ import annotations

import numpy as np
import pytest

from mcvesicle.config import parse_config
from mcvesicle.engines.bim import interactions, run_bim_suspension
from mcvesicle.engines.bim.interactions import (
    PairFlow,
    Sources,
    contact_force,
    induced_velocity,
)
from mcvesicle.engines.bim.rheology import stress_series
from mcvesicle.errors import ConfigError
from mcvesicle.geometry import Curve, crossed, gaps, nearest_points, upsample_periodic
from mcvesicle.rheology import force_moment, shear_rheology
from mcvesicle.stokes import (
    evaluate_double_layer_off,
    evaluate_single_layer_off,
    off_curve_matrices,
)
from mcvesicle.suspension import members

N = 64


def _ellipse(centre: tuple[float, float], a: float = 1.3, b: float = 0.7,
             n: int = N) -> np.ndarray:
    t = 2.0 * np.pi * np.arange(n) / n
    return np.concatenate([centre[0] + a * np.cos(t), centre[1] + b * np.sin(t)])


def _fields(n: int = N) -> tuple[np.ndarray, np.ndarray]:
    t = 2.0 * np.pi * np.arange(n) / n
    force = np.concatenate([np.cos(2.0 * t), np.sin(3.0 * t) + 0.2 * np.cos(t)])
    velocity = np.concatenate([0.3 * np.sin(t), -0.5 * np.cos(2.0 * t)])
    return force, velocity


@pytest.mark.parametrize("gap", [1e-2, 0.3, 3.0])
def test_induced_velocity_at_any_gap(gap):
    """Vesicle 1's flow on vesicle 2's points at gaps from 0.1 to 30 node spacings (near:
    close evaluation; far: trapezoidal sums) against the trapezoidal sums on 64 times as
    many nodes, to 1e-9 (lambda 3 for vesicle 1, so the double layer counts)."""
    sources = np.stack([_ellipse((0.0, 0.0)), _ellipse((2.6 + gap, 0.0))])
    force, velocity = _fields()
    forces, velocities = np.stack([force, 0 * force]), np.stack([velocity, 0 * velocity])
    lam = np.array([3.0, 1.0])
    got = induced_velocity(sources, forces, velocities, lam)
    m = 64 * N
    fine = Curve.from_points(upsample_periodic(sources[0, :N], m),
                             upsample_periodic(sources[0, N:], m))

    def fine_density(q: np.ndarray) -> np.ndarray:
        return np.concatenate([upsample_periodic(q[:N], m), upsample_periodic(q[N:], m)])

    targets = np.stack([sources[1, :N], sources[1, N:]], axis=-1)
    want = (evaluate_single_layer_off(fine, fine_density(force), targets)
            - 2.0 * evaluate_double_layer_off(fine, fine_density(velocity), targets))
    assert np.abs(got[1] - np.concatenate([want[:, 0], want[:, 1]])).max() < 1e-9
    assert not got[0].any()  # vesicle 2 has neither force nor velocity


def test_gaps_measure_distance_and_detect_crossing():
    apart = np.stack([_ellipse((0.0, 0.0)), _ellipse((3.0, 0.0))])
    assert np.allclose(gaps(apart), 3.0 - 2.6)
    crossing = np.stack([_ellipse((0.0, 0.0)), _ellipse((2.0, 0.0))])
    assert np.all(gaps(crossing) == -1.0)
    assert gaps(apart[:1])[0] == np.inf
    # a membrane wholly inside another is a crossing too, however far from its wall
    inside = np.stack([_ellipse((0.0, 0.0), 3.0, 2.0), _ellipse((0.0, 0.0), 0.5, 0.3),
                       _ellipse((9.0, 0.0))])
    assert list(crossed(inside)) == [True, True, False]
    assert list(gaps(inside)[:2]) == [-1.0, -1.0] and gaps(inside)[2] > 4.0


@pytest.mark.parametrize("gap", [1e-3, 1e-2, 0.1, 0.3, 1.0, 3.0])
def test_the_implicit_pairs_matrices_give_the_zoned_sums(gap, monkeypatch):
    """PairFlow (the trapezoidal zones as dense matrices, the nearer rows corrected by
    resampled sums on as few nodes as their distance allows, the close zone evaluated)
    equals Sources.on_vesicles, the compiled zoned sums on the source resampled FINE-fold,
    for three vesicles of mixed lambda and resolved densities; and so does PairFlow beyond
    its memory limit, which takes those sums."""
    xs = np.stack([_ellipse((0.0, 0.0)), _ellipse((2.6 + gap, 0.0)),
                   _ellipse((1.3, 1.4 + gap))])
    t = 2.0 * np.pi * np.arange(N) / N
    force = np.stack([np.concatenate([np.cos(2.0 * t + k), np.sin(3.0 * t) + 0.2 * np.cos(t)])
                      for k in range(3)])
    velocity = np.stack([np.concatenate([0.3 * np.sin(t + k), -0.5 * np.cos(2.0 * t)])
                         for k in range(3)])
    sources = Sources(xs, np.array([3.0, 1.0, 0.2]))
    want = sources.on_vesicles(force, velocity)
    dense = PairFlow(sources)
    assert dense.stokeslet is not None and dense.double is not None
    got = dense.apply(force, velocity)
    assert np.abs(got - want).max() < 1e-12 * np.abs(want).max()
    monkeypatch.setattr(interactions, "PAIR_MATRIX_BYTES", 0)
    sums = PairFlow(sources)
    assert sums.stokeslet is None
    assert np.array_equal(sums.apply(force, velocity), want)


def test_off_curve_matrices_are_the_trapezoidal_sums():
    curve = Curve.from_points(_ellipse((0.0, 0.0))[:N], _ellipse((0.0, 0.0))[N:])
    targets = np.array([[2.0, 0.3], [0.1, 1.5], [-3.0, -2.0]])
    q = np.random.default_rng(0).normal(size=2 * N)
    single, double = off_curve_matrices(curve, targets)
    for matrix, want in ((single, evaluate_single_layer_off(curve, q, targets)),
                         (double, evaluate_double_layer_off(curve, q, targets))):
        assert np.abs(matrix @ q - np.concatenate([want[:, 0], want[:, 1]])).max() < 1e-15


def test_nearest_points_measure_the_distance_to_the_chords():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    moved = square + np.array([5.0, 0.0])
    points = np.array([[0.5, -0.25], [1.5, 1.5], [0.5, 0.9]])
    dist, at = nearest_points(points, np.full(3, -1), [square, moved])
    assert np.allclose(dist, [0.25, np.sqrt(0.5), 0.1])
    assert np.allclose(at, [[0.5, 0.0], [1.0, 1.0], [0.5, 1.0]])
    dist, _ = nearest_points(points, np.zeros(3, dtype=int), [square, moved])
    assert np.allclose(dist[1], np.hypot(3.5, 0.5))  # its own polygon left out: the other


def test_the_contact_force_follows_its_law():
    """f = strength (range / d - 1) e within range of another membrane or a wall, e away
    from it; zero beyond."""
    n, gap = 256, 0.04
    t = 2.0 * np.pi * np.arange(n) / n
    circle = np.concatenate([np.cos(t), np.sin(t)])
    xs = np.stack([circle, circle + np.repeat([2.0 + gap, 0.0], n)])
    push = contact_force(xs, [], 0.1, 10.0)
    assert push[0, 0] == pytest.approx(-10.0 * (0.1 / gap - 1.0), rel=1e-12)  # at (1, 0)
    assert abs(push[0, n]) < 1e-12 and push[1, n // 2] == pytest.approx(10.0 * (0.1 / gap - 1.0))
    far = np.hypot(xs[0, :n] - 2.0 - gap, xs[0, n:]) > 1.1
    assert not push[0, :n][far].any() and not push[0, n:][far].any()
    wall = 1.03 * np.stack([np.cos(t), np.sin(t)], axis=-1)  # a container just outside
    alone = contact_force(xs[:1], [wall], 0.1, 10.0)
    radial = alone[0, :n] * np.cos(t) + alone[0, n:] * np.sin(t)
    assert np.allclose(radial, -10.0 * (0.1 / 0.03 - 1.0), rtol=1e-3)  # inward, all round


def _squeezed(lam: float, t_end: float) -> list:
    """Two vesicles pressed together by an extensional flow, from a gap of 0.55."""
    config = parse_config({
        "engine": "bim",
        "physics": {"reduced_area": 0.9, "capillary": 10.0, "viscosity_ratio": lam,
                    "flow": "extensional"},
        "initial": {"kind": "ellipse", "inclination": 0.0},
        "numerics": {"points": 32, "t_end": t_end, "adaptive": False},
        "output": {"save_every": 10},
        "vesicles": [{"initial": {"center": [0.0, 1.0]}}, {"initial": {"center": [0.0, -1.0]}}]})
    return run_bim_suspension(members(config))


def test_the_implicit_coupling_holds_where_an_explicit_one_failed():
    """Two runs that an explicit coupling (the others' force and velocity extrapolated) did
    not survive (benchmarks/explicit_coupling.py): squeezed at lambda 5 it grew a length
    error from a gap of 0.49 and stopped at t = 0.84; implicit, area and length hold to 1e-9
    as the gap closes below 0.4. And 25 vesicles on a lattice of pitch 3 in shear, which it
    stopped within the first steps."""
    squeezed = _squeezed(5.0, 1.5)
    assert [ds.attrs["status"] for ds in squeezed] == ["complete", "complete"]
    for ds in squeezed:
        for name in ("area", "length"):
            assert np.abs(ds[name].values / ds[name].values[0] - 1.0).max() < 1e-9
    assert squeezed[0]["minimum_gap"].values[-1] < 0.4
    from mcvesicle.simulate import run

    grid = [(3.0 * (i % 5 - 2), 3.0 * (i // 5 - 2)) for i in range(25)]
    lattice = run(parse_config({
        "engine": "bim", "physics": {"reduced_area": 0.9, "capillary": 10.0},
        "initial": {"kind": "ellipse"}, "numerics": {"points": 32, "t_end": 0.05},
        "output": {"save_every": 1000},
        "vesicles": [{"initial": {"center": [x, y]}} for x, y in grid]}))
    assert lattice.attrs["status"] == "complete"
    assert np.abs(lattice["area"].values / lattice["area"].values[:, :1] - 1.0).max() < 1e-8


def _pair(dy: float, t_end: float, **numerics) -> list:
    def cfg(x: float, y: float):
        return parse_config({
            "engine": "bim", "physics": {"reduced_area": 0.9, "capillary": 10.0},
            "initial": {"kind": "ellipse", "center": [x, y]},
            "numerics": {"t_end": t_end, **numerics}, "output": {"save_every": 50}})
    return [cfg(-4.0, dy), cfg(4.0, -dy)]


@pytest.fixture(scope="module")
def pair():
    """Two vesicles approaching in shear, offset by 1 across the flow, to t = 6."""
    return run_bim_suspension(_pair(0.5, 6.0))


def test_pair_in_shear_keeps_its_symmetry_and_repels(pair):
    """Shear is symmetric under (x, y) -> (-x, -y): the centroids stay opposite to
    round-off. Approaching, the vesicles push each other across the streamlines."""
    a, b = pair
    assert a.attrs["status"] == b.attrs["status"] == "complete"
    ca = np.array(Curve.from_points(a["x"].values, a["y"].values).centroid)
    cb = np.array(Curve.from_points(b["x"].values, b["y"].values).centroid)
    assert np.abs(ca + cb).max() < 1e-11
    assert ca[1, -1] > ca[1, 0] + 0.02  # lifted: 0.5 -> 0.55 (measured)
    gap = a["minimum_gap"].values
    assert gap[0] > 6.0 and 0.0 < gap[-1] < gap[0]
    # beyond contact range no force joins them: the pair's stress is the sum of the two
    # stresslets, which the symmetry makes equal
    assert gap.min() > 0.1
    eta = a["total_intrinsic_viscosity"].values[1:]
    assert np.abs(eta - a["intrinsic_viscosity"].values[1:]).max() < 1e-10
    assert np.abs(eta - b["intrinsic_viscosity"].values[1:]).max() < 1e-10


def test_the_contact_force_enters_the_particle_stress():
    """Two vesicles passing in shear within a contact range of 0.5: at the closest frame the
    recorded [eta] exceeds the elastic force's alone by the contact force's moment (as
    recomputed on the frame's positions: the step's is on X*, O(dt^2) away), and the
    pair's total carries the interparticle term of their equal and opposite forces."""
    def cfg(x: float, y: float):
        return parse_config({
            "engine": "bim", "physics": {"reduced_area": 0.9, "capillary": 10.0},
            "initial": {"kind": "ellipse", "center": [x, y]},
            "numerics": {"t_end": 6.0, "points": 32}, "output": {"save_every": 50},
            "contact": {"range": 0.5, "strength": 10.0}})

    out = run_bim_suspension([cfg(-2.2, 0.4), cfg(2.2, -0.4)])
    assert out[0].attrs["status"] == "complete"
    j = int(np.argmin(out[0]["minimum_gap"].values))
    assert out[0]["minimum_gap"].values[j] < 0.5  # measured 0.445, at t = 5.5
    xs = np.stack([np.concatenate([d["x"].values[j], d["y"].values[j]]) for d in out])
    push = contact_force(xs, [], 0.5, 10.0)
    for d, f in zip(out, push, strict=True):
        none = np.zeros((d.sizes["time"], 2, 2))
        stress, area = stress_series(cfg(0.0, 0.0), d["x"].values, d["y"].values,
                                     d["tension"].values, d["bending"].values,
                                     d["spontaneous_curvature"].values, none, none)
        elastic = shear_rheology(stress[j], area[j])[0]
        curve = Curve.from_points(d["x"].values[j], d["y"].values[j])
        contact = force_moment(curve, f)[0, 1] / area[j]
        assert contact > 0.05  # measured 0.077
        assert abs(d["intrinsic_viscosity"].values[j] - elastic - contact) < 0.02 * contact
    total = out[0]["total_intrinsic_viscosity"].values[j]
    assert total < out[0]["intrinsic_viscosity"].values[j] - 0.05  # measured 1.463 to 1.548


def test_pair_resume_is_bitwise(tmp_path, pair):
    configs = _pair(0.5, 6.0)
    ckpt = tmp_path / "pair.ckpt"

    class Killed(Exception):
        pass

    def kill(fraction):
        if fraction > 0.5:
            raise Killed

    configs = [c.replace({"numerics.checkpoint_every": 17}) for c in configs]
    with pytest.raises(Killed):
        run_bim_suspension(configs, progress=kill, checkpoint=ckpt)
    resumed = run_bim_suspension(configs, checkpoint=ckpt, resume=True)
    for got, want in zip(resumed, pair, strict=True):
        for name in ("x", "y", "tension", "minimum_gap", "intrinsic_viscosity"):
            assert np.array_equal(got[name].values, want[name].values, equal_nan=True), name


def test_overlapping_start_is_refused():
    with pytest.raises(ConfigError, match=r"initial\.center"):
        run_bim_suspension([parse_config({
            "engine": "bim", "physics": {"reduced_area": 0.9, "capillary": 10.0},
            "initial": {"kind": "ellipse", "center": [x, 0.0]}}) for x in (0.0, 1.0)])


def _container(radius: float = 4.0, n: int = 128) -> np.ndarray:
    a = 2.0 * np.pi * np.arange(n) / n
    return radius * np.stack([np.cos(a), np.sin(a)], axis=-1)


def test_vesicle_in_a_rotating_container_turns_with_it():
    """Stokes flow has no inertia: in a container turning rigidly at Omega a vesicle relaxes
    as in the container at rest, turned by Omega t. The walls must supply the rotation and
    hold against the vesicle's own flow (R_A 0.8, Ca 1, defaults). Measured at t = 1: the
    angle 5.3e-6 from the rest run's + Omega t (2.8e-6 at t = 2 with dt/2 from 1.0e-5:
    second order), the Taylor deformation to 2e-7."""
    from mcvesicle.walls import Walls

    outer = _container()
    walls, omega = Walls(outer), 0.3
    cfg = parse_config({
        "engine": "bim", "physics": {"reduced_area": 0.8, "capillary": 1.0, "flow": "none"},
        "initial": {"kind": "ellipse", "inclination": 0.3}, "numerics": {"t_end": 1.0},
        "output": {"save_every": 50}})
    spin = np.stack([-outer[:, 1], outer[:, 0]], axis=-1) * omega
    [turning] = run_bim_suspension([cfg], walls=walls, wall_velocity=[spin])
    [resting] = run_bim_suspension([cfg], walls=walls, wall_velocity=[0.0 * spin])
    lag = (turning["inclination_angle"].values - resting["inclination_angle"].values
           - omega * turning["time"].values)
    assert np.abs(lag).max() < 2e-5
    assert np.abs(turning["deformation"].values - resting["deformation"].values).max() < 1e-6
    relaxed = resting["deformation"].values
    assert abs(relaxed[-1] - relaxed[0]) > 1e-3  # the shape does relax


def test_vesicle_in_a_couette_cell_raises_the_torque():
    """A vesicle at mid-gap of a Couette cell (R1 2, R2 6, outer wall turning clockwise at a
    nominal shear rate of 1) orbits clockwise, tank-treads, and raises the torque on the
    inner cylinder by a few per cent (a suspension of area fraction 0.02 and [eta] ~ 2)."""
    from mcvesicle.walls import couette

    walls, velocity = couette(2.0, 6.0, -4.0 / 6.0, points=128, inner_points=64)
    empty = walls.solve(velocity).torque_on_walls[0]
    cfg = parse_config({
        "engine": "bim", "physics": {"reduced_area": 0.8, "capillary": 10.0, "flow": "none"},
        "initial": {"kind": "ellipse", "center": [0.0, 4.0]}, "numerics": {"t_end": 2.0},
        "output": {"save_every": 100}})
    [ds] = run_bim_suspension([cfg], walls=walls, wall_velocity=velocity)
    assert ds.attrs["status"] == "complete"
    torque = ds["wall_torque"].values[1:, 0]
    assert np.all(torque < 0.0) and np.all(1.01 < torque / empty) and np.all(torque / empty < 1.1)
    cx, cy = Curve.from_points(ds["x"].values, ds["y"].values).centroid
    assert np.all(np.diff(np.arctan2(cy, cx)) < 0.0)  # clockwise
    # the angle to the local flow: the initial pi/4 at the top of the cell, then relaxing
    # towards the tank-treading angle (0.49 at t = 6, benchmarks/suspension_cases.py)
    local = ds["azimuthal_inclination_angle"].values
    assert abs(local[0] - np.pi / 4.0) < 1e-12 and 0.4 < local[-1] < local[0]


def test_vesicles_outside_the_fluid_or_with_a_background_flow_are_refused():
    from mcvesicle.walls import Walls

    walls = Walls(_container())
    velocity = [np.zeros((128, 2))]

    def cfg(center, flow="none"):
        return parse_config({
            "engine": "bim", "physics": {"reduced_area": 0.9, "capillary": 10.0, "flow": flow},
            "initial": {"kind": "ellipse", "center": center}})
    with pytest.raises(ConfigError,
                       match=r"vesicles\.0\.initial\.center: the vesicle does not lie"):
        run_bim_suspension([cfg([3.5, 0.0])], walls=walls, wall_velocity=velocity)
    with pytest.raises(ConfigError, match=r"physics\.flow"):
        run_bim_suspension([cfg([0.0, 0.0], "shear")], walls=walls, wall_velocity=velocity)


def _in_couette(width: float, t_end: float):
    """One vesicle at radius 10 midway across a Couette cell of gap ``width``, the local
    shear rate of the empty cell there 1 (benchmarks/couette_gap.py)."""
    from mcvesicle.simulate import run

    r1, r2 = 10.0 - width / 2, 10.0 + width / 2
    return run(parse_config({
        "engine": "bim", "physics": {"reduced_area": 0.9, "capillary": 10.0, "flow": "none"},
        "initial": {"kind": "ellipse"}, "numerics": {"points": 32, "t_end": t_end},
        "output": {"save_every": 100},
        "walls": {"geometry": "couette", "inner_radius": r1, "outer_radius": r2,
                  "shear_rate": 100.0 * (r1 + r2) / (2.0 * r1**2 * r2)},
        "vesicles": [{"initial": {"center": [0.0, 10.0]}}]}))


def test_a_couette_vesicle_tends_to_the_unbounded_one_as_the_gap_widens():
    """At t = 6: confined to a gap of 3 (walls 0.48 away) the vesicle lies flatter than in
    unbounded shear; in a gap of 6 its angle is within 2 % of the unbounded one."""
    from mcvesicle.simulate import run

    free = run(parse_config({
        "engine": "bim", "physics": {"reduced_area": 0.9, "capillary": 10.0},
        "initial": {"kind": "ellipse"}, "numerics": {"points": 32, "t_end": 6.0},
        "output": {"save_every": 100}}))["inclination_angle"].values[-1]
    tight = _in_couette(3.0, 6.0)["azimuthal_inclination_angle"].values[0, -1]
    wide = _in_couette(6.0, 6.0)["azimuthal_inclination_angle"].values[0, -1]
    assert tight < free - 0.01
    assert abs(wide / free - 1.0) < 0.02


def _in_channel(half_width: float, walls: bool, t_end: float = 4.0):
    """A vesicle (R_A 0.9, Ca 10, N 32) from (-3 w / 2, 0.8) in a closed channel of half-width
    w (length 14 w, wall shear rate 1) or in the unbounded Poiseuille flow it bounds
    (benchmarks/channel_width.py): its centroid's travel along x and final distance from
    the centreline."""
    from mcvesicle.simulate import run

    start = [-1.5 * half_width, 0.8]
    base = {"engine": "bim", "initial": {"kind": "ellipse"},
            "numerics": {"points": 32, "t_end": t_end}, "output": {"save_every": 100}}
    physics = {"reduced_area": 0.9, "capillary": 10.0}
    if walls:
        ds = run(parse_config({**base, "physics": {**physics, "flow": "none"},
                               "walls": {"geometry": "channel", "half_width": half_width,
                                         "length": 14.0 * half_width},
                               "vesicles": [{"initial": {"center": start}}]}))
        assert ds.attrs["status"] == "complete" and ds["minimum_gap"].values.min() > 0.1
        x, y = ds["center_x"].values[0], ds["center_y"].values[0]
    else:
        ds = run(parse_config({**base, "physics": {**physics, "flow": "poiseuille",
                                                   "channel_width": half_width},
                               "initial": {"kind": "ellipse", "center": start}}))
        x, y = Curve.from_points(ds["x"].values, ds["y"].values).centroid
    return float(x[-1] - x[0]), float(y[-1])


def test_a_channel_vesicle_tends_to_the_unbounded_poiseuille_one_as_it_widens():
    """At t = 4, against the unbounded Poiseuille flow of the same width: between walls 1.2
    away (w 3) the vesicle moves 0.019 nearer the centreline and 0.034 farther along;
    between walls 4.2 away (w 6) the differences are below 0.005 (measured 0.0043, 0.0021)."""
    (tx, ty), (fx, fy) = _in_channel(3.0, True), _in_channel(3.0, False)
    assert 0.012 < fy - ty < 0.03 and 0.02 < tx - fx < 0.05
    (tx, ty), (fx, fy) = _in_channel(6.0, True), _in_channel(6.0, False)
    assert 0.0 < fy - ty < 0.005 and abs(tx - fx) < 0.005


def test_outlets_are_where_the_fluid_leaves():
    """A channel's outlet is its downstream end; a Couette cell, whose walls move along
    themselves, has none (their U . n is round-off, not outflow)."""
    from mcvesicle.engines.bim.run import _outlets
    from mcvesicle.walls import channel, couette

    walls, velocity = channel(2.0, 28.0, 0.5, points=320)
    outlet = _outlets(walls, velocity)
    assert outlet is not None and outlet[:, 0].min() > 14.0 - 2.0
    assert np.abs(outlet[:, 1]).max() < 2.0
    assert _outlets(*couette(3.0, 10.0, -0.7, points=640, inner_points=192)) is None
