"""What the ``-v2`` balance ids add to an episode: the fall band, the random start, the band counters.

All three are read from the scenario and its device, never written per plant:

- **fall band**: ``|wrap(x_balanced)| <= b`` with ``b`` the scenario's own success band
  (``SuccessSpec.balanced_band``: 0.35 rad = 20 deg on the QUBE and the SRV02, gym-brt's
  ``QubeBalanceEnv`` ends its episodes at the same 20 deg; 0.2 rad, or 0.3 rad for
  ``nxt/balance-0.2-v1``, of body pitch on the NXT). A state outside it fails the scenario's
  balance criterion, so the episode can no longer succeed: the ``-v2`` env ends it there
  (status ``fell``), as Gymnasium's ``InvertedPendulum-v5`` ends at ``|angle| > 0.2 rad``.
- **start box** (:func:`start_half_widths`): the start is the scenario's ``initial_state`` plus
  a uniform draw in ``[-h, h]`` per state channel, with ``h = 0.1 b`` on the balanced channel
  (the QUBE: 0.035 rad = 2 deg; the NXT: 0.02 rad), ``h = 0.05 rad`` on every other position
  channel (arm, wheel and yaw angles) and ``h = 0.1 rad/s`` on every velocity channel (unit
  ``.../s``). Small beside the band (InvertedPendulum-v5 draws +-0.01 with its band 0.2): the
  registered LQR controllers still meet every success criterion from such starts
  (tests/test_gym_v2.py checks 10 starts of ``qube/balance-v1``).
- **counters** (:class:`BandProgress`): ``time_in_band``, the seconds so far whose state is inside
  the band, and ``revolutions``, the net turns of the balanced channel so far,
  ``|x_bal(t) - x_bal(0)| / 2 pi`` (unwrapped, true state).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.sim.scenarios import Scenario

__all__ = [
    "START_STREAM",
    "BALANCED_START_FRACTION",
    "POSITION_START",
    "VELOCITY_START",
    "BandProgress",
    "check_balance_scenario",
    "start_half_widths",
    "draw_start",
    "explicit_start",
]

START_STREAM = 0x737461
"""Spawn key of the start draw (``SeedSequence(seed, spawn_key=(this,))``): a stream of its own, apart
from the runner's (sensor noise) and from domain randomisation (``RANDOMIZE_STREAM``)."""

BALANCED_START_FRACTION = 0.1
"""Half-width of the balanced channel's start draw, as a fraction of the fall band."""
POSITION_START = 0.05
"""Half-width of every other position channel's start draw, rad."""
VELOCITY_START = 0.1
"""Half-width of every velocity channel's start draw, rad/s."""


def check_balance_scenario(scenario: Scenario, what: str) -> None:
    """ConfigError unless ``scenario`` is a balance task on a device with a balanced channel."""
    if scenario.task != "balance" or scenario.device.balanced is None:
        reason = f"its task is {scenario.task}" if scenario.task != "balance" else f"device {scenario.plant} has no balanced channel"
        raise ConfigError(f"{what}: needs a balance scenario whose device balances a channel; {scenario.id}: {reason}")


def start_half_widths(scenario: Scenario) -> np.ndarray:
    """Half-widths of the uniform start draw, one per state channel (see the module docstring)."""
    device, band = scenario.device, scenario.success.balanced_band
    widths = []
    for i, channel in enumerate(device.state):
        if i == device.balanced_index:
            widths.append(BALANCED_START_FRACTION * band)
        elif channel.unit.endswith("/s"):
            widths.append(VELOCITY_START)
        else:
            widths.append(POSITION_START)
    return np.array(widths)


def draw_start(scenario: Scenario, seed: int) -> np.ndarray:
    """The start of episode ``seed``: ``initial_state + uniform(-h, h)`` from the start stream (float64)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(START_STREAM,)))
    half = start_half_widths(scenario)
    return np.asarray(scenario.initial_state, dtype=float) + rng.uniform(-half, half)


def explicit_start(value: object, scenario: Scenario) -> np.ndarray:
    """``reset(options={"initial_state": ...})``: a sequence of ``n_state`` finite numbers, or a mapping channel -> value
    (channels left out keep the scenario's initial state)."""
    device = scenario.device
    where = "reset options: initial_state"
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - set(device.state_names))
        if unknown:
            raise ConfigError(f"{where}: unknown channel {unknown[0]!r}; expected {', '.join(device.state_names)}")
        start = list(scenario.initial_state)
        for name, entry in value.items():
            start[device.index(name)] = entry
        value = start
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise ConfigError(f"{where}: expected {device.n_state} numbers ({', '.join(device.state_names)}), got {value!r}")
    try:
        x0 = np.array([float(v) for v in value])
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: expected {device.n_state} numbers ({', '.join(device.state_names)}), got {value!r}") from None
    if x0.shape != (device.n_state,) or not np.isfinite(x0).all():
        raise ConfigError(f"{where}: expected {device.n_state} finite numbers ({', '.join(device.state_names)}), got {list(value)!r}")
    return x0


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclasses.dataclass
class BandProgress:
    """The episode's band counters: seconds inside ``|wrap(x_bal)| <= band`` and net revolutions.

    ``start(x0)`` at reset, then ``update(x)`` with every new state (each counts one control
    period ``period`` if inside the band). A non-finite state (a diverged plant) counts nothing.
    """

    band: float
    period: float
    wrapped: bool = True
    """The balanced channel is an angle (wrapped to [-pi, pi) for the band; turns are counted)."""
    time_in_band: float = 0.0
    revolutions: float = 0.0
    _origin: float = 0.0
    _ticks: int = 0

    def start(self, x_balanced: float) -> None:
        self._origin, self._ticks, self.time_in_band, self.revolutions = float(x_balanced), 0, 0.0, 0.0

    def inside(self, x_balanced: float) -> bool:
        value = _wrap(x_balanced) if self.wrapped else x_balanced
        return abs(value) <= self.band

    def update(self, x_balanced: float) -> None:
        x_balanced = float(x_balanced)
        if not math.isfinite(x_balanced):
            return
        if self.inside(x_balanced):
            self._ticks += 1
            self.time_in_band = self._ticks * self.period
        if self.wrapped:
            self.revolutions = abs(x_balanced - self._origin) / (2.0 * math.pi)

    def as_dict(self) -> dict[str, float]:
        return {"time_in_band": self.time_in_band, "revolutions": self.revolutions}
