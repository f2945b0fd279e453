"""Write :class:`DiskParams` into the ``src/furuta_bench/models/qube_disk.xml`` spec through ``MjSpec``.

The same conventions as the pendulum QUBE (:func:`furuta_bench.devices.furuta.device.apply_furuta_params`):
integrator, timestep and gravity by :func:`furuta_bench.devices.mjcf.apply_simulation_options` (MuJoCo's
auto-reset off), the motor as MuJoCo's native ``dcmotor`` (``tau = gear K (V - K gear w) / R``
with ``K = km``, ``R = Rm km / kt``, ``gear = 1``: exactly ``kt (V - km w) / Rm``; the rotor
inertia as the actuator's ``armature``; the electrical time constant ``Lm / Rm`` when
``ModelOptions.motor_inductance`` is on).
"""

from __future__ import annotations

import mujoco

from furuta_bench.devices.furuta.params import QUBE_SERVO2
from furuta_bench.devices.mjcf import ModelOptions, apply_simulation_options
from furuta_bench.devices.qube_disk.params import DiskParams

__all__ = ["apply_params"]

_TRANSVERSE = 0.6
"""Transverse inertia of the disk and hub bodies as a fraction of the axial one: it never acts on
a body turning about a fixed vertical hinge, and 0.6 keeps MuJoCo's triangle inequality."""


def apply_params(spec: mujoco.MjSpec, params: DiskParams, options: ModelOptions = ModelOptions()) -> None:
    """Write every parameter (and the simulation options) into the disk's spec, in place."""
    p = params
    # Gravity acts along the disk's vertical axis, so it never enters the dynamics; the QUBE's g.
    apply_simulation_options(spec, options, gravity=QUBE_SERVO2.g, params=p)

    disk = spec.body("disk")
    disk.mass = p.md
    disk.ipos = [0.0, 0.0, 0.0]
    disk.inertia = [_TRANSVERSE * p.J_disk, _TRANSVERSE * p.J_disk, p.J_disk]
    geom = spec.geom("disk")
    geom.size = [p.rd, geom.size[1], geom.size[2]]
    mark = spec.geom("disk_mark")  # a red bar from the centre towards the rim: shows the rotation
    mark.pos = [0.5 * p.rd, 0.0, mark.pos[2]]
    mark.size = [0.45 * p.rd, mark.size[1], mark.size[2]]

    hub = spec.body("hub")
    hub.inertia = [_TRANSVERSE * p.J_hub, _TRANSVERSE * p.J_hub, p.J_hub] if p.J_hub > 0 else [1e-12, 1e-12, 1e-12]

    spec.joint("disk").damping = [p.D_disk, 0.0, 0.0]

    motor = spec.actuator("motor")
    motor.set_to_dcmotor(
        motorconst=[p.km, p.km],
        resistance=p.Rm * p.km / p.kt,
        inductance=[0.0, p.electrical_time_constant] if options.motor_inductance else [0.0, 0.0],
    )
    motor.gear = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    motor.armature = p.Jm
    motor.ctrlrange = [-p.V_max, p.V_max]
    motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
