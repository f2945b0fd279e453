"""PO-MOESP subspace identification (Verhaegen & Verdult, "Filtering and System Identification",
ch. 9), as seed 002 sec. IV-D uses it.

Past inputs and outputs are the instrumental variables; an LQ factorisation of the stacked
block-Hankel matrices and an SVD give the extended observability matrix, from which ``A`` and
``C`` follow by shift invariance; ``B``, ``D`` (and the initial state) by linear least squares.
"""

from __future__ import annotations

import numpy as np

from furuta_bench.core.errors import ConfigError

__all__ = ["block_hankel", "po_moesp"]


def block_hankel(signal: np.ndarray, start: int, rows: int, columns: int) -> np.ndarray:
    """Block-Hankel matrix of ``signal`` (N, d): block ``(i, j)`` is ``signal[start + i + j]``."""
    d = signal.shape[1]
    H = np.empty((rows * d, columns))
    for i in range(rows):
        H[i * d : (i + 1) * d] = signal[start + i : start + i + columns].T
    return H


def po_moesp(u: np.ndarray, y: np.ndarray, order: int, block_rows: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Discrete-time ``(A, B, C, D, singular_values)`` from input (N, m) and output (N, l) data."""
    u = np.asarray(u, dtype=float).reshape(len(u), -1)
    y = np.asarray(y, dtype=float).reshape(len(y), -1)
    N, m = u.shape
    l = y.shape[1]
    s = block_rows
    columns = N - 2 * s + 1
    if columns < 10 * (2 * s * (m + l)):
        raise ConfigError(f"identification data too short: {N} samples for {s} block rows (need at least {2 * s - 1 + 10 * 2 * s * (m + l)})")
    U_p, U_f = block_hankel(u, 0, s, columns), block_hankel(u, s, s, columns)
    Y_p, Y_f = block_hankel(y, 0, s, columns), block_hankel(y, s, s, columns)
    stacked = np.vstack([U_f, U_p, Y_p, Y_f]) / np.sqrt(columns)
    R = np.linalg.qr(stacked.T, mode="r")
    L = R.T  # stacked = L Q'
    r1, r2 = s * m, s * m + s * (m + l)
    L32 = L[r2:, r1:r2]
    U_svd, sigma, _ = np.linalg.svd(L32, full_matrices=False)
    if order > len(sigma) or sigma[order - 1] < 1e-12 * sigma[0]:
        raise ConfigError("identification data are not informative enough for the model order (rank-deficient)")
    Gamma = U_svd[:, :order] * np.sqrt(sigma[:order])
    C = Gamma[:l]
    A = np.linalg.lstsq(Gamma[:-l], Gamma[l:], rcond=None)[0]
    B, D, _ = input_matrices(A, C, u, y)
    return A, B, C, D, sigma


def input_matrices(A: np.ndarray, C: np.ndarray, u: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares ``(B, D, x0)`` for known ``(A, C)``: ``y_k = C A^k x0 + sum_j C A^(k-1-j) B u_j + D u_k``."""
    n, m, l, N = A.shape[0], u.shape[1], C.shape[0], len(u)
    # regressors for x0 (n), vec(B) (n m), vec(D) (l m), built by simulating unit responses
    columns = n + n * m + l * m
    Phi = np.zeros((N * l, columns))
    state_x0 = np.eye(n)  # response of the state to x0 directions
    state_b = np.zeros((n, n * m))  # response of the state to each entry of B
    for k in range(N):
        rows = slice(k * l, (k + 1) * l)
        Phi[rows, :n] = C @ state_x0
        Phi[rows, n : n + n * m] = C @ state_b
        for i in range(m):
            Phi[rows, n + n * m + i * l : n + n * m + (i + 1) * l] = np.eye(l) * u[k, i]
        # advance: x_{k+1} = A x_k + B u_k ; d x / d B[p, i] gets e_p u_k[i]
        state_x0 = A @ state_x0
        contribution = np.zeros((n, n * m))
        for i in range(m):
            contribution[:, i * n : (i + 1) * n] = np.eye(n) * u[k, i]
        state_b = A @ state_b + contribution
    theta, *_ = np.linalg.lstsq(Phi, y.reshape(-1), rcond=None)
    x0 = theta[:n]
    B = theta[n : n + n * m].reshape(m, n).T
    D = theta[n + n * m :].reshape(m, l).T
    return B, D, x0
