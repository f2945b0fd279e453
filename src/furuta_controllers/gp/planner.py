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
import scipy.linalg.lapack

from furuta_controllers.gp.horizon import horizon_for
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
    sigma_d: float  # gp_alpha's variance at the inner loop's input (eq. 23's Sigma_d)
    status: int
    iterations: int
    v: float  # the inner loop's v of eq. (15) for this plan and the measured state
    mu_d: float  # gp_alpha's mean there: the inner loop applies V = v + mu_d (eq. 14)


class _Rollout:
    """One evaluation of the cost at ``W`` and, with derivatives, its gradient and Gauss-Newton matrix."""

    __slots__ = ("cost", "finite", "gradient", "hessian", "mu_d", "sigma_d", "v")


class GPPlanner:
    """Builds and solves eq. (24) each control step; keeps the plan for the next warm start.

    One evaluation: the sequential mean rollout (``horizon.GPHorizon``: a few small NumPy calls
    per stage), then everything else batched over the stages. The arm-state sensitivities
    ``d theta_hat(i) / dW`` of the linearised rollout solve ``L S = B``, ``L`` the unit lower
    triangular (2(H+1))-square matrix of the transitions ``A_i`` (one LAPACK ``dtrtri``); the
    covariance terms use the adjoint of eq. (21), ``sum_i tr(Q1 Sigma(i)) = sum_j c_j var_j`` with
    ``c_j = dt^2 e2' P_(j+1) e2``, ``P_j = Q1 + A_j' P_(j+1) A_j``, read off the same inverse
    (``P_(j+1)``'s (2, 2) entry is the Q1-weighted square norm of ``L^-1``'s column of stage j+1's
    rate). No Python loop but the rollout's.
    """

    def __init__(self, gp_theta: GaussianProcess, gp_alpha: GaussianProcess, settings: PlannerSettings) -> None:
        self.gp_theta, self.gp_alpha, self.settings = gp_theta, gp_alpha, settings
        s = settings
        H = s.horizon
        n = self.n_var = 2 + H + 1
        stages = H + 1
        dt = s.dt
        self.horizon = horizon_for(gp_theta, H)
        self._sq1 = np.sqrt([s.q1_theta, s.q1_dtheta])
        self._sq1_rows = np.tile(self._sq1, stages)  # (2(H+1),): theta, dtheta of stages 1..H+1
        self._q1_rows = self._sq1_rows**2
        # alpha_hat(i) = Phi_i W (linear, fixed): rows for alpha_hat1, alpha_hat2
        F = np.array([[1.0, dt], [0.0, 1.0]])
        S = np.zeros((H + 2, 2, n))
        S[0, :, :2] = np.eye(2)
        for i in range(H + 1):
            S[i + 1] = F @ S[i]
            S[i + 1, 1, 2 + i] += dt
        self._alpha_map = S
        self._alpha_rows = S.reshape(-1, n)  # (2(H+2), n)
        self._alpha_stage_rows = S[:stages].reshape(-1, n)  # stages 0..H
        # the cost's part that does not depend on the model: R |w|^2 + sum |alpha_hat(i)|^2_Q2 = W' C0 W
        a_jac = (np.sqrt([s.q2_alpha, s.q2_dalpha])[None, :, None] * S[:stages]).reshape(-1, n)
        self._c0 = a_jac.T @ a_jac
        self._c0[2:, 2:] += s.r * np.eye(stages)
        self._w_index = 2 + np.arange(stages)
        self._fixed = np.empty((stages, 3))
        # L: unit lower triangular, rows/columns (stage i+1, component) for i = 0..H
        size = 2 * stages
        self._transition = np.eye(size)
        i = np.arange(1, stages)
        self._transition[2 * i, 2 * (i - 1)] = -1.0
        self._transition[2 * i, 2 * (i - 1) + 1] = -dt
        # the rate rows' entries (2i+1, 2i-2) and (2i+1, 2i-1), i = 1..H, as strided slices of the flat matrix
        flat = self._transition.reshape(-1)
        self._rate_on_angle = flat[3 * size :: 2 * size + 2]
        self._rate_on_rate = flat[3 * size + 1 :: 2 * size + 2]
        self._dv_dW = np.zeros(n)
        self._dv_dW[0], self._dv_dW[1], self._dv_dW[2] = s.kp, s.kd, 1.0
        self._diagonal = np.diag_indices(n)
        self.reset()

    def reset(self) -> None:
        self._plan = np.zeros(self.n_var)

    # ------------------------------------------------------------------ evaluation
    def _transition_inverse(self, d_mean: np.ndarray) -> np.ndarray:
        """``L^-1`` for the transitions ``A_i = [[1, dt], [dt dmu/dtheta, 1 + dt dmu/ddtheta]]`` at the stage inputs."""
        dt = self.settings.dt
        np.multiply(d_mean[1:, 0], -dt, out=self._rate_on_angle)
        np.multiply(d_mean[1:, 1], -dt, out=self._rate_on_rate)
        self._rate_on_rate -= 1.0
        inverse, _ = scipy.linalg.lapack.dtrtri(self._transition, lower=1, unitdiag=1)
        return inverse

    def _evaluate(self, W, theta0, theta_d, inner, derivatives: bool) -> _Rollout:
        """Cost at ``W``; with ``derivatives`` also its gradient and the Gauss-Newton matrix."""
        s = self.settings
        dt = s.dt
        out = _Rollout()
        out.gradient = out.hessian = None
        alphas = (self._alpha_rows @ W).reshape(-1, 2)  # (H+2, 2)
        fixed = self._fixed
        fixed[:, :2] = alphas[:-1]
        fixed[:, 2] = W[2:]
        thetas = self.horizon.rollout(theta0, fixed, dt)
        # tracking residuals (stages 1..H+1; Qe = Q1) and the model-free quadratic part
        r_track = ((thetas[1:] - theta_d[1:]) * self._sq1).ravel()
        c0W = self._c0 @ W
        cost = float(r_track @ r_track) + float(W @ c0W)
        # the covariance terms tr(Q1 Sigma(i)) of eq. (22)'s expectation, through eq. (21)'s adjoint
        variance_terms = s.variance_cost and self.horizon.has_variance
        inverse = weights = d_mean = d_var = None
        if math.isfinite(cost) and (derivatives or variance_terms):
            d_mean, var, d_var = self.horizon.linearise(derivatives and variance_terms)
            if variance_terms:
                inverse = self._transition_inverse(d_mean)
                weights = (dt * dt) * (self._q1_rows @ np.square(inverse[:, 1::2]))
                cost += float(weights @ var)
        # rho * Sigma_d at the inner loop's input (eqs. 14, 15)
        v_in = W[2] - s.kd * (inner[3] - W[1]) - s.kp * (inner[2] - W[0])
        z_in = np.array([inner[0], inner[1], inner[2], inner[3], v_in])
        out.mu_d, out.sigma_d, dvar_d = self.gp_alpha.predict_point(z_in, derivatives and s.rho != 0.0)
        out.v = float(v_in)
        out.cost = cost + s.rho * out.sigma_d
        out.finite = math.isfinite(out.cost)
        if not derivatives or not out.finite:
            return out
        # forward sensitivities d theta_hat(i) / dW through the linearised mean: L S = dt e2 (dz_i/dW)
        amap = self._alpha_map
        dz_alpha = d_mean[:, 2:3] * amap[:-1, 0] + d_mean[:, 3:4] * amap[:-1, 1]  # (H+1, n)
        dz_alpha[np.arange(len(dz_alpha)), self._w_index] += d_mean[:, 4]
        if inverse is None:
            inverse = self._transition_inverse(d_mean)
        sens = inverse[:, 1::2] @ (dt * dz_alpha)  # (2(H+1), n): stages 1..H+1
        track_jac = self._sq1_rows[:, None] * sens
        gradient = 2.0 * (track_jac.T @ r_track + c0W)
        hessian = 2.0 * (track_jac.T @ track_jac + self._c0)
        if variance_terms:
            # gradient of sum_j c_j var_j with the A_i (so c_j) held fixed: dvar_j/dW through z_j
            coef = weights[:, None] * d_var  # (H+1, 5)
            gradient += coef[1:, :2].ravel() @ sens[:-2]  # theta_hat(j), j = 1..H (theta_hat(0) is measured)
            gradient += coef[:, 2:4].ravel() @ self._alpha_stage_rows
            gradient[self._w_index] += coef[:, 4]
        if dvar_d is not None:
            gradient += s.rho * dvar_d[4] * self._dv_dW
        out.gradient, out.hessian = gradient, hessian
        return out

    def variance_penalty_response(self, theta0, theta_d, inner) -> dict[str, float]:
        """What ``rho`` can do at the current plan (the rho experiment of ``reproduce_seed004``).

        ``Sigma_d`` at the inner loop's input, its slope in ``v`` (the only input the plan moves),
        and the first-order response of the solved plan to ``rho``: adding ``rho Sigma_d`` to a
        cost with Gauss-Newton matrix ``H`` moves the plan by ``-rho H^-1 g``, ``g = d Sigma_d / dW``,
        so ``d Sigma_d / d rho = -g' H^-1 g`` and ``d v / d rho = -(dv/dW)' H^-1 g``. Also the cost
        at the plan (the scale ``rho Sigma_d`` is added to).
        """
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            current = self._evaluate(self._plan, theta0, theta_d, inner, True)
            z = np.array([inner[0], inner[1], inner[2], inner[3], current.v])
            _, var, d_var = self.gp_alpha.predict_point(z, True)
            g = d_var[4] * self._dv_dW
            response = np.linalg.solve(current.hessian, g)
        return {
            "sigma_d": var,
            "dsigma_dv": float(d_var[4]),
            "dsigma_drho": float(-g @ response),
            "dv_drho": float(-self._dv_dW @ response),
            "v": current.v,
            "cost": current.cost - self.settings.rho * current.sigma_d,
        }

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
                return PlanResult(W[:2].copy(), W[2:].copy(), current.cost, current.sigma_d, FALLBACK, 0, current.v, current.mu_d)
        status, iterations, accepted = ITERATION_CAP, 0, False
        for iterations in range(1, s.max_iterations + 1):
            if current.gradient is None:  # an accepted trial point: linearise it for this step
                current = self._evaluate(W, theta0, theta_d, inner, True)
            g = current.gradient
            Hm = current.hessian
            Hm[self._diagonal] += 1e-9 * np.trace(Hm) / self.n_var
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
        return PlanResult(W[:2].copy(), W[2:].copy(), current.cost, current.sigma_d, status, iterations, current.v, current.mu_d)
