"""Constrained MPC of the disk angle with a Kalman filter (``disk_mpc``, ``disk_mpc_seed003``).

Seed 003 part B: a constrained MPC (horizon 5, ``|V| <= 10 V``, ``R = 1``, Q a 5x5 matrix) on a
3-state model discretised at ``T_s = 0.1 s`` with a discrete Kalman filter, solved by LabVIEW's
``fmin_qp`` ("similar to quadprog"), tracking a +-60 deg square wave held 4 s. ``disk_mpc`` is
ours at the control period (10 ms, N = 20, terminal cost). Both see the reference as
it is now, held over the horizon, by default (``preview = false``): the settle criterion of
``qube_disk/disk-square-v1`` then measures a reaction, as for the LQR; with ``preview = true``
the MPC leaves each level up to ``N T_s`` before the change.

Every sample (period ``T_s``, a whole multiple of the control period; the command is held in
between) the filter of :mod:`.kalman` gives ``x = [theta, dtheta]`` and the voltage disturbance
``w``; with ``v_k = u_k + w`` (the voltage the disk feels) the prediction is
``X = Phi x + Gamma v`` (:func:`furuta_controllers.mpc.prediction.state_prediction`) and the QP is::

    min_u  sum_{k=1}^{N} (x_k - x_s,k)' Q_k (x_k - x_s,k) + r sum_{k=0}^{N-1} v_k^2
    s.t.   |u_k| <= V_max          (x_s,k = [r_k, 0]; Q_N = P of the DARE when terminal_cost)

condensed (the inputs are the only variables) and solved by the project's QP backends
(:func:`furuta_controllers.mpc.qp.make_qp`, DAQP by default, OSQP selectable). The solver status
is checked by name every time; if it fails, the previous plan shifted by one sample is applied
while it lasts, then the clipped LQR law; ``internals()`` reports it.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import numpy as np
import scipy.linalg

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import option
from furuta_bench.interfaces import ControllerContext, Supports, controller
from furuta_controllers.disk._model import discrete_model, whole_periods
from furuta_controllers.disk.kalman import DisturbanceKalman
from furuta_controllers.mpc.prediction import state_prediction
from furuta_controllers.mpc.qp import make_qp

__all__ = ["DiskMPCSettings", "DiskMPCSeed003Settings", "DiskMPC", "disk_mpc", "disk_mpc_seed003"]


@dataclasses.dataclass(frozen=True)
class DiskMPCSettings:
    """``disk_mpc``: our MPC at the control period."""

    horizon: int = option(20, "prediction horizon N, samples", low=1, high=400)
    sample_period: float | None = option(
        None, "MPC and filter period T_s, s (a whole multiple of the control period); none: the control period", low=0.0, low_exclusive=True
    )
    q_angle: float = option(100.0, "weight of the angle error, 1/rad^2", low=0.0)
    q_rate: float = option(0.01, "weight of the disk rate, s^2/rad^2", low=0.0)
    r: float = option(1.0, "weight of the voltage (with the disturbance estimate), 1/V^2", low=0.0, low_exclusive=True)
    terminal_cost: bool = option(True, "the DARE's cost-to-go on the last predicted state")
    preview: bool = option(False, "the reference over the horizon (false: held at r(t), as the LQR sees it)")
    backend: Literal["daqp", "osqp"] = option("daqp", "QP solver of src/furuta_controllers/mpc/qp.py")
    warm_start: bool = option(True, "reuse the solver's working set / iterate between samples")
    kf_q_angle: float = option(1e-8, "Kalman process-noise weight of the angle, rad^2", low=0.0)
    kf_q_rate: float = option(1e-2, "Kalman process-noise weight of the rate, (rad/s)^2", low=0.0)
    kf_q_disturbance: float = option(1e-4, "Kalman process-noise weight of the voltage disturbance, V^2", low=0.0)
    kf_r: float = option(1e-6, "Kalman measurement-noise weight of the encoder angle, rad^2", low=0.0, low_exclusive=True)


@dataclasses.dataclass(frozen=True)
class DiskMPCSeed003Settings(DiskMPCSettings):
    """``disk_mpc_seed003``: seed 003's settings (N = 5 at 0.1 s, Q = I on the 5 predicted angles, R = 1,
    no terminal cost, the reference as the signal generator gives it now)."""

    horizon: int = option(5, "prediction horizon N, samples", low=1, high=400)
    sample_period: float | None = option(
        0.1, "MPC and filter period T_s, s (a whole multiple of the control period); none: the control period", low=0.0, low_exclusive=True
    )
    q_angle: float = option(1.0, "weight of the angle error, 1/rad^2", low=0.0)
    q_rate: float = option(0.0, "weight of the disk rate, s^2/rad^2", low=0.0)
    terminal_cost: bool = option(False, "the DARE's cost-to-go on the last predicted state")


class DiskMPC:
    """Constrained MPC on the Kalman estimate; ``y = [angle, rate]`` (only the angle is used)."""

    def __init__(self, context: ControllerContext, settings: DiskMPCSettings = DiskMPCSettings()) -> None:
        s = settings
        T = context.control_period
        Ts = T if s.sample_period is None else s.sample_period
        self._hold = whole_periods(Ts, T, "disk_mpc: sample_period")
        self.settings, self.horizon, self.sample_period = s, s.horizon, Ts
        self._reference, self._v_limit = context.reference, context.voltage_limit
        A, B = discrete_model(context.prior, Ts)
        Q = np.diag([s.q_angle, s.q_rate])
        try:
            self.P = scipy.linalg.solve_discrete_are(A, B, Q, np.array([[s.r]]))
        except (np.linalg.LinAlgError, ValueError) as error:
            raise ConfigError(f"disk_mpc: terminal cost design failed (DARE): {error}") from None
        self.K = np.linalg.solve(s.r + B.T @ self.P @ B, B.T @ self.P @ A).ravel()
        N = s.horizon
        Phi, Gamma = state_prediction(A, B, N)
        weights = [Q] * N
        if s.terminal_cost:
            weights[-1] = self.P
        Q_bar = scipy.linalg.block_diag(*weights)
        H = 2.0 * (Gamma.T @ Q_bar @ Gamma + s.r * np.eye(N))
        self._H = 0.5 * (H + H.T)
        self._f_x = 2.0 * Gamma.T @ Q_bar @ Phi  # f_v = f_x x - f_ref r_{1..N}
        self._f_ref = 2.0 * Gamma.T @ Q_bar @ np.kron(np.eye(N), np.array([[1.0], [0.0]]))
        self._f_w = self._H @ np.ones(N)  # f_u = f_v + H w 1  (u = v - w)
        box = np.full(N, self._v_limit)
        self._lower, self._upper = -box, box
        self.qp = make_qp(s.backend, self._H, np.zeros((0, N)), -box, box, np.zeros(0), np.zeros(0), warm=s.warm_start)
        self._offsets = np.arange(1, N + 1) * Ts
        self._filter = DisturbanceKalman(
            context.prior, Ts, q_angle=s.kf_q_angle, q_rate=s.kf_q_rate, q_disturbance=s.kf_q_disturbance, r_angle=s.kf_r, v_limit=self._v_limit
        )
        self.reset()

    def reset(self) -> None:
        self._tick = 0
        self._u = 0.0
        self._plan: np.ndarray | None = None
        self._plan_index = 0
        self._failed = False
        self._fallback = False
        self._iterations = 0
        self._status_ok = True
        self._filter.reset()
        self.qp.reset()

    def _references(self, t: float) -> np.ndarray:
        times = t + self._offsets if self.settings.preview else np.full(self.horizon, t)
        return np.asarray(self._reference(times), dtype=float)

    def _solve(self, x: np.ndarray, w: float, t: float) -> float:
        r = self._references(t)
        f = self._f_x @ x - self._f_ref @ r + self._f_w * w
        result = self.qp.solve(f, self._lower, self._upper)
        self._iterations, self._status_ok = result.iterations, result.ok
        if result.ok:
            self._plan, self._plan_index = result.z, 0
            self._failed = self._fallback = False
            # the solver meets the box to its tolerance (DAQP: 10 + 4e-15 V measured); the command is exact
            return min(max(float(result.z[0]), -self._v_limit), self._v_limit)
        self._failed = self._fallback = True
        if self._plan is not None and self._plan_index + 1 < self.horizon:
            self._plan_index += 1
            return min(max(float(self._plan[self._plan_index]), -self._v_limit), self._v_limit)
        self._plan = None
        u = -w - float(self.K @ (x - np.array([r[0], 0.0])))
        return min(max(u, -self._v_limit), self._v_limit)

    def step(self, y, t: float) -> float:
        if self._tick % self._hold == 0:
            x_hat = self._filter.update(float(y[0]))
            self._u = self._solve(x_hat[:2], float(x_hat[2]), t)
            self._filter.predict(self._u)
        else:
            self._failed = False
        self._tick += 1
        return self._u

    def internals(self) -> dict[str, float]:
        x = self._filter.x
        return {
            "solver_failures": float(self._failed),
            "fallback_steps": float(self._fallback),
            "qp_iterations": float(self._iterations),
            "x_hat.disk": float(x[0]),
            "x_hat.ddisk": float(x[1]),
            "disturbance_estimate": float(x[2]),
        }


@controller("disk_mpc", settings=DiskMPCSettings, supports=Supports(devices=("qube_disk",)))
def disk_mpc(context: ControllerContext, settings: DiskMPCSettings) -> DiskMPC:
    """Constrained MPC at the control period, N = 20, terminal cost, Kalman filter (DAQP)."""
    return DiskMPC(context, settings)


@controller("disk_mpc_seed003", settings=DiskMPCSeed003Settings, supports=Supports(devices=("qube_disk",)))
def disk_mpc_seed003(context: ControllerContext, settings: DiskMPCSeed003Settings) -> DiskMPC:
    """Seed 003's MPC: N = 5 sampled at 0.1 s, |V| <= 10 V, Q = I, R = 1, Kalman filter, no preview."""
    return DiskMPC(context, settings)
