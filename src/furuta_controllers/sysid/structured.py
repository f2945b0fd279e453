"""Seed 002 Algorithm 1: from a subspace realisation to the structured physical form, refined by
output error, and flipped from the hanging to the upright equilibrium.

The structured continuous-time form (state ``[theta, alpha, dtheta, dalpha]``, outputs the two
angles) is ``A = [0 I; Phi1 Phi2]``, ``B = [0; Phi3]``, ``C = [I 0]``. A subspace realisation
``(A0, B0, C0)`` (discrete, converted to continuous time) equals it up to a similarity
transform, and ``T = [C0; C0 A0]`` is that transform when it has full rank (seed 002 IV-C).
The structure is then enforced and the free entries refined by minimising the simulated
output error (``scipy.optimize.least_squares``), starting from the transformed estimate: no
parameter guess from a data sheet is used anywhere.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.optimize

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices.furuta.dynamics import discretize_zoh

__all__ = ["to_continuous", "structured_form", "simulate", "refine_output_error", "refine_prediction_error", "flip_to_upright"]


def to_continuous(A_d: np.ndarray, B_d: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of the zero-order-hold discretisation (principal matrix logarithm)."""
    A = np.real_if_close(scipy.linalg.logm(A_d)) / period
    if np.iscomplexobj(A):
        raise ConfigError("the identified discrete model has no real continuous-time equivalent (negative real poles)")
    # B_d = int_0^T e^{A s} ds B = A^-1 (A_d - I) B
    B = np.linalg.solve(A_d - np.eye(len(A_d)), A @ B_d)
    return np.asarray(A, dtype=float), B


def structured_form(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(T A T^-1, T B, C T^-1)`` with ``T = [C; C A]`` (seed 002 IV-C); ConfigError if singular."""
    T = np.vstack([C, C @ A])
    if np.linalg.matrix_rank(T) < T.shape[0] or np.linalg.cond(T) > 1e12:
        raise ConfigError("structure transform T = [C; CA] is singular: the data do not excite both angles")
    T_inv = np.linalg.inv(T)
    return T @ A @ T_inv, T @ B, C @ T_inv


def simulate(A: np.ndarray, B: np.ndarray, u: np.ndarray, period: float, x0: np.ndarray | None = None) -> np.ndarray:
    """Outputs (the two angles) of the continuous model under ZOH input ``u`` (N,)."""
    A_d, B_d = discretize_zoh(A, B, period)
    x = np.zeros(4) if x0 is None else np.asarray(x0, dtype=float)
    out = np.empty((len(u), 2))
    b = B_d[:, 0]
    for k, value in enumerate(u):
        out[k] = x[:2]
        x = A_d @ x + b * value
    return out


def _pack(A: np.ndarray, B: np.ndarray, x0: np.ndarray) -> np.ndarray:
    return np.concatenate([A[2:].ravel(), B[2:, 0], x0])


def _unpack(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    A[2:] = p[:8].reshape(2, 4)
    B = np.zeros((4, 1))
    B[2:, 0] = p[8:10]
    return A, B, p[10:14]


def refine_output_error(A0: np.ndarray, B0: np.ndarray, u: np.ndarray, y: np.ndarray, period: float):
    """Output-error fit of the free entries (rows 3-4 of A, B) and the initial state.

    Returns ``(A, B, x0, result)``; the kinematic rows ``[0 I]`` and the zero entries of ``B``
    are the enforced structure.
    """
    scale = np.std(y, axis=0) + 1e-12

    def residuals(p):
        A, B, x0 = _unpack(p)
        return ((simulate(A, B, u, period, x0) - y) / scale).ravel()

    A_s = A0.copy()
    A_s[:2] = [[0, 0, 1, 0], [0, 0, 0, 1]]
    B_s = B0.copy()
    B_s[:2] = 0.0
    start = _pack(A_s, B_s, np.concatenate([y[0], (y[1] - y[0]) / period]))
    result = scipy.optimize.least_squares(residuals, start, method="lm", xtol=1e-12, ftol=1e-12, max_nfev=4000)
    A, B, x0 = _unpack(result.x)
    return A, B, x0, result


def flip_to_upright(A_hanging: np.ndarray, B_hanging: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The upright model from the model identified about hanging (seed 002 sec. II-C sign rules).

    With ``alpha`` measured from upright, the hanging model's pendulum coordinate is
    ``alpha - pi``. Writing the pendulum coordinate with the opposite sign makes the mass
    matrix, damping and input identical to the upright ones; only gravity changes sign. In
    our state order that is: negate ``A[2, 3]``, ``A[3, 0]``, ``A[3, 1]``, ``A[3, 2]`` and
    ``B[3]`` (seed 002's ``A34, A42, A43, B4`` in its own order; its ``A41`` is zero there).
    """
    A = np.asarray(A_hanging, dtype=float).copy()
    B = np.asarray(B_hanging, dtype=float).copy()
    for i, j in ((2, 3), (3, 0), (3, 1), (3, 2)):
        A[i, j] = -A[i, j]
    B[3] = -B[3]
    return A, B


def refine_prediction_error(A0: np.ndarray, B0: np.ndarray, u: np.ndarray, y: np.ndarray, period: float):
    """Prediction-error fit with a noise model (seed 002 IV-C, Fig. 12): the innovation form
    ``x+ = A_d x + B_d u + K (y - C x)`` with the Kalman-like gain ``K`` (4x2) fitted too,
    minimising the one-step-ahead prediction errors. Returns ``(A, B, K, result)``."""
    scale = np.std(y, axis=0) + 1e-12
    C = np.eye(2, 4)

    def predictions(p):
        A, B, x0 = _unpack(p[:14])
        K = p[14:].reshape(4, 2)
        A_d, B_d = discretize_zoh(A, B, period)
        x = x0.copy()
        out = np.empty((len(u), 2))
        for k, value in enumerate(u):
            out[k] = C @ x
            x = A_d @ x + B_d[:, 0] * value + K @ (y[k] - out[k])
        return out

    def residuals(p):
        return ((predictions(p) - y) / scale).ravel()

    A_s = A0.copy()
    A_s[:2] = [[0, 0, 1, 0], [0, 0, 0, 1]]
    B_s = B0.copy()
    B_s[:2] = 0.0
    start = np.concatenate([_pack(A_s, B_s, np.concatenate([y[0], (y[1] - y[0]) / period])), np.zeros(8)])
    result = scipy.optimize.least_squares(residuals, start, method="lm", xtol=1e-10, ftol=1e-10, max_nfev=300)
    A, B, _ = _unpack(result.x[:14])
    return A, B, result.x[14:].reshape(4, 2), result
