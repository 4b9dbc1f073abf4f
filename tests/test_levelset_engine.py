"""The level-set engine as a whole: the surface force, the coupled step, and runs checked
against the boundary-integral engine (docs/levelset.md has the larger grids)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from mcvesicle.config import parse_config
from mcvesicle.engines.bim.run import run_bim
from mcvesicle.engines.levelset.contour import zero_contour
from mcvesicle.engines.levelset.coupling import coupled_step
from mcvesicle.engines.levelset.fluid import FlowSolver, Grid
from mcvesicle.engines.levelset.jet import NodeGrid
from mcvesicle.engines.levelset.reinit import ClosedCurve, distance_jet
from mcvesicle.engines.levelset.run import run_levelset
from mcvesicle.engines.levelset.surface_force import SurfaceForce, _far_sides, _signed_distance
from mcvesicle.errors import ConfigError
from mcvesicle.geometry import Curve
from mcvesicle.membrane import bending_energy


def levelset(physics: dict, numerics: dict | None = None, **tables: dict):
    data = {"engine": "levelset", "physics": {"capillary": 10.0, **physics},
            "initial": {"kind": "ellipse"}, "numerics": numerics or {}, **tables}
    return parse_config(data)


def circle_points(grid: Grid, n: int, radius: float = 1.0):
    t = 2 * np.pi * np.arange(n) / n
    return grid.width / 2 + radius * np.cos(t), radius * np.sin(t)


def test_surface_force_reads_back_with_its_adjoint_at_second_order():
    """<spread F, u>_grid = <F, read u>_membrane exactly; reading a smooth field is second
    order (the band average's O(eps^2)); the spread force integrates to the membrane's."""
    errors = []
    for cells in (32, 64, 128):
        grid = Grid(cells, cells, 8.0)
        n = max(16, 2 * round(np.pi / (2 * grid.h)))
        x, y = circle_points(grid, n)
        force = SurfaceForce.on(grid, x, y)
        xu, yu = grid.u_points
        xv, yv = grid.v_points
        u, v = np.sin(xu) + yu**2, (np.cos(yv) * xv)[1:-1]
        ux, uy = force.read(u, v)
        errors.append(max(np.max(np.abs(ux - (np.sin(x) + y**2))),
                          np.max(np.abs(uy - np.cos(y) * x))))
        rng = np.random.default_rng(cells)
        fx, fy = rng.standard_normal(n), rng.standard_normal(n)
        gu, gv = force.spread(fx, fy)
        grid_side = grid.h**2 * (np.sum(gu * u) + np.sum(gv * v))
        membrane_side = force.spacing * (np.dot(fx, ux) + np.dot(fy, uy))
        assert abs(grid_side - membrane_side) < 1e-12 * abs(membrane_side)
        total = grid.h**2 * np.sum(force.spread(np.ones(n), np.ones(n))[1])
        assert abs(total / (2 * np.pi) - 1) < 0.01  # the delta's quadrature on a curve
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 1.5), (errors, orders)


def test_cells_off_the_band_get_their_side_from_their_region():
    """The side of every cell off the surface force's band, decided once per connected
    region, is the winding number's, for a peanut whose inside the band cuts in two."""
    grid = Grid(128, 128, 8.0)
    n = 64
    t = 2 * np.pi * np.arange(n) / n
    r = 1.0 + 0.8 * np.cos(2 * t)  # a peanut: its waist (0.36) is narrower than the band
    x, y = 4.0 + 1.6 * r * np.cos(t), 0.9 * r * np.sin(t)
    curve = ClosedCurve(x, y)
    sample = curve.sample(8 * n)
    xc, yc = grid.centres
    reach = 3.5 * grid.h
    near = _signed_distance(curve, sample, xc.ravel(), yc.ravel(), reach)[0].reshape(xc.shape)
    side = _far_sides(sample, near, xc, yc)
    p = curve.evaluate(2 * np.pi * np.arange(16 * n) / (16 * n))[0]
    dx, dy = p[0][None] - xc.reshape(-1, 1), p[1][None] - yc.reshape(-1, 1)
    turn = np.angle((dx + 1j * dy) / np.roll(dx + 1j * dy, 1, axis=1)).sum(axis=1)
    inside = (np.abs(turn) > np.pi).reshape(xc.shape)  # winding number 1 or 0
    assert ndimage.label(~near & inside)[1] == 2  # the band cuts the inside in two
    assert np.array_equal(side[~near] < 0, inside[~near])
    assert np.all(side[near] == 1.0)


def test_circle_at_rest_has_spurious_velocities_falling_with_the_grid():
    """An exact circle at rest with uniform bending (Ca = 1): the flow it drives is spurious.
    The normal force is spread as a discrete gradient and its gradient part goes to the
    pressure at once (balanced force), so what is left is small and falls fast with the
    grid: maxima over eight steps 4.4e-4, 3.3e-5, 1.8e-6 at 32^2, 64^2, 128^2 (the
    unbalanced spreading gave 2.7e-2, 4.3e-3, 4.3e-4)."""
    peaks = []
    for cells in (32, 64, 128):
        grid = Grid(cells, cells, 8.0)
        nodes = NodeGrid(cells, cells, 8.0, -4.0)
        n = max(16, 2 * round(np.pi / (2 * grid.h)))
        jet = distance_jet(nodes, ClosedCurve(*circle_points(grid, 512)))
        flow = FlowSolver(grid, 1e-3, wall_speed=0.0)
        state, sigma, peak = flow.rest(), None, 0.0
        # The length target as the contour measures it: a circle cannot change its length
        # at fixed area, so any other target has no solution.
        length0 = float(Curve.from_points(*zero_contour(nodes, jet, n)).length)
        for _ in range(8):
            x, y = zero_contour(nodes, jet, n)
            result = coupled_step(flow, state, np.ones((cells, cells)), x, y, np.ones(n),
                                  np.zeros(n), 1.0, 1.0, length0, 0.02, sigma)
            assert result.converged
            state, sigma = result.flow, result.multiplier
            peak = max(peak, np.abs(state.u).max(), np.abs(state.v).max())
        peaks.append(peak)
    assert peaks[0] > peaks[1] > peaks[2]
    assert np.log2(peaks[0] / peaks[2]) / 2 > 3.0, peaks
    assert peaks[2] < 1e-5


def test_relaxed_viscous_solves_give_the_coupled_step_at_its_tolerance_for_less_work():
    """One coupled step of an ellipse in shear at 64^2, with GMRES asking its later viscous
    solves for less accuracy (the default) and with every solve to the viscous tolerance:
    the positions agree to the GMRES tolerance (measured 1.2e-10 apart), for fewer
    conjugate-gradient iterations (76 against 116; 0.54 of them per step over a 256^2 run,
    where GMRES takes more iterations)."""
    cells, n = 64, 26
    grid = Grid(cells, cells, 8.0)
    t = 2 * np.pi * np.arange(n) / n
    x, y = 4.0 + 1.3 * np.cos(t), 0.75 * np.sin(t)
    length0 = float(Curve.from_points(x, y).length)
    flow = FlowSolver(grid, 1e-3)
    made = {}
    for relax in (True, False):
        solvers = []

        def counted(mu, dt, solvers=solvers):
            solvers.append(FlowSolver.viscous_solver(flow, mu, dt))
            return solvers[-1]

        flow.viscous_solver = counted  # type: ignore[method-assign]
        result = coupled_step(flow, flow.undisturbed(), np.ones((cells, cells)), x, y,
                              np.ones(n), np.zeros(n), 0.1, 1.0, length0, 0.02, relax=relax)
        assert result.converged
        made[relax] = (result.positions, sum(s.iterations for s in solvers))
    gap = np.abs(made[True][0] - made[False][0]).max()
    assert gap < 1e-9 * np.linalg.norm(np.concatenate([x, y])), gap
    assert made[True][1] < 0.75 * made[False][1], (made[True][1], made[False][1])


def test_stiff_membrane_tank_treads_at_the_boundary_integral_rate():
    """Ca = 0.01, R_A = 0.99, dt = 0.02: the membrane's mean angular velocity agrees with the
    boundary-integral engine's (second order, dt 0.01) within 2 %. Measured: SBDF2 (the
    default) 0.8 % slow at dt 0.02 and 0.7 % at 0.01, the grid's error at 64^2; SBDF1 0.9 %
    fast at dt 0.02, its time error. With the whole displacement in the implicit bending it was
    half of it (the sliding points turn the frozen-geometry force: a torque of order dt/Ca;
    coupling.slide_remover)."""
    physics = {"reduced_area": 0.99, "capillary": 0.01}
    ds = run_levelset(levelset(physics, {"t_end": 1.0, "dt": 0.02}))
    assert ds.attrs["scheme"] == "SBDF2"
    ref = run_bim(parse_config({"engine": "bim", "physics": physics,
                                "initial": {"kind": "ellipse"},
                                "numerics": {"t_end": 1.0, "dt": 0.01}}))

    def rate(d):
        late = d["time"].values >= 0.4
        return np.polyfit(d["time"].values[late], d["material_phase"].values[late], 1)[0]

    assert ds.attrs["status"] == "complete"
    assert abs(rate(ds) / rate(ref) - 1) < 0.02, (rate(ds), rate(ref))


@pytest.mark.parametrize(("order", "rise"), [(1, 1e-6), (2, 5e-6)])
def test_relaxation_at_rest_never_increases_the_bending_energy(order, rise):
    """An ellipse of reduced area 0.8 between walls at rest relaxes: at 128^2 its bending
    energy falls by 12 % to t = 1, and area and length drift little. With SBDF1 it never
    increases by more than the precision of the contour it is computed from (1e-6 relative;
    measured 2.6e-7). BDF2 is not energy-decreasing step by step as backward Euler is: with
    SBDF2 it rises once, by 1.8e-6, at a reinitialisation (bound 5e-6, still 2e4 times below
    the fall). (At 64^2 the tips have a radius of two cells, and the low-pass of the
    interface at reinitialisation raises the energy by 3e-4 once.)"""
    cfg = levelset({"reduced_area": 0.8, "flow": "none", "capillary": 1.0},
                   {"t_end": 1.0, "dt": 0.05}, levelset={"cells": 128, "order": order})
    ds = run_levelset(cfg)
    assert ds.attrs["status"] == "complete"
    curve = Curve.from_points(ds["x"].values, ds["y"].values)
    energy = bending_energy(curve, ds["bending"].values, ds["spontaneous_curvature"].values)
    assert np.all(np.diff(energy) < rise * energy[0]), np.diff(energy)
    assert energy[-1] < 0.97 * energy[0]
    area0 = float(ds["area"][0])
    drift = np.sum(np.abs(ds["area_correction"].values)) / area0
    assert drift < 1e-3  # what the transport lost, before the correction put it back
    assert np.max(np.abs(ds["length"].values / ds["length"].values[0] - 1)) < 1e-3


def test_tank_treading_agrees_with_the_boundary_integral_engine():
    """R_A = 0.9, lambda = 1, Ca = 10: the steady inclination angle and deformation at 64^2
    in an 8 x 8 box against the boundary-integral engine (measured at t = 6: 0.0033 rad, 3e-4;
    most of the difference is the confinement by the walls, docs/levelset.md)."""
    cfg = levelset({"reduced_area": 0.9}, {"t_end": 4.0, "dt": 0.02},
                   levelset={"cells": 64, "fields_every": 100}, output={"save_every": 10})
    ds = run_levelset(cfg)
    ref = run_bim(parse_config({"engine": "bim", "physics": {"reduced_area": 0.9,
                                                              "capillary": 10.0},
                                "initial": {"kind": "ellipse"},
                                "numerics": {"t_end": 4.0, "dt": 0.01}}))
    assert ds.attrs["status"] == "complete" and ds.attrs["engine"] == "levelset"
    angle, ref_angle = float(ds["inclination_angle"][-1]), float(ref["inclination_angle"][-1])
    assert abs(angle - ref_angle) < 0.01, (angle, ref_angle)
    assert abs(float(ds["deformation"][-1]) - float(ref["deformation"][-1])) < 2e-3
    # the membrane tank-treads: its marked material point turns the right way
    assert float(ds["material_phase"][-1]) < float(ds["material_phase"][0]) - 0.5
    assert ds["level_set"].shape == (3, 65, 64) and ds["velocity_x"].shape == (3, 64, 64)
    assert np.isnan(ds["tension"].values[0]).all() and np.isfinite(ds["tension"].values[1:]).all()


def test_viscosity_contrast_lowers_the_angle_as_the_boundary_integral_engine_does():
    """R_A = 0.9, lambda = 3, Ca = 10, 64^2, t = 6: the angle falls from about 0.54 at
    lambda = 1 to the BIM's 0.352, within the engine's measured contrast error (+0.033 here;
    +0.023 on 128^2, first order at lambda = 2; docs/levelset.md)."""
    physics = {"reduced_area": 0.9, "viscosity_ratio": 3.0}
    ds = run_levelset(levelset(physics, {"t_end": 6.0, "dt": 0.02}, levelset={"cells": 64},
                               output={"save_every": 50}))
    ref = run_bim(parse_config({"engine": "bim", "physics": {**physics, "capillary": 10.0},
                                "initial": {"kind": "ellipse"},
                                "numerics": {"t_end": 6.0, "dt": 0.01}}))
    assert ds.attrs["status"] == "complete"
    angle, ref_angle = float(ds["inclination_angle"][-1]), float(ref["inclination_angle"][-1])
    assert abs(angle - ref_angle) < 0.04, (angle, ref_angle)
    assert abs(float(ds["deformation"][-1]) - float(ref["deformation"][-1])) < 1e-3


def test_second_order_membrane_step_converges_at_second_order_in_time():
    """The paper's Fig. 3a case (R_A 0.998, Ca 0.01, kappa_bar/C 0.8) at 64^2: the angle at
    t = 2. SBDF2 changes by 1.22e-3 and 2.9e-4 as dt halves from 0.04 to 0.01 (order 2.1),
    SBDF1 by 0.012 from dt 0.02 to 0.01 (order 1.0 with dt 0.04), and the two Richardson
    limits agree to 2e-4: both schemes converge to the same solution, SBDF2 far sooner."""
    paper = {"Q": 3.0, "C": 1.0, "lambda": 1.0, "eps": 0.01, "kappa_bar_over_C": 0.8, "M": 2}
    angle = {}
    for order, steps in ((2, (0.04, 0.02, 0.01)), (1, (0.02, 0.01))):
        for dt in steps:
            ds = run_levelset(parse_config({"engine": "levelset", "paper": paper,
                                            "numerics": {"dt": dt, "t_end": 2.0},
                                            "output": {"save_every": 50},
                                            "levelset": {"cells": 64, "order": order}}))
            assert ds.attrs["status"] == "complete" and ds.attrs["scheme"] == f"SBDF{order}"
            angle[order, dt] = float(ds["inclination_angle"][-1])
    coarse, fine = angle[2, 0.04] - angle[2, 0.02], angle[2, 0.02] - angle[2, 0.01]
    assert np.log2(coarse / fine) > 1.6, angle
    first = angle[1, 0.02] - angle[1, 0.01]
    assert abs(first) > 10 * abs(fine), angle
    limits = angle[1, 0.01] - first, angle[2, 0.01] - fine / 3  # Richardson, orders 1 and 2
    assert abs(limits[0] - limits[1]) < 1e-3, (angle, limits)


def test_a_vesicle_moved_by_whole_cells_is_the_same_run_moved():
    """Started two cells right of the middle, the vesicle is rolled back to it (an exact
    symmetry of the periodic box) and the run is the centred one moved by two cells: to
    1.2e-6 over ten steps, not to rounding. The two initial level sets differ in their last
    digits, which on the medial axis of the ellipse (where the distance has a kink) picks
    other closest points and changes the transported level set there by 1e-4; a roll off by
    a cell would differ by 0.1."""
    runs = [run_levelset(levelset({"reduced_area": 0.9}, {"t_end": 0.2, "dt": 0.02},
                                  initial={"kind": "ellipse", "center": [cx, 0.0]},
                                  levelset={"order": 2}))
            for cx in (0.0, 2 * 8.0 / 64)]
    assert runs[1].attrs["status"] == "complete"
    assert np.max(np.abs(runs[1]["x"].values - runs[0]["x"].values - 0.25)) < 1e-5
    assert np.max(np.abs(runs[1]["y"].values - runs[0]["y"].values)) < 1e-5
    assert np.max(np.abs(runs[1]["inclination_angle"].values
                         - runs[0]["inclination_angle"].values)) < 1e-5


def test_an_off_centre_vesicle_is_followed_across_the_periodic_boundary():
    """At y = 1 in the shear the vesicle drifts right at about the local speed 1 and
    reaches the periodic boundary of the 8-wide box near t = 2.7, where the run used to stop
    (area error 0.0145 at t = 2.66): the grid is rolled by whole cells to keep it in the
    middle, and its positions continue past the box."""
    ds = run_levelset(levelset({"reduced_area": 0.9}, {"t_end": 4.0, "dt": 0.02},
                               initial={"kind": "ellipse", "center": [0.0, 1.0]},
                               output={"save_every": 25}))
    assert ds.attrs["status"] == "complete"
    centroid = ds["x"].values.mean(axis=1)
    assert centroid[-1] > 8.0 and np.all(np.diff(centroid) > 0.4)  # 0.5 per frame at speed 1
    assert np.max(np.abs(ds["length"].values / ds["length"].values[0] - 1)) < 1e-3


@pytest.mark.parametrize("order", [1, 2])
def test_checkpoint_resume_is_bitwise(tmp_path, order):
    # Off the middle, so that the grid is rolled (recentred) while the run goes.
    cfg = levelset({"reduced_area": 0.9}, {"t_end": 0.3, "dt": 0.02, "checkpoint_every": 4},
                   membrane={"bending": [{"mode": 2, "amplitude": 0.2}]},
                   initial={"kind": "ellipse", "center": [0.0, 2.0]},
                   levelset={"reinit_every": 3, "order": order})
    reference = run_levelset(cfg)
    ckpt = tmp_path / "run.ckpt"

    class Killed(Exception):
        pass

    def kill(fraction: float) -> None:
        if fraction > 0.6:
            raise Killed

    with pytest.raises(Killed):
        run_levelset(cfg, progress=kill, checkpoint=ckpt)
    assert ckpt.is_file()
    resumed = run_levelset(cfg, checkpoint=ckpt, resume=True)
    for name in ("x", "y", "tension", "inclination_angle", "area_correction"):
        assert np.array_equal(resumed[name].values, reference[name].values, equal_nan=True)


@pytest.mark.parametrize(("change", "message"), [
    ({"numerics": {"points": 128}}, "numerics.points"),
    ({"physics": {"reduced_area": 0.9, "capillary": 1.0, "flow": "extensional"}},
     "physics.flow"),
    ({"levelset": {"box": [2.0, 8.0]}}, "levelset.box"),
    ({"levelset": {"box": [8.0, 5.1], "cells": 64}}, "levelset: box height"),
    ({"initial": {"center": [0.0, 3.0]}}, "initial.center"),
    ({"membrane": {"bending": [{"mode": 20, "amplitude": 0.1}]}}, "levelset.cells"),
    ({"levelset": {"order": 3}}, "levelset.order: Input should be 1 or 2"),
])
def test_bad_levelset_configurations_are_refused(change, message):
    data = {"engine": "levelset", "physics": {"reduced_area": 0.9, "capillary": 1.0}}
    for table, values in change.items():
        data[table] = {**data.get(table, {}), **values}
    with pytest.raises(ConfigError, match=message):
        parse_config(data)
