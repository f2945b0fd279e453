"""A named scalar time series: what a study hands to a recording or a plot, without importing either."""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class Series:
    """One scalar time series: entity path, times (s), values, display name and RGB colour."""

    path: str
    times: np.ndarray
    values: np.ndarray
    name: str
    color: tuple[int, int, int]
