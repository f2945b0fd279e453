"""Write :class:`NXTParams` into ``src/furuta_bench/models/nxtway_gs.xml`` through ``MjSpec``, and read the state.

Motors as in :func:`furuta_bench.devices.furuta.device.apply_furuta_params`: MuJoCo's native ``dcmotor``
computes ``tau = gear K (V - K gear w) / R``; with ``K = Kb``, ``R = Rm Kb / Kt`` and
``gear = n`` this is ``n Kt (V - n Kb w) / Rm`` ([NXT] eq. 3.21-3.25; ``w`` is the wheel's rate
relative to the body, the document's ``dtheta - dpsi``). The rotor inertia is the actuator's
``armature`` (reflected as ``n^2 Jm``), the body-motor friction ``fm`` the wheel hinge's damping.
``fw`` (wheel-floor viscous friction, 0 in the document) is a damping on the body's forward
slide: ``-2 fw dtheta`` on theta, which is ``fw / R^2`` per unit of forward speed per wheel.

Contact: one sphere of radius ``R`` per wheel against the floor (explicit ``pair``), elliptic
cones, sliding friction ``floor_friction``, and the stiffest contact MuJoCo allows at the
physics step (``solref`` time constant ``2 h``, critically damped). The codec settles the
contact's static penetration once per compiled model so an episode starts loaded (no slip at
t = 0). docs/nxt.md has the measured slip (<= 1 % of the distance rolled).
"""

from __future__ import annotations

import collections
import dataclasses
import hashlib
import threading

import mujoco
import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices.mjcf import ModelOptions, apply_simulation_options
from furuta_bench.devices.nxt.params import NXTParams

__all__ = ["apply_params", "NXTStateCodec", "BoundNXTCodec", "STATE_NAMES", "SLIDE_JOINTS", "CONTACT_SOLIMP", "load_nxt_model"]

STATE_NAMES = ("theta", "psi", "phi", "dtheta", "dpsi", "dphi")
"""Channel order of the NXT state: mean wheel angle (absolute: joint angle + pitch), body pitch,
yaw, then their rates (rad, rad/s)."""

SLIDE_JOINTS = ("x", "y", "z")
WHEEL_PAIRS = ("floor_left", "floor_right")
"""The two tyre-floor contact pairs of the MJCF, whose impedance `CONTACT_SOLIMP` sets."""
CONTACT_SOLIMP = (0.99, 0.999, 0.0001, 0.5, 2.0)
"""Tyre contact impedance: near-rigid from 0.1 mm of penetration (MuJoCo's default 0.9/0.95/1 mm
lets the robot sink 5 um and slip more at the start of a step; docs/nxt.md)."""
_TRANSVERSE_MIN = 1e-9


def apply_params(spec: mujoco.MjSpec, params: NXTParams, options: ModelOptions = ModelOptions()) -> None:
    """Write every parameter (and the simulation options) into the NXT spec, in place."""
    p = params
    if options.motor_inductance:
        raise ConfigError("ModelOptions.motor_inductance: the NXT motor model has no inductance ([NXT] eq. 3.21 neglects it)")
    apply_simulation_options(spec, options, gravity=p.g)
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC

    body = spec.body("body")
    body.pos = [0.0, 0.0, p.R]
    body.mass = p.M
    body.ipos = [0.0, 0.0, p.L]
    body.inertia = [p.J_roll, p.J_psi, p.J_phi]
    chassis = spec.geom("chassis")
    chassis.pos = [0.0, 0.0, p.H / 2]
    chassis.size = [p.D / 2, max(p.W / 2 - p.wheel_width, p.wheel_width / 2), p.H / 2]
    spec.joint("x").damping = [p.fw / p.R**2 * 2.0, 0.0, 0.0]

    for side, sign in (("left", 1.0), ("right", -1.0)):
        wheel = spec.body(f"wheel_{side}")
        wheel.pos = [0.0, sign * p.W / 2, 0.0]
        wheel.mass = p.m
        wheel.ipos = [0.0, 0.0, 0.0]
        wheel.inertia = [max(p.Jw_diameter, _TRANSVERSE_MIN), p.Jw, max(p.Jw_diameter, _TRANSVERSE_MIN)]
        tyre = spec.geom(f"tyre_{side}")
        tyre.size = [p.R, p.wheel_width / 2, 0.0]
        hub = spec.geom(f"hub_{side}")
        hub.size = [0.375 * p.R, p.wheel_width / 2 + 0.0005, 0.0]
        spoke = spec.geom(f"spoke_{side}")  # shows the wheel turning in videos
        spoke.pos = [0.5 * p.R, 0.0, 0.0]
        spoke.size = [0.3 * p.R, p.wheel_width / 2 + 0.0006, 0.075 * p.R]
        spec.geom(f"contact_{side}").size = [p.R, 0.0, 0.0]
        spec.joint(f"wheel_{side}").damping = [p.fm, 0.0, 0.0]

        motor = spec.actuator(f"motor_{side}")
        motor.set_to_dcmotor(motorconst=[p.Kb, p.Kb], resistance=p.Rm * p.Kb / p.Kt, inductance=[0.0, 0.0])
        motor.gear = [p.n, 0.0, 0.0, 0.0, 0.0, 0.0]
        motor.armature = p.Jm
        motor.ctrlrange = [-p.V_max, p.V_max]
        motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE

    timestep = spec.option.timestep
    for name in WHEEL_PAIRS:
        pair = spec.pair(name)
        pair.friction = [p.floor_friction, p.floor_friction, 0.0, 0.0, 0.0]
        pair.solref = [2.0 * timestep, 1.0]
        pair.solimp = list(CONTACT_SOLIMP)
        pair.condim = 3
    spec.pair("floor_chassis").friction = [p.floor_friction, p.floor_friction, 0.0, 0.0, 0.0]


@dataclasses.dataclass(frozen=True)
class NXTStateCodec:
    """Reads and writes ``[theta, psi, phi, dtheta, dpsi, dphi]`` (:data:`STATE_NAMES`).

    ``theta`` is the mean of the two wheels' absolute angles, ``(q_l + q_r) / 2 + psi`` with
    ``q`` the wheel hinges (relative to the body). Writing a state rolls the wheels without slip:
    ``theta_l,r = theta -/+ W phi / (2 R)`` ([NXT] eq. 3.1), the axle's middle at
    ``R theta (cos phi, sin phi)``, its height at the contact's static penetration.
    """

    def bind(self, model: mujoco.MjModel) -> BoundNXTCodec:
        return BoundNXTCodec(model)


class BoundNXTCodec:
    """:class:`NXTStateCodec` resolved against one compiled model."""

    def __init__(self, model: mujoco.MjModel) -> None:
        def joint(name: str) -> tuple[int, int]:
            joint_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if joint_id < 0:
                raise ConfigError(f"MJCF model has no joint {name!r} (the NXT needs x, y, z, yaw, pitch, wheel_left, wheel_right)")
            return int(model.jnt_qposadr[joint_id]), int(model.jnt_dofadr[joint_id])

        self._x, self._y, self._z, self._yaw, self._pitch, self._left, self._right = (
            joint(n) for n in (*SLIDE_JOINTS, "yaw", "pitch", "wheel_left", "wheel_right")
        )
        wheel = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "contact_left")
        self.radius = float(model.geom_size[wheel][0])
        self.track = 2.0 * abs(float(model.body_pos[model.geom_bodyid[wheel]][1]))
        self.rest_height = _static_sink(model, self._z)
        self._addresses = (self._pitch[0], self._left[0], self._right[0], self._yaw[0], self._pitch[1], self._left[1], self._right[1], self._yaw[1])

    def read(self, data: mujoco.MjData) -> np.ndarray:
        """The state, a new array (plain floats inside: this runs after every plant step)."""
        q, v = data.qpos.tolist(), data.qvel.tolist()
        pitch_q, left_q, right_q, yaw_q, pitch_v, left_v, right_v, yaw_v = self._addresses
        psi, dpsi = q[pitch_q], v[pitch_v]
        return np.array([0.5 * (q[left_q] + q[right_q]) + psi, psi, q[yaw_q], 0.5 * (v[left_v] + v[right_v]) + dpsi, dpsi, v[yaw_v]])

    def write(self, data: mujoco.MjData, x: np.ndarray) -> None:
        theta, psi, phi, dtheta, dpsi, dphi = (float(value) for value in x)
        half_turn = self.track / (2.0 * self.radius)
        q, v = data.qpos, data.qvel
        q[self._x[0]] = self.radius * theta * np.cos(phi)
        q[self._y[0]] = self.radius * theta * np.sin(phi)
        q[self._z[0]] = self.rest_height
        q[self._yaw[0]] = phi
        q[self._pitch[0]] = psi
        q[self._left[0]] = theta - half_turn * phi - psi
        q[self._right[0]] = theta + half_turn * phi - psi
        v[self._x[1]] = self.radius * dtheta * np.cos(phi)
        v[self._y[1]] = self.radius * dtheta * np.sin(phi)
        v[self._z[1]] = 0.0
        v[self._yaw[1]] = dphi
        v[self._pitch[1]] = dpsi
        v[self._left[1]] = dtheta - half_turn * dphi - dpsi
        v[self._right[1]] = dtheta + half_turn * dphi - dpsi

    def slide_velocity(self, data: mujoco.MjData) -> np.ndarray:
        """Velocity of the axle's middle in the floor plane, m/s, shape (2,)."""
        return np.array([data.qvel[self._x[1]], data.qvel[self._y[1]]])


_SINK_CACHE_SIZE = 32
_sink_cache: collections.OrderedDict[bytes, float] = collections.OrderedDict()
_sink_lock = threading.Lock()


def _model_digest(model: mujoco.MjModel) -> bytes:
    """sha1 of the model's binary form (``mj_saveModel``): equal digests, equal simulations."""
    buffer = np.empty(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    return hashlib.sha1(buffer).digest()


def _static_sink(model: mujoco.MjModel, z: tuple[int, int]) -> float:
    """Height of the axle (slide ``z``) at which the contacts carry the robot's weight, m.

    Settled once per compiled model: 0.2 s upright with only ``z`` free (the other coordinates
    held at rest), deterministic. Starting there keeps the first steps from slipping. Remembered
    per model content (every episode compiles the same model again, and the 200 steps cost more
    than hashing it), so the value is the one a fresh settle gives, bit for bit.
    """
    digest = _model_digest(model)
    with _sink_lock:
        height = _sink_cache.get(digest)
        if height is not None:
            _sink_cache.move_to_end(digest)
            return height
    height = _settle(model, z)
    with _sink_lock:
        _sink_cache[digest] = height
        while len(_sink_cache) > _SINK_CACHE_SIZE:
            _sink_cache.popitem(last=False)
    return height


def _settle(model: mujoco.MjModel, z: tuple[int, int]) -> float:
    """The settle itself: only ``z`` free, 0.2 s."""
    data = mujoco.MjData(model)
    held = [i for i in range(model.nv) if i != z[1]]
    steps = int(round(0.2 / model.opt.timestep))
    for _ in range(steps):
        mujoco.mj_step(model, data)
        data.qvel[held] = 0.0
        data.qpos[: model.nq] = np.where(np.arange(model.nq) == z[0], data.qpos, 0.0)
    return float(data.qpos[z[0]])


def load_nxt_model(params: NXTParams, options: ModelOptions = ModelOptions()) -> mujoco.MjModel:
    """Compile ``src/furuta_bench/models/nxtway_gs.xml`` with ``params`` written in (for studies and tests)."""
    import importlib.resources

    path = importlib.resources.files("furuta_bench.models").joinpath("nxtway_gs.xml")
    spec = mujoco.MjSpec.from_file(str(path))
    apply_params(spec, params, options)
    try:
        return spec.compile()
    except ValueError as error:
        raise ConfigError(f"nxtway_gs.xml: MuJoCo rejected the parameters: {error}") from None
