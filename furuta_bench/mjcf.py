"""Load the devices' MJCF models and write parameters into them through ``MjSpec``.

The XML files in ``models/`` are complete, loadable models whose numbers equal the devices'
presets. :func:`load_model` always writes the given parameters into the spec before compiling
(through the device's ``apply_params``), so an override (``mp = 0.026``, a damping, the cable
stiffness, the voltage limit...) produces a modified model without any edited copy of the XML.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import pathlib
from collections.abc import Mapping

import mujoco

from furuta_bench.errors import ConfigError

__all__ = [
    "INTEGRATORS",
    "ModelOptions",
    "model_path",
    "load_spec",
    "apply_simulation_options",
    "load_model",
    "inductance_timestep",
]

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
            raise ConfigError(f"ModelOptions.integrator: unknown integrator {self.integrator!r}; expected one of: {', '.join(INTEGRATORS)}")
        if self.timestep is not None and not (0.0 < self.timestep <= 0.01):
            raise ConfigError(f"ModelOptions.timestep: expected 0 < timestep <= 0.01 s, got {self.timestep!r}")


def model_path(plant: str) -> pathlib.Path:
    """Path of a device's MJCF file, inside the installed package."""
    from furuta_bench.devices import get_device

    name = get_device(plant).model_file
    return pathlib.Path(str(importlib.resources.files("furuta_bench.models").joinpath(name)))


def load_spec(plant: str) -> mujoco.MjSpec:
    """The device's MJCF as an editable ``MjSpec`` (no parameters applied)."""
    return mujoco.MjSpec.from_file(str(model_path(plant)))


def inductance_timestep(params) -> float:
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


def apply_simulation_options(spec: mujoco.MjSpec, options: ModelOptions, *, gravity: float, params=None) -> None:
    """Write the integrator, the physics step and gravity into the spec, and keep divergence visible.

    ``params`` (with an ``electrical_time_constant``) is needed only when ``options.motor_inductance``
    asks for the inductance step.
    """
    spec.option.gravity = [0.0, 0.0, -gravity]
    spec.option.integrator = INTEGRATORS[options.integrator]
    timestep = options.timestep
    if timestep is None:
        timestep = inductance_timestep(params) if options.motor_inductance else 1e-3
    spec.option.timestep = timestep
    # A diverged state must stay diverged so the harness can see and report it: MuJoCo's
    # default is to reset the simulation to its initial state, silently, on a bad acceleration.
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET


def load_model(
    plant: str,
    params=None,
    *,
    overrides: Mapping[str, object] | None = None,
    options: ModelOptions = ModelOptions(),
) -> tuple[mujoco.MjModel, object]:
    """Compile a device's model with its parameters; returns ``(model, params_used)``.

    Args:
        plant: a device name (``qube``, ``srv02``, ...; see :mod:`furuta_bench.devices`).
        params: full parameter set; default: the device's preset.
        overrides: field name -> value changes on top of ``params`` (``{"mp": 0.026}``);
            unknown names and non-physical values raise :class:`ConfigError`.
        options: integrator, timestep, motor inductance.
    """
    from furuta_bench.devices import get_device

    device = get_device(plant)
    base = params if params is not None else device.params
    used = base.replace(overrides) if overrides else base
    spec = load_spec(plant)
    device.apply_params(spec, used, options)
    try:
        model = spec.compile()
    except ValueError as error:  # MuJoCo's compiler message names the element
        raise ConfigError(f"{model_path(plant)}: MuJoCo rejected the parameters: {error}") from None
    return model, used
