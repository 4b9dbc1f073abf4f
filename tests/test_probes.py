"""The flow at fixed points: layer potentials' velocity and pressure against exact flows."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import quad

from mcvesicle.config import parse_config
from mcvesicle.geometry import Curve
from mcvesicle.probes import layer_flow
from mcvesicle.simulate import run

X, Y = sp.symbols("x y", real=True)


def _laplacian(g: sp.Expr) -> sp.Expr:
    return sp.diff(g, X, 2) + sp.diff(g, Y, 2)


def test_pressure_kernels_go_with_the_velocity_kernels():
    """grad p = laplacian u and div u = 0 for the Stokeslet and the stresslet kernels of
    mcvesicle.stokes with the pressures of mcvesicle.probes (r = (x, y), any f, q, n)."""
    fx, fy, qx, qy, nx, ny = sp.symbols("f_x f_y q_x q_y n_x n_y", real=True)
    r2 = X**2 + Y**2
    rf, rq, rn = X * fx + Y * fy, X * qx + Y * qy, X * nx + Y * ny
    pairs = [
        ([(-sp.log(r2) / 2 * fx + X * rf / r2) / (4 * sp.pi),
          (-sp.log(r2) / 2 * fy + Y * rf / r2) / (4 * sp.pi)], rf / r2 / (2 * sp.pi)),
        ([rn * X * rq / r2**2 / sp.pi, rn * Y * rq / r2**2 / sp.pi],
         (-(qx * nx + qy * ny) / r2 + 2 * rq * rn / r2**2) / sp.pi),
    ]
    for (u, v), p in pairs:
        assert sp.simplify(_laplacian(u) - sp.diff(p, X)) == 0
        assert sp.simplify(_laplacian(v) - sp.diff(p, Y)) == 0
        assert sp.simplify(sp.diff(u, X) + sp.diff(v, Y)) == 0


def _circle(n: int, a: float = 1.0, centre=(0.3, -0.2)) -> Curve:
    t = 2 * np.pi * np.arange(n) / n
    return Curve.from_points(centre[0] + a * np.cos(t), centre[1] + a * np.sin(t))


def _points_at(curve: Curve, distances: np.ndarray, centre=(0.3, -0.2)) -> np.ndarray:
    """Points at the given distances outside the unit circle, at angles between nodes."""
    angle = 2 * np.pi * (np.arange(distances.size) * 0.37 + 0.21) / curve.n_points
    r = 1.0 + distances
    return np.stack([centre[0] + r * np.cos(angle), centre[1] + r * np.sin(angle)], axis=-1)


# distances from the membrane, in node spacings h = 2 pi / 32 and beyond
SPACING = 2 * np.pi / 32
DISTANCES = np.concatenate([SPACING * np.geomspace(0.01, 10.0, 13), [3.0, 10.0, 100.0]])


def test_uniform_force_on_a_circle():
    """A uniform force density f0 on a circle of radius a: outside, the Stokeslet of
    F = 2 pi a f0 at the centre plus (a^2 / 4) times its Laplacian (the mean over a circle
    of a biharmonic function), and the Stokeslet's pressure F . r / (2 pi rho^2) (harmonic:
    its mean is its centre value)."""
    curve = _circle(32)
    f0 = np.array([0.7, -1.3])
    force = np.concatenate([np.full(32, f0[0]), np.full(32, f0[1])])
    pts = _points_at(curve, DISTANCES)
    velocity, pressure = layer_flow(curve, force[None], None, pts)
    big_f = 2 * np.pi * f0
    r = pts - np.array([0.3, -0.2])
    rho2 = (r**2).sum(axis=-1)
    rf = r @ big_f
    stokeslet = (-0.5 * np.log(rho2)[:, None] * big_f + r * (rf / rho2)[:, None]) / (4 * np.pi)
    dipole = (big_f / rho2[:, None] - 2 * r * (rf / rho2**2)[:, None]) / (8 * np.pi)
    assert np.abs(velocity - (stokeslet + dipole)).max() < 1e-12
    assert np.abs(pressure - rf / (2 * np.pi * rho2)).max() < 1e-12


def _cylinder_in_shear():
    """The freely rotating cylinder of radius 1 in u_inf = (y, 0): stream function, velocity
    and pressure (grad p = laplacian u solved by p = -4 x y / r^4), and the force density
    f = (sigma_in - sigma_out) n on r = 1 (rigid rotation inside: sigma_in = 0)."""
    r2 = X**2 + Y**2
    psi = r2 / 4 - (X**2 - Y**2) / r2 * (r2 - 2 + 1 / r2) / 4
    u, v = sp.diff(psi, Y), -sp.diff(psi, X)
    p = -4 * X * Y / r2**2
    assert sp.simplify(_laplacian(u) - sp.diff(p, X)) == 0
    assert sp.simplify(_laplacian(v) - sp.diff(p, Y)) == 0
    exx, exy, eyy = 2 * sp.diff(u, X), sp.diff(u, Y) + sp.diff(v, X), 2 * sp.diff(v, Y)
    nx, ny = X, Y  # on r = 1
    fx = -(-p * nx + exx * nx + exy * ny)
    fy = -(-p * ny + exy * nx + eyy * ny)
    return [sp.lambdify((X, Y), e, "numpy") for e in (u, v, p, fx, fy)]


@pytest.mark.parametrize("viscosity_ratio", [1.0, 4.0])
def test_circle_in_shear(viscosity_ratio):
    """The exterior flow of a circular membrane turning rigidly in shear: u_inf + S[f]; the
    double layer of its rigid-body velocity, weighted 1 - lambda, adds nothing outside."""
    u, v, p, fx, fy = _cylinder_in_shear()
    n = 32
    curve = _circle(n, centre=(0.0, 0.0))
    x, y = curve.x, curve.y
    force = np.concatenate([fx(x, y), fy(x, y)])
    rigid = np.concatenate([0.5 * y, -0.5 * x])  # angular velocity -1/2
    pts = _points_at(curve, DISTANCES, centre=(0.0, 0.0))
    velocity, pressure = layer_flow(curve, force[None], (1.0 - viscosity_ratio) * rigid[None],
                                    pts)
    velocity[:, 0] += pts[:, 1]  # u_inf = (y, 0), p_inf = 0
    exact = np.stack([u(pts[:, 0], pts[:, 1]), v(pts[:, 0], pts[:, 1])], axis=-1)
    # round-off, raised by the pressure kernel's 1 / rho^2 at a hundredth of a spacing
    assert np.abs(velocity - exact).max() < 1e-11
    assert np.abs(pressure - p(pts[:, 0], pts[:, 1])).max() < 1e-10


def test_double_layer_pressure_against_adaptive_quadrature():
    """P_D and D of a smooth non-rigid density on an ellipse, against scipy's adaptive
    quadrature of the integrals, from a hundredth of a spacing to far."""
    n = 48
    t = 2 * np.pi * np.arange(n) / n
    a, b = 1.4, 0.7

    def shape(s):
        return np.array([a * np.cos(s), b * np.sin(s)]), np.array([-a * np.sin(s), b * np.cos(s)])

    def density(s):
        return np.array([np.cos(2 * s) + 0.3, np.sin(s) - 0.5 * np.cos(3 * s)])

    curve = Curve.from_points(a * np.cos(t), b * np.sin(t))
    q = np.concatenate(density(t))
    spacing = float(curve.speed.max()) * 2 * np.pi / n
    pts = np.array([[0.0, b + d] for d in spacing * np.array([0.01, 0.1, 1.0, 10.0])])
    velocity, pressure = layer_flow(curve, np.zeros(2 * n)[None], q[None], pts)

    def integrands(s, point):
        y, dy = shape(s)
        r = point - y
        rho2 = r @ r
        qs = density(s)
        normal_ds = np.array([dy[1], -dy[0]])
        u = (r @ normal_ds) * r * (r @ qs) / rho2**2 / np.pi
        pd = (-(qs @ normal_ds) / rho2 + 2 * (r @ qs) * (r @ normal_ds) / rho2**2) / np.pi
        return u[0], u[1], pd

    for point, vel, pres in zip(pts, velocity, pressure, strict=True):
        ref = [quad(lambda s, c=c, at=point: integrands(s, at)[c], 0, 2 * np.pi, limit=500,
                    points=[np.pi / 2], epsabs=1e-12, epsrel=1e-12)[0] for c in range(3)]
        assert np.abs(vel - ref[:2]).max() < 1e-9 * max(1.0, np.abs(ref[:2]).max())
        assert abs(pres - ref[2]) < 1e-9 * max(1.0, abs(ref[2]))


def test_points_inside_a_membrane_are_nan():
    curve = _circle(32)
    velocity, pressure = layer_flow(curve, np.ones(64)[None], None, [[0.3, -0.2], [5.0, 5.0]])
    assert np.isnan(pressure[0]) and np.isnan(velocity[0]).all()
    assert np.isfinite(pressure[1]) and np.isfinite(velocity[1]).all()


def _normal_velocity_gap(viscosity_ratio: float, dt: float) -> float:
    """The normal velocity of the fluid at the membrane, from probes at 1e-3 and 2e-3 along
    the normal of eight nodes (extrapolated to 0), against the membrane's own, from the
    second-order differences of its last three frames (N 64, fixed steps)."""
    base = {"engine": "bim", "physics": {"reduced_area": 0.9, "capillary": 10.0,
                                         "viscosity_ratio": viscosity_ratio},
            "numerics": {"points": 64, "t_end": 1.0, "dt": dt, "adaptive": False},
            "output": {"save_every": 1}}
    ds = run(parse_config(base))
    x, y = ds["x"].values, ds["y"].values
    nx, ny = Curve.from_points(x[-1], y[-1]).normal
    nodes = np.arange(0, 64, 8)
    points = [[x[-1][j] + d * nx[j], y[-1][j] + d * ny[j]] for d in (1e-3, 2e-3) for j in nodes]
    probed = run(parse_config({**base, "probes": {"points": points}}))
    assert np.array_equal(probed["x"].values, x)  # probes only look
    assert np.isnan(probed["probe_pressure"].values[0]).all()  # no tension at t = 0
    ux, uy = probed["probe_velocity_x"].values[-1], probed["probe_velocity_y"].values[-1]
    normal = ux * np.tile(nx[nodes], 2) + uy * np.tile(ny[nodes], 2)
    at_membrane = 2 * normal[:8] - normal[8:]
    vx = (3 * x[-1] - 4 * x[-2] + x[-3]) / (2 * dt)
    vy = (3 * y[-1] - 4 * y[-2] + y[-3]) / (2 * dt)
    return float(np.abs(at_membrane - (vx * nx + vy * ny)[nodes]).max())


@pytest.mark.parametrize("viscosity_ratio", [1.0, 5.0])
def test_probes_next_to_the_membrane_move_with_it(viscosity_ratio):
    """The engine's probes against its membrane motion (normal velocities of about 0.03 and
    0.09): they agree to the time discretisation, 2e-5 at dt 0.01, less than half that at
    dt 0.005 (the step is taken on the extrapolated X*, the probes on X^(n+1))."""
    coarse = _normal_velocity_gap(viscosity_ratio, 0.01)
    fine = _normal_velocity_gap(viscosity_ratio, 0.005)
    assert coarse < 3e-5
    assert fine < 0.5 * coarse


PAIR_TOML = """\
engine = "bim"

[physics]
reduced_area = 0.9
capillary = 10.0

[numerics]
points = 32
t_end = 0.2

[output]
save_every = 5

[[vesicles]]
initial = { center = [-2.0, 0.5] }

[[vesicles]]
initial = { center = [2.0, -0.5] }

[probes]
points = [[0.0, 0.0], [0.0, 3.0]]
"""


def test_a_suspension_records_the_flow_of_all_its_vesicles_once(tmp_path):
    """``mcvesicle simulate`` of two vesicles with [probes]: one (time, probe) series of the
    whole flow in the NetCDF file, the sum of both vesicles' disturbances and the shear;
    by the pair's symmetry about the origin, zero velocity there (the pressure, even in r,
    doubles instead)."""
    import xarray as xr
    from typer.testing import CliRunner

    from mcvesicle.cli import app

    config = tmp_path / "pair.toml"
    config.write_text(PAIR_TOML, encoding="utf-8")
    out = tmp_path / "pair.nc"
    result = CliRunner().invoke(app, ["simulate", str(config), "-o", str(out), "--quiet"])
    assert result.exit_code == 0, result.stderr
    with xr.open_dataset(out) as ds:
        assert ds["probe_pressure"].dims == ("time", "probe")
        assert ds["probe_velocity_x"].dims == ("time", "probe")
        later = ds.isel(time=slice(1, None))
        # the pair is symmetric under (x, y) -> (-x, -y), its velocity odd
        assert np.abs(later["probe_velocity_x"].values[:, 0]).max() < 1e-10
        assert np.abs(later["probe_velocity_y"].values[:, 0]).max() < 1e-10
        assert np.isfinite(later["probe_pressure"].values).all()
        assert np.all(np.abs(later["probe_velocity_x"].values[:, 1] - 3.0) < 0.5)


def test_the_level_set_pressure_is_read_to_second_order_between_cell_centres():
    """Bilinear between the cell centres: exact for a pressure linear in y, second order
    for a smooth one (the rms error over random points falls fourfold as h halves)."""
    from mcvesicle.engines.levelset.fluid import FlowState, Grid, pressure_at

    rng = np.random.default_rng(4)
    x, y = rng.uniform(0.0, 8.0, 4000), rng.uniform(-3.5, 3.5, 4000)
    errors = []
    for cells in (32, 64, 128):
        grid = Grid(cells, cells, 8.0)
        xc, yc = grid.centres
        zero = np.zeros_like(xc)
        linear = FlowState(zero, np.zeros((cells + 1, cells)), 0.3 - 0.7 * yc)
        assert np.max(np.abs(pressure_at(grid, linear, x, y) - (0.3 - 0.7 * y))) < 1e-13
        smooth = FlowState(zero, np.zeros((cells + 1, cells)),
                           np.cos(2 * np.pi * xc / 8.0) * np.sin(yc))
        errors.append(np.sqrt(np.mean((pressure_at(grid, smooth, x, y)
                                       - np.cos(2 * np.pi * x / 8.0) * np.sin(y)) ** 2)))
    order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(order - 2.0) < 0.1), order


def test_the_level_set_records_its_probes_where_the_fluid_is():
    """NaN at t = 0 and inside the membrane; far from it the shear flow (u = y) with the
    vesicle's disturbance, which decays: smaller at 3.5 than at 2 radii."""
    config = parse_config({
        "engine": "levelset", "physics": {"reduced_area": 0.9, "capillary": 1.0},
        "numerics": {"dt": 0.02, "t_end": 0.2}, "output": {"save_every": 5},
        "levelset": {"cells": 32},
        "probes": {"points": [[0.0, 0.0], [0.0, 2.0], [0.0, 3.5]]}})
    ds = run(config)
    assert ds.attrs["status"] == "complete"
    p, u = ds["probe_pressure"].values, ds["probe_velocity_x"].values
    assert np.all(np.isnan(p[0])) and np.all(np.isnan(p[:, 0]))
    assert np.all(np.isfinite(p[1:, 1:])) and np.all(np.isfinite(u[1:, 1:]))
    disturbance = np.abs(u[-1, 1:] - np.array([2.0, 3.5]))
    assert disturbance[1] < disturbance[0] < 0.2


@pytest.mark.parametrize(("change", "message"), [
    ({"engine": "theory"}, "the theory has no flow field"),
    ({"engine": "levelset", "probes": {"points": [[0.0, 4.5]]}}, "probes.points.0"),
])
def test_probes_are_refused_where_no_flow_is_computed(change, message):
    from mcvesicle.config import ConfigError

    base = {"physics": {"reduced_area": 0.9, "capillary": 1.0},
            "probes": {"points": [[0.0, 2.0]]}}
    with pytest.raises(ConfigError, match=message):
        parse_config({**base, **change})
