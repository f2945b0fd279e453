"""Plants: the MuJoCo simulation and the analytic models, behind one small protocol.

The runner drives a :class:`Plant` and knows nothing of MuJoCo (dm_control's split): it resets
it, reads its state, and advances it ``n`` physics steps with the inputs held (zero-order
hold) and given disturbance torques. ``advance`` returns an :class:`~furuta_bench.core.events.Event`
when the simulation diverged, else None. There is one divergence rule for every plant
(:func:`divergence`): a non-finite state, a state beyond :data:`EXPLODED`, or (MuJoCo) one of
its instability warnings, which would otherwise be followed by a silent reset.

- :class:`MujocoPlant`: a device's MJCF model with parameters written through ``MjSpec``.
- :class:`AnalyticPlant`: a device's analytic model (exact, workbook, or a paper's) integrated
  by fixed-step RK4 at the same physics step, so results are comparable with MuJoCo's RK4.
- :class:`OdePlant`: the Furuta model by an adaptive high-order solver (DOP853), the
  reference of the fidelity report and the integrator study.
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import mujoco
import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.events import Event, Status
from furuta_bench.core.mujoco_log import route_mujoco_log_to_logging
from furuta_bench.devices.furuta.dynamics import FurutaDynamics
from furuta_bench.devices.furuta.params import FurutaParams
from furuta_bench.devices.mjcf import ModelOptions, compiled_model

if TYPE_CHECKING:
    from furuta_bench.devices.base import Device

route_mujoco_log_to_logging()  # MuJoCo's warnings go to logging, never to MUJOCO_LOG.TXT in the current directory

__all__ = ["Plant", "MujocoPlant", "AnalyticPlant", "OdePlant", "EXPLODED", "divergence", "make_plant"]

EXPLODED = 1e8
"""rad, rad/s (or m, m/s): a state entry beyond this has diverged."""


@runtime_checkable
class Plant(Protocol):
    """What the runner needs from a plant (``EpisodeLoop(..., plant=P)`` drives any object with these)."""

    params: object
    timestep: float

    def reset(self, x0) -> None: ...

    def state(self) -> np.ndarray: ...

    def advance(self, inputs: np.ndarray, n_steps: int, torques: np.ndarray | None = None) -> Event | None:
        """Hold ``inputs`` (array of volts, one per device input) and the disturbance ``torques``
        (one per device disturbance channel; None: none) for ``n_steps`` physics steps.
        Returns a ``DIVERGED`` Event if the simulation diverged, else None."""
        ...


def divergence(x: np.ndarray) -> str | None:
    """Why state ``x`` counts as diverged (non-finite or beyond :data:`EXPLODED`), or None."""
    for value in x.tolist():  # (a Python loop: faster than numpy for a handful of entries)
        if not -EXPLODED < value < EXPLODED:  # also true for NaN
            return "non-finite or exploding state"
    return None


def _check_state(x0, n: int) -> np.ndarray:
    x = np.asarray(x0, dtype=float)
    if x.shape != (n,) or not np.all(np.isfinite(x)):
        raise ConfigError(f"initial state: expected {n} finite numbers, got {x0!r}")
    return x


_INSTABILITY_WARNINGS = sorted(
    int(w)
    for w in (
        mujoco.mjtWarning.mjWARN_BADQACC,
        mujoco.mjtWarning.mjWARN_BADQVEL,
        mujoco.mjtWarning.mjWARN_BADQPOS,
        mujoco.mjtWarning.mjWARN_BADCTRL,
    )
)
# The four are neighbours in MuJoCo's enum (3..6 in 4.0.1): one slice of the counter array.
_WARNING_SLICE = slice(_INSTABILITY_WARNINGS[0], _INSTABILITY_WARNINGS[-1] + 1)
assert _INSTABILITY_WARNINGS == list(range(_WARNING_SLICE.start, _WARNING_SLICE.stop)), "MuJoCo's warning enum changed"


def _instability_warnings(data: mujoco.MjData) -> int:
    """How often MuJoCo warned of an unstable simulation (``data.warning.number`` is a live view)."""
    return int(data.warning.number[_WARNING_SLICE].sum())


_BOUND_CODECS: dict[tuple[int, str], tuple[weakref.ref, object]] = {}
_BOUND_CODECS_LIMIT = 64


def _bound_codec(device, model: mujoco.MjModel):
    """The device's state codec bound to ``model``, once per shared compiled model (binding the
    NXT's codec settles its contact first). Entries hold the model weakly: one whose model is gone
    (evicted from the compile cache) is bound anew, never mistaken for another at the same id."""
    key = (id(model), device.name)
    entry = _BOUND_CODECS.get(key)
    if entry is None or entry[0]() is not model:
        if len(_BOUND_CODECS) >= _BOUND_CODECS_LIMIT:
            _BOUND_CODECS.clear()
        entry = _BOUND_CODECS[key] = (weakref.ref(model), device.mujoco_state.bind(model))
    return entry[1]


class MujocoPlant:
    """A device's MJCF model, stepped with ``mj_step`` at the model's timestep.

    ``model`` is the process's cached compile for these parameters and options
    (:func:`furuta_bench.devices.mjcf.compiled_model`), shared by every plant built the same way, so it is
    read-only (``load_model`` gives a private copy to edit); ``data`` is the plant's own.
    """

    def __init__(
        self,
        plant: str,
        params=None,
        *,
        overrides: Mapping[str, object] | None = None,
        options: ModelOptions = ModelOptions(),
    ) -> None:
        from furuta_bench.devices import get_device

        self.device = get_device(plant)
        base = params if params is not None else self.device.params
        self.params = base.replace(overrides) if overrides else base
        self.model = compiled_model(self.device, self.params, options)  # shared with every plant of these parameters: read-only
        self.data = mujoco.MjData(self.model)
        self.timestep = float(self.model.opt.timestep)
        self.plant = self.device.name
        self._codec = _bound_codec(self.device, self.model)
        self._cached: tuple[float, np.ndarray] | None = None
        self._warnings_seen = 0
        self._actuators = np.array([self._id(mujoco.mjtObj.mjOBJ_ACTUATOR, name) for name in self.device.inputs], dtype=int)
        self._single_actuator = self.model.nu == 1 and len(self._actuators) == 1
        self._all_actuators = self._actuators.tolist() == list(range(self.model.nu))  # in order: a slice, not fancy indexing
        self._torque_dofs = np.array(
            [self.model.jnt_dofadr[self._id(mujoco.mjtObj.mjOBJ_JOINT, d.joint)] for d in self.device.disturbances], dtype=int
        )
        self._torques_held = False
        self._bind_views()

    _VIEWS = ("_ctrl", "_qfrc_applied", "_warning_counts")

    def _bind_views(self) -> None:
        """Live views into MjData (its buffers never move), resolved once instead of on every step."""
        self._ctrl = self.data.ctrl
        self._qfrc_applied = self.data.qfrc_applied
        self._warning_counts = self.data.warning.number[_WARNING_SLICE]

    def __getstate__(self) -> dict:
        """Pickling and ``copy.deepcopy`` copy the model and data, and bind the views anew to the copy's
        data (a copied view would be a detached array: the copy's steps would never see its commands)."""
        return {key: value for key, value in self.__dict__.items() if key not in self._VIEWS}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._bind_views()

    def _id(self, kind: mujoco.mjtObj, name: str) -> int:
        index = mujoco.mj_name2id(self.model, kind, name)
        if index < 0:
            raise ConfigError(f"{self.device.model_file}: no {kind.name.removeprefix('mjOBJ_').lower()} named {name!r}")
        return index

    def reset(self, x0) -> None:
        x = _check_state(x0, self.device.n_state)
        mujoco.mj_resetData(self.model, self.data)
        self._codec.write(self.data, x)
        mujoco.mj_forward(self.model, self.data)
        self._cached = None
        self._torques_held = False
        self._warnings_seen = _instability_warnings(self.data)

    def state(self) -> np.ndarray:
        """The state vector, a new array. The first call after ``advance`` returns the state that
        ``advance`` read for its divergence check (the runner reads each state once)."""
        cached, self._cached = self._cached, None
        if cached is not None and cached[0] == self.data.time:
            return cached[1]
        return self._codec.read(self.data)

    def advance(self, inputs: np.ndarray, n_steps: int, torques: np.ndarray | None = None) -> Event | None:
        data = self.data
        if self._single_actuator:
            self._ctrl[0] = inputs[0]
        elif self._all_actuators:
            self._ctrl[:] = inputs
        else:
            self._ctrl[self._actuators] = inputs
        if torques is not None:
            self._qfrc_applied[self._torque_dofs] = torques
            self._torques_held = True
        elif self._torques_held:  # None: no torques (written once, not on every quiet step)
            self._qfrc_applied[self._torque_dofs] = 0.0
            self._torques_held = False
        t_start = data.time
        mujoco.mj_step(self.model, data, nstep=n_steps)
        warnings = sum(self._warning_counts.tolist())
        if warnings != self._warnings_seen:  # counted once per advance: the count after the last one is kept
            self._warnings_seen = warnings
            self._cached = None
            return Event(t_start, Status.DIVERGED, "MuJoCo warned of a bad acceleration")
        x = self._codec.read(data)
        self._cached = (data.time, x)
        reason = divergence(x)
        return Event(t_start, Status.DIVERGED, reason) if reason else None


class AnalyticPlant:
    """A device's analytic model, integrated by classical fixed-step RK4 at ``timestep``.

    The same integrator and step as the MJCF models (RK4, 1 ms), so a closed loop on this plant
    differs from MuJoCo only by the model (the exact Furuta model agrees with MuJoCo to about
    1e-8 rad open loop). Inputs are clipped to the device's voltage limit, as MuJoCo's
    ``ctrlrange`` does.
    """

    def __init__(self, plant: str, params=None, *, variant: str | None = None, timestep: float | None = None) -> None:
        from furuta_bench.devices import get_device

        device = get_device(plant)
        plant = device.name
        if device.analytic is None:
            raise ConfigError(f"simulator: device {plant} has no analytic model")
        variant = variant or device.analytic_variants[0]
        if variant not in device.analytic_variants:
            raise ConfigError(f"simulator: unknown analytic model {variant!r} for {plant}; expected one of: {', '.join(device.analytic_variants)}")
        self.device = device
        self.plant = plant
        self.variant = variant
        self.params = params if params is not None else device.params
        self.model = device.analytic(self.params, variant)
        self.timestep = 1e-3 if timestep is None else float(timestep)
        self._v_max = device.voltage_limit(self.params)
        self._n_dof = device.n_state // 2
        self._coordinates = [d.coordinate for d in device.disturbances]
        self._x = np.zeros(device.n_state)
        self._time = 0.0

    def reset(self, x0) -> None:
        self._x = _check_state(x0, self.device.n_state).copy()
        self._time = 0.0

    def state(self) -> np.ndarray:
        return self._x.copy()

    def advance(self, inputs: np.ndarray, n_steps: int, torques: np.ndarray | None = None) -> Event | None:
        u = np.clip(np.asarray(inputs, dtype=float), -self._v_max, self._v_max)
        forces = np.zeros(self._n_dof)
        for coordinate, torque in zip(self._coordinates, () if torques is None else torques):
            forces[coordinate] += torque
        f, h, x = self.model.f, self.timestep, self._x
        t_start = self._time
        for _ in range(n_steps):
            k1 = f(x, u, forces)
            k2 = f(x + 0.5 * h * k1, u, forces)
            k3 = f(x + 0.5 * h * k2, u, forces)
            k4 = f(x + h * k3, u, forces)
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            if not np.all(np.isfinite(x)):
                break
        self._x = x
        self._time = t_start + n_steps * h
        reason = divergence(x)
        return Event(t_start, Status.DIVERGED, reason) if reason else None


def make_plant(plant: str | Device, params, simulator: str, timestep: float | None) -> MujocoPlant | AnalyticPlant:
    """The plant a scenario's ``simulator`` setting names: ``mujoco``, ``analytic`` or ``analytic:VARIANT``."""
    kind, _, variant = simulator.partition(":")
    if kind == "mujoco" and not variant:
        return MujocoPlant(plant, params, options=ModelOptions(timestep=timestep, visual=False))  # physics only: rendering loads its own
    if kind == "analytic":
        return AnalyticPlant(plant, params, variant=variant or None, timestep=timestep)
    raise ConfigError(f"simulator: expected mujoco, analytic or analytic:VARIANT, got {simulator!r}")


class OdePlant:
    """The Furuta analytic model integrated by scipy (DOP853, tight tolerances) over each hold."""

    def __init__(
        self,
        params: FurutaParams,
        *,
        variant: str = "exact",
        timestep: float = 1e-3,
        rtol: float = 1e-11,
        atol: float = 1e-12,
    ) -> None:
        self.params = params
        self.dynamics = FurutaDynamics(params, variant)
        self.timestep = timestep
        self._rtol, self._atol = rtol, atol
        self._x = np.zeros(4)

    def reset(self, x0) -> None:
        self._x = _check_state(x0, 4).copy()

    def state(self) -> np.ndarray:
        return self._x.copy()

    def advance(self, inputs: np.ndarray, n_steps: int, torques: np.ndarray | None = None) -> Event | None:
        """Hold ``inputs[0]`` volts for ``n_steps`` steps' worth of time (no disturbance torques)."""
        if torques is not None and np.any(torques):
            raise ConfigError("OdePlant takes no disturbance torques")
        v_max = self.params.V_max
        v = min(max(float(inputs[0]), -v_max), v_max)
        f = self.dynamics.f
        import scipy.integrate  # here, not at the top: a sweep worker that never builds this plant skips the import

        solution = scipy.integrate.solve_ivp(
            lambda _t, x: f(x, v),
            (0.0, n_steps * self.timestep),
            self._x,
            method="DOP853",
            rtol=self._rtol,
            atol=self._atol,
        )
        if not solution.success or divergence(solution.y[:, -1]):
            return Event(0.0, Status.DIVERGED, f"ODE integration failed: {solution.message}")
        self._x = solution.y[:, -1]
        return None
