"""Controllers: the public conformance check over every registered controller, and oracles."""

import dataclasses
import math

import numpy as np
import pytest

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices import device_names
from furuta_bench.execution.registry import controller_names, load_controller
from furuta_bench.interfaces import supports_of
from furuta_bench.sim.references import Constant
from furuta_bench.testing import check_controller, default_context
from furuta_controllers._model import upright_model
from furuta_controllers.compose import Switch
from furuta_controllers.lqr import LQR, LQRSettings
from furuta_controllers.observers import SteadyStateKalman

REGISTERED = controller_names()


def devices_for(name: str) -> tuple[str, ...]:
    """The devices the registered controller ``name`` declares (``factory.supports``; None: every device)."""
    declared = supports_of(load_controller(name)).devices
    return tuple(declared) if declared is not None else tuple(device_names())


CONFORMANCE_CASES = [(name, device) for name in REGISTERED for device in devices_for(name)]


def test_the_builtin_controllers_are_registered():
    assert {"lqr", "lqr_integral", "lqr_kalman", "pid", "energy_swingup", "swingup_lqr", "zero"} <= set(REGISTERED)
    assert all(devices_for(name) == ("qube", "srv02") for name in ("lqr", "mpc", "tvmpc_case_b"))
    assert set(devices_for("zero")) == set(device_names())


@pytest.mark.parametrize(("name", "plant"), CONFORMANCE_CASES)
def test_every_registered_controller_passes_the_conformance_check(name, plant):
    check_controller(load_controller(name), default_context(plant))


class SharedState:
    history: list = []  # class attribute: every instance shares it (the bug to catch)

    def __init__(self, context):
        pass

    def reset(self):
        SharedState.history.clear()

    def step(self, y, t):
        self.history.append(float(y[0]))
        return float(sum(self.history))


class NoReset:
    def __init__(self, context):
        self.count = 0

    def reset(self):
        pass

    def step(self, y, t):
        self.count += 1
        return float(self.count)


class NotANumber:
    def __init__(self, context):
        pass

    def reset(self):
        pass

    def step(self, y, t):
        return math.inf if t > 0.1 else 0.0


@pytest.mark.parametrize(
    ("broken", "message"),
    [(SharedState, "share state"), (NoReset, "reset\\(\\) did not restore"), (NotANumber, "non-finite voltage")],
)
def test_the_conformance_check_catches_broken_controllers(broken, message):
    with pytest.raises(AssertionError, match=message):
        check_controller(broken)


def test_unknown_controller_and_option_are_clear_errors():
    with pytest.raises(ConfigError, match="unknown controller 'mpc9000'"):
        load_controller("mpc9000")
    context = dataclasses.replace(default_context(), options={"q_thta": 1.0})
    with pytest.raises(ConfigError, match=r"unknown option\(s\) ctrl.q_thta"):
        load_controller("lqr")(context)


@pytest.mark.parametrize("plant", ["qube", "srv02"])
def test_lqr_cost_to_go_equals_x0_P_x0_on_the_linear_plant(plant):
    """The dm_control oracle: simulated sum of x'Qx + u'Ru under the controller's own steps."""
    context = dataclasses.replace(default_context(plant), reference=Constant(0.0))
    controller = LQR(context, LQRSettings())
    A, B = upright_model(context.prior, context.control_period)
    design = controller.design
    x0 = np.array([0.1, 0.05, -0.2, 0.3])
    x, cost = x0.copy(), 0.0
    for k in range(3000):
        u = controller.step(x, k * context.control_period)
        cost += x @ design.Q @ x + design.R[0, 0] * u * u
        x = A @ x + B[:, 0] * u
    assert cost == pytest.approx(x0 @ design.P @ x0, rel=1e-9)
    assert np.abs(np.linalg.eigvals(A - B @ design.K[None, :])).max() < 1.0


def test_lqr_feedforward_gain_gives_zero_steady_state_error_on_the_linear_plant():
    context = dataclasses.replace(default_context("qube"), reference=Constant(0.4))
    controller = LQR(context, LQRSettings())
    A, B = upright_model(context.prior, context.control_period)
    x = np.zeros(4)
    for k in range(3000):
        x = A @ x + B[:, 0] * controller.step(x, k * context.control_period)
    assert x[0] == pytest.approx(0.4, abs=1e-9) and abs(x[1]) < 1e-9


def test_kalman_observer_converges_on_the_linear_plant():
    """Closed loop LQR-on-estimate of the linear plant: the estimate error decays to zero."""
    context = dataclasses.replace(default_context("qube"), reference=Constant(0.0))
    observer, controller = SteadyStateKalman(context), LQR(context, LQRSettings())
    A, B = observer.A, observer.B
    x = np.array([0.05, 0.02, 0.5, -0.4])  # the observer starts at rest: velocity error 0.5 rad/s
    rng = np.random.default_rng(0)
    errors = []
    for k in range(1000):
        estimate = observer.update(np.r_[x[:2], np.nan, np.nan])  # velocities are not measured
        errors.append(np.abs(estimate - x).max())
        u = controller.step(estimate, k * context.control_period) + float(rng.normal(0.0, 0.5))
        observer.predict(u)
        x = A @ x + B[:, 0] * u
    # Table IV's weights give a slow estimator mode (about 4 % per step at 10 ms)
    assert errors[0] > 0.3 and max(errors[-50:]) < 1e-9


def test_switch_catches_inside_the_catch_angle_and_releases_beyond_the_release_angle():
    class Constant_:
        def __init__(self, value):
            self.value, self.resets = value, 0

        def reset(self):
            self.resets += 1

        def step(self, y, t):
            return self.value

    swing, balance = Constant_(1.0), Constant_(2.0)
    switch = Switch(swing, balance, catch_angle=math.radians(5), release_angle=math.radians(30))
    outputs = [switch.step(np.array([0.0, a, 0.0, 0.0]), 0.0) for a in (math.pi, 0.2, 0.05, 0.3, 0.6, 0.3)]
    assert outputs == [1.0, 1.0, 2.0, 2.0, 1.0, 1.0]
    assert switch.internals()["mode"] == 0.0
