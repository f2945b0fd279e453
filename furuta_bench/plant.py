"""Plants: the MuJoCo rigid-body simulation and the analytic model, behind one small interface.

Both hold the motor voltage constant over each ``advance`` call (zero-order hold), clip it to
``+-V_max`` as the amplifier does, and expose the state ``[theta, alpha, dtheta, dalpha]``.
Tests and the fidelity report run them side by side.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

import mujoco
import numpy as np
import scipy.integrate

from furuta_bench.dynamics import FurutaDynamics
from furuta_bench.errors import ConfigError
from furuta_bench.mjcf import ModelOptions, load_model
from furuta_bench.params import FurutaParams

__all__ = ["Plant", "MujocoPlant", "OdePlant", "SimulationDiverged"]


class SimulationDiverged(RuntimeError):
    """The state became non-finite or MuJoCo flagged instability (it would silently reset)."""


class Plant(Protocol):
    """What the harness needs from a plant."""

    params: FurutaParams
    timestep: float

    def reset(self, x0) -> None: ...

    def advance(self, voltage: float, n_steps: int) -> None: ...

    def state(self) -> np.ndarray: ...


def _check_state(x0) -> np.ndarray:
    x = np.asarray(x0, dtype=float)
    if x.shape != (4,) or not np.all(np.isfinite(x)):
        raise ConfigError(f"initial state: expected 4 finite numbers [theta, alpha, dtheta, dalpha], got {x0!r}")
    return x


_INSTABILITY_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)


def _instability_warnings(data: mujoco.MjData) -> int:
    return sum(int(data.warning[w].number) for w in _INSTABILITY_WARNINGS)


class MujocoPlant:
    """The MJCF plant, stepped with ``mj_step`` at the model's timestep."""

    def __init__(
        self,
        plant: str,
        params: FurutaParams | None = None,
        *,
        overrides: Mapping[str, object] | None = None,
        options: ModelOptions = ModelOptions(),
    ) -> None:
        self.model, self.params = load_model(plant, params, overrides=overrides, options=options)
        self.data = mujoco.MjData(self.model)
        self.timestep = float(self.model.opt.timestep)
        self.plant = plant

    def reset(self, x0) -> None:
        x = _check_state(x0)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = x[:2]
        self.data.qvel[:] = x[2:]
        mujoco.mj_forward(self.model, self.data)

    def advance(self, voltage: float, n_steps: int) -> None:
        """Hold ``voltage`` for ``n_steps`` physics steps.

        Raises:
            SimulationDiverged: MuJoCo's instability warning fired or the state is not finite.
        """
        data = self.data
        data.ctrl[0] = voltage
        t_start = data.time
        warnings_before = _instability_warnings(data)
        mujoco.mj_step(self.model, data, nstep=n_steps)
        if _instability_warnings(data) != warnings_before or not (
            np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
        ):
            raise SimulationDiverged(
                f"MuJoCo simulation diverged between t = {t_start:.6f} s and {t_start + n_steps * self.timestep:.6f} s"
            )

    def state(self) -> np.ndarray:
        return np.concatenate([self.data.qpos, self.data.qvel])


class OdePlant:
    """The analytic model integrated by scipy (DOP853, tight tolerances) over each hold."""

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
        self._x = _check_state(x0).copy()

    def advance(self, voltage: float, n_steps: int) -> None:
        v_max = self.params.V_max
        v = min(max(float(voltage), -v_max), v_max)
        f = self.dynamics.f
        solution = scipy.integrate.solve_ivp(
            lambda _t, x: f(x, v),
            (0.0, n_steps * self.timestep),
            self._x,
            method="DOP853",
            rtol=self._rtol,
            atol=self._atol,
        )
        if not solution.success or not np.all(np.isfinite(solution.y[:, -1])):
            raise SimulationDiverged(f"ODE integration failed: {solution.message}")
        self._x = solution.y[:, -1]

    def state(self) -> np.ndarray:
        return self._x.copy()
