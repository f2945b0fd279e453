"""Motor dead-zone calibration by square waves of growing amplitude (seed 002 sec. III-B).

Seed 002 feeds the motor a square wave and raises its amplitude until the arm moves; the
voltage where it breaks away is the dead zone ``b_l = b_r`` of its compensator. Here each
amplitude gets two periods of a square wave from rest, and the arm "moves" when its measured
angle spans more than ``threshold_counts`` encoder counts.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from furuta_bench.core.errors import ConfigError

__all__ = ["DeadZoneCalibration"]


@dataclasses.dataclass
class DeadZoneCalibration:
    """Settings in the constructor; ``fit(record)`` returns self with ``dead_zone_`` (V).

    ``record(voltages) -> (u, y)`` runs one experiment; the estimator never runs the plant itself
    (the studies layer passes one built on :func:`furuta_bench.studies.experiments.record_open_loop`).
    """

    step: float = 0.02
    max_amplitude: float = 1.0
    square_period: float = 1.0
    periods: int = 2
    threshold_counts: float = 5.0
    counts_per_rev: int = 2048
    sample_period: float = 0.01

    def fit(self, record) -> DeadZoneCalibration:
        resolution = 2.0 * np.pi / self.counts_per_rev
        n = int(round(self.periods * self.square_period / self.sample_period))
        t = np.arange(n) * self.sample_period
        wave = np.where((t % self.square_period) < 0.5 * self.square_period, 1.0, -1.0)
        self.amplitudes_, self.spans_ = [], []
        self.dead_zone_ = None
        for amplitude in np.arange(self.step, self.max_amplitude + 1e-12, self.step):
            _, y = record(amplitude * wave)
            span = float(np.ptp(y[:, 0]))
            self.amplitudes_.append(float(amplitude))
            self.spans_.append(span)
            if span > self.threshold_counts * resolution:
                self.dead_zone_ = float(amplitude)
                break
        if self.dead_zone_ is None:
            raise ConfigError(f"dead-zone calibration: the arm did not move up to {self.max_amplitude} V")
        return self
