"""Shared fixtures: the Furuta plants (devices whose parameters are FurutaParams)."""

import pytest

from furuta_bench.devices import all_devices
from furuta_bench.params import FurutaParams

PLANTS = sorted(name for name, device in all_devices().items() if isinstance(device.params, FurutaParams))


@pytest.fixture(params=PLANTS)
def plant_name(request):
    return request.param
