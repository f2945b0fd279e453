"""The Lego Mindstorms NXT two-wheeled balancing robot, NXTway-GS (seed 003 part A; issue 12).

State ``[theta, psi, phi, dtheta, dpsi, dphi]``: mean wheel angle (absolute, positive rolling
forward), body pitch (0 upright, positive leaning forward), yaw (counter-clockwise from above)
and their rates: the signs of Yamamoto's *NXTway-GS Model-Based Design* (2009), sec. 3.
Inputs ``motor_left``, ``motor_right`` (volts, through the NXT's PWM quantisation at the
battery's ``V_max``). Measurement ``[theta_m_l, theta_m_r, gyro]`` (encoder angles of the wheels
relative to the body, gyro pitch rate). Watchdog ``fall``: ``|psi| > 45 deg``.

Parameters :data:`~furuta_bench.devices.nxt.params.NXTWAY_GS`; MJCF ``src/furuta_bench/models/nxtway_gs.xml``
(:mod:`~furuta_bench.devices.nxt.mjcf`); analytic models ``nonlinear`` (the document's eq.
3.13-3.15) and ``linear`` (eq. 3.29-3.30) in :mod:`~furuta_bench.devices.nxt.dynamics`; sensors
and the PWM input model in :mod:`~furuta_bench.devices.nxt.sensors`. docs/nxt.md has what was
measured (slip, MuJoCo vs analytic, linearisations).
"""

from __future__ import annotations

import math

from furuta_bench.core.events import Status
from furuta_bench.devices.base import Channel, Device, DisturbanceChannel, Watchdog
from furuta_bench.devices.nxt.dynamics import VARIANTS, make_analytic
from furuta_bench.devices.nxt.mjcf import NXTStateCodec, apply_params
from furuta_bench.devices.nxt.params import NXTWAY_GS, NXTParams
from furuta_bench.devices.nxt.sensors import (
    MEASUREMENT_NAMES,
    NXTSensorSpec,
    make_nxt_sensor,
    pwm_input_model,
)

__all__ = ["NXT_STATE", "FALL_LIMIT", "DEVICE"]

NXT_STATE = (
    Channel("theta", "rad"),
    Channel("psi", "rad", angle=True),
    Channel("phi", "rad"),
    Channel("dtheta", "rad/s"),
    Channel("dpsi", "rad/s"),
    Channel("dphi", "rad/s"),
)

FALL_LIMIT = math.radians(45.0)
"""Body pitch beyond which the robot is taken as fallen: with the 8.1 V of a full battery the
motors cannot bring it back from much past 30 deg (docs/nxt.md)."""

DEVICE: Device[NXTParams, NXTSensorSpec] = Device(
    name="nxt",
    title=NXTWAY_GS.device,
    model_file="nxtway_gs.xml",
    params=NXTWAY_GS,
    apply_params=apply_params,
    mujoco_state=NXTStateCodec(),
    state=NXT_STATE,
    inputs=("motor_left", "motor_right"),
    tracked="theta",
    balanced="psi",
    disturbances=(
        DisturbanceChannel("body_torque", joint="pitch", coordinate=1),
        DisturbanceChannel("yaw_torque", joint="yaw", coordinate=2),
    ),
    sensor_spec=NXTSensorSpec(),
    make_sensor=make_nxt_sensor,
    watchdogs=(Watchdog("fall", "psi", FALL_LIMIT, Status.FELL, "the body pitch beyond 45 deg: fallen"),),
    analytic=make_analytic,
    analytic_variants=VARIANTS,
    voltage_limit=lambda p: float(p.V_max),
    input_model=pwm_input_model,
    measurement_names=MEASUREMENT_NAMES,
    reference_controller="nxt_servo_lqr",
    camera="follow",
)
