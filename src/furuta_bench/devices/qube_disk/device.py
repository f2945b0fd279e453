"""The Quanser QUBE-Servo 2 with its inertia disk module (seed 003 part B; issue 11).

State ``[disk, ddisk]`` (the disk angle, counter-clockwise seen from above, and its rate), one
input (``motor``, volts). The sensor is the QUBE's motor encoder, 2048 counts/rev (the same
encoder as the pendulum QUBE's arm, Quanser PAL ``qube.py``), with the filtered-difference
velocity of :mod:`furuta_bench.devices.furuta.sensors`. No watchdog: the disk may turn freely. Parameters:
:data:`furuta_bench.devices.qube_disk.params.QUBE_DISK`; MJCF ``src/furuta_bench/models/qube_disk.xml``;
analytic models :mod:`furuta_bench.devices.qube_disk.dynamics`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from furuta_bench.core.options import check_declared_fields, option
from furuta_bench.devices.base import Channel, Device, DisturbanceChannel, JointCodec
from furuta_bench.devices.furuta.sensors import COUNTS_RANGE, EncoderSensor, Velocity
from furuta_bench.devices.qube_disk.dynamics import VARIANTS, analytic_model
from furuta_bench.devices.qube_disk.mjcf import apply_params
from furuta_bench.devices.qube_disk.params import QUBE_DISK, DiskParams

__all__ = ["DiskSensorSpec", "make_disk_sensor", "DEVICE"]


@dataclasses.dataclass(frozen=True)
class DiskSensorSpec:
    """The disk's measurement model (scenario ``sensor`` table, ``--set sensor.X``; the encoder
    chain of :mod:`furuta_bench.devices.furuta.sensors`)."""

    counts: int = option(2048, "encoder counts per revolution (0: no quantisation, the ideal angle sensor)", **COUNTS_RANGE)
    velocity: Velocity = option("filtered", "velocity entry: filtered encoder differences, the true rate, or none (NaN)")
    velocity_cutoff: float = option(50.0, "cutoff wc of the velocity filter, rad/s (Quanser's labs: 50)", low=0.0, high=1e6, low_exclusive=True)
    angle_noise_std: float = option(0.0, "standard deviation of Gaussian noise added to the angle, rad", low=0.0, high=10.0)

    def __post_init__(self) -> None:
        check_declared_fields(self, "sensor.")

    @property
    def resolution(self) -> float:
        """rad per count (0 when not quantised)."""
        return 2.0 * math.pi / self.counts if self.counts else 0.0


def make_disk_sensor(spec: DiskSensorSpec, period: float, rng: np.random.Generator, params=None) -> EncoderSensor:
    """``y = [disk angle (encoder), disk rate (filtered difference, ideal, or NaN)]``."""
    return EncoderSensor(
        (spec.resolution,),
        velocity=spec.velocity,
        velocity_cutoff=spec.velocity_cutoff,
        angle_noise_std=spec.angle_noise_std,
        period=period,
        rng=rng,
    )


DEVICE: Device[DiskParams, DiskSensorSpec] = Device(
    name="qube_disk",
    title=QUBE_DISK.device,
    model_file="qube_disk.xml",
    params=QUBE_DISK,
    apply_params=apply_params,
    mujoco_state=JointCodec(("disk",)),
    state=(Channel("disk", "rad"), Channel("ddisk", "rad/s")),
    inputs=("motor",),
    tracked="disk",
    balanced=None,
    disturbances=(DisturbanceChannel("disk_torque", joint="disk", coordinate=0),),
    sensor_spec=DiskSensorSpec(),
    make_sensor=make_disk_sensor,
    watchdogs=(),
    analytic=analytic_model,
    analytic_variants=VARIANTS,
    voltage_limit=lambda p: float(p.V_max),
    reference_controller="disk_lqr",
)
