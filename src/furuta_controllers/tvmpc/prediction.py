"""The TV-MPC cost matrices ``Omega`` and ``psi`` of seed 000 eq. (21)-(22), algebraically.

With the Laguerre parametrisation ``udot(tau) = L(tau)' eta`` the prediction of the augmented
model ``xdot = A x + B udot`` is ``x(tau) = e^{A tau} x0 + phi(tau)' eta`` with

    phi(tau)' = X e^{A_p' tau} - e^{A tau} X,      A X - X A_p' = -B L(0)'   (Sylvester)

(differentiate: ``d phi'/dtau = A phi' + B L'``, ``phi'(0) = 0``). The cost integrals then
reduce to three matrix integrals of the form ``int_0^Tp e^{F tau} M e^{G tau} dtau``:

    I1 = int e^{A_p tau} X'QX e^{A_p' tau},   I2 = int e^{A_p tau} X'Q e^{A tau},   I3 = int e^{A' tau} Q e^{A tau}
    Omega = R_L + I1 - I2 X - (I2 X)' + X' I3 X,        psi = I2 - X' I3

Each integral ``Y`` solves the Sylvester equation ``F Y + Y G = e^{F Tp} M e^{G Tp} - M`` when
``F`` and ``-G`` share no eigenvalue; otherwise (``A`` has the integrator's zero eigenvalues,
so ``A'`` and ``-A`` do) it is read off one matrix exponential (Van Loan's block method). No
quadrature loop is involved; a test checks both against fine numerical quadrature.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

__all__ = ["exp_integral", "laguerre_cost_matrices", "LaguerreCost"]


def exp_integral(
    F: np.ndarray, M: np.ndarray, G: np.ndarray, T: float, exp_F: np.ndarray | None = None, exp_G: np.ndarray | None = None
) -> np.ndarray:
    """``int_0^T e^{F t} M e^{G t} dt``."""
    eig_f = np.linalg.eigvals(F)
    eig_g = np.linalg.eigvals(G)
    separation = np.min(np.abs(eig_f[:, None] + eig_g[None, :]))
    if separation > 1e-6 * max(1.0, np.abs(eig_f).max(), np.abs(eig_g).max()):
        exp_F = scipy.linalg.expm(F * T) if exp_F is None else exp_F
        exp_G = scipy.linalg.expm(G * T) if exp_G is None else exp_G
        return scipy.linalg.solve_sylvester(F, G, exp_F @ M @ exp_G - M)
    # Van Loan: expm([[-F, M], [0, G]] T) has top-right block e^{-F T} int_0^T e^{F s} M e^{G s} ds
    n, m = M.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:], block[n:, n:] = -F, M, G
    E = scipy.linalg.expm(block * T)
    exp_F = scipy.linalg.expm(F * T) if exp_F is None else exp_F
    return exp_F @ E[:n, n:]


def laguerre_cost_matrices(A, B, Q, r, A_p, L0, T_p, exp_Ap=None):
    """``(Omega, psi)`` of eq. (22) for the model ``(A, B)``, weights ``Q`` and ``R_L = r I``."""
    X = scipy.linalg.solve_sylvester(A, -A_p.T, -np.outer(B[:, 0], L0))
    exp_Ap = scipy.linalg.expm(A_p * T_p) if exp_Ap is None else exp_Ap
    exp_A = scipy.linalg.expm(A * T_p)
    XtQ = X.T @ Q
    I1 = exp_integral(A_p, XtQ @ X, A_p.T, T_p, exp_Ap, exp_Ap.T)
    I2 = exp_integral(A_p, XtQ, A, T_p, exp_Ap, exp_A)
    I3 = exp_integral(A.T, Q, A, T_p, exp_A.T, exp_A)
    I2X = I2 @ X
    Omega = r * np.eye(len(L0)) + I1 - I2X - I2X.T + X.T @ I3 @ X
    Omega = 0.5 * (Omega + Omega.T)
    psi = I2 - X.T @ I3
    return Omega, psi


class LaguerreCost:
    """:func:`laguerre_cost_matrices` for a fixed Laguerre basis, fast enough for every period.

    The basis matrix ``A_p`` is constant, so its real Schur form and ``e^{A_p T_p}`` are computed
    once and each Sylvester equation reduces to LAPACK's triangular solver ``trsyl`` (the same
    algebra as ``scipy.linalg.solve_sylvester``, without repeating the large factorisation).
    """

    def __init__(self, A_p: np.ndarray, L0: np.ndarray, T_p: float) -> None:
        self.A_p, self.L0, self.T_p = A_p, L0, T_p
        self._exp_Ap = scipy.linalg.expm(A_p * T_p)
        self._S, self._V = scipy.linalg.schur(A_p, output="real")  # A_p = V S V'
        self._trsyl = scipy.linalg.get_lapack_funcs("trsyl", (self._S,))
        self.last_eigenvalues = np.zeros(0)
        """Eigenvalues of the last model ``A`` (the prediction model: Hurwitz or not)."""

    def _solve(self, T_a, U_a, T_b, U_b, C, isgn: int, transpose_b: bool = False, transpose_a: bool = False) -> np.ndarray:
        """``op(A) X + isgn X op(B) = C`` with ``A = U_a T_a U_a'``, ``B = U_b T_b U_b'`` (real
        Schur forms, ``T`` upper quasi-triangular) and ``op(M) = M'`` when asked."""
        Y, scale, info = self._trsyl(T_a, T_b, U_a.T @ C @ U_b, trana="T" if transpose_a else "N", tranb="T" if transpose_b else "N", isgn=isgn)
        if info < 0:
            raise ValueError(f"trsyl failed (info = {info})")
        return U_a @ (Y / scale) @ U_b.T

    def matrices(self, A: np.ndarray, B: np.ndarray, Q: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
        """``(Omega, psi)`` of eq. (22)."""
        S, V, T_p = self._S, self._V, self.T_p
        T_a, U_a = scipy.linalg.schur(A, output="real", check_finite=False)
        # X: A X - X A_p' = -B L0'  (A_p' = V S' V')
        X = self._solve(T_a, U_a, S, V, -np.outer(B[:, 0], self.L0), -1, transpose_b=True)
        exp_A = scipy.linalg.expm(A * T_p)
        exp_Ap = self._exp_Ap
        XtQ = X.T @ Q
        # I1: A_p Y + Y A_p' = e^{A_p T} M e^{A_p' T} - M
        M1 = XtQ @ X
        I1 = self._solve(S, V, S, V, exp_Ap @ M1 @ exp_Ap.T - M1, 1, transpose_b=True)
        # I2: A_p Y + Y A = e^{A_p T} M e^{A T} - M  (A_p has eigenvalues -p; A and A_p share none
        # unless A has the eigenvalue +p)
        eig_a = np.linalg.eigvals(A)
        self.last_eigenvalues = eig_a
        if np.min(np.abs(eig_a - self.L0[0] ** 2 / 2.0)) > 1e-8:
            I2 = self._solve(S, V, T_a, U_a, exp_Ap @ XtQ @ exp_A - XtQ, 1)
        else:
            I2 = exp_integral(self.A_p, XtQ, A, T_p, exp_Ap, exp_A)
        # I3: A' Y + Y A = e^{A' T} Q e^{A T} - Q, singular when two eigenvalues of A sum to zero
        # (the integrator's zeros without exponential weighting): then Van Loan's exponential
        if np.min(np.abs(eig_a[:, None] + eig_a[None, :])) > 1e-8 * max(1.0, np.abs(eig_a).max()):
            I3 = self._solve(T_a, U_a, T_a, U_a, exp_A.T @ Q @ exp_A - Q, 1, transpose_a=True)
            I3 = 0.5 * (I3 + I3.T)
        else:
            I3 = exp_integral(A.T, Q, A, T_p, exp_A.T, exp_A)
        I2X = I2 @ X
        Omega = r * np.eye(len(self.L0)) + I1 - I2X - I2X.T + X.T @ I3 @ X
        return 0.5 * (Omega + Omega.T), I2 - X.T @ I3
