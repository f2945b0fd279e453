"""Continuous-time TV-MPC with dynamics decomposition and Laguerre functions (seed 000).

Each period ``h``, at the measured state ``x_m`` (all states measured, Assumption 3.2):

1. ``A_m(x_m)`` by the ordered-difference decomposition of the prior's exact EOM and
   ``B_m(x_m) = g(x_m)`` (eq. (8)-(10), :mod:`.sdc`);
2. the augmented model with embedded integrator, eq. (13)-(14)::

       d/dt [z; e] = [A_m 0; C_m 0] [z; e] + [B_m; 0] udot,    z = xdot_m,  e = C_m x_m - r

   with ``C_m`` selecting ``theta`` and ``dtheta`` (q = 2) and ``r = [theta_ref, dtheta_ref]``;
   ``z`` is the model's ``f(x_m) + g(x_m) u`` (the accelerations are not measured);
3. ``Omega``, ``psi`` of eq. (21)-(22) (:mod:`.prediction`), optionally with exponential data
   weighting (eq. (32)-(37)): ``A`` replaced by ``A_gamma = A - gamma I`` and ``Q`` by
   ``Q_gamma = Q + 2 (gamma + beta) P``, ``P`` from the continuous ARE of ``(A + beta I, B, Q, R)``
   (equivalent to eq. (37); scipy);
4. ``eta = -Omega^-1 psi x`` (eq. (23), Cholesky) or, with constraints, the QP of eq. (28): the
   same unconstrained minimiser when its planned voltages respect ``|u| <= V_max`` (to
   :data:`CONSTRAINT_TOLERANCE`), else OSQP on the QP in ``w = U eta`` (``Omega = U'U``: Hessian
   ``2 I`` instead of Case A's cond ~1e13); ``internals()["qp_calls"]`` counts the OSQP periods;
   ``udot = L(0)' eta`` (eq. (26)-(27)) and ``u = u_prev + h udot`` (eq. (29)-(31)).

Failures, checked every period: a QP that OSQP does not solve (status by name), a non-convex
QP (``Omega`` not positive definite: it is ``>= R_L`` up to a round-off of ``eps ||Omega||``, so
only where ``cond(Omega)`` nears ``1/eps``, e.g. Case A's settings on the QUBE, ~1e16, or for a
non-finite model) or non-finite coefficients. The controller then applies the previous
plan shifted by one period, exactly (``L(tau + h) = e^{A_p h} L(tau)``, so
``eta <- e^{A_p' h} eta``), for at most ``max_shift_steps`` periods, then the unconstrained
law of eq. (23) (the voltage clipped), and ``udot = 0`` if even that is not finite;
``internals()`` reports ``solver_failures`` and ``fallback_steps`` per period.

``internals()`` exposes what seed 000 plots: the condition number of ``Omega``, the largest
real part of the prediction model's eigenvalues (Hurwitz or not, Fig. 9/15), the fitness
``||A_m(x_pred) - A_m(x_m)||`` of the previous period's one-step prediction (Fig. 8/13) and
``dV/dt``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.linalg

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import option
from furuta_bench.devices.furuta.dynamics import FurutaDynamics
from furuta_bench.interfaces import ControllerContext, controller
from furuta_controllers._model import FURUTA, measured_state
from furuta_controllers.tvmpc.laguerre import laguerre_generator
from furuta_controllers.tvmpc.prediction import LaguerreCost
from furuta_controllers.tvmpc.sdc import decompose, input_matrix

__all__ = ["TVMPCSettings", "TVMPCCaseASettings", "TVMPCCaseBSettings", "CASE_A", "CASE_B", "TVMPC", "tvmpc_case_a", "tvmpc_case_b"]

_C_M = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])  # outputs theta, dtheta

CONSTRAINT_TOLERANCE = 1e-7
"""With ``constraints``: the unconstrained minimiser is used when its planned voltages exceed
``+-V_max`` by at most this fraction of ``V_max`` (1 uV at 10 V; OSQP's own ``eps_abs`` is 1e-7)."""


@dataclasses.dataclass(frozen=True)
class TVMPCSettings:
    """Seed 000's tuning: horizon, weights, Laguerre basis, exponential data weighting,
    and whether the voltage limit is a constraint of the QP (eq. (28))."""

    prediction_horizon: float = option(2.0, "prediction horizon T_p, s", low=0.0, high=60.0, low_exclusive=True)
    q: float = option(1.0, "Q = q C'C on the augmented state (the output errors)", low=0.0)
    r: float = option(0.1, "R_L = r I, weight of the Laguerre coefficients", low=0.0, low_exclusive=True)
    p: float = option(1.1, "Laguerre scaling factor, 1/s", low=0.0, low_exclusive=True)
    n_laguerre: int = option(50, "number of Laguerre functions N", low=1, high=200)
    gamma: float = option(0.0, "exponential data weighting, 1/s; 0: off (Case A)", low=0.0)
    beta: float = option(0.0, "prescribed degree of stability, 1/s (only with gamma > 0)")
    constraints: bool = option(False, "enforce |V| <= V_max over the horizon with OSQP (eq. (28)); false: the unconstrained law")
    max_shift_steps: int = option(
        10, "after a failed solve, periods the previous plan may be applied shifted before the unconstrained law", low=0, high=1000
    )


@dataclasses.dataclass(frozen=True)
class TVMPCCaseASettings(TVMPCSettings):
    """Seed 000 Table 3 (Case A: no exponential data weighting)."""

    q: float = option(800.0, "Q = q C'C on the augmented state (the output errors)", low=0.0)
    r: float = option(0.01, "R_L = r I, weight of the Laguerre coefficients", low=0.0, low_exclusive=True)


@dataclasses.dataclass(frozen=True)
class TVMPCCaseBSettings(TVMPCSettings):
    """Seed 000 Table 4 (Case B: exponential data weighting, gamma = 15, beta = -0.1)."""

    gamma: float = option(15.0, "exponential data weighting, 1/s; 0: off (Case A)", low=0.0)
    beta: float = option(-0.1, "prescribed degree of stability, 1/s (only with gamma > 0)")


CASE_A = TVMPCCaseASettings()
"""Seed 000 Table 3."""
CASE_B = TVMPCCaseBSettings()
"""Seed 000 Table 4."""


class TVMPC:
    def __init__(self, context: ControllerContext, settings: TVMPCSettings = CASE_B) -> None:
        s = settings
        n = int(s.n_laguerre)
        if n < 1 or n != s.n_laguerre or not s.prediction_horizon > 0.0:
            raise ConfigError("tvmpc: n_laguerre must be a whole number >= 1 and prediction_horizon > 0")
        self.settings = s
        self._dynamics = FurutaDynamics(context.prior, "exact")
        self._f = lambda x: self._dynamics.f(x, 0.0)
        self._period, self._reference, self._v_limit = context.control_period, context.reference, context.voltage_limit
        self.A_p, self.L0 = laguerre_generator(s.p, n)
        self._cost = LaguerreCost(self.A_p, self.L0, s.prediction_horizon)
        C = np.hstack([np.zeros((2, 4)), np.eye(2)])
        self.Q = s.q * C.T @ C
        # one period on, the plan udot(tau) = L(tau)' eta becomes L(tau)' (e^{A_p' h} eta), since
        # L(tau + h) = e^{A_p h} L(tau): the previous plan shifted, exactly
        self._shift = scipy.linalg.expm(self.A_p * self._period).T
        self._constraint_rows = None
        if s.constraints:
            self._setup_constraints()
        self.reset()

    def reset(self) -> None:
        self._steps = 0
        self._u = 0.0
        self._udot = 0.0
        self._condition = math.nan
        self._max_real = math.nan
        self._fitness = math.nan
        self._indefinite = 0.0
        self._predicted_next: np.ndarray | None = None
        self._P: np.ndarray | None = None
        self._plan: np.ndarray | None = None  # eta of the last solved period, shifted while it is used
        self._plan_age = 0
        self._failures = self._fallback = 0.0
        self._qp_calls = 0.0
        self.last_status = "not_solved"

    # --- model -----------------------------------------------------------------------------------
    def augmented_model(self, x_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, A_m)`` of eq. (13) at the state ``x_m``."""
        A_m = decompose(self._f, x_m)
        B_m = input_matrix(self._dynamics, x_m)
        A = np.zeros((6, 6))
        A[:4, :4] = A_m
        A[4:, :4] = _C_M
        B = np.vstack([B_m, np.zeros((2, 1))])
        return A, B, A_m

    def cost_matrices(self, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(Omega, psi, A_pred)`` with the exponential weighting of eq. (32)-(37) when gamma > 0."""
        s = self.settings
        Q, A_pred = self.Q, A
        if s.gamma > 0.0:
            P = _care(A + s.beta * np.eye(6), B, self.Q, s.r, self._P)
            self._P = P
            Q = self.Q + 2.0 * (s.gamma + s.beta) * P
            A_pred = A - s.gamma * np.eye(6)
        Omega, psi = self._cost.matrices(A_pred, B, Q, s.r)
        return Omega, psi, A_pred

    # --- control ---------------------------------------------------------------------------------
    def step(self, y, t: float) -> float:
        x_m = measured_state(y)
        A, B, A_m = self.augmented_model(x_m)
        self._steps += 1
        diagnostics = self._steps % 10 == 1  # condition number and fitness every 10th period (0.2 ms)
        if diagnostics and self._predicted_next is not None:
            difference = decompose(self._f, self._predicted_next) - A_m  # Euclidean (spectral) norm:
            self._fitness = float(np.sqrt(max(np.linalg.eigvalsh(difference.T @ difference)[-1], 0.0)))
        elif not diagnostics:
            self._fitness = math.nan
        Omega, psi, A_pred = self.cost_matrices(A, B)
        if diagnostics:  # the 2-norm condition number
            eigenvalues = np.linalg.eigvalsh(Omega)  # Omega is symmetric
            self._condition = float(abs(eigenvalues).max() / max(abs(eigenvalues).min(), 1e-300))
        else:
            self._condition = math.nan
        self._max_real = float(self._cost.last_eigenvalues.real.max())
        r, r_rate = self._reference(t), self._reference_rate(t)
        z = self._dynamics.f(x_m, self._u)  # xdot_m: the model's, the accelerations are not measured
        x = np.concatenate([z, [x_m[0] - r, x_m[2] - r_rate]])
        linear = psi @ x
        eta = self._constrained_eta(Omega, linear) if self._constraint_rows is not None else self._unconstrained_eta(Omega, linear)
        if eta is not None:
            self._plan, self._plan_age = eta, 0
            self._failures = self._fallback = 0.0
        else:
            eta = self._fallback_eta(Omega, linear)
        self._udot = float(self.L0 @ eta)
        # eq. (29)-(31), the integrated voltage held inside the limit: the plant cannot apply
        # more, and the model's z = f(x, u) must see the voltage that was applied (anti-windup)
        self._u = min(max(self._u + self._period * self._udot, -self._v_limit), self._v_limit)
        h = self._period
        self._predicted_next = x_m + h * z  # one-step (Euler) prediction for the fitness check
        return self._u

    def _reference_rate(self, t: float) -> float:
        """dr/dt from one-sided differences, combined by minmod: the slope where the reference
        is smooth, 0 at a jump (a step's 0.2 rad / 2e-5 s would be a 10^4 rad/s "rate") and the
        smaller slope at a kink."""
        h = 1e-5
        r = self._reference(t)
        left, right = (r - self._reference(t - h)) / h, (self._reference(t + h) - r) / h
        if left * right <= 0.0:
            return 0.0
        return left if abs(left) < abs(right) else right

    # --- constraints (eq. (28)) ---------------------------------------------------------------
    def _setup_constraints(self) -> None:
        """``|u(tau)| <= V_max`` at 10 instants of the horizon: ``u(tau) = u_prev + S(tau)' eta``
        with ``S(tau) = int_0^tau L = A_p^-1 (e^{A_p tau} - I) L(0)``."""
        s = self.settings
        taus = np.linspace(self._period, s.prediction_horizon, 10)
        A_p_inv = np.linalg.inv(self.A_p)
        self._constraint_rows = np.array([A_p_inv @ (scipy.linalg.expm(self.A_p * tau) - np.eye(len(self.L0))) @ self.L0 for tau in taus])

    def _unconstrained_eta(self, Omega: np.ndarray, linear: np.ndarray) -> np.ndarray | None:
        """``-Omega^-1 psi x`` (eq. (23)); None if the solve gave non-finite coefficients."""
        solution, self._indefinite = _solve_spd(Omega, linear)
        if not np.all(np.isfinite(solution)):
            self.last_status = "non_finite"
            return None
        self.last_status = "solved"
        return -solution

    def _constrained_eta(self, Omega: np.ndarray, linear: np.ndarray) -> np.ndarray | None:
        """The QP of eq. (28); None (``last_status`` says why) when it is not solved.

        The unconstrained minimiser ``-Omega^-1 psi x`` (eq. (23), by the Cholesky factor) comes
        first: when its voltages ``u_prev + S(tau_i)' eta`` are inside ``+-V_max`` at every
        constraint instant, to :data:`CONSTRAINT_TOLERANCE` ``* V_max``, it is the convex QP's
        minimiser and is used as it is. Only when a constraint would be violated is OSQP called
        (``internals()["qp_calls"]`` is 1.0 on those periods), and on the QP in ``w = U eta``
        (``Omega = U'U``, the same factor), whose Hessian is ``2 I``: Case A's ``Omega`` is positive
        definite with cond ~1e13, where OSQP's ADMM returned "solved" plans far from the minimiser
        (the constrained run tripped the arm at ~1.3 s when every period went to OSQP with
        ``Omega``). In the registered scenarios the limit is never reached (Case A's voltages stay
        below 0.1 V), so OSQP is not called and the run is the unconstrained one, bit for bit.

        A QP whose Hessian ``Omega`` is not positive definite would be non-convex: OSQP's setup
        would raise, so it is not called (``Omega >= R_L`` as computed, :mod:`.prediction`)."""
        self._qp_calls = 0.0
        try:
            factor = scipy.linalg.cho_factor(Omega, check_finite=False)  # upper: Omega = U'U
        except np.linalg.LinAlgError:
            self._indefinite = 1.0
            self.last_status = "non_convex"
            return None
        self._indefinite = 0.0
        eta = -scipy.linalg.cho_solve(factor, linear, check_finite=False)
        if not np.all(np.isfinite(eta)):
            self.last_status = "non_finite"
            return None
        lower = -self._v_limit - self._u
        upper = self._v_limit - self._u
        planned = self._constraint_rows @ eta  # u(tau_i) - u_prev
        slack = CONSTRAINT_TOLERANCE * self._v_limit
        if planned.min() >= lower - slack and planned.max() <= upper + slack:
            self.last_status = "solved"
            return eta
        # the QP in w = U eta (Omega = U'U, the same factor): eta' Omega eta + 2 linear' eta = w'w + 2 (U^-T linear)' w,
        # a Hessian of 2 I for OSQP instead of Case A's cond ~1e13, the constraints' rows S U^-1 (||U^-1|| <= r^-1/2)
        self._qp_calls = 1.0
        U = factor[0]
        c = scipy.linalg.solve_triangular(U, linear, trans="T", check_finite=False)
        rows = scipy.linalg.solve_triangular(U, self._constraint_rows.T, trans="T", check_finite=False).T
        status, w = _solve_osqp(2.0 * np.eye(len(linear)), 2.0 * c, rows, lower, upper)
        if status != "solved" or w is None or not np.all(np.isfinite(w)):
            self.last_status = status if status != "solved" else "non_finite"
            return None
        self.last_status = "solved"
        return scipy.linalg.solve_triangular(U, w, check_finite=False)

    def _fallback_eta(self, Omega: np.ndarray, linear: np.ndarray) -> np.ndarray:
        """After a failed solve: the previous plan shifted by one period (for at most
        ``max_shift_steps`` periods), then the unconstrained law of eq. (23) (the voltage is
        clipped), and if even that is not finite, ``udot = 0`` (hold the voltage)."""
        self._failures = self._fallback = 1.0
        if self._plan is not None and self._plan_age < self.settings.max_shift_steps:
            self._plan = self._shift @ self._plan
            self._plan_age += 1
            return self._plan
        self._plan = None
        if self._constraint_rows is not None:
            solution, self._indefinite = _solve_spd(Omega, linear)
            if np.all(np.isfinite(solution)):
                return -solution
        return np.zeros(len(self.L0))

    def internals(self) -> dict[str, float]:
        values = {
            "omega_condition": self._condition,
            "max_real_eigenvalue": self._max_real,
            "fitness": self._fitness,
            "dV_dt": self._udot,
            "omega_indefinite": self._indefinite,
            "solver_failures": self._failures,
            "fallback_steps": self._fallback,
        }
        if self._constraint_rows is not None:  # 1.0 on the periods the QP went to OSQP (a constraint would be violated)
            values["qp_calls"] = self._qp_calls
        return values


def _solve_osqp(P: np.ndarray, q: np.ndarray, rows: np.ndarray, lower: float, upper: float) -> tuple[str, np.ndarray | None]:
    """``min 1/2 z' P z + q' z`` s.t. ``lower <= rows z <= upper`` by OSQP; ``(status name, z)``.

    OSQP does not raise on a failed solve (``raise_error=False``) but its setup raises
    ``OSQPException`` on a non-convex problem: that is reported as a status too."""
    import osqp
    import scipy.sparse

    solver = osqp.OSQP()
    try:
        solver.setup(
            scipy.sparse.triu(scipy.sparse.csc_matrix(P), format="csc"),
            q,
            scipy.sparse.csc_matrix(rows),
            np.full(len(rows), lower),
            np.full(len(rows), upper),
            verbose=False,
            eps_abs=1e-7,
            eps_rel=1e-7,
            polishing=True,
        )
    except osqp.OSQPException as error:
        return f"setup_failed_{error}", None
    result = solver.solve(raise_error=False)
    status = str(result.info.status).lower().replace(" ", "_")
    return status, (None if result.x is None else np.asarray(result.x))


def _solve_spd(Omega: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """``(Omega^-1 b, indefinite)`` by Cholesky (Omega is the Hessian, symmetric positive
    definite, ``>= R_L``). If the factorisation fails nonetheless (``cond(Omega)`` near ``1/eps``,
    where the round-off ``eps ||Omega||`` reaches ``r``, or a non-finite model) the solve falls back
    to LU, which is no longer a minimiser: ``indefinite`` is then 1.0, and
    ``internals()["omega_indefinite"]`` reports it for that period."""
    try:
        return scipy.linalg.cho_solve(scipy.linalg.cho_factor(Omega, check_finite=False), b, check_finite=False), 0.0
    except np.linalg.LinAlgError:
        return np.linalg.solve(Omega, b), 1.0


def _care(A: np.ndarray, B: np.ndarray, Q: np.ndarray, r: float, guess: np.ndarray | None = None) -> np.ndarray:
    """Stabilising solution of ``A'P + PA - P B B' P / r + Q = 0`` (eq. (37)).

    With the previous period's solution as ``guess``, two Newton-Kleinman steps (one 6x6
    Lyapunov equation each) usually reach the residual tolerance; otherwise:

    From the stable invariant subspace of the Hamiltonian (ordered real Schur form, one 12x12
    factorisation, several times cheaper than ``scipy.linalg.solve_continuous_are``, which it
    falls back to when the residual is not small).
    """
    n = A.shape[0]

    def converged(P: np.ndarray) -> bool:
        residual = A.T @ P + P @ A - np.outer(P @ B[:, 0], P @ B[:, 0]) / r + Q
        return bool(np.isfinite(residual).all() and np.abs(residual).max() <= 1e-8 * max(1.0, np.abs(P).max()))

    if guess is not None:
        P = guess
        for _ in range(2):
            K = (B[:, 0] @ P) / r
            A_cl = A - np.outer(B[:, 0], K)
            if np.linalg.eigvals(A_cl).real.max() >= 0.0:
                break
            P = scipy.linalg.solve_continuous_lyapunov(A_cl.T, -(Q + r * np.outer(K, K)))
            P = 0.5 * (P + P.T)
            if converged(P):
                return P
    H = np.empty((2 * n, 2 * n))
    H[:n, :n], H[:n, n:], H[n:, :n], H[n:, n:] = A, -np.outer(B[:, 0], B[:, 0]) / r, -Q, -A.T
    _, U, stable = scipy.linalg.schur(H, output="real", sort="lhp", check_finite=False)
    if stable == n:
        U11, U21 = U[:n, :n], U[n:, :n]
        try:
            P = np.linalg.solve(U11.T, U21.T).T
        except np.linalg.LinAlgError:
            P = None
        if P is not None:
            P = 0.5 * (P + P.T)
            if converged(P):
                return P
    return scipy.linalg.solve_continuous_are(A, B, Q, np.array([[r]]))


@controller("tvmpc_case_a", settings=TVMPCCaseASettings, supports=FURUTA)
def tvmpc_case_a(context: ControllerContext, settings: TVMPCCaseASettings) -> TVMPC:
    """Seed 000 TV-MPC, Case A (Table 3: no exponential data weighting)."""
    return TVMPC(context, settings)


@controller("tvmpc_case_b", settings=TVMPCCaseBSettings, supports=FURUTA)
def tvmpc_case_b(context: ControllerContext, settings: TVMPCCaseBSettings) -> TVMPC:
    """Seed 000 TV-MPC, Case B (Table 4: exponential data weighting, gamma = 15, beta = -0.1)."""
    return TVMPC(context, settings)
