"""Load the devices' MJCF models and write parameters into them through ``MjSpec``.

The XML files in ``src/furuta_bench/models/`` are complete, loadable models whose numbers equal the devices'
presets. :func:`load_model` always writes the given parameters into the spec before compiling
(through the device's ``apply_params``), so an override (``mp = 0.026``, a damping, the cable
stiffness, the voltage limit...) produces a modified model without any edited copy of the XML.

Compiled models are cached per process (:func:`compiled_model`), keyed on the exact parameter
and option values (floats by their bits), the model file (path, size, modification time) and the
device's ``apply_params``: a sweep worker that runs many episodes of the same plant compiles each
distinct model once (a compile is ~6-16 ms, a 10 s episode's physics ~80 ms). The cached model
is shared and read-only (the plant steps it with its own ``MjData``); :func:`load_model` returns a
private copy (``mj_copyModel``, bit-identical to a fresh compile), so a caller that edits its model
never changes anyone else's.
"""

from __future__ import annotations

import collections
import copy
import dataclasses
import importlib.resources
import math
import pathlib
from collections.abc import Mapping
from typing import TYPE_CHECKING

import mujoco

from furuta_bench.core.errors import ConfigError

if TYPE_CHECKING:
    from furuta_bench.devices.base import Device

__all__ = [
    "INTEGRATORS",
    "ModelOptions",
    "model_path",
    "load_spec",
    "apply_simulation_options",
    "load_model",
    "compiled_model",
    "clear_model_cache",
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
        integrator: MuJoCo integrator name (``RK4`` by default; see src/furuta_bench/models/README.md).
        timestep: physics step in seconds; ``None`` means 1 ms, or the step that
            :func:`inductance_timestep` picks when ``motor_inductance`` is on.
        motor_inductance: model the armature current as a state (dcmotor ``inductance``).
            Its time constant Lm/Rm (0.14 ms on the QUBE) needs a sub-millisecond step.
        visual: keep the visual-only assets (the textures: sky and floor). ``False`` gives a
            model for simulation only: the same physics, bit for bit (textures enter no
            dynamics), compiled about 8x faster (the built-in textures are generated at
            compile time: ~5 of ~6 ms on the QUBE) and 11 kB instead of 1.4 MB; rendering
            needs ``True``.
    """

    integrator: str = "RK4"
    timestep: float | None = None
    motor_inductance: bool = False
    visual: bool = True

    def __post_init__(self) -> None:
        if self.integrator not in INTEGRATORS:
            raise ConfigError(f"ModelOptions.integrator: unknown integrator {self.integrator!r}; expected one of: {', '.join(INTEGRATORS)}")
        if self.timestep is not None and not (0.0 < self.timestep <= 0.01):
            raise ConfigError(f"ModelOptions.timestep: expected 0 < timestep <= 0.01 s, got {self.timestep!r}")
        for name in ("motor_inductance", "visual"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"ModelOptions.{name}: expected true or false, got {getattr(self, name)!r}")


def model_path(plant: str | Device) -> pathlib.Path:
    """Path of a device's MJCF file, inside the installed package."""
    from furuta_bench.devices import get_device

    name = get_device(plant).model_file
    return pathlib.Path(str(importlib.resources.files("furuta_bench.models").joinpath(name)))


def load_spec(plant: str | Device) -> mujoco.MjSpec:
    """The device's MJCF as an editable ``MjSpec`` (no parameters applied)."""
    return mujoco.MjSpec.from_file(str(model_path(plant)))


def inductance_timestep(params) -> float:
    """Largest physics step (from a ladder that divides 1 ms) not above a quarter of Lm/Rm.

    RK4 diverges above ``h = 2.78 Lm/Rm`` (measured: 0.5 ms diverges on the QUBE, 0.25 ms on
    the SRV02). The current's effect on the motion converges only linearly in ``h`` (measured;
    consistent with the current reaching the force one step late), so a quarter of the time
    constant is needed to get that effect within about 10 % (src/furuta_bench/models/README.md,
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


def _exact(value: object) -> object:
    """A hashable stand-in for ``value`` that tells apart every two values that could compile differently
    (floats by their bits, so ``-0.0`` and ``0.0`` are two keys; arrays by dtype, shape and bytes)."""
    if isinstance(value, float):
        return ("float", value.hex()) if math.isfinite(value) else ("float", repr(value))
    if isinstance(value, (bool, int, str, type(None))):
        return (type(value).__name__, value)
    if isinstance(value, (tuple, list)):
        return (type(value).__name__, tuple(_exact(v) for v in value))
    if isinstance(value, Mapping):
        return ("mapping", tuple(sorted((str(k), _exact(v)) for k, v in value.items())))
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return (type(value).__qualname__, tuple((f.name, _exact(getattr(value, f.name))) for f in dataclasses.fields(value)))
    try:
        import numpy as np

        if isinstance(value, np.ndarray):
            return ("ndarray", value.dtype.str, value.shape, value.tobytes())
        if isinstance(value, np.generic):
            return _exact(value.item())
    except ImportError:  # pragma: no cover - numpy is a dependency
        pass
    return (type(value).__qualname__, repr(value))


_CACHE_SIZE = 64
"""Compiled models kept per process (a QUBE model is a few tens of kB)."""
_MODELS: collections.OrderedDict[tuple, mujoco.MjModel] = collections.OrderedDict()


def clear_model_cache() -> None:
    """Forget every cached compiled model (tests; a long-lived process after editing a model file)."""
    _MODELS.clear()


def _drop_textures(spec: mujoco.MjSpec) -> None:
    """Remove the textures (visual only) and the materials' references to them."""
    for material in spec.materials:
        material.textures = [""] * len(material.textures)
    for texture in list(spec.textures):
        spec.delete(texture)


def compiled_model(plant: str, params, options: ModelOptions = ModelOptions()) -> mujoco.MjModel:
    """The device's model compiled with exactly ``params`` and ``options``, from this process's cache.

    The returned model is **shared**: treat it as read-only (make a fresh ``MjData`` per episode);
    :func:`load_model` gives a private copy. The key holds the model file's path, size and
    modification time and the device's ``apply_params``, so an edited file or a replaced writer
    compiles anew (the files it includes are not checked: :func:`clear_model_cache` after editing
    one in a running process); a spec MuJoCo rejects raises ConfigError every time (failures are
    not cached).
    """
    from furuta_bench.devices import get_device

    device = get_device(plant)
    path = model_path(device)
    stat = path.stat()
    key = (device.name, str(path), stat.st_size, stat.st_mtime_ns, device.apply_params, _exact(params), _exact(options))
    model = _MODELS.get(key)
    if model is not None:
        _MODELS.move_to_end(key)
        return model
    spec = mujoco.MjSpec.from_file(str(path))
    device.apply_params(spec, params, options)
    if not options.visual:
        _drop_textures(spec)
    try:
        model = spec.compile()
    except ValueError as error:  # MuJoCo's compiler message names the element
        raise ConfigError(f"{path}: MuJoCo rejected the parameters: {error}") from None
    _MODELS[key] = model
    while len(_MODELS) > _CACHE_SIZE:
        _MODELS.popitem(last=False)
    return model


def load_model(
    plant: str | Device,
    params=None,
    *,
    overrides: Mapping[str, object] | None = None,
    options: ModelOptions = ModelOptions(),
) -> tuple[mujoco.MjModel, object]:
    """Compile a device's model with its parameters; returns ``(model, params_used)``.

    The model is the caller's own copy of the process's cached compile (:func:`compiled_model`):
    bit-identical to compiling the spec again, and free to edit.

    Args:
        plant: a device or its name (``qube``, ``srv02``, ...; see :mod:`furuta_bench.devices`).
        params: full parameter set; default: the device's preset.
        overrides: field name -> value changes on top of ``params`` (``{"mp": 0.026}``);
            unknown names and non-physical values raise :class:`ConfigError`.
        options: integrator, timestep, motor inductance.
    """
    from furuta_bench.devices import get_device

    device = get_device(plant)
    base = params if params is not None else device.params
    used = base.replace(overrides) if overrides else base
    return copy.copy(compiled_model(device, used, options)), used
