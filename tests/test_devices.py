"""What every device record must hold: a malformed one is refused when it is made, naming the device and the field."""

import dataclasses

import pytest

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices import all_devices, get_device
from furuta_bench.devices.base import Channel, Watchdog
from furuta_bench.devices.mjcf import model_path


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
