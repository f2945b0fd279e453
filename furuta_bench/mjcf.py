"""Load the MJCF plants and write parameters into them through ``MjSpec``.

The XML files in ``models/`` are complete, loadable models whose numbers equal the presets of
:mod:`furuta_bench.params`. :func:`load_model` always writes the given parameters into the
spec before compiling, so an override (``mp = 0.026``, a damping, the cable stiffness, the
voltage limit...) produces a modified model without any edited copy of the XML.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import pathlib
from collections.abc import Mapping

import mujoco

from furuta_bench.errors import ConfigError
from furuta_bench.params import FurutaParams, params_for

__all__ = [
    "MODEL_FILES",
    "INTEGRATORS",
    "ModelOptions",
    "model_path",
    "load_spec",
    "apply_params",
    "load_model",
    "inductance_timestep",
]

MODEL_FILES = {"qube": "qube_servo2.xml", "srv02": "srv02_rotpen.xml"}
INTEGRATORS = {
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}
# Physics steps that divide every control period the harness offers (1, 2, 10, 20 ms).
_TIMESTEP_LADDER = (1e-3, 5e-4, 2.5e-4, 2e-4, 1.25e-4, 1e-4, 5e-5, 2.5e-5, 2e-5, 1e-5)


@dataclasses.dataclass(frozen=True, kw_only=True)
class ModelOptions:
    """Simulation options that are not physical parameters of the device.

    Attributes:
        integrator: MuJoCo integrator name (``RK4`` by default; see models/README.md).
        timestep: physics step in seconds; ``None`` means 1 ms, or the step that
            :func:`inductance_timestep` picks when ``motor_inductance`` is on.
        motor_inductance: model the armature current as a state (dcmotor ``inductance``).
            Its time constant Lm/Rm (0.14 ms on the QUBE) needs a sub-millisecond step.
    """

    integrator: str = "RK4"
    timestep: float | None = None
    motor_inductance: bool = False

    def __post_init__(self) -> None:
        if self.integrator not in INTEGRATORS:
            raise ConfigError(
                f"ModelOptions.integrator: unknown integrator {self.integrator!r}; expected one of: "
                f"{', '.join(INTEGRATORS)}"
            )
        if self.timestep is not None and not (0.0 < self.timestep <= 0.01):
            raise ConfigError(f"ModelOptions.timestep: expected 0 < timestep <= 0.01 s, got {self.timestep!r}")


def model_path(plant: str) -> pathlib.Path:
    """Path of a plant's MJCF file, inside the installed package."""
    try:
        name = MODEL_FILES[plant]
    except KeyError:
        raise ConfigError(f"unknown plant {plant!r}; expected one of: {', '.join(MODEL_FILES)}") from None
    return pathlib.Path(str(importlib.resources.files("furuta_bench.models").joinpath(name)))


def load_spec(plant: str) -> mujoco.MjSpec:
    """The plant's MJCF as an editable ``MjSpec`` (no parameters applied)."""
    return mujoco.MjSpec.from_file(str(model_path(plant)))


def inductance_timestep(params: FurutaParams) -> float:
    """Largest physics step (from a ladder that divides 1 ms) not above a quarter of Lm/Rm.

    RK4 diverges above ``h = 2.78 Lm/Rm`` (measured: 0.5 ms diverges on the QUBE, 0.25 ms on
    the SRV02). The current's effect on the motion converges only linearly in ``h`` (measured;
    consistent with the current reaching the force one step late), so a quarter of the time
    constant is needed to get that effect within about 10 % (models/README.md,
    benchmarks/integrator_study.py).
    """
    tau = params.electrical_time_constant
    if tau <= 0.0:
        raise ConfigError("motor_inductance needs Lm > 0")
    for h in _TIMESTEP_LADDER:
        if h <= tau / 4.0:
            return h
    return _TIMESTEP_LADDER[-1]


def apply_params(spec: mujoco.MjSpec, params: FurutaParams, options: ModelOptions = ModelOptions()) -> None:
    """Write every parameter (and the options) into the spec, in place."""
    p = params
    spec.option.gravity = [0.0, 0.0, -p.g]
    spec.option.integrator = INTEGRATORS[options.integrator]
    timestep = options.timestep
    if timestep is None:
        timestep = inductance_timestep(p) if options.motor_inductance else 1e-3
    spec.option.timestep = timestep
    # A diverged state must stay diverged so the harness can see and report it: MuJoCo's
    # default is to reset the simulation to its initial state, silently, on a bad acceleration.
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET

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


def load_model(
    plant: str,
    params: FurutaParams | None = None,
    *,
    overrides: Mapping[str, object] | None = None,
    options: ModelOptions = ModelOptions(),
) -> tuple[mujoco.MjModel, FurutaParams]:
    """Compile a plant with its parameters; returns ``(model, params_used)``.

    Args:
        plant: ``qube`` or ``srv02``.
        params: full parameter set; default: the plant's preset.
        overrides: field name -> value changes on top of ``params`` (``{"mp": 0.026}``);
            unknown names and non-physical values raise :class:`ConfigError`.
        options: integrator, timestep, motor inductance.
    """
    base = params if params is not None else params_for(plant)
    used = base.replace(overrides) if overrides else base
    spec = load_spec(plant)
    apply_params(spec, used, options)
    try:
        model = spec.compile()
    except ValueError as error:  # MuJoCo's compiler message names the element
        raise ConfigError(f"{model_path(plant)}: MuJoCo rejected the parameters: {error}") from None
    return model, used
