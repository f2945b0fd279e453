"""The devices (plant families) the harness can run, found by looking at this package.

One folder per device family (``furuta/``, ``qube_disk/``, ``nxt/``); every module below this package
that defines ``DEVICE`` (a :class:`~furuta_bench.devices.base.Device`) is a device, and its ``name`` is
the first part of its scenario ids. Adding a device needs no edit here (``docs/devices.md``).
"""

from __future__ import annotations

import functools
import importlib
import pkgutil

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices.base import Channel, Device, DisturbanceChannel, JointCodec, Watchdog

__all__ = ["Channel", "Device", "DisturbanceChannel", "JointCodec", "Watchdog", "all_devices", "device_names", "get_device"]


@functools.lru_cache(maxsize=1)
def _registry() -> dict[str, Device]:
    devices: dict[str, Device] = {}
    for info in sorted(pkgutil.walk_packages(__path__, prefix=f"{__name__}."), key=lambda i: i.name):
        below = info.name.removeprefix(f"{__name__}.")  # furuta.qube, nxt.device, ...
        if below.rsplit(".", 1)[-1].startswith("_") or below == "base":
            continue
        module = importlib.import_module(f"{__name__}.{below}")
        device = getattr(module, "DEVICE", None)
        if isinstance(device, Device):
            if device.name in devices:
                raise ConfigError(f"two device modules define the device name {device.name!r}")
            devices[device.name] = device
    return dict(sorted(devices.items()))  # by name, whatever the folders


def all_devices() -> dict[str, Device]:
    """Every device, by name (sorted)."""
    return dict(_registry())


def device_names() -> list[str]:
    return list(_registry())


def get_device(name: str | Device) -> Device:
    """The device called ``name`` (a :class:`Device` is returned as it is, so every function that
    takes a device takes the record or its name); ConfigError naming the known ones otherwise."""
    if isinstance(name, Device):
        return name
    devices = _registry()
    try:
        return devices[name]
    except (KeyError, TypeError):
        raise ConfigError(f"unknown plant {name!r}; expected one of: {', '.join(devices)}") from None
