"""Analytic model: Jacobians against finite differences and MuJoCo, ZOH, energy conservation."""

import math

import mujoco
import numpy as np
import pytest
import scipy.linalg

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices.furuta.dynamics import HANGING, UPRIGHT, VARIANTS, FurutaDynamics, discretize_zoh
from furuta_bench.devices.furuta.params import params_for
from furuta_bench.devices.mjcf import load_model
from furuta_bench.sim.fidelity.furuta import linearization_errors, mujoco_continuous_jacobians


def finite_difference_jacobians(dynamics, x, u, eps=1e-6):
    A = np.zeros((4, 4))
    for i in range(4):
        dx = np.zeros(4)
        dx[i] = eps
        A[:, i] = (dynamics.f(x + dx, u) - dynamics.f(x - dx, u)) / (2 * eps)
    B = ((dynamics.f(x, u + eps) - dynamics.f(x, u - eps)) / (2 * eps))[:, None]
    return A, B


@pytest.mark.parametrize("variant", VARIANTS)
def test_analytic_jacobians_match_finite_differences_at_random_states(plant_name, variant):
    dynamics = FurutaDynamics(params_for(plant_name), variant)
    rng = np.random.default_rng(7)
    for _ in range(20):
        x = rng.uniform([-2, -math.pi, -10, -20], [2, math.pi, 10, 20])
        u = rng.uniform(-10, 10)
        A, B = dynamics.jacobians(x, u)
        A_fd, B_fd = finite_difference_jacobians(dynamics, x, u)
        np.testing.assert_allclose(A, A_fd, rtol=1e-6, atol=1e-5)
        np.testing.assert_allclose(B, B_fd, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize(
    ("x0", "tolerance"),
    [(UPRIGHT, 1e-3), (HANGING, 1e-3), (np.array([0.3, 0.8, 2.0, -3.0]), 5e-3)],
    ids=["upright", "hanging", "moving"],
)
def test_exact_jacobians_match_mjd_transitionFD(plant_name, x0, tolerance):
    p = params_for(plant_name)
    A_mj, B_mj = mujoco_continuous_jacobians(plant_name, p, x0, 1.0)
    A, B = FurutaDynamics(p, "exact").jacobians(x0, 1.0)
    for analytic, reference in ((A, A_mj), (B, B_mj)):
        errors = linearization_errors(analytic, reference)
        # target 1 %; measured 4e-5 at rest, 1e-3 moving: the O(h) error of the Euler step
        assert errors["max_rel_error"] < tolerance
        assert errors["max_abs_error_zero_entries"] < 1e-6


def test_workbook_model_differs_from_exact_off_equilibrium():
    """The simplified model drops the pendulum inertia Jp sin^2(alpha) from M11: visible away from alpha = 0."""
    p = params_for("qube")
    x = np.array([0.0, 1.0, 3.0, 0.0])
    exact, workbook = FurutaDynamics(p, "exact").f(x, 2.0), FurutaDynamics(p, "workbook").f(x, 2.0)
    assert abs(exact[2] - workbook[2]) > 0.05 * abs(exact[2])


def test_zoh_matches_matrix_exponential():
    A, B = FurutaDynamics(params_for("qube")).linearize()
    Ad, Bd = discretize_zoh(A, B, 0.01)
    block = scipy.linalg.expm(np.block([[A, B], [np.zeros((1, 5))]]) * 0.01)
    np.testing.assert_allclose(Ad, block[:4, :4], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(Bd, block[:4, 4:], rtol=1e-10, atol=1e-12)
    with pytest.raises(ConfigError):
        discretize_zoh(A, B, 0.0)


def test_unknown_variant_is_rejected():
    with pytest.raises(ConfigError, match="unknown model variant 'linear'"):
        FurutaDynamics(params_for("qube"), "linear")


def test_energy_is_conserved_without_damping_and_back_emf(plant_name):
    """MuJoCo's energy and the analytic total energy both stay constant over a 3 s free swing."""
    lossless = {"Dr": 0.0, "Dp": 0.0, "km": 1e-12, "K_cable": 1e-3}
    model, p = load_model(plant_name, overrides=lossless)
    model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    data = mujoco.MjData(model)
    data.qpos[:] = [0.2, math.pi - 2.0]
    data.qvel[:] = [1.0, 0.0]
    mujoco.mj_forward(model, data)
    dynamics = FurutaDynamics(p)
    mj_energy0, analytic0 = data.energy.sum(), dynamics.total_energy(np.r_[data.qpos, data.qvel])
    scale = p.mp * p.g * p.lp
    for _ in range(3000):
        mujoco.mj_step(model, data)
    x = np.r_[data.qpos, data.qvel]
    # RK4 at 1 ms drifts ~2e-7 of m g lp in 3 s; the default damping would lose ~0.3 of it
    assert abs(np.sum(data.energy) - mj_energy0) < 1e-6 * scale
    assert abs(dynamics.total_energy(x) - analytic0) < 1e-6 * scale
    assert abs(x[1] - (math.pi - 2.0)) + abs(x[0] - 0.2) > 0.1  # it really moved


def test_pendulum_energy_reference_points():
    dynamics = FurutaDynamics(params_for("qube"))
    p = dynamics.params
    assert dynamics.pendulum_energy(UPRIGHT) == 0.0
    assert dynamics.pendulum_energy(HANGING) == pytest.approx(-2 * p.mp * p.g * p.lp)
