"""The TV-MPC cost matrices ``Omega`` and ``psi`` of seed 000 eq. (21)-(22), without cancellation.

With the Laguerre parametrisation ``udot(tau) = L(tau)' eta`` the prediction of the augmented
model ``xdot = A x + B udot`` is ``x(tau) = e^{A tau} x0 + phi(tau)' eta``, and eq. (22) reads

    Omega = R_L + int_0^Tp phi(tau) Q phi(tau)' dtau,      psi = int_0^Tp phi(tau) Q e^{A tau} dtau.

Both are blocks of one integral of Van Loan's block exponential: since ``d phi'/dtau = A phi' +
B L(0)' e^{A_p' tau}`` with ``phi'(0) = 0``,

    E(tau) = expm([[A, B L(0)'], [0, A_p']] tau) = [[e^{A tau}, phi(tau)'], [0, e^{A_p' tau}]],
    W(T) = int_0^T E' diag(Q, 0) E dtau = [[., psi'], [psi, Omega - R_L]].

``W`` is computed as (1) ``E(delta)`` once per call (scipy's ``expm``), the nodes ``E(j delta)``
by stepping, ``W(t0)`` on ``[0, t0 = K delta]`` by Romberg's rule (scipy's ``romb`` weights, all
positive); (2) doubling to ``T = 2^k t0``: ``W(2t) = W(t) + E(t)' W(t) E(t)``, ``E(2t) = E(t)^2``,
exact. Every term is a congruence of the positive semidefinite ``Q``, so nothing cancels and
``Omega >= R_L`` holds up to round-off relative to ``||Omega||``.

Why not the closed form: ``phi' = X e^{A_p' tau} - e^{A tau} X`` with ``A X - X A_p' = -B L(0)'``
(Sylvester) turns eq. (22) into ``R_L + I1 - I2 X - (I2 X)' + X' I3 X``, three matrix-exponential
integrals. ``A_p`` is one Jordan block at ``-p`` with ``-2p`` below the diagonal, so ``X`` grows
like ``(|lambda - p| / |lambda + p|)^N`` for each stable eigenvalue ``lambda`` of ``A`` (Case A:
``|X|`` ~1e9, from ``lambda = -5.3``), and the unstable one (``+7.2``) makes ``I3`` ~1e12: the terms
reach 1e22 and more and cancel to an ``Omega`` with eigenvalues down to -2e22, where the true
``Omega >= r = 0.01`` and its condition number is ~1.2e13 (the paper: 2.82e13). Case B (``|X|``
~1e6, ``A - gamma I`` Hurwitz) lost less: ``Omega`` off by 3e-4 relative, smallest eigenvalue
0.0996 < r = 0.1. ``tests/test_tvmpc.py`` checks this module at Case A's and B's full ``N = 50``
against that closed form evaluated in 70-digit decimal arithmetic and against an ODE-integrated
quadrature (agreement to 2e-13 relative or better).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.integrate
import scipy.linalg

__all__ = ["laguerre_cost_matrices", "LaguerreCost"]

ROMBERG_STEPS = 16
"""Steps of the Romberg rule on the first interval ``[0, t0]`` (``2^4``: four Richardson levels)."""
STEP_SCALE = 100.0
"""1/s: the fastest rate of the integrand the step must resolve besides the basis's ``||A_p||_1``: a
sum of two model eigenvalues (the SDC model's are below 40 1/s in magnitude, Case B's shifted ones
included)."""
STEP_FRACTION = 0.125
"""``delta * max(||A_p||_1, STEP_SCALE) <= STEP_FRACTION``: Romberg's error is then at round-off
(at 1/2, Case B's ``Omega`` is off by ~1e-9 relative; at 1/8 by ~2e-14)."""


class LaguerreCost:
    """``(Omega, psi)`` of eq. (22) for a fixed Laguerre basis ``(A_p, L(0))`` and horizon ``T_p``.

    The step ``delta = T_p / (K 2^k)`` is the largest with ``delta * max(||A_p||_1, STEP_SCALE) <=
    STEP_FRACTION`` (``K`` = :data:`ROMBERG_STEPS`): Case A/B (``N = 50``, ``p = 1.1``, ``T_p = 2 s``)
    gives ``delta = T_p / 2048`` and ``k = 7`` doublings, a relative error below 2e-13 against the
    70-digit reference, for one 56x56 ``expm`` and about forty 56x56 products per call.
    """

    def __init__(self, A_p: np.ndarray, L0: np.ndarray, T_p: float) -> None:
        self.A_p, self.L0, self.T_p = A_p, L0, T_p
        scale = max(float(np.linalg.norm(A_p, 1)), STEP_SCALE)
        self.doublings = max(0, math.ceil(math.log2(scale * T_p / (STEP_FRACTION * ROMBERG_STEPS))))
        self.delta = T_p / (ROMBERG_STEPS * 2**self.doublings)
        self._weights = scipy.integrate.romb(np.eye(ROMBERG_STEPS + 1), dx=self.delta, axis=0)
        self._exp_Ap_t0 = scipy.linalg.expm(A_p.T * (self.delta * ROMBERG_STEPS))  # e^{A_p' t0}, the fixed block of E(t0)
        self.last_eigenvalues = np.zeros(0)
        """Eigenvalues of the last model ``A`` (the prediction model: Hurwitz or not)."""

    def matrices(self, A: np.ndarray, B: np.ndarray, Q: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
        """``(Omega, psi)`` of eq. (22) for the model ``(A, B)``, weight ``Q`` and ``R_L = r I``."""
        m, n = A.shape[0], len(self.L0)
        size = m + n
        M = np.zeros((size, size))
        M[:m, :m] = A
        M[:m, m:] = np.outer(B[:, 0], self.L0)
        M[m:, m:] = self.A_p.T
        self.last_eigenvalues = np.linalg.eigvals(A)
        step = scipy.linalg.expm(M * self.delta)
        # top block rows [e^{A tau}, phi(tau)'] at tau = j delta: E((j+1) delta) = E(j delta) E(delta)
        rows = np.empty((ROMBERG_STEPS + 1, m, size))
        rows[0] = 0.0
        rows[0, :, :m] = np.eye(m)
        for j in range(ROMBERG_STEPS):
            rows[j + 1] = rows[j] @ step
        weighted = np.matmul(Q, rows) * self._weights[:, None, None]
        W = rows.reshape(-1, size).T @ weighted.reshape(-1, size)
        E = np.zeros((size, size))
        E[:m] = rows[-1]
        E[m:, m:] = self._exp_Ap_t0
        for _ in range(self.doublings):
            W = W + E.T @ W @ E
            E = E @ E
        W = 0.5 * (W + W.T)
        Omega = W[m:, m:] + r * np.eye(n)
        return Omega, W[m:, :m].copy()


def laguerre_cost_matrices(A, B, Q, r, A_p, L0, T_p):
    """``(Omega, psi)`` of eq. (22) for the model ``(A, B)``, weights ``Q`` and ``R_L = r I`` (one-off:
    :class:`LaguerreCost` keeps the basis's constants across calls)."""
    return LaguerreCost(A_p, L0, T_p).matrices(A, B, Q, r)
