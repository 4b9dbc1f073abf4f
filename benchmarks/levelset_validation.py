"""The level-set engine against the boundary-integral engine: the numbers of docs/levelset.md.

Run: ``python benchmarks/levelset_validation.py [OUT_DIR] [--only NAME ...]`` (about eight
hours on one core, most of it the 256^2 runs and the long runs of the tumbling study).
Every run is written to OUT_DIR (default ``levelset_validation``) as a trajectory and
skipped when it is there already with the same configuration, and checkpoints as it goes,
so an interrupted run of this script continues where it stopped. The tests in
tests/test_levelset_engine.py assert bounds on the same quantities at 64^2.
"""

from __future__ import annotations

import hashlib
import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr
from threadpoolctl import threadpool_limits

from mcvesicle.config import parse_config
from mcvesicle.geometry import Curve
from mcvesicle.io import read_trajectory, write_trajectory
from mcvesicle.membrane import bending_energy
from mcvesicle.regimes import classify, flip_or_settle
from mcvesicle.simulate import run

OUT = Path(sys.argv[1]) if len(sys.argv) > 1 and not sys.argv[1].startswith("--") else Path(
    "levelset_validation")
ONLY = sys.argv[sys.argv.index("--only") + 1:] if "--only" in sys.argv else None


def config(engine: str, physics: dict, numerics: dict, **tables: dict):
    data = {"engine": engine, "physics": {"capillary": 10.0, **physics},
            "initial": {"kind": "ellipse"}, "numerics": numerics, **tables}
    if engine == "bim":
        data["numerics"] = {"points": 64, "dt": 0.01, **{k: v for k, v in numerics.items()
                                                          if k != "dt"}}
    return parse_config(data)


def simulate(name: str, cfg) -> tuple[xr.Dataset, float]:
    """The run's trajectory (from OUT if it is there with the same configuration, so a run
    of an older default is redone) and its wall time in seconds (of its last part, if it
    was resumed). A run checkpoints as it goes, under a name that depends on its
    configuration: a killed run continues, a changed one starts anew."""
    path = OUT / f"{name}.nc"
    if not path.is_file() or read_trajectory(path).attrs["config"] != cfg.to_toml():
        key = hashlib.sha1(cfg.to_toml().encode()).hexdigest()[:12]
        checkpoint = OUT / f"{name}.{key}.ckpt"
        start = time.perf_counter()
        ds = run(cfg, checkpoint=checkpoint, resume=True)
        ds.attrs["wall_time"] = time.perf_counter() - start
        write_trajectory(ds, path)
        checkpoint.unlink(missing_ok=True)
    ds = read_trajectory(path)
    return ds, float(ds.attrs["wall_time"])


def steady(ds: xr.Dataset) -> tuple[float, float]:
    return float(ds["inclination_angle"][-1]), float(ds["deformation"][-1])


def viscous_solver() -> None:
    print("## Viscous solve: CG iterations to 1e-10 and seconds, a disc of viscosity lambda "
          "(radius 1) in the 8 x 8 box, Re/dt = 0.05")
    from mcvesicle.engines.levelset.fluid import Grid, ViscousSolver

    for cells in (64, 128, 256):
        grid = Grid(cells, cells, 8.0)
        xc, yc = grid.centres
        for lam in (1.0, 2.0, 4.0, 10.0):
            mu = np.where((xc - 4) ** 2 + yc**2 < 1, lam, 1.0)
            row = []
            for kind in ("fft", "amg"):
                solver = ViscousSolver(grid, mu, 0.05, preconditioner=kind)
                rng = np.random.default_rng(0)
                start = time.perf_counter()
                solver.solve(rng.standard_normal((cells, cells)),
                             rng.standard_normal((cells - 1, cells)), -4.0, 4.0,
                             (np.zeros((cells, cells)), np.zeros((cells - 1, cells))))
                row.append(f"{kind} {solver.iterations} ({time.perf_counter() - start:.3f} s)")
            print(f"  {cells}^2, lambda {lam:g}: " + ", ".join(row))


def tank_treading() -> None:
    print("## Tank-treading, lambda 1, Ca 10, t_end 6 (dt 0.02), against the BIM (N 64)")
    for ra in (0.9, 0.8):
        ref, _ = simulate(f"bim_ra{ra}", config("bim", {"reduced_area": ra}, {"t_end": 6.0}))
        phi_ref, d_ref = steady(ref)
        print(f"R_A {ra}: BIM angle {phi_ref:.5f}, D {d_ref:.5f}")
        box8 = []
        for cells, box in ((64, 8.0), (128, 8.0), (256, 8.0), (128, 16.0), (256, 16.0)):
            ds, wall = simulate(
                f"tt_ra{ra}_n{cells}_box{box:g}",
                config("levelset", {"reduced_area": ra}, {"t_end": 6.0, "dt": 0.02},
                       levelset={"cells": cells, "box": [box, box]}, output={"save_every": 5}))
            phi, d = steady(ds)
            h = box / cells
            if box == 8.0:
                box8.append(phi)
            drift = float(np.abs(ds["length"][-1] / ds["length"][0] - 1))
            print(f"  box {box:g}, {cells}^2 (h {h:.4f}): angle {phi:.5f} (BIM "
                  f"{phi - phi_ref:+.5f}), D {d:.5f} ({d - d_ref:+.5f}), length drift {drift:.1e}, "
                  f"{wall / 300:.2f} s per step")
        if len(box8) == 3:
            ratio = (box8[0] - box8[1]) / (box8[1] - box8[2])
            limit = box8[2] + (box8[2] - box8[1]) / (ratio - 1)
            print(f"  box 8: grid convergence order {np.log2(abs(ratio)):.2f}, extrapolated "
                  f"angle {limit:.5f} (BIM {limit - phi_ref:+.5f}: the confinement)")


def time_step() -> None:
    print("## Time step, R_A 0.9, 64^2, box 8, t_end 6")
    angles = []
    for dt in (0.04, 0.02, 0.01):
        ds, _ = simulate(f"dt_ra0.9_{dt:g}" if dt != 0.02 else "tt_ra0.9_n64_box8",
                         config("levelset", {"reduced_area": 0.9}, {"t_end": 6.0, "dt": dt},
                                levelset={"cells": 64, "box": [8.0, 8.0]},
                                output={"save_every": 5}))
        angles.append(steady(ds)[0])
        print(f"  dt {dt:g}: angle {angles[-1]:.6f}")
    # The differences do not fall like a power of dt: the semi-Lagrangian transport adds an
    # interpolation error every step, O(h^4 / dt) per unit time, against the scheme's O(dt).
    print(f"  differences from dt 0.02: {angles[0] - angles[1]:+.2e} (dt 0.04), "
          f"{angles[2] - angles[1]:+.2e} (dt 0.01) rad")
    fine = [steady(simulate(name, config("levelset", {"reduced_area": 0.9},
                                         {"t_end": 6.0, "dt": dt},
                                         levelset={"cells": 128, "box": [8.0, 8.0]},
                                         output={"save_every": 5}))[0])[0]
            for name, dt in (("tt_ra0.9_n128_box8", 0.02), ("dt_ra0.9_n128_0.01", 0.01))]
    print(f"  128^2: dt 0.02 angle {fine[0]:.6f}, dt 0.01 {fine[1]:.6f}, difference "
          f"{fine[1] - fine[0]:+.2e} rad")


def reynolds() -> None:
    print("## Finite Reynolds number, R_A 0.9, lambda 1, 128^2, box 8")
    for re in (1e-3, 0.1, 1.0):
        name = "tt_ra0.9_n128_box8" if re == 1e-3 else f"re{re:g}_ra0.9_n128"
        ds, _ = simulate(name, config("levelset", {"reduced_area": 0.9},
                                      {"t_end": 6.0, "dt": 0.02},
                                      levelset={"cells": 128, "reynolds": re},
                                      output={"save_every": 5}))
        phi, d = steady(ds)
        late = np.interp(5.0, ds["time"].values, ds["inclination_angle"].values)
        print(f"  Re {re:g}: angle {phi:.5f} (changed by {phi - late:+.1e} since t = 5), "
              f"D {d:.5f}")


def relaxation() -> None:
    print("## Relaxation at rest, R_A 0.8 ellipse, Ca 1, 128^2, dt 0.05, to t = 20")
    ds, wall = simulate("relax_ra0.8_n128", config(
        "levelset", {"reduced_area": 0.8, "flow": "none", "capillary": 1.0},
        {"t_end": 20.0, "dt": 0.05}, levelset={"cells": 128}, output={"save_every": 4}))
    curve = Curve.from_points(ds["x"].values, ds["y"].values)
    energy = bending_energy(curve, ds["bending"].values, ds["spontaneous_curvature"].values)
    rise = float(np.max(np.diff(energy)) / energy[0])
    lost = float(np.sum(np.abs(ds["area_correction"].values)) / float(ds["area"][0]))
    drift = float(np.max(np.abs(ds["length"].values / ds["length"].values[0] - 1)))
    print(f"  energy {energy[0]:.5f} -> {energy[-1]:.5f}; largest rise between frames "
          f"{rise:+.1e} relative; area lost by the transport and restored {lost:.1e}; "
          f"length drift {drift:.1e}; {wall:.0f} s ({wall / 400:.2f} s per step)")


def contrast() -> None:
    print("## Viscosity contrast, R_A 0.9, Ca 10, t_end 6")
    for lam in (2.0, 3.0):
        physics = {"reduced_area": 0.9, "viscosity_ratio": lam}
        ref, _ = simulate(f"bim_ra0.9_lam{lam:g}", config("bim", physics, {"t_end": 6.0}))
        for cells, box in ((64, 8.0), (128, 8.0), (128, 16.0)):
            suffix = "" if box == 8.0 else f"_box{box:g}"
            ds, _ = simulate(f"lam_ra0.9_{lam:g}_n{cells}{suffix}", config(
                "levelset", physics, {"t_end": 6.0, "dt": 0.02}, output={"save_every": 10},
                levelset={"cells": cells, "box": [box, box]}))
            print(f"  lambda {lam:g}, {cells}^2, box {box:g}: angle {steady(ds)[0]:.4f} (BIM "
                  f"{steady(ref)[0]:.4f}, {steady(ds)[0] - steady(ref)[0]:+.4f}), status "
                  f"{ds.attrs['status']}")


def tumbling() -> None:
    print("## Tumbling threshold in lambda, R_A 0.8, Ca 10, t_end 40 (the BIM 120, the 16 x 16 "
          "box 80)")
    histories = {}
    # Near the threshold the angle falls for a long time before a flip (the BIM at lambda
    # 4.5 flips near t = 70), so the BIM, which is cheap, runs to t = 120.
    for engine, lams, extra, suffix, t_end in (
            ("bim", (4.0, 4.25, 4.5, 4.75, 5.0), {}, "_t120", 120.0),
            ("levelset", (4.0, 4.5, 5.0, 5.5, 6.0), {"levelset": {"cells": 128}}, "_n128", 40.0),
            # the walls twice as far, at the spacing of 128^2 in the 8 x 8 box, and past
            # the BIM's flip at lambda 4.5 (t = 71)
            ("levelset", (5.0,), {"levelset": {"cells": 256, "box": [16.0, 16.0]}},
             "_n256_box16_t80", 80.0)):
        for lam in lams:
            name = f"lam_{engine}_{lam:g}{suffix}"
            ds, _ = simulate(name, config(
                engine, {"reduced_area": 0.8, "viscosity_ratio": lam},
                {"t_end": t_end, "dt": 0.02}, output={"save_every": 10}, **extra))
            # A uniform membrane either tank-treads (the angle settles) or tumbles (it
            # passes -pi/2); an angle still moving at the end decides neither.
            t, phi = ds["time"].values, ds["inclination_angle"].values
            motion, value = flip_or_settle(t, phi)
            said = {"tumbling": f"tumbles (first at t = {value:.0f})",
                    "tank-treading": "tank-treads",
                    "unsettled": f"undecided (the angle moved by {value:+.4f} over the last 5)"}
            motion = ("stopped before a flip" if motion != "tumbling"
                      and ds.attrs["status"] != "complete" else said[motion])
            print(f"  {engine}{suffix}, lambda {lam:g}: {motion}, final angle "
                  f"{phi[-1]:.4f}, status {ds.attrs['status']}")
            histories[name] = ds
    # Without the walls of the 8 x 8 box, lambda 5 of the level set against 4.5 of the BIM.
    times = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0)
    for name in ("lam_levelset_5_n256_box16_t80", "lam_bim_4.5_t120"):
        ds = histories[name]
        angles = np.interp(times, ds["time"].values, ds["inclination_angle"].values)
        print(f"  {name}: angle at t = " + ", ".join(f"{t:g}" for t in times) + ": "
              + ", ".join(f"{a:.3f}" for a in angles))


def rotation_rate(ds: xr.Dataset) -> float:
    """Mean angular velocity of the marked material point over the run (least squares)."""
    return float(np.polyfit(ds["time"].values, ds["material_phase"].values, 1)[0])


def figures() -> None:
    print("## The paper's Fig. 3a (eps 0.01, Q 3, C 1, M 2) and Fig. 6 (eps 0.1, M 4) cases")
    cases = (("fig3a_k0.8", {"eps": 0.01, "kappa_bar_over_C": 0.8, "M": 2}, 4 * np.pi, {}),
             ("fig3a_k1.2", {"eps": 0.01, "kappa_bar_over_C": 1.2, "M": 2}, 4 * np.pi, {}),
             ("fig6_m4", {"eps": 0.1, "kappa_bar_over_C": 2.0, "M": 4}, 20.0,
              {"initial": {"kind": "ellipse"}}))
    for name, paper, t_end, extra in cases:
        paper = {"Q": 3.0, "C": 1.0, "lambda": 1.0, **paper}
        ref, _ = simulate(f"bim_{name}", parse_config({
            "engine": "bim", "paper": paper, "output": {"save_every": 2},
            "numerics": {"points": 64, "dt": 0.01, "t_end": t_end}, **extra}))
        s = classify(ref["time"].values, ref["inclination_angle"].values, discard=0.1)
        late = ref["time"].values > 4.0
        phi = ref["inclination_angle"].values[late]
        print(f"{name}: BIM {s.regime}, period {s.period:.2f}, angle {phi.min():.3f} to "
              f"{phi.max():.3f} for t > 4, membrane rotation rate {rotation_rate(ref):.4f}")
        # In the swinging case the walls are tested too: boxes 16 and 32 at the spacing
        # h 0.125 of 64^2 in the 8 x 8 box (the time step: the scheme study); in the
        # tumbling cases the phase with SBDF1, and in Fig. 6 its dependence on the time
        # step and the walls.
        grids = [(64, 8.0, 0.02, 2), (128, 8.0, 0.02, 2)]
        grids += ([(128, 16.0, 0.02, 2), (256, 32.0, 0.02, 2)] if name == "fig3a_k0.8"
                  else [(64, 8.0, 0.02, 1)])
        if name == "fig6_m4":
            grids += [(64, 8.0, 0.01, 2), (64, 8.0, 0.01, 1), (128, 16.0, 0.02, 2)]
        for cells, box, dt, order in grids:
            ds, wall = simulate(f"{name}_n{cells}" + ("" if box == 8.0 else f"_box{box:g}")
                                + ("" if dt == 0.02 else f"_dt{dt:g}")
                                + ("" if order == 2 else "_o1"), parse_config({
                "engine": "levelset", "paper": paper, "output": {"save_every": 1},
                "numerics": {"dt": dt, "t_end": t_end},
                "levelset": {"cells": cells, "box": [box, box], "order": order}, **extra}))
            t = ds["time"].values
            late = t > 4.0  # the swings after the start-up
            ref_phi = np.interp(t, ref["time"].values, ref["inclination_angle"].values)
            rms = float(np.sqrt(np.mean((ds["inclination_angle"].values - ref_phi) ** 2)))
            s = classify(t, ds["inclination_angle"].values, discard=0.1)
            phi = ds["inclination_angle"].values[late]
            print(f"  {cells}^2, box {box:g}, dt {dt:g}, SBDF{order}: {s.regime}, period "
                  f"{s.period:.2f}, angle {phi.min():.3f} to {phi.max():.3f} for t > 4, "
                  f"RMS difference from the BIM {rms:.3f} rad, "
                  f"membrane rotation rate {rotation_rate(ds):.4f}, status "
                  f"{ds.attrs['status']}, {wall:.0f} s")


def confinement() -> None:
    print("## The walls and the viscosity contrast, R_A 0.9, Ca 10, t_end 6: box 8, 16, 32 at "
          "fixed spacing")
    for lam in (1.0, 2.0, 3.0):
        physics = {"reduced_area": 0.9, "viscosity_ratio": lam}
        name = "bim_ra0.9" if lam == 1.0 else f"bim_ra0.9_lam{lam:g}"
        ref, _ = simulate(name, config("bim", physics, {"t_end": 6.0}))
        phi_ref = steady(ref)[0]
        errors = []
        for h in (0.125, 0.0625):
            angles = []
            for box in (8.0, 16.0, 32.0)[:3 if h == 0.125 else 2]:  # at most 256^2
                cells = round(box / h)
                # lambda 1 shares its runs with tank_treading, the others with contrast.
                if lam == 1.0:
                    name = f"tt_ra0.9_n{cells}_box{box:g}"
                    output = {"save_every": 5}
                else:
                    name = f"lam_ra0.9_{lam:g}_n{cells}" + ("" if box == 8.0 else f"_box{box:g}")
                    output = {"save_every": 10}
                ds, wall = simulate(name, config(
                    "levelset", physics, {"t_end": 6.0, "dt": 0.02}, output=output,
                    levelset={"cells": cells, "box": [box, box]}))
                angles.append(steady(ds)[0])
                print(f"  lambda {lam:g}, h {h:g}, box {box:g} ({cells}^2): angle "
                      f"{angles[-1]:.5f} (BIM {angles[-1] - phi_ref:+.5f}), {wall:.0f} s")
            if h == 0.125:
                # phi(W) = phi_inf + c W^-p from three boxes in ratio 2 (Richardson in W),
                # and the share of the walls' effect left at box 16. Without a decaying
                # trend the walls' effect is below the differences, and box 32 is taken.
                ratio = (angles[0] - angles[1]) / (angles[1] - angles[2])
                limit = angles[2] + (angles[2] - angles[1]) / (ratio - 1) if ratio > 1 else (
                    angles[2])
                left = (limit - angles[1]) / (angles[1] - angles[0]) if ratio > 1 else 0.0
                trend = f"W^-{np.log2(ratio):.2f}" if ratio > 1 else "no trend"
                print(f"  lambda {lam:g}, h {h:g}: box 8 -> 16 -> 32 differences "
                      f"{angles[1] - angles[0]:+.5f}, {angles[2] - angles[1]:+.5f} ({trend}); "
                      f"unbounded angle {limit:.5f} (BIM {limit - phi_ref:+.5f})")
            else:
                # The same share left at box 16 as at h 0.125 (the walls' effect is smooth
                # in h): the unbounded angle at this spacing.
                limit = angles[1] + left * (angles[1] - angles[0])
                print(f"  lambda {lam:g}, h {h:g}: unbounded angle about {limit:.5f} (BIM "
                      f"{limit - phi_ref:+.5f})")
            errors.append(limit - phi_ref)
        print(f"  lambda {lam:g}: error of the unbounded angle falls by {errors[0] / errors[1]:.2f}"
              f" as h halves (order {np.log2(abs(errors[0] / errors[1])):.2f})")


def scheme() -> None:
    print("## The SBDF2 membrane step (levelset.order = 2) against SBDF1, 64^2, box 8")
    paper = {"Q": 3.0, "C": 1.0, "lambda": 1.0, "eps": 0.01, "kappa_bar_over_C": 0.8, "M": 2}
    for order, dt in ((1, 0.02), (2, 0.02), (2, 0.01), (2, 0.005)):
        # SBDF2 at dt 0.02 is the figures study's run
        ds, wall = simulate("fig3a_k0.8_n64" + ("" if dt == 0.02 else f"_dt{dt:g}")
                            + ("_o1" if order == 1 else ""), parse_config({
            "engine": "levelset", "paper": paper, "output": {"save_every": 1},
            "numerics": {"dt": dt, "t_end": 4 * np.pi},
            "levelset": {"cells": 64, "order": order}}))
        phi = ds["inclination_angle"].values[ds["time"].values > 4.0]
        print(f"  Fig. 3a, SBDF{order}, dt {dt:g}: swing {np.ptp(phi):.3f} ({phi.min():.3f} to "
              f"{phi.max():.3f}) for t > 4, membrane rotation rate {rotation_rate(ds):.4f}, "
              f"status {ds.attrs['status']}, {wall:.0f} s")
    steps = (0.04, 0.02, 0.01, 0.005)
    finer = (0.02, 0.01, 0.005, 0.0025)
    # The order in time, also at finite Re (the flow's inertia is BDF2 in SBDF2 too)
    for re, order, dts in ((1e-3, 1, steps), (1e-3, 2, steps), (0.1, 1, finer),
                           (0.1, 2, steps), (1.0, 1, finer), (1.0, 2, (*steps, 0.0025))):
        suffix = "" if re == 1e-3 else f"_re{re:g}"
        angles = [float(simulate(f"fig3a_k0.8_n64_t2{suffix}_o{order}_dt{dt:g}", parse_config({
            "engine": "levelset", "paper": paper, "output": {"save_every": 50},
            "numerics": {"dt": dt, "t_end": 2.0},
            "levelset": {"cells": 64, "order": order, "reynolds": re}}))[0][
                "inclination_angle"][-1]) for dt in dts]
        changes = np.diff(angles)
        print(f"  Fig. 3a, Re {re:g}, SBDF{order}: angle at t = 2 for dt {dts[0]:g} ... "
              f"{dts[-1]:g}: " + ", ".join(f"{a:.6f}" for a in angles) + "; changes "
              + ", ".join(f"{c:+.2e}" for c in changes) + "; orders "
              + ", ".join(f"{o:.2f}" for o in np.log2(np.abs(changes[:-1] / changes[1:]))))
    for order in (1, 2):
        angles = [steady(simulate(f"ca0.1_ra0.9_n64_o{order}_dt{dt:g}", config(
            "levelset", {"reduced_area": 0.9, "capillary": 0.1}, {"t_end": 6.0, "dt": dt},
            output={"save_every": 10}, levelset={"order": order}))[0])[0] for dt in steps]
        print(f"  R_A 0.9, Ca 0.1, SBDF{order}: angle at t = 6 for dt 0.04 ... 0.005: "
              + ", ".join(f"{a:.5f}" for a in angles))
    ref, _ = simulate("bim_ca0.1_ra0.9", config("bim", {"reduced_area": 0.9, "capillary": 0.1},
                                                {"t_end": 6.0}))
    print(f"  R_A 0.9, Ca 0.1, BIM: {steady(ref)[0]:.5f}")
    # The stiff tank-treading of test_stiff_membrane_tank_treads_at_the_boundary_integral_rate
    physics = {"reduced_area": 0.99, "capillary": 0.01}
    ref, _ = simulate("bim_ca0.01_ra0.99", config("bim", physics, {"t_end": 1.0}))

    def rate(d: xr.Dataset) -> float:
        late = d["time"].values >= 0.4
        return float(np.polyfit(d["time"].values[late], d["material_phase"].values[late], 1)[0])

    for order, dt in ((1, 0.02), (1, 0.01), (2, 0.02), (2, 0.01)):
        ds, _ = simulate(f"ca0.01_ra0.99_n64_o{order}_dt{dt:g}", config(
            "levelset", physics, {"t_end": 1.0, "dt": dt}, levelset={"order": order}))
        print(f"  R_A 0.99, Ca 0.01, SBDF{order}, dt {dt:g}: membrane rotation rate "
              f"{rate(ds):.4f} (BIM {rate(ref):.4f}, {100 * (rate(ds) / rate(ref) - 1):+.1f} %)")
    # The relaxation of test_relaxation_at_rest_never_increases_the_bending_energy
    for order in (1, 2):
        ds, _ = simulate(f"relax_ra0.8_n128_t1_o{order}", config(
            "levelset", {"reduced_area": 0.8, "flow": "none", "capillary": 1.0},
            {"t_end": 1.0, "dt": 0.05}, levelset={"cells": 128, "order": order}))
        curve = Curve.from_points(ds["x"].values, ds["y"].values)
        energy = bending_energy(curve, ds["bending"].values, ds["spontaneous_curvature"].values)
        rises = np.diff(energy) / energy[0]
        print(f"  relaxation R_A 0.8, Ca 1, 128^2, dt 0.05, SBDF{order}: energy {energy[0]:.5f} "
              f"-> {energy[-1]:.5f}; largest rise {rises.max():+.1e} relative, after frame "
              f"{int(np.argmax(rises))} (the level set is reinitialised every 10 steps)")
    # High lambda at R_A 0.8, 128^2: the tumbling study's run at lambda 6 with SBDF1
    ds, wall = simulate("lam_levelset_6_n128_o1", config(
        "levelset", {"reduced_area": 0.8, "viscosity_ratio": 6.0},
        {"t_end": 40.0, "dt": 0.02}, output={"save_every": 10},
        levelset={"cells": 128, "order": 1}))
    t, phi = ds["time"].values, ds["inclination_angle"].values
    motion, value = flip_or_settle(t, phi)
    print(f"  R_A 0.8, lambda 6, 128^2, SBDF1: {motion} ({value:.4g}), final angle "
          f"{phi[-1]:.4f}, status {ds.attrs['status']} at t = {t[-1]:.1f}, {wall:.0f} s")


STUDIES = {"viscous_solver": viscous_solver, "tank_treading": tank_treading,
           "time_step": time_step, "reynolds": reynolds,
           "relaxation": relaxation, "figures": figures, "contrast": contrast,
           "tumbling": tumbling, "confinement": confinement, "scheme": scheme}

if __name__ == "__main__":
    OUT.mkdir(parents=True, exist_ok=True)
    with threadpool_limits(1):
        for name, study in STUDIES.items():
            if ONLY is None or name in ONLY:
                study()
