"""What the two Furuta devices (QUBE-Servo 2 and SRV02 + ROTPEN) share.

State ``[theta, alpha, dtheta, dalpha]`` (:mod:`furuta_bench.devices.furuta.conventions`), one motor, arm
and pendulum encoders, torque disturbances on both joints, the arm watchdog, the exact and
workbook analytic models of :mod:`furuta_bench.devices.furuta.dynamics` (and the seed papers' own models of
:mod:`furuta_bench.devices.furuta.paper_models` as further variants), and the MJCF parameter writer.
:func:`furuta_device` builds a device record from the few facts in which the two differ.
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np

from furuta_bench.core.events import Status
from furuta_bench.devices.base import Channel, Device, DisturbanceChannel, JointCodec, Watchdog
from furuta_bench.devices.furuta.dynamics import VARIANTS, FurutaAnalyticModel
from furuta_bench.devices.furuta.paper_models import PAPER_VARIANTS, paper_model
from furuta_bench.devices.furuta.params import FurutaParams
from furuta_bench.devices.furuta.sensors import Sensor, SensorSpec
from furuta_bench.devices.mjcf import ModelOptions, apply_simulation_options

__all__ = ["FURUTA_STATE", "apply_furuta_params", "furuta_device"]

FURUTA_STATE = (
    Channel("theta", "rad", angle=True),
    Channel("alpha", "rad", angle=True),
    Channel("dtheta", "rad/s"),
    Channel("dalpha", "rad/s"),
)


def apply_furuta_params(spec: mujoco.MjSpec, params: FurutaParams, options: ModelOptions = ModelOptions()) -> None:
    """Write every parameter (and the simulation options) into a Furuta MJCF spec, in place."""
    p = params
    apply_simulation_options(spec, options, gravity=p.g, params=p)

    arm = spec.body("arm")
    arm.mass = p.mr
    arm.ipos = [p.lr, 0.0, 0.0]
    arm.inertia = [min(arm.inertia[0], p.Jr), p.Jr, p.Jr]

    hub = spec.body("hub")
    hub.inertia = [0.6 * p.J_hub, 0.6 * p.J_hub, p.J_hub] if p.J_hub > 0 else [1e-12, 1e-12, 1e-12]

    pendulum = spec.body("pendulum")
    pendulum.pos = [p.Lr, pendulum.pos[1], pendulum.pos[2]]
    pendulum.mass = p.mp
    pendulum.ipos = [0.0, 0.0, p.lp]
    pendulum.inertia = [p.Jp, p.Jp, p.Jp_axial]
    rod = spec.geom("pendulum_rod")
    rod.fromto = [rod.fromto[0], rod.fromto[1], rod.fromto[2], rod.fromto[0], rod.fromto[1], rod.fromto[2] + p.Lp]

    arm_joint = spec.joint("arm")
    arm_joint.damping = [p.Dr, 0.0, 0.0]
    arm_joint.stiffness = [p.K_cable, 0.0, 0.0]
    arm_joint.springref = 0.0
    arm_joint.frictionloss = p.arm_friction
    spec.joint("pendulum").damping = [p.Dp, 0.0, 0.0]

    motor = spec.actuator("motor")
    # dcmotor: tau = gear K (V - K gear w) / R. With K = km and R = Rm km / (eta kt) this is
    # exactly eta Kg kt (V - Kg km w) / Rm; the electrical time constant stays Lm / Rm.
    motor.set_to_dcmotor(
        motorconst=[p.km, p.km],
        resistance=p.Rm * p.km / (p.eta * p.kt),
        inductance=[0.0, p.electrical_time_constant] if options.motor_inductance else [0.0, 0.0],
    )
    motor.gear = [p.Kg, 0.0, 0.0, 0.0, 0.0, 0.0]
    motor.armature = p.Jm
    motor.ctrlrange = [-p.V_max, p.V_max]
    motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE


def _analytic_model(params: FurutaParams, variant: str):
    """``exact`` / ``workbook`` on the scenario's parameters; a paper's variant on its own table
    (:mod:`furuta_bench.devices.furuta.paper_models`)."""
    if variant in VARIANTS:
        return FurutaAnalyticModel(params, variant)
    return paper_model(variant)


def _furuta_sensor(spec: SensorSpec, period: float, rng: np.random.Generator, params: FurutaParams | None = None) -> Sensor:
    return Sensor(spec, period, rng)


def furuta_device(
    *,
    name: str,
    title: str,
    model_file: str,
    params: FurutaParams,
    encoder_counts: int,
    arm_trip: float,
    arm_trip_source: str,
    baseline_tuning: Mapping[str, Mapping[str, object]] | None = None,
) -> Device[FurutaParams, SensorSpec]:
    """A Furuta device record: the shared layout plus what differs between the two plants."""
    return Device(
        name=name,
        title=title,
        model_file=model_file,
        params=params,
        apply_params=apply_furuta_params,
        mujoco_state=JointCodec(("arm", "pendulum")),
        state=FURUTA_STATE,
        inputs=("motor",),
        tracked="theta",
        balanced="alpha",
        disturbances=(
            DisturbanceChannel("arm_torque", joint="arm", coordinate=0),
            DisturbanceChannel("pendulum_torque", joint="pendulum", coordinate=1),
        ),
        sensor_spec=SensorSpec(arm_counts=encoder_counts, pendulum_counts=encoder_counts),
        make_sensor=_furuta_sensor,
        watchdogs=(Watchdog("arm_trip", "theta", arm_trip, Status.ARM_TRIP, arm_trip_source),),
        analytic=_analytic_model,
        analytic_variants=VARIANTS + PAPER_VARIANTS.get(name, ()),
        voltage_limit=lambda p: float(p.V_max),
        baseline_tuning=baseline_tuning or {},
        reference_controller="lqr",
    )
