"""Metric functions on synthetic signals with known answers."""

import math

import numpy as np
import pytest

from furuta_bench.sim.metrics import compute_time_stats, integral, overshoot_percent, rise_time, settling_time


def test_settling_time_of_an_exponential():
    t = np.linspace(0.0, 10.0, 100001)
    assert settling_time(t, np.exp(-t), 0.0, 0.02) == pytest.approx(math.log(50.0), abs=1e-4)
    assert settling_time(t, np.ones_like(t), 0.0, 0.5) is None  # never settles
    assert settling_time(t, np.zeros_like(t), 0.0, 0.1, start=2.0) == 0.0


def test_rise_time_of_a_first_order_step():
    t = np.linspace(0.0, 10.0, 100001)
    y = 1.0 - np.exp(-t)
    assert rise_time(t, y, 0.0, 1.0) == pytest.approx(math.log(9.0), abs=1e-4)  # ln(0.9/0.1)
    assert rise_time(t, 2.0 * y, 0.0, 2.0, start=0.0) == pytest.approx(math.log(9.0), abs=1e-4)


def test_overshoot_of_a_known_peak():
    signal = np.array([0.0, 0.5, 1.2, 1.05, 1.0])
    assert overshoot_percent(signal, 0.0, 1.0) == pytest.approx(20.0)
    assert overshoot_percent(-signal, 0.0, -1.0) == pytest.approx(20.0)
    assert overshoot_percent(np.array([0.0, 0.9, 1.0]), 0.0, 1.0) == 0.0


def test_effort_integral_and_compute_stats():
    t = np.arange(101) * 0.01
    assert integral(t, np.full(100, 2.0) ** 2) == pytest.approx(4.0)
    stats = compute_time_stats(np.array([1e-6] * 98 + [2e-2, 3e-2]), period=0.01)
    assert stats["compute_median_us"] == pytest.approx(1.0)
    assert stats["compute_max_us"] == pytest.approx(3e4)
    assert stats["deadline_misses"] == 2
