"""Sign conventions, asserted numerically on MuJoCo and on both analytic models."""

import math

import numpy as np
import pytest

from furuta_bench.devices.furuta.conventions import from_seed002_state, to_seed002_state, wrap_to_pi
from furuta_bench.devices.furuta.dynamics import HANGING, UPRIGHT, VARIANTS, FurutaDynamics
from furuta_bench.sim.plant import MujocoPlant


@pytest.mark.parametrize("x0", [UPRIGHT, HANGING], ids=["upright", "hanging"])
def test_positive_voltage_accelerates_arm_positively(plant_name, x0):
    plant = MujocoPlant(plant_name)
    plant.reset(x0)
    plant.advance([3.0], 5)
    assert plant.state()[2] > 0.0
    for variant in VARIANTS:
        assert FurutaDynamics(plant.params, variant).f(x0, 3.0)[2] > 0.0


def test_positive_arm_acceleration_makes_upright_pendulum_fall_positive(plant_name):
    plant = MujocoPlant(plant_name)
    plant.reset(UPRIGHT)
    plant.advance([3.0], 20)
    assert plant.state()[1] > 1e-4  # the pendulum lags: alpha grows positive


def test_small_positive_alpha_falls_further_positive(plant_name):
    plant = MujocoPlant(plant_name)
    plant.reset([0.0, 0.01, 0.0, 0.0])
    plant.advance([0.0], 300)
    alpha, dalpha = plant.state()[1], plant.state()[3]
    assert alpha > 0.02 and dalpha > 0.0


def test_hanging_is_stable(plant_name):
    plant = MujocoPlant(plant_name)
    plant.reset([0.0, math.pi - 0.1, 0.0, 0.0])
    deviations = []
    for _ in range(300):  # 6 s
        plant.advance([0.0], 20)
        deviations.append(abs(float(wrap_to_pi(plant.state()[1] - math.pi))))
    assert max(deviations) < 0.1 + 1e-6  # never leaves the initial amplitude
    assert max(deviations[-50:]) < max(deviations[:50])  # and damping shrinks it


def test_upright_linearisation_is_unstable_and_hanging_stable(plant_name):
    plant = MujocoPlant(plant_name)
    dynamics = FurutaDynamics(plant.params)
    assert np.linalg.eigvals(dynamics.linearize(UPRIGHT)[0]).real.max() > 1.0
    hanging_poles = np.linalg.eigvals(dynamics.linearize(HANGING)[0])
    # without cable stiffness the arm angle is a free integrator (a pole at 0); all else decays
    assert hanging_poles.real.max() <= 1e-9
    assert np.sort(hanging_poles.real)[-2] < -0.1


def test_wrap_to_pi():
    angles = np.array([0.0, math.pi, -math.pi, 3 * math.pi / 2, -7.0, 100.0])
    wrapped = wrap_to_pi(angles)
    assert np.all(wrapped >= -math.pi) and np.all(wrapped < math.pi)
    assert np.allclose(np.cos(wrapped), np.cos(angles)) and np.allclose(np.sin(wrapped), np.sin(angles))


def test_seed002_conversion_round_trips_and_puts_upright_at_zero():
    x_seed = np.array([0.3, math.pi, 0.1, -0.2])  # seed 002: pendulum angle pi is upright
    x = from_seed002_state(x_seed)
    assert x[1] == 0.0 and x[0] == 0.3
    assert np.array_equal(to_seed002_state(x), x_seed)
