"""Shared fixtures: the two plants and their presets."""

import pytest

from furuta_bench.params import PRESETS

PLANTS = sorted(PRESETS)


@pytest.fixture(params=PLANTS)
def plant_name(request):
    return request.param
