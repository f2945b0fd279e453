"""Nonlinear MPC on the exact rigid-body model (beyond the papers; seed 002 names it as future work).

Multiple shooting with one RK4 step per interval on the prior's exact EOM (CasADi expressions
of :meth:`FurutaDynamics.accelerations`, the same equations the fidelity check verifies),
the cost of the constrained linear MPC (Q, R, terminal cost P from the upright DARE) and the
constraints ``|V| <= V_max``, ``|theta_k| <= theta_limit``. Two solvers:

``rti`` (default, ``nmpc``)
    A Gauss-Newton real-time iteration: each period one linearisation of all N shooting
    intervals (one mapped CasADi call for ``F``, ``dF/dx``, ``dF/du``), condensing in numpy and
    one DAQP solve of the resulting QP, then the plan is shifted as the next guess.

``ipopt`` (``nmpc_ipopt``)
    The converged reference: the same NLP solved by IPOPT, warm-started from the previous
    solution, with a hard iteration budget (30) and, optionally, a wall-clock budget
    (``--set ctrl.time_budget=0.01``; off by default because it makes runs machine-dependent).

Failures (QP infeasible, IPOPT not converged or out of time, non-finite plans) are detected
by status name and fall back to the previous plan shifted, then to LQR, like the linear MPC.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import option
from furuta_bench.devices.furuta.dynamics import FurutaDynamics
from furuta_bench.interfaces import ControllerContext, controller
from furuta_controllers._model import FURUTA, measured_state, upright_model
from furuta_controllers.lqr import design_lqr
from furuta_controllers.mpc._common import MAX_HORIZON, TrackingMPCSettings, arm_limit, clipped_references, lqr_fallback

__all__ = ["NonlinearMPCSettings", "NonlinearMPC", "discrete_model", "nmpc", "nmpc_ipopt"]


@dataclasses.dataclass(frozen=True)
class NonlinearMPCSettings(TrackingMPCSettings):
    """The tracking MPC's settings and IPOPT's budgets (``nmpc_ipopt`` only).

    ``time_budget`` is off by default: a wall-clock limit makes the result depend on the
    machine's load, while ``max_iterations`` keeps runs bit-identical.
    """

    horizon: int = option(20, "prediction horizon N, steps (at least 2 shooting intervals)", low=2, high=MAX_HORIZON)
    time_budget: float | None = option(
        None, "IPOPT's wall-clock budget (max_cpu_time), s; none: no clock limit (deterministic)", low=0.0, low_exclusive=True
    )
    max_iterations: int = option(30, "IPOPT's iteration budget per period (deterministic)", low=1, high=10000)


def _require_casadi():
    try:
        import casadi
    except ImportError:
        raise ConfigError('the nonlinear MPC needs CasADi: pip install "furuta-bench[nmpc]"') from None
    return casadi


def discrete_model(prior, period: float):
    """CasADi ``F(x, u) -> x+``: one RK4 step of the exact EOM over ``period``."""
    ca = _require_casadi()
    dynamics = FurutaDynamics(prior, "exact")
    x = ca.SX.sym("x", 4)
    u = ca.SX.sym("u")

    def f(state, voltage):
        ddtheta, ddalpha = dynamics.accelerations(state[0], state[1], state[2], state[3], voltage, sin=ca.sin, cos=ca.cos)
        return ca.vertcat(state[2], state[3], ddtheta, ddalpha)

    h = period
    k1 = f(x, u)
    k2 = f(x + h / 2 * k1, u)
    k3 = f(x + h / 2 * k2, u)
    k4 = f(x + h * k3, u)
    x_next = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("F", [x, u], [x_next]), ca.Function("F_jac", [x, u], [x_next, ca.jacobian(x_next, x), ca.jacobian(x_next, u)])


class NonlinearMPC:
    def __init__(self, context: ControllerContext, settings: NonlinearMPCSettings = NonlinearMPCSettings(), method: str = "rti") -> None:
        if method not in ("rti", "ipopt"):
            raise ConfigError(f"nonlinear MPC: unknown method {method!r}; expected rti or ipopt")
        ca = _require_casadi()
        s = settings
        N = int(s.horizon)
        if N < 2 or N != s.horizon:
            raise ConfigError(f"nonlinear MPC: horizon must be a whole number >= 2, got {s.horizon!r}")
        self.settings, self.method, self.horizon = s, method, N
        T = context.control_period
        self._period, self._reference, self._v_limit = T, context.reference, context.voltage_limit
        self.last_status = None
        self.theta_limit = arm_limit(s.theta_limit, context)
        A, B = upright_model(context.prior, T)
        lqr = design_lqr(A, B, s.lqr_settings(), T)
        self.K, self.P, self.Q, self.R = lqr.K[:4], lqr.P, lqr.Q, float(lqr.R[0, 0])
        self._hold = float(np.linalg.lstsq(B, (np.eye(4) - A)[:, 0], rcond=None)[0][0])
        self.F, F_jac = discrete_model(context.prior, T)
        self._stages = F_jac.map(N)
        self._offsets = np.arange(N + 1) * T
        if method == "ipopt":
            self._build_ipopt(ca, s)
        self.reset()

    # --- shared --------------------------------------------------------------------------------
    def reset(self) -> None:
        self._X: np.ndarray | None = None  # (N+1, 4) guess
        self._U = np.zeros(self.horizon)  # the solver's guess (RTI: already shifted)
        self._plan: np.ndarray | None = None  # the last solved input sequence, unshifted
        self._plan_index = 0
        self._failures = self._fallback = self._iterations = 0.0
        self._ipopt_guess = None

    def _references(self, t: float) -> np.ndarray:
        return clipped_references(self._reference, t + self._offsets, self.theta_limit)

    def _fallback_input(self, x: np.ndarray, r0: float) -> float:
        self._failures = self._fallback = 1.0
        N = self.horizon
        if self._plan is not None and self._plan_index + 1 < N:
            self._plan_index += 1
            if self._X is not None:  # keep the RTI guess aligned with time
                self._U = np.append(self._U[1:], self._U[-1])
                self._X = np.vstack([self._X[1:], self._X[-1]])
            return float(self._plan[self._plan_index])
        self._X, self._plan = None, None
        return lqr_fallback(self.K, self._hold, x, r0, self._v_limit)

    def step(self, y, t: float) -> float:
        x = measured_state(y)
        r = self._references(t)
        u = self._rti(x, r) if self.method == "rti" else self._solve_ipopt(x, r)
        return u if math.isfinite(u) else self._fallback_input(x, r[0])

    def internals(self) -> dict[str, float]:
        return {"solver_failures": self._failures, "fallback_steps": self._fallback, "iterations": self._iterations}

    # --- real-time iteration ---------------------------------------------------------------------
    def _rti(self, x: np.ndarray, r: np.ndarray) -> float:
        import daqp

        N, V = self.horizon, self._v_limit
        if self._X is None:
            self._X = np.tile(x, (N + 1, 1))
            self._U = np.zeros(N)
        X, U = self._X, self._U
        F_all, A_all, B_all = (np.asarray(m) for m in self._stages(X[:-1].T, U[None, :]))
        A_k = [A_all[:, 4 * k : 4 * k + 4] for k in range(N)]
        B_k = [B_all[:, k] for k in range(N)]
        gaps = F_all.T - X[1:]
        # condense dX_{k+1} = A_k dX_k + B_k dU_k + c_k with dX_0 = x - X_0
        Gamma = np.zeros((4 * N, N))
        drift = np.zeros((N, 4))
        dx = x - X[0]
        for k in range(N):
            dx = A_k[k] @ dx + gaps[k]
            drift[k] = dx
            if k:
                Gamma[4 * k : 4 * k + 4, :k] = A_k[k] @ Gamma[4 * (k - 1) : 4 * k, :k]
            Gamma[4 * k : 4 * k + 4, k] = B_k[k]
        target = np.zeros((N, 4))
        target[:, 0] = r[1:]
        weights = [self.Q] * (N - 1) + [self.P]
        error = (X[1:] + drift - target).ravel()
        Q_bar = np.zeros((4 * N, 4 * N))
        for k, W in enumerate(weights):
            Q_bar[4 * k : 4 * k + 4, 4 * k : 4 * k + 4] = W
        H = 2.0 * (Gamma.T @ Q_bar @ Gamma + self.R * np.eye(N))
        f = 2.0 * Gamma.T @ Q_bar @ error + 2.0 * self.R * (U - self._hold * r[:-1])
        theta_rows = Gamma[0::4]
        theta_now = X[1:, 0] + drift[:, 0]
        upper = np.concatenate([V - U, self.theta_limit - theta_now])
        lower = np.concatenate([-V - U, -self.theta_limit - theta_now])
        dU, _, flag, info = daqp.solve(0.5 * (H + H.T), f, theta_rows, upper, lower, np.zeros(2 * N, dtype=np.int32))
        self._iterations = float(info.get("iterations", 0))
        if flag <= 0 or not np.all(np.isfinite(dU)):
            return math.nan
        U = U + dU
        X_new = np.empty_like(X)
        X_new[0] = x
        X_new[1:] = X[1:] + drift + (Gamma @ dU).reshape(N, 4)
        u0 = float(U[0])
        # shift the plan: the guess for the next period
        self._U = np.append(U[1:], U[-1])
        self._X = np.vstack([X_new[1:], np.asarray(self.F(X_new[-1], U[-1])).ravel()])
        self._plan, self._plan_index = U, 0
        self._failures = self._fallback = 0.0
        return u0

    # --- IPOPT -----------------------------------------------------------------------------------
    def _build_ipopt(self, ca, s: NonlinearMPCSettings) -> None:
        N = self.horizon
        X = ca.SX.sym("X", 4, N + 1)
        U = ca.SX.sym("U", N)
        p_x0 = ca.SX.sym("x0", 4)
        p_r = ca.SX.sym("r", N + 1)
        cost = 0
        gaps = [X[:, 0] - p_x0]
        for k in range(N):
            target = ca.vertcat(p_r[k], 0, 0, 0)
            if k:
                e = X[:, k] - target
                cost += ca.mtimes([e.T, self.Q, e])
            du = U[k] - self._hold * p_r[k]
            cost += self.R * du * du
            gaps.append(X[:, k + 1] - self.F(X[:, k], U[k]))
        e = X[:, N] - ca.vertcat(p_r[N], 0, 0, 0)
        cost += ca.mtimes([e.T, self.P, e])
        w = ca.vertcat(ca.vec(X), U)
        nlp = {"x": w, "p": ca.vertcat(p_x0, p_r), "f": cost, "g": ca.vertcat(*gaps)}
        ipopt = {"print_level": 0, "max_iter": int(s.max_iterations), "tol": 1e-6, "warm_start_init_point": "yes", "sb": "yes"}
        if s.time_budget is not None:
            ipopt["max_cpu_time"] = float(s.time_budget)
        options = {"print_time": False, "ipopt": ipopt}
        self._nlp = ca.nlpsol("nmpc", "ipopt", nlp, options)
        lbx = np.full((4, N + 1), -np.inf)
        ubx = np.full((4, N + 1), np.inf)
        lbx[0, 1:], ubx[0, 1:] = -self.theta_limit, self.theta_limit
        self._lbw = np.concatenate([lbx.ravel(order="F"), np.full(N, -self._v_limit)])
        self._ubw = np.concatenate([ubx.ravel(order="F"), np.full(N, self._v_limit)])
        self._ng = 4 * (N + 1)

    def _solve_ipopt(self, x: np.ndarray, r: np.ndarray) -> float:
        N = self.horizon
        if self._ipopt_guess is None:
            w0 = np.concatenate([np.tile(x, N + 1), np.zeros(N)])
            lam_g, lam_w = np.zeros(self._ng), np.zeros(len(w0))
        else:
            w0, lam_g, lam_w = self._ipopt_guess
        solution = self._nlp(x0=w0, lam_g0=lam_g, lam_x0=lam_w, p=np.concatenate([x, r]), lbx=self._lbw, ubx=self._ubw, lbg=0.0, ubg=0.0)
        stats = self._nlp.stats()
        self._iterations = float(stats.get("iter_count", 0))
        if not stats.get("success", False):  # nlpsol does not raise: check the status by name
            self._ipopt_guess = None
            self.last_status = stats.get("return_status", "unknown")
            return math.nan
        self.last_status = stats.get("return_status")
        w = np.asarray(solution["x"]).ravel()
        X = w[: 4 * (N + 1)].reshape(N + 1, 4)
        U = w[4 * (N + 1) :]
        # shift primal and dual guesses one period (states and gap rows by 4, inputs by 1)
        lam_g = np.asarray(solution["lam_g"]).ravel()
        lam_w = np.asarray(solution["lam_x"]).ravel()
        lam_X, lam_U = lam_w[: 4 * (N + 1)], lam_w[4 * (N + 1) :]
        self._ipopt_guess = (
            np.concatenate([_shift(X.ravel(), 4), _shift(U, 1)]),
            _shift(lam_g, 4),
            np.concatenate([_shift(lam_X, 4), _shift(lam_U, 1)]),
        )
        self._X, self._U, self._plan, self._plan_index = X, U, U, 0
        self._failures = self._fallback = 0.0
        return float(U[0])


def _shift(values: np.ndarray, block: int) -> np.ndarray:
    """Drop the first ``block`` entries and repeat the last ``block``: a plan one period on."""
    return np.concatenate([values[block:], values[-block:]])


@controller("nmpc", settings=NonlinearMPCSettings, supports=FURUTA)
def nmpc(context: ControllerContext, settings: NonlinearMPCSettings) -> NonlinearMPC:
    """Nonlinear MPC, Gauss-Newton real-time iteration with DAQP (N = 20)."""
    return NonlinearMPC(context, settings, "rti")


@controller("nmpc_ipopt", settings=NonlinearMPCSettings, supports=FURUTA)
def nmpc_ipopt(context: ControllerContext, settings: NonlinearMPCSettings) -> NonlinearMPC:
    """Nonlinear MPC solved to convergence by IPOPT, iteration budget 30 (N = 20)."""
    return NonlinearMPC(context, settings, "ipopt")
