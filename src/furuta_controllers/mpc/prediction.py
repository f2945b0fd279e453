"""Prediction matrices of a linear model over a horizon (condensing)."""

from __future__ import annotations

import numpy as np

__all__ = ["state_prediction", "output_prediction"]


def state_prediction(A: np.ndarray, B: np.ndarray, N: int) -> tuple[np.ndarray, np.ndarray]:
    """``X = Phi x0 + Gamma U`` with ``X = [x_1; ...; x_N]`` (nN,) and ``U = [u_0; ...; u_{N-1}]`` (mN,)."""
    n, m = B.shape
    Phi = np.zeros((n * N, n))
    Gamma = np.zeros((n * N, m * N))
    power = np.eye(n)
    impulse = [B]
    for k in range(N):
        power = A @ power
        Phi[k * n : (k + 1) * n] = power
        if k:
            impulse.append(A @ impulse[-1])
        for j in range(k + 1):  # x_{k+1} gets A^(k-j) B u_j
            Gamma[k * n : (k + 1) * n, j * m : (j + 1) * m] = impulse[k - j]
    return Phi, Gamma


def output_prediction(A: np.ndarray, B: np.ndarray, C: np.ndarray, N: int) -> tuple[np.ndarray, np.ndarray]:
    """Seed 001 eq. (8): ``Y = E x_k + F rho`` with ``Y = [y_{k+1}; ...; y_{k+N}]``, ``rho = [u_k; ...; u_{k+N-1}]``."""
    Phi, Gamma = state_prediction(A, B, N)
    C_bar = np.kron(np.eye(N), C)
    return C_bar @ Phi, C_bar @ Gamma
