"""The particle stress: the rigid disc's intrinsic viscosity, the stresslet far field of the
boundary-integral flow, and the nearly circular vesicle's limit."""

from __future__ import annotations

import numpy as np
import pytest

from mcvesicle.config import parse_config
from mcvesicle.engines.bim import run_bim
from mcvesicle.geometry import Curve
from mcvesicle.membrane import elastic_force
from mcvesicle.rheology import net_force, particle_stress, shear_rheology, suspension_stress
from mcvesicle.stokes import (
    evaluate_double_layer_off,
    evaluate_single_layer_off,
    interface_operator,
    single_layer_matrix,
)

N = 64


def _alpha(n: int = N) -> np.ndarray:
    return 2.0 * np.pi * np.arange(n) / n


def _shear(curve: Curve) -> np.ndarray:
    return np.concatenate([curve.y, np.zeros_like(curve.y)])


def test_rigid_disc_in_shear_has_intrinsic_viscosity_two():
    """A disc turning at half the vorticity, with the traction that makes it so
    (S f = u - u_inf, solved on the disc): [eta] = 2 and no normal-stress difference, for
    any inner viscosity (a rigid rotation strains nothing)."""
    a = _alpha()
    curve = Curve.from_points(np.cos(a) + 2.0, np.sin(a) - 1.0)
    x, y = curve.x - 2.0, curve.y + 1.0
    rotation = np.concatenate([0.5 * y, -0.5 * x])  # rate -1/2 about the centre
    u_inf = np.concatenate([curve.y, np.zeros(N)])
    force = np.linalg.lstsq(single_layer_matrix(curve), rotation - u_inf, rcond=1e-12)[0]
    for lam in (1.0, 5.0):
        eta, n1 = shear_rheology(particle_stress(curve, force, rotation, lam), curve.area)
        assert abs(eta - 2.0) < 1e-10 and abs(n1) < 1e-10


@pytest.fixture(scope="module")
def vesicle():
    """A deformed curve with bending, spontaneous curvature and a varying tension, lambda 3:
    its force, and its velocity from the interface equation in shear. N 128 resolves the
    force, whose net value (2e-5 at N 64) would add a Stokeslet to the far field."""
    a = _alpha(128)
    r = 1.0 + 0.2 * np.cos(2.0 * a) + 0.1 * np.sin(3.0 * a)
    curve = Curve.from_points(r * np.cos(a) + 0.3, r * np.sin(a) - 0.1)
    force = elastic_force(curve, 1.0 + 0.3 * np.cos(a), 0.2, 1.0 + 0.5 * np.cos(2.0 * a), 1.0)
    lam = 3.0
    rhs = _shear(curve) + single_layer_matrix(curve) @ force
    velocity = np.linalg.solve(interface_operator(curve, lam)[0], rhs)
    return curve, force, velocity, lam


def test_particle_stress_sets_the_stresslet_far_field(vesicle):
    """The disturbance S[f] + (1 - lambda) D[u] far away is the 2D stresslet of Sigma:
    (tr Sigma) x / (4 pi r^2) - x (x . Sigma x) / (2 pi r^4), up to O(1/r^2)."""
    curve, force, velocity, lam = vesicle
    sigma = particle_stress(curve, force, velocity, lam)
    cx, cy = curve.centroid
    theta = np.linspace(0.0, 2.0 * np.pi, 12, endpoint=False)
    errors = []
    for radius in (1e2, 1e3):
        d = radius * np.stack([np.cos(theta), np.sin(theta)], axis=-1)
        targets = d + np.array([cx, cy])
        disturbance = (evaluate_single_layer_off(curve, force, targets)
                       + (1.0 - lam) * evaluate_double_layer_off(curve, velocity, targets))
        quad = np.einsum("mi,ij,mj->m", d, sigma, d)
        stresslet = (np.trace(sigma) * d / (4.0 * np.pi * radius**2)
                     - d * quad[:, None] / (2.0 * np.pi * radius**4))
        errors.append(np.abs(disturbance - stresslet).max() / np.abs(stresslet).max())
    assert errors[1] < 1e-3  # the next order, relative: a / r (measured 8.2e-4)
    assert 9.5 < errors[0] / errors[1] < 10.5  # and it falls like 1/r


def test_two_vesicles_pushing_each_other_have_the_stresslet_of_the_suspension_stress(vesicle):
    """Two membranes with equal and opposite net forces (a contact force between them): far
    away their disturbance is the stresslet of sum_k (Sigma_k - F_k x_k^T), which the
    stresslets Sigma_k alone miss by the pair term, and the rotlet A x / (2 pi r^2) of the
    forces' torque, A the antisymmetric part of sum_k int f x^T ds."""
    curve, force, velocity, lam = vesicle
    a = _alpha(128)
    other = Curve.from_points(0.8 * np.cos(a) + 3.1, 1.1 * np.sin(a) + 1.2)
    push = np.concatenate([np.exp(-4.0 * (1.0 - np.cos(a - 2.8))), 0.3 * np.exp(
        -4.0 * (1.0 - np.cos(a - 2.8)))])  # on the side facing the first vesicle
    on_first = -push * (net_force(other, push) / net_force(curve, push))[
        np.repeat([0, 1], 128)]  # rescaled per component: F_1 = -F_2
    f1, f2 = force + on_first, push
    np.testing.assert_allclose(net_force(curve, f1) + net_force(other, f2), 0.0, atol=1e-12)
    sigmas = [particle_stress(curve, f1, velocity, lam), particle_stress(other, f2, 0 * f2, 1.0)]
    centroids = [np.array(c.centroid) for c in (curve, other)]
    total = suspension_stress(sigmas, centroids, [net_force(curve, f1), net_force(other, f2)])
    moment = sum(np.einsum("in,jn,n->ij", np.stack([f[:128], f[128:]]), np.stack([c.x, c.y]),
                           c.speed * 2.0 * np.pi / 128) for c, f in ((curve, f1), (other, f2)))
    torque = 0.5 * (moment - moment.T)
    theta = np.linspace(0.0, 2.0 * np.pi, 12, endpoint=False)
    errors = {}
    for name, sigma in (("total", total), ("stresslets", sigmas[0] + sigmas[1])):
        for radius in (1e3, 1e4):
            d = radius * np.stack([np.cos(theta), np.sin(theta)], axis=-1)
            disturbance = (evaluate_single_layer_off(curve, f1, d)
                           + (1.0 - lam) * evaluate_double_layer_off(curve, velocity, d)
                           + evaluate_single_layer_off(other, f2, d))
            quad = np.einsum("mi,ij,mj->m", d, sigma, d)
            stresslet = (np.trace(sigma) * d / (4.0 * np.pi * radius**2)
                         - d * quad[:, None] / (2.0 * np.pi * radius**4)
                         + d @ torque.T / (2.0 * np.pi * radius**2))
            errors[name, radius] = np.abs(disturbance - stresslet).max() / np.abs(
                stresslet).max()
    assert errors["total", 1e4] < 1e-3  # the next order, relative (measured 1.5e-4)
    assert 9.5 < errors["total", 1e3] / errors["total", 1e4] < 10.5  # falls like 1/r
    assert errors["stresslets", 1e4] > 0.1  # without the pair term it is not the far field


def test_particle_stress_does_not_depend_on_the_origin(vesicle):
    curve, force, velocity, lam = vesicle
    moved = Curve.from_points(curve.x + 7.0, curve.y - 3.0)
    np.testing.assert_allclose(particle_stress(moved, force, velocity, lam),
                               particle_stress(curve, force, velocity, lam), atol=1e-12)


def test_nearly_circular_vesicle_tends_to_the_disc():
    """A tank-treading vesicle approaches the rigid disc's [eta] = 2 linearly in the excess
    length: 2 - [eta] falls tenfold from R_A 0.99 to 0.999 (measured 0.0258 and 0.00265),
    and the Trajectory carries the series (NaN at t = 0, before any tension is known)."""
    deficit = []
    for ra in (0.99, 0.999):
        ds = run_bim(parse_config({
            "engine": "bim", "physics": {"reduced_area": ra, "capillary": 10.0},
            "numerics": {"t_end": 20.0}, "output": {"save_every": 200}}))
        eta = ds["intrinsic_viscosity"].values
        assert np.isnan(eta[0]) and np.all(np.isfinite(eta[1:]))
        assert np.ptp(eta[-3:]) < 1e-5  # steady tank-treading
        deficit.append(2.0 - eta[-1])
    assert 0.0 < deficit[1] < 0.005
    assert 9.0 < deficit[0] / deficit[1] < 11.0


def test_step_velocity_gives_the_stress_of_the_frame_s_own_solve():
    """With lambda != 1 the run takes the strain moment from its step's velocity; solving the
    interface equation afresh on each saved frame gives the same [eta] to the scheme's
    error (R_A 0.8, lambda 3, Ca 10, ALE points, error-controlled steps)."""
    ds = run_bim(parse_config({
        "engine": "bim",
        "physics": {"reduced_area": 0.8, "viscosity_ratio": 3.0, "capillary": 10.0},
        "numerics": {"t_end": 6.0}, "output": {"save_every": 100}}))
    lam, eta = 3.0, ds["intrinsic_viscosity"].values
    for i in range(1, ds.sizes["time"]):
        curve = Curve.from_points(ds["x"].values[i], ds["y"].values[i])
        force = elastic_force(curve, ds["bending"].values[i],
                              ds["spontaneous_curvature"].values[i], ds["tension"].values[i],
                              10.0)
        rhs = _shear(curve) + single_layer_matrix(curve) @ force
        velocity = np.linalg.solve(interface_operator(curve, lam)[0], rhs)
        fresh, _ = shear_rheology(particle_stress(curve, force, velocity, lam), curve.area)
        # measured: 5e-6 at t = 1, in the transient, falling to 2e-8 at t = 6
        assert abs(eta[i] - fresh) < 2e-5 * abs(fresh), (i, eta[i], fresh)


def test_intrinsic_viscosity_matches_the_published_2d_values():
    """One tank-treading vesicle (lambda 1, Ca 0.5: bending modulus 1 at shear rate 0.5, as
    Quaife, Veerapaneni & Young, arXiv:1902.05775, who give [eta] = 1.55, 1.66, 1.83 and
    1.91 at R_A 0.7, 0.8, 0.9, 0.95; Ghigliotti, Biben & Misbah, J. Fluid Mech. 653, 2010,
    1.8 at 0.9): within 1.5 % at R_A 0.9 (this code gives 1.803 over t in [10, 20])."""
    config = parse_config({"engine": "bim",
                           "physics": {"reduced_area": 0.9, "capillary": 0.5},
                           "numerics": {"t_end": 12.0}, "output": {"save_every": 50}})
    ds = run_bim(config)
    late = ds["time"].values >= 6.0
    assert abs(ds["intrinsic_viscosity"].values[late].mean() / 1.83 - 1.0) < 0.015
