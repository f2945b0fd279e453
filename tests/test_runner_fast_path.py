"""The runner's per-tick shortcuts give exactly the numbers of the plain forms they replace.

Each shortcut (plain-float arithmetic instead of small numpy calls, remembered per-model or
per-filter results, rows of internals written in one go) is checked here against the plain form,
bit for bit; tests/test_goldens.py checks whole episodes.
"""

import math

import mujoco
import numpy as np
import pytest

from furuta_bench.devices.mjcf import load_model
from furuta_bench.devices.nxt import mjcf as nxt_mjcf
from furuta_bench.devices.nxt.params import NXTWAY_GS
from furuta_bench.devices.nxt.sensors import pwm_duty, pwm_input_model
from furuta_bench.execution.registry import load_controller
from furuta_bench.sim.plant import MujocoPlant
from furuta_bench.sim.runner import command_error, disturbance_profiles, run
from furuta_bench.sim.scenarios import get_scenario
from furuta_controllers.nxt.estimator import KalmanSettings, NXTKalman, innovation
from furuta_controllers.nxt.model import PWM_FULL_SCALE, prior_model, pwm_volts

C = np.array([[1.0, -1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0, 1.0]])


def test_the_innovation_in_floats_is_bit_identical_to_the_matrix_product():
    rng = np.random.default_rng(3)
    special = [np.zeros(5), np.array([1.0, 1.0, 2.0, -3.0, 3.0]), np.array([-0.0, 0.0, 1.0, 0.0, -0.0]), np.array([1.0, 2.0, math.inf, 1.0, 1.0])]
    for z in special + [rng.standard_normal(5) * 10.0 ** rng.uniform(-8, 8, 5) for _ in range(3000)]:
        measured = (float(rng.standard_normal()), -0.0 if rng.random() < 0.1 else float(rng.standard_normal()))
        with np.errstate(invalid="ignore"):  # the infinite state: 0 * inf in the product
            expected = np.array(measured) - C @ z
            assert innovation(measured, z, C).tobytes() == expected.tobytes(), z


def test_a_remembered_kalman_gain_schedule_gives_the_computed_estimates():
    model = prior_model(NXTWAY_GS)
    settings = KalmanSettings(freeze_after=0.2)  # 50 Riccati steps, a key of its own
    rng = np.random.default_rng(0)
    ys = rng.standard_normal((80, 3)) * 0.05
    first, second = NXTKalman(model, 0.004, settings), NXTKalman(model, 0.004, settings)
    assert first._schedule is None  # nothing remembered yet: this filter computes
    estimates = [first.update(y, 0.1 * k).copy() for k, y in enumerate(ys)]
    second.reset()
    assert second._schedule is not None and len(second._schedule) == 50
    for k, y in enumerate(ys):
        assert second.update(y, 0.1 * k).tobytes() == estimates[k].tobytes()
    np.testing.assert_array_equal(second.P, first.P)


def test_the_settled_contact_height_is_remembered_per_model_content():
    model, _ = load_model("nxt", NXTWAY_GS)
    codec = nxt_mjcf.NXTStateCodec().bind(model)
    assert codec.rest_height == nxt_mjcf._settle(model, codec._z)  # the remembered value is a fresh settle's
    heavier, _ = load_model("nxt", NXTWAY_GS.replace({"M": 1.2 * NXTWAY_GS.M}))
    assert nxt_mjcf.NXTStateCodec().bind(heavier).rest_height < codec.rest_height  # another model, its own settle


def test_pwm_in_floats_matches_the_array_form():
    volts = np.array([-20.0, -8.0, -0.0808, -0.0, 0.0, 0.04, 1.0, 3.999, 8.0, 20.0])
    for value in volts:
        u = np.array([value, -value])
        np.testing.assert_array_equal(pwm_input_model(u, NXTWAY_GS), pwm_duty(u, NXTWAY_GS) * NXTWAY_GS.V_max / PWM_FULL_SCALE)
        duty = min(max(PWM_FULL_SCALE * value / NXTWAY_GS.V_max, -PWM_FULL_SCALE), PWM_FULL_SCALE)
        expected = math.trunc(duty) * (NXTWAY_GS.V_max / PWM_FULL_SCALE)
        assert pwm_volts(float(value), NXTWAY_GS.V_max) == expected


@pytest.mark.parametrize(
    ("command", "problem"),
    [
        (np.array([1.0, 2.0]), None),
        (np.array([1, 2]), None),
        (np.array([1.0, math.nan]), "non-finite"),
        (np.array([-math.inf, 0.0]), "non-finite"),
        (np.array([1.0, 2.0, 3.0]), "shape"),
        (np.array([True, False]), "shape"),
        ([1.0, 2.0], "shape"),
    ],
)
def test_two_input_commands_are_checked(command, problem):
    found = command_error(command, 2)
    assert found is None if problem is None else problem in found


class _ChangingInternals:
    """Internals whose names and types change over the episode: new names, an int, a numpy float."""

    def __init__(self, context):
        self.k = 0

    def reset(self):
        self.k = 0

    def step(self, y, t):
        self.k += 1
        return 0.0

    def internals(self):
        k = self.k
        out = {"a": float(k)}
        if k % 7 == 0:
            out["b"] = k  # an int: written value by value
        if k > 50:
            out["c"] = np.float64(-k)
        return out


def test_internals_kept_as_rows_land_in_their_ticks():
    scenario = get_scenario("qube/balance-v1").with_settings({"duration": 1.0})
    trajectory = run(scenario, _ChangingInternals)
    k = np.arange(1, 101, dtype=float)
    np.testing.assert_array_equal(trajectory.internals["a"], k)
    np.testing.assert_array_equal(trajectory.internals["b"], np.where(k % 7 == 0, k, np.nan))
    np.testing.assert_array_equal(trajectory.internals["c"], np.where(k > 50, -k, np.nan))


def test_torque_pulses_start_and_stop_as_their_profile_says():
    """The runner hands the plant no torque row on quiet ticks; the physics is that of writing every row."""
    scenario = get_scenario("qube/disturbance-v1")
    trajectory = run(scenario, load_controller("lqr"))
    profiles = disturbance_profiles(scenario, trajectory.n)
    torques = np.column_stack([profiles[d.kind] for d in scenario.device.disturbances])
    assert torques.any() and not torques.any(axis=1).all()  # pulses, and quiet ticks between them
    plant = MujocoPlant(scenario.plant, scenario.true_params())
    plant.reset(scenario.initial_state)
    for k, volts in enumerate(trajectory.u_applied):
        plant.data.ctrl[0] = volts
        plant.data.qfrc_applied[plant._torque_dofs] = torques[k]  # every tick, zeros included
        mujoco.mj_step(plant.model, plant.data, nstep=10)
        assert plant.state().tobytes() == trajectory.x[k + 1].tobytes(), k
