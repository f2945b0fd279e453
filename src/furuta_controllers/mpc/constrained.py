"""Constrained linear MPC with terminal cost and terminal set (seed 002 sec. VIII).

Model: the prior's upright linearisation, ZOH at the control period. Every period it solves,
in deviation from the reference's steady state ``(x_s, u_s)`` (``x_s = [r, 0, 0, 0]``, ``u_s``
the voltage that holds the arm there against the cable)::

    min  sum_{k=0}^{N-1} (x_k - x_s)' Q (x_k - x_s) + R (u_k - u_s)^2 + (x_N - x_s)' P (x_N - x_s)
    s.t. x_{k+1} = A x_k + B u_k,   |u_k| <= V_max,   |theta_k| <= theta_limit (k = 1..N),
         x_N - x_s in X_f

``P`` is the DARE solution and ``X_f`` the maximal positively invariant set of the LQR
closed loop inside the constraints (:mod:`.terminal`), taken over the deviation *and* the
reference (held constant after the horizon): ``|r + dtheta| <= theta_limit`` and
``|u_s - K dx| <= V_max``, so that it stays inside the limits for any tracked reference, not
only for ``r = 0``. The QP is condensed (the inputs are
the only variables) and solved by DAQP (default) or OSQP. A reference beyond the arm limit
is clipped to it (a minimal target selection): the arm then holds at the limit.

Failure handling, checked by status name on every call: if the QP is not solved, the
controller applies the previous plan shifted by one step while it lasts, then the LQR law
(clipped); ``internals()`` reports ``solver_failures`` and ``fallback_steps`` per step.

Optional disturbance estimator (seed 002 sec. VIII-G / VI-D): an augmented steady-state
Kalman filter estimates ``x`` and a constant input disturbance ``w`` from the two angles; the
MPC gets ``x_hat`` and an outer loop applies ``u = u_mpc - K_w w_hat`` with ``K_w = 1``.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import scipy.linalg
import scipy.sparse

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import option
from furuta_bench.devices.furuta.dynamics import discretize_zoh
from furuta_bench.interfaces import ControllerContext, controller
from furuta_controllers._model import FURUTA, measured_state, upright_model, wrap
from furuta_controllers.lqr import design_lqr
from furuta_controllers.mpc._common import TrackingMPCSettings, arm_limit, clipped_references, lqr_fallback, reference_bound
from furuta_controllers.mpc.prediction import state_prediction
from furuta_controllers.mpc.qp import make_qp
from furuta_controllers.mpc.terminal import InvariantSet, maximal_invariant_set

__all__ = [
    "ConstrainedMPCSettings",
    "DisturbanceMPCSettings",
    "ConstrainedMPC",
    "mpc",
    "mpc_osqp",
    "mpc_osqp_sparse",
    "mpc_disturbance",
]

# A one-sided row's open side. Finite on purpose: with np.inf OSQP (1.x) failed 41 of 2000
# condensed N = 80 solves on the benchmark states, with 1e20 only 5 (the same 4 fail without
# the terminal set); DAQP treats both alike.
_NO_BOUND = 1e20


@dataclasses.dataclass(frozen=True)
class ConstrainedMPCSettings(TrackingMPCSettings):
    """The tracking MPC's settings (:class:`TrackingMPCSettings`) and the constrained MPC's own."""

    terminal_set: bool = option(True, "constrain x_N to the MPI set of the LQR loop (false: terminal cost only)")
    disturbance_estimator: bool = option(False, "augmented Kalman filter with a disturbance estimate and the K_w = 1 outer loop")
    q_disturbance: float = option(1e-7, "process-noise weight of the disturbance state (seed 002 sec. VI-D)", low=0.0)
    preview: bool = option(True, "the reference over the horizon, so the MPC moves before a step (false: held at r(t))")
    warm_start: bool = option(True, "reuse the solver's previous working set / iterate (false: solve cold, for benchmarks)")


@dataclasses.dataclass(frozen=True)
class DisturbanceMPCSettings(ConstrainedMPCSettings):
    """``mpc_disturbance``: :class:`ConstrainedMPCSettings` with the disturbance estimator on."""

    disturbance_estimator: bool = option(True, "augmented Kalman filter with a disturbance estimate and the K_w = 1 outer loop")


@functools.lru_cache(maxsize=32)
def _terminal_set(A_cl_bytes: bytes, K_bytes: bytes, hold: float, theta_limit: float, v_limit: float) -> InvariantSet:
    """MPI set over ``z = [x - x_s; r]``: ``z+ = blkdiag(A - B K, 1) z``, constraints on
    ``theta = r + dtheta``, ``u = hold r - K dx`` and ``|r| <= reference_bound``."""
    A_cl = np.frombuffer(A_cl_bytes).reshape(4, 4)
    K = np.frombuffer(K_bytes).reshape(4)
    A_z = scipy.linalg.block_diag(A_cl, np.ones((1, 1)))
    theta = np.array([1.0, 0.0, 0.0, 0.0, 1.0])
    u = np.append(-K, hold)
    r = np.eye(1, 5, 4)[0]
    G = np.vstack([theta, -theta, u, -u, r, -r])
    r_max = reference_bound(theta_limit)
    if abs(hold) * r_max >= v_limit:
        raise ConfigError(f"mpc terminal set: holding the arm at {r_max:.3g} rad needs {abs(hold) * r_max:.3g} V, over the {v_limit} V limit")
    g = np.array([theta_limit, theta_limit, v_limit, v_limit, r_max, r_max])
    return maximal_invariant_set(A_z, G, g)


class ConstrainedMPC:
    def __init__(
        self,
        context: ControllerContext,
        settings: ConstrainedMPCSettings = ConstrainedMPCSettings(),
        backend: str = "daqp",
        model: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        """``backend``: ``daqp`` or ``osqp`` on the condensed QP, or ``osqp_sparse``. ``model``: a
        continuous upright ``(A, B)`` to design with instead of the prior's (e.g. an identified one)."""
        s = settings
        N = int(s.horizon)
        if N < 1 or N != s.horizon:
            raise ConfigError(f"mpc: horizon must be a whole number >= 1, got {s.horizon!r}")
        self.settings, self.horizon, self.backend = s, N, backend
        T = context.control_period
        self._period, self._reference = T, context.reference
        self._v_limit = context.voltage_limit
        self.theta_limit = arm_limit(s.theta_limit, context)
        A, B = upright_model(context.prior, T) if model is None else discretize_zoh(model[0], model[1], T)
        self.A, self.B = A, B
        lqr = design_lqr(A, B, s.lqr_settings(), T)
        self.K, self.P = lqr.K[:4], lqr.P
        Q, R = lqr.Q, float(lqr.R[0, 0])
        # steady state holding theta = r: (I - A) x_s = B u_s with x_s = r e1  ->  u_s = hold * r
        e1 = np.eye(4)[:, 0]
        self._hold = float(np.linalg.lstsq(B, (np.eye(4) - A) @ e1, rcond=None)[0][0])
        Phi, Gamma = state_prediction(A, B, N)
        Q_bar = scipy.linalg.block_diag(*([Q] * (N - 1) + [self.P]))
        H = 2.0 * (Gamma.T @ Q_bar @ Gamma + R * np.eye(N))
        self._H = 0.5 * (H + H.T)
        self._fx = 2.0 * Gamma.T @ Q_bar @ Phi  # f = fx x0 - fr r_vec
        S_x = np.kron(np.eye(N), e1[:, None])  # X_s = S_x [r_1..r_N]
        self._fr_x = 2.0 * Gamma.T @ Q_bar @ S_x  # acts on r_1..r_N
        self._fr_u = 2.0 * R * self._hold  # acts on r_0..r_{N-1}
        rows = [Gamma[4 * k] for k in range(N)]  # theta_{k+1}
        self._theta_rows = np.array(rows)
        self._theta_free = np.array([Phi[4 * k] for k in range(N)])
        constraint_rows = [self._theta_rows]
        self.terminal: InvariantSet | None = None
        if s.terminal_set:
            A_cl = A - B @ self.K[None, :]
            self.terminal = _terminal_set(A_cl.tobytes(), self.K.tobytes(), self._hold, self.theta_limit, self._v_limit)
            self._terminal_state, self._terminal_reference = self.terminal.H[:, :4], self.terminal.H[:, 4]
            self._terminal_gamma = self._terminal_state @ Gamma[-4:]
            self._terminal_phi = self._terminal_state @ Phi[-4:]
            constraint_rows.append(self._terminal_gamma)
        A_ineq = np.vstack(constraint_rows)
        self._n_theta = N
        box = np.full(N, self._v_limit)
        self._lower = np.concatenate([-box, np.full(len(A_ineq), -_NO_BOUND)])
        self._upper = np.concatenate([box, np.full(len(A_ineq), _NO_BOUND)])
        if backend == "osqp_sparse":
            self.qp = _SparseOSQP(self, Q, R)
        else:
            self.qp = make_qp(backend, self._H, A_ineq, -box, box, self._lower[N:], self._upper[N:], warm=bool(s.warm_start))
        self._offsets = np.arange(N + 1) * T
        self._estimator = _DisturbanceKalman(A, B, s.q_disturbance, self._v_limit) if s.disturbance_estimator else None
        self.reset()

    def reset(self) -> None:
        self._plan: np.ndarray | None = None
        self._plan_index = 0
        self._failures = 0.0
        self._fallback = 0.0
        self._iterations = 0.0
        self._w_hat = 0.0
        self._first_input = 0.0
        if self._estimator is not None:
            self._estimator.reset()
        self.qp.reset()

    def _references(self, t: float) -> np.ndarray:
        times = t + self._offsets if self.settings.preview else np.full(self.horizon + 1, t)
        return clipped_references(self._reference, times, self.theta_limit)

    def _optimise(self, x: np.ndarray, t: float) -> float:
        r = self._references(t)
        if self.backend == "osqp_sparse":
            return self._apply(self.qp.solve(x, r), x, r)
        f = self._fx @ x - self._fr_x @ r[1:] - self._fr_u * r[:-1]
        N = self.horizon
        free = self._theta_free @ x
        lower, upper = self._lower.copy(), self._upper.copy()
        lower[N : 2 * N] = -self.theta_limit - free
        upper[N : 2 * N] = self.theta_limit - free
        if self.terminal is not None:
            upper[2 * N :] = self.terminal_bound(r[-1]) - self._terminal_phi @ x
        return self._apply(self.qp.solve(f, lower, upper), x, r)

    def terminal_bound(self, r_N: float) -> np.ndarray:
        """``H_x x_N <= h + H_x x_s - H_r r_N``: the terminal rows' right side for reference ``r_N``."""
        return self.terminal.h + self._terminal_state[:, 0] * r_N - self._terminal_reference * r_N

    def _apply(self, result, x: np.ndarray, r: np.ndarray) -> float:
        """First input of the plan, or the fallback chain when the QP was not solved."""
        N = self.horizon
        self._iterations = float(result.iterations)
        if result.ok:
            self._plan, self._plan_index = result.z, 0
            self._failures = self._fallback = 0.0
            return float(result.z[0])
        self._failures, self._fallback = 1.0, 1.0
        if self._plan is not None and self._plan_index + 1 < N:
            self._plan_index += 1
            return float(self._plan[self._plan_index])
        self._plan = None
        return lqr_fallback(self.K, self._hold, x, r[0], self._v_limit)

    def step(self, y, t: float) -> float:
        if self._estimator is not None:
            x, self._w_hat = self._estimator.update(y)
        else:
            x = measured_state(y)
        u = self._optimise(x, t)
        self._first_input = u
        if self._estimator is not None:
            u = u - self._w_hat
            self._estimator.predict(u)
        return u

    def internals(self) -> dict[str, float]:
        values = {
            "solver_failures": self._failures,
            "fallback_steps": self._fallback,
            "qp_iterations": self._iterations,
            "planned_u0": self._first_input,
        }
        if self._estimator is not None:
            values["disturbance_estimate"] = self._w_hat
        return values


class _SparseOSQP:
    """The same MPC in OSQP's sparse (stage-wise) form: variables ``[x_1..x_N, u_0..u_{N-1}]``
    with the dynamics as equality rows (the OSQP documentation's MPC example)."""

    def __init__(self, mpc: "ConstrainedMPC", Q: np.ndarray, R: float) -> None:
        import osqp

        N, A, B = mpc.horizon, mpc.A, mpc.B
        nx, nz = 4 * N, 5 * N
        self.N, self.A = N, A
        P_cost = scipy.sparse.block_diag([scipy.sparse.kron(scipy.sparse.eye(N - 1), Q), mpc.P, R * scipy.sparse.eye(N)], format="csc")
        dynamics = scipy.sparse.kron(scipy.sparse.eye(N), -scipy.sparse.eye(4)) + scipy.sparse.kron(scipy.sparse.eye(N, k=-1), A)
        A_eq = scipy.sparse.hstack([dynamics, scipy.sparse.kron(scipy.sparse.eye(N), B)])
        A_u = scipy.sparse.hstack([scipy.sparse.csc_matrix((N, nx)), scipy.sparse.eye(N)])
        A_theta = scipy.sparse.hstack([scipy.sparse.kron(scipy.sparse.eye(N), np.eye(1, 4)), scipy.sparse.csc_matrix((N, N))])
        blocks = [A_eq, A_u, A_theta]
        if mpc.terminal is not None:
            select = scipy.sparse.hstack([scipy.sparse.csc_matrix((4, nx - 4)), scipy.sparse.eye(4), scipy.sparse.csc_matrix((4, N))])
            blocks.append(scipy.sparse.csc_matrix(mpc._terminal_state) @ select)
        self._A = scipy.sparse.vstack(blocks, format="csc")
        self._Q, self._P, self._R, self._mpc = Q, mpc.P, R, mpc
        m = self._A.shape[0]
        self._lower, self._upper = np.full(m, -_NO_BOUND), np.full(m, _NO_BOUND)
        self._lower[:nx] = self._upper[:nx] = 0.0  # dynamics (the first block is set per solve)
        self._lower[nx : nx + N], self._upper[nx : nx + N] = -mpc._v_limit, mpc._v_limit
        self._lower[nx + N : nx + 2 * N], self._upper[nx + N : nx + 2 * N] = -mpc.theta_limit, mpc.theta_limit
        self._nx, self._nz, self._m = nx, nz, m
        self._osqp = osqp
        self._args = (scipy.sparse.triu(2.0 * P_cost, format="csc"), np.zeros(nz), self._A, self._lower, self._upper)
        self._settings = dict(warm_starting=bool(mpc.settings.warm_start), polishing=False, eps_abs=1e-4, eps_rel=1e-4, max_iter=4000, verbose=False)
        self.reset()

    def reset(self) -> None:
        self._solver = self._osqp.OSQP()
        self._solver.setup(*self._args, **self._settings)

    def solve(self, x0: np.ndarray, r: np.ndarray):
        from furuta_controllers.mpc.qp import QPResult

        N, nx, mpc = self.N, self._nx, self._mpc
        x_s = np.zeros((N, 4))
        x_s[:, 0] = r[1:]
        weights = [self._Q] * (N - 1) + [self._P]
        q_x = np.concatenate([-2.0 * W @ xs for W, xs in zip(weights, x_s)])
        q_u = -2.0 * self._R * mpc._hold * r[:-1]
        lower, upper = self._lower.copy(), self._upper.copy()
        lower[:4] = upper[:4] = -(self.A @ x0)
        if mpc.terminal is not None:
            upper[nx + 2 * N :] = mpc.terminal_bound(r[-1])
        self._solver.update(q=np.concatenate([q_x, q_u]), l=lower, u=upper)
        result = self._solver.solve(raise_error=False)
        status = str(result.info.status).lower().replace(" ", "_")
        ok = status == "solved" and result.x is not None and bool(np.all(np.isfinite(result.x)))
        z = result.x[nx:] if ok else None
        return QPResult("optimal" if ok else status, ok, z, int(result.info.iter))


class _DisturbanceKalman:
    """Steady-state KF on ``[x; w]``: ``x+ = A x + B (u + w)``, ``w+ = w``, measuring the angles.

    Weights: seed 002 Table IV for ``x``, ``Q_w`` for the disturbance, ``R = 1e-9``.
    """

    def __init__(self, A, B, q_w: float, v_limit: float) -> None:
        self.A = np.block([[A, B], [np.zeros((1, 4)), np.ones((1, 1))]])
        self.B = np.vstack([B, np.zeros((1, 1))])
        C = np.eye(2, 5)
        Q = np.diag([1e-2, 1e-3, 1e-2, 1e-2, q_w])
        R = 1e-9 * np.eye(2)
        P = scipy.linalg.solve_discrete_are(self.A.T, C.T, Q, R)
        self.gain = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
        self.C, self._v_limit = C, v_limit
        self.reset()

    def reset(self) -> None:
        self._prior: np.ndarray | None = None
        self._x = np.zeros(5)

    def update(self, y) -> tuple[np.ndarray, float]:
        angles = np.array([float(y[0]), wrap(float(y[1]))])
        if self._prior is None:
            self._prior = np.array([angles[0], angles[1], 0.0, 0.0, 0.0])
        innovation = angles - self.C @ self._prior
        innovation[1] = wrap(innovation[1])
        self._x = self._prior + self.gain @ innovation
        return self._x[:4].copy(), float(self._x[4])

    def predict(self, u: float) -> None:
        u = min(max(u, -self._v_limit), self._v_limit)
        self._prior = self.A @ self._x + self.B[:, 0] * u


@controller("mpc", settings=ConstrainedMPCSettings, supports=FURUTA)
def mpc(context: ControllerContext, settings: ConstrainedMPCSettings) -> ConstrainedMPC:
    """Constrained MPC, terminal cost and set, condensed QP on DAQP (seed 002 sec. VIII)."""
    return ConstrainedMPC(context, settings, "daqp")


@controller("mpc_osqp", settings=ConstrainedMPCSettings, supports=FURUTA)
def mpc_osqp(context: ControllerContext, settings: ConstrainedMPCSettings) -> ConstrainedMPC:
    """The same constrained MPC with OSQP on the condensed QP."""
    return ConstrainedMPC(context, settings, "osqp")


@controller("mpc_osqp_sparse", settings=ConstrainedMPCSettings, supports=FURUTA)
def mpc_osqp_sparse(context: ControllerContext, settings: ConstrainedMPCSettings) -> ConstrainedMPC:
    """The same constrained MPC with OSQP on the sparse (stage-wise) QP."""
    return ConstrainedMPC(context, settings, "osqp_sparse")


@controller("mpc_disturbance", settings=DisturbanceMPCSettings, supports=FURUTA)
def mpc_disturbance(context: ControllerContext, settings: DisturbanceMPCSettings) -> ConstrainedMPC:
    """Constrained MPC with seed 002's disturbance estimator and K_w = 1 outer loop (DAQP)."""
    return ConstrainedMPC(context, settings, "daqp")
