"""The MPC planner of seed 004 eqs. (19)-(24) over the reduced model, solved by Gauss-Newton.

Reduced model (eq. 19), planner step ``dt``, stages ``i = 0..H``::

    theta_hat(i+1) = F theta_hat(i) + G mu_theta(z_i),   z_i = (theta_hat(i), alpha_hat(i), w(i))
    alpha_hat(i+1) = F alpha_hat(i) + G w(i)             F = [[1, dt], [0, 1]],  G = [0, dt]'

with ``theta_hat(0)`` the measured arm state. Decision variables (eq. 22):
``W = (alpha_hat(0) (2), w(0..H) (H+1))``. Cost (eqs. 22-23)::

    J = sum_{i=0..H} [ E|theta_hat(i) - theta_d(i)|^2_Q1 + R w(i)^2 + |alpha_hat(i)|^2_Q2 ]
        + E|theta_hat(H+1) - theta_d(H+1)|^2_Qe + rho Sigma_d

``E|e|^2_Q = |mu_e|^2_Q + tr(Q Sigma_theta)`` with the covariance propagated through the
linearised GP mean (eq. 21), here with its cross terms::

    Sigma(i+1) = A_i Sigma(i) A_i' + G var_theta(z_i) G',   A_i = F + G d mu_theta / d theta_hat

(eq. 21 as printed, ``F Sigma F' + G (J Sigma J' + var) G'``, drops ``F Sigma J' G'``; the
first-order propagation it cites, Hewing et al., keeps it). ``Sigma_d`` is the variance of
``gp_alpha`` at the inner loop's input ``(theta, alpha, v)`` of this step (eq. 14), ``v`` from
eq. (15); it depends on ``W`` through ``alpha_hat(0)`` and ``w(0)``.

The paper writes ``|alpha_hat(k)|_Q2`` inside the sum over ``i``; we weight every stage's
``alpha_hat(k+i)`` (the index looks like a typo: a constant term would not need the sum).

Solver (the paper: "a gradient descent method", no settings given): Gauss-Newton on the
residuals of the mean cost, with the exact gradients of ``rho Sigma_d`` and of the
``tr(Q Sigma)`` terms added to the step's right-hand side. Approximation, stated: the gradient
of ``tr(Q Sigma)`` holds the ``A_i`` fixed (their derivative needs the kernel's second
derivatives) and keeps the exact ``d var_theta / dW``; these terms add no curvature. Armijo
backtracking on the full cost, at most ``max_iterations`` Gauss-Newton steps, warm-started from
the previous plan shifted by one step. Outcome codes: 0 converged, 1 iteration cap (best iterate
kept), 2 fallback: no descent from the shifted plan or non-finite numbers, shifted plan used.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from furuta_controllers.gp.regression import GaussianProcess

__all__ = ["CONVERGED", "FALLBACK", "ITERATION_CAP", "GPPlanner", "PlanResult", "PlannerSettings"]

CONVERGED, ITERATION_CAP, FALLBACK = 0, 1, 2


@dataclasses.dataclass(frozen=True)
class PlannerSettings:
    """Seed 004 sec. IV: dt = 20 ms, H = 27, Q1 = Qe = diag(1000, 100), Q2 = diag(100, 100), R = 10, rho = 1."""

    dt: float = 0.02
    horizon: int = 27
    q1_theta: float = 1000.0
    q1_dtheta: float = 100.0
    q2_alpha: float = 100.0
    q2_dalpha: float = 100.0
    r: float = 10.0
    rho: float = 1.0
    kp: float = 144.0
    kd: float = 24.0
    max_iterations: int = 3
    tolerance: float = 1e-6
    """Stop when the relative cost decrease of a step is below this."""
    variance_cost: bool = True
    """Include the covariance terms ``tr(Q Sigma)`` of the expected cost (eq. 22's E)."""


@dataclasses.dataclass
class PlanResult:
    alpha0: np.ndarray  # (2,) planned alpha_hat(0)
    w: np.ndarray  # (H+1,)
    cost: float
    sigma_d: float
    status: int
    iterations: int


class _Rollout:
    """One evaluation of the cost at ``W``: means, covariance trace cost, and (optionally) derivatives."""

    __slots__ = ("cost", "finite", "grad_extra", "jac", "residual", "sigma_d")


class GPPlanner:
    """Builds and solves eq. (24) each control step; keeps the plan for the next warm start."""

    def __init__(self, gp_theta: GaussianProcess, gp_alpha: GaussianProcess, settings: PlannerSettings) -> None:
        self.gp_theta, self.gp_alpha, self.settings = gp_theta, gp_alpha, settings
        s = settings
        H = s.horizon
        self.n_var = 2 + H + 1
        dt = s.dt
        self._F = np.array([[1.0, dt], [0.0, 1.0]])
        self._G = np.array([0.0, dt])
        self._sq1 = np.sqrt([s.q1_theta, s.q1_dtheta])
        self._sq2 = np.sqrt([s.q2_alpha, s.q2_dalpha])
        self._Q1 = np.diag([s.q1_theta, s.q1_dtheta])
        # alpha_hat(i) = Phi_i W (linear, fixed): rows for alpha_hat1, alpha_hat2
        S = np.zeros((H + 2, 2, self.n_var))
        S[0, :, :2] = np.eye(2)
        for i in range(H + 1):
            S[i + 1] = self._F @ S[i]
            S[i + 1, 1, 2 + i] += dt
        self._alpha_map = S
        self.reset()

    def reset(self) -> None:
        self._plan = np.zeros(self.n_var)

    # ------------------------------------------------------------------ evaluation
    def _evaluate(self, W, theta0, theta_d, inner, derivatives: bool) -> _Rollout:
        """Cost at ``W``; with ``derivatives`` also the residual Jacobian and the extra gradient.

        The means need a sequential rollout (each stage's GP input is the previous output); the
        variances and Jacobians are then one batched GP call at all H+1 stage inputs.
        """
        s = self.settings
        H, dt = s.horizon, s.dt
        alphas = self._alpha_map @ W  # (H+2, 2)
        w = W[2:]
        gp = self.gp_theta
        n = self.n_var
        # 1. mean rollout (eq. 21, first line)
        Z = np.empty((H + 1, 5))
        Z[:, 2:4] = alphas[: H + 1]
        Z[:, 4] = w
        thetas = np.empty((H + 2, 2))
        t1, t2 = float(theta0[0]), float(theta0[1])
        thetas[0] = t1, t2
        for i in range(H + 1):
            Z[i, 0], Z[i, 1] = t1, t2
            t1, t2 = t1 + dt * t2, t2 + dt * gp.mean_at(Z[i])
            thetas[i + 1] = t1, t2
        # 2. variances (and Jacobians) at all stage inputs at once
        _, var, d_mean, d_var = gp.predict_with_gradients(Z)  # d_mean is needed for A_i either way
        # 3. covariance propagation (eq. 21 with its cross terms); tr(Q Sigma) cost
        Q1 = self._Q1
        trace_cost = 0.0
        s11 = s12 = s22 = 0.0
        A_list = []
        for i in range(H + 1):
            a10, a11 = dt * d_mean[i, 0], 1.0 + dt * d_mean[i, 1]
            # A = [[1, dt], [a10, a11]];  Sigma <- A Sigma A' + G var G'
            n11 = s11 + 2.0 * dt * s12 + dt * dt * s22
            n12 = a10 * (s11 + dt * s12) + a11 * (s12 + dt * s22)
            n22 = a10 * a10 * s11 + 2.0 * a10 * a11 * s12 + a11 * a11 * s22 + dt * dt * var[i]
            s11, s12, s22 = n11, n12, n22
            trace_cost += Q1[0, 0] * s11 + Q1[1, 1] * s22
            A_list.append((a10, a11))
        if not s.variance_cost:
            trace_cost = 0.0
        # 4. residuals: tracking (stages 1..H+1; Qe = Q1), controls, internal states
        e = thetas[1:] - theta_d[1:]
        r = np.concatenate([(self._sq1 * e).ravel(), math.sqrt(s.r) * w, (self._sq2 * alphas[: H + 1]).ravel()])
        # 5. rho * Sigma_d at the inner loop's input (eqs. 14, 15)
        v_in = W[2] - s.kd * (inner[3] - W[1]) - s.kp * (inner[2] - W[0])
        z_in = np.array([inner[0], inner[1], inner[2], inner[3], v_in])
        if derivatives:
            _, var_d, _, dvar_d = self.gp_alpha.predict_with_gradients(z_in)
        else:
            _, var_d = self.gp_alpha.predict(z_in)
        out = _Rollout()
        out.jac = out.grad_extra = None
        out.sigma_d = float(var_d[0])
        out.cost = float(r @ r) + trace_cost + s.rho * out.sigma_d
        out.residual = r
        out.finite = math.isfinite(out.cost)
        if not derivatives or not out.finite:
            return out
        # 6. forward sensitivities d theta_hat(i) / dW through the linearised mean
        amap = self._alpha_map
        sens = np.zeros((H + 2, 2, n))
        dz_alpha = np.einsum("ij,ijn->in", d_mean[:, 2:4], amap[: H + 1])  # (H+1, n)
        dz_alpha[np.arange(H + 1), 2 + np.arange(H + 1)] += d_mean[:, 4]
        for i in range(H + 1):
            a10, a11 = A_list[i]
            sens[i + 1, 0] = sens[i, 0] + dt * sens[i, 1]
            sens[i + 1, 1] = a10 * sens[i, 0] + a11 * sens[i, 1] + dt * dz_alpha[i]
        track_jac = (self._sq1[None, :, None] * sens[1:]).reshape(-1, n)
        w_jac = np.zeros((H + 1, n))
        w_jac[:, 2:] = math.sqrt(s.r) * np.eye(H + 1)
        a_jac = (self._sq2[None, :, None] * amap[: H + 1]).reshape(-1, n)
        out.jac = np.vstack([track_jac, w_jac, a_jac])
        # 7. gradient of tr(Q Sigma) with A_i held fixed: adjoint P, dC/dvar_j = G' P_{j+1} G
        dvar_dW = np.einsum("ij,ijn->in", d_var[:, 0:2], sens[: H + 1])
        dvar_dW += np.einsum("ij,ijn->in", d_var[:, 2:4], amap[: H + 1])
        dvar_dW[np.arange(H + 1), 2 + np.arange(H + 1)] += d_var[:, 4]
        weights = np.empty(H + 1)
        p11, p12, p22 = Q1[0, 0], 0.0, Q1[1, 1]  # P_{H+1} = Qe
        for j in range(H, -1, -1):
            weights[j] = dt * dt * p22
            if j > 0:
                a10, a11 = A_list[j]
                # P <- Q1 + A' P A,  A = [[1, dt], [a10, a11]]
                q11 = p11 + 2.0 * a10 * p12 + a10 * a10 * p22
                q12 = dt * p11 + (a11 + dt * a10) * p12 + a10 * a11 * p22
                q22 = dt * dt * p11 + 2.0 * dt * a11 * p12 + a11 * a11 * p22
                p11, p12, p22 = Q1[0, 0] + q11, q12, Q1[1, 1] + q22
        grad = weights @ dvar_dW if s.variance_cost else np.zeros(n)
        dv_dW = np.zeros(n)
        dv_dW[2], dv_dW[1], dv_dW[0] = 1.0, s.kd, s.kp
        grad += s.rho * dvar_d[0, 4] * dv_dW
        out.grad_extra = grad
        return out

    # ------------------------------------------------------------------ solve
    def shifted_plan(self, control_period: float) -> np.ndarray:
        """The previous plan advanced by one control period (the warm start and the fallback)."""
        s = self.settings
        W = self._plan
        shift = control_period / s.dt
        w = W[2:]
        grid = np.arange(len(w), dtype=float)
        w_new = np.interp(grid + shift, grid, w)
        a1, a2 = W[0], W[1]
        t = control_period
        w0 = w[0]
        a1, a2 = a1 + t * a2 + 0.5 * t * t * w0, a2 + t * w0
        return np.concatenate([[a1, a2], w_new])

    def solve(self, theta0, theta_d, inner, control_period: float) -> PlanResult:
        """Plan from the measured arm state ``theta0`` (2,), references ``theta_d`` (H+2, 2) and the
        inner loop's measured ``(theta, dtheta, alpha, dalpha)`` (for ``Sigma_d``).

        A trial that overflows is rejected by the line search (its cost is not finite), so the
        floating-point warnings of such trials are silenced here rather than printed per step.
        """
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return self._solve(theta0, theta_d, inner, control_period)

    def _solve(self, theta0, theta_d, inner, control_period: float) -> PlanResult:
        s = self.settings
        W = self.shifted_plan(control_period)
        current = self._evaluate(W, theta0, theta_d, inner, True)
        if not current.finite:
            W = np.zeros(self.n_var)
            current = self._evaluate(W, theta0, theta_d, inner, True)
            if not current.finite:
                self._plan = W
                return PlanResult(W[:2].copy(), W[2:].copy(), current.cost, current.sigma_d, FALLBACK, 0)
        status, iterations, accepted = ITERATION_CAP, 0, False
        for iterations in range(1, s.max_iterations + 1):
            if current.jac is None:  # an accepted trial point: linearise it for this step
                current = self._evaluate(W, theta0, theta_d, inner, True)
            J = current.jac
            g = 2.0 * (J.T @ current.residual) + current.grad_extra
            Hm = 2.0 * (J.T @ J)
            Hm[np.diag_indices_from(Hm)] += 1e-9 * np.trace(Hm) / self.n_var
            try:
                step = -np.linalg.solve(Hm, g)
            except np.linalg.LinAlgError:
                break
            slope = float(g @ step)
            t, found = 1.0, None
            for _ in range(6):
                trial = self._evaluate(W + t * step, theta0, theta_d, inner, False)
                if trial.finite and trial.cost <= current.cost + 1e-4 * t * slope:
                    found = trial
                    break
                t *= 0.5
            if found is None:
                status = CONVERGED if accepted else FALLBACK
                break
            decrease = current.cost - found.cost
            W, current = W + t * step, found
            accepted = True
            if decrease <= s.tolerance * max(1.0, abs(current.cost)):
                status = CONVERGED
                break
        self._plan = W
        return PlanResult(W[:2].copy(), W[2:].copy(), current.cost, current.sigma_d, status, iterations)
