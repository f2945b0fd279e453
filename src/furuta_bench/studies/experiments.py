"""Open-loop experiments on the MuJoCo plant for system identification (seed 002 sec. IV-A, IV-G).

The input is played back through the normal runner, so the recorded data carry the plant's
realistic sensor model (encoder counts, the scenario's noise) and the amplifier's limit.
Experiments start at rest hanging down, the stable equilibrium; the outputs are the measured
arm angle and the pendulum angle from hanging.

Part of the studies layer: it drives the judge's runner, so contestant code
(``furuta_controllers``) must not import it; estimators take the recorded arrays, or a
``record(voltages) -> (u, y)`` callable built here (see ``identification``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.signal

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.events import Status
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import Scenario, get_scenario

__all__ = ["prbs", "square_wave", "coloured_prbs", "chirp", "Playback", "record_open_loop"]


def prbs(n: int, amplitude: float, rng: np.random.Generator) -> np.ndarray:
    """Seed 002's PRBS: ``+-amplitude`` by the sign of a zero-mean Gaussian sequence, per sample."""
    return np.where(rng.standard_normal(n) >= 0.0, amplitude, -amplitude)


def square_wave(n: int, amplitude: float, omega: float, period: float) -> np.ndarray:
    """``amplitude sign(sin(omega t))`` (seed 002 validation: 8 and 4 rad/s)."""
    return amplitude * np.where(np.sin(omega * np.arange(n) * period) >= 0.0, 1.0, -1.0)


def coloured_prbs(n: int, amplitude: float, cutoff: float, period: float, rng: np.random.Generator) -> np.ndarray:
    """Gaussian noise low-pass filtered at ``cutoff`` rad/s, scaled to ``amplitude`` RMS (seed 002 IV-G)."""
    b, a = scipy.signal.butter(2, cutoff, fs=2.0 * math.pi / period)
    v = scipy.signal.lfilter(b, a, rng.standard_normal(n))
    return amplitude * v / np.std(v)


def chirp(n: int, amplitude: float, f0: float, f1: float, period: float) -> np.ndarray:
    """A linear sweep from ``f0`` to ``f1`` Hz over the experiment (seed 002 IV-A's first try)."""
    t = np.arange(n) * period
    return amplitude * scipy.signal.chirp(t, f0=f0, t1=t[-1], f1=f1, method="linear")


class Playback:
    """A 'controller' that plays a fixed input sequence (0 V after its end)."""

    def __init__(self, context, voltages: np.ndarray) -> None:
        self._voltages, self._period = voltages, context.control_period

    def reset(self) -> None:
        pass

    def step(self, y, t: float) -> float:
        k = int(round(t / self._period))
        return float(self._voltages[k]) if k < len(self._voltages) else 0.0


def record_open_loop(plant: str, voltages: np.ndarray, *, period: float = 0.01, seed: int = 0, settings=None):
    """Play ``voltages`` from rest hanging; returns ``(u_applied, y, trajectory)``.

    ``y`` (N, 2) is the measured arm angle and pendulum angle from hanging, sampled when each
    voltage is applied. ConfigError if the arm trips or the episode ends early.
    """
    base: Scenario = get_scenario(f"{plant}/balance-v1")
    scenario = dataclasses.replace(
        base,
        id=f"{plant}/identification",
        description="open-loop identification experiment from hanging",
        duration=len(voltages) * period,
        control_period=period,
        initial_state=(0.0, math.pi, 0.0, 0.0),
        success=dataclasses.replace(base.success, balanced_band=10.0, tracked_error_band=None),
    ).with_settings(dict(settings or {}))
    trajectory = run(scenario, lambda context: Playback(context, voltages), seed, controller_name="playback")
    if trajectory.status is not Status.COMPLETED:
        raise ConfigError(f"identification experiment ended early ({trajectory.status}: {trajectory.events[-1].detail}); lower the amplitude")
    y = np.column_stack([trajectory.y[:, 0], trajectory.y[:, 1] - math.pi])
    return trajectory.u_applied.copy(), y, trajectory
