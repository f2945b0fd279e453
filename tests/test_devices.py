"""What every device record must hold: a malformed one is refused when it is made, naming the device and the field."""

import dataclasses

import numpy as np
import pytest

from furuta_bench.core.errors import ConfigError
from furuta_bench.device_check import analytic_agreement, random_inputs
from furuta_bench.devices import all_devices, get_device
from furuta_bench.devices.base import Channel, Watchdog
from furuta_bench.devices.mjcf import model_path
from furuta_bench.sim.fidelity import TARGET_MAX_ERROR_1S
from furuta_bench.testing import check_device


@pytest.mark.parametrize("name", sorted(all_devices()))
def test_every_registered_device_passes_check_device(name):
    check_device(name, analytic=name != "nxt")  # the NXT's model: below


@pytest.mark.parametrize("name", ["qube", "srv02", "qube_disk"])
@pytest.mark.parametrize("seed", [1, 2])
def test_the_rigid_devices_models_agree_for_other_random_inputs_too(name, seed):
    check_device(name, seed=seed)


def test_the_nxt_model_is_claimed_for_gentle_inputs_only():
    """Random common-mode levels at half the voltage limit, compared until the robot falls: the model
    (wheels rolling without slip, Yamamoto 2009) stays within the target on some draws and parts on
    others (measured over seeds 0-9: 5 of 10 beyond 1e-4 rad, up to 2.5e-2). The documented open-loop
    runs (a 2 V step, a fall) agree within 1.4e-5 rad (tests/test_nxt.py)."""
    nxt = get_device("nxt")
    errors = [analytic_agreement(nxt, random_inputs(nxt, np.random.default_rng(seed), seconds=1.0)) for seed in (0, 2)]
    assert errors[0] < TARGET_MAX_ERROR_1S < errors[1]


def test_check_device_names_a_broken_promise():
    qube = get_device("qube")
    wrong_limit = dataclasses.replace(qube, voltage_limit=lambda params: -1.0)
    with pytest.raises(AssertionError, match="device qube: voltage_limit"):
        check_device(wrong_limit)
    wrong_sensor = dataclasses.replace(qube, make_sensor=lambda spec, period, rng, params: _OneValueSensor())
    with pytest.raises(AssertionError, match="device qube: the sensor must measure 4 finite values"):
        check_device(wrong_sensor)


class _OneValueSensor:
    def reset(self, x0):
        pass

    def measure(self, x):
        return np.array([0.0])


def test_every_registered_device_is_well_formed():
    devices = all_devices()
    assert set(devices) == {"nxt", "qube", "qube_disk", "srv02"}
    for name, device in devices.items():
        assert device.name == name and device.n_state == len(device.state_names) and device.n_inputs >= 1
        assert model_path(name).name == device.model_file and model_path(name).is_file()


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda d: {"state": (*d.state, Channel(d.state[0].name, "rad", angle=True))}, "state channel names repeat"),
        (lambda d: {"tracked": "no_such_channel"}, "tracked channel 'no_such_channel' is not a state channel"),
        (lambda d: {"balanced": "no_such_channel"}, "balanced channel 'no_such_channel' is not a state channel"),
        (lambda d: {"watchdogs": (dataclasses.replace(d.watchdogs[0], channel="nowhere"),)}, "watches unknown channel 'nowhere'"),
        (lambda d: {"inputs": ()}, "needs at least one input"),
        (lambda d: {"analytic_variants": ()}, "an analytic model needs at least one variant name"),
    ],
)
def test_a_malformed_device_record_is_refused(change, message):
    qube = get_device("qube")
    with pytest.raises(ConfigError, match=f"device qube: .*{message}"):
        dataclasses.replace(qube, **change(qube))


def test_the_refusal_checks_watchdogs_of_the_device_itself():
    qube = get_device("qube")
    assert isinstance(qube.watchdogs[0], Watchdog)
    assert dataclasses.replace(qube, watchdogs=()).watchdogs == ()  # no watchdog is a valid device
