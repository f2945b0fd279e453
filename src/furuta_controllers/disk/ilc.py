"""Iterative learning control in the lifted (trial-domain) form (seed 003 part III).

Over one trial of ``N`` samples the sampled plant from rest is the lower-triangular Toeplitz map
of its Markov parameters (seed 003 sec. III-A)::

    [y(1); ...; y(N)] = G [u(0); ...; u(N-1)],   G[i, j] = C A^(i-j) B  (i >= j), 0 above

and the trial-to-trial updates, with ``e_k = r - y_k`` the error of trial k:

- norm-optimal ILC: ``u_{k+1} = u_k + (R + G' Q G)^-1 G' Q e_k`` (the standard NOILC update of
  Amann, Owens and Rogers; seed 003 prints it garbled as ``inv((R + R*Q*G)*G + Q*e)'``, and
  the same course's script ``A3ILC_cf.m`` uses this form with ``Q = I``, ``R = 0.01 I``);
- gradient ILC: ``u_{k+1} = u_k + gamma G' e_k`` with seed 003's ``gamma = 1 / ||G||^2``.

On the model itself both errors contract every trial: ``e_{k+1} = (I - G L) e_k`` with
``||I - G L||_2 < 1`` (for NOILC with ``Q = qI, R = rI`` it is ``r / (r + q sigma_min(G)^2)``),
so ``||e_k||`` is monotone non-increasing: the seed's claim. ``contraction()`` reports it.

Estimator rules (scikit-learn's): ``__init__`` stores settings, ``fit(G)`` returns self, learned
results end in ``_``. Pure numerics (numpy / scipy); the trial loop that runs the plant is the
study ``furuta_bench.studies.ilc_trials``.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from furuta_bench.core.errors import ConfigError
from furuta_controllers.disk._model import discrete_model

__all__ = ["markov_parameters", "lifted_matrix", "disk_lifted_model", "NormOptimalILC", "GradientILC", "UPDATES", "make_learner"]


def markov_parameters(A: np.ndarray, B: np.ndarray, C: np.ndarray, N: int) -> np.ndarray:
    """``[C B, C A B, ..., C A^(N-1) B]`` of a single-input single-output discrete model, shape (N,)."""
    if isinstance(N, bool) or not isinstance(N, int) or N < 1:
        raise ConfigError(f"ILC: the trial length must be a whole number of samples >= 1, got {N!r}")
    C, B = np.asarray(C, dtype=float).reshape(1, -1), np.asarray(B, dtype=float).reshape(-1, 1)
    out = np.empty(N)
    state = B
    for i in range(N):
        out[i] = float((C @ state)[0, 0])
        state = A @ state
    return out


def lifted_matrix(A: np.ndarray, B: np.ndarray, C: np.ndarray, N: int) -> np.ndarray:
    """The N x N lower-triangular Toeplitz ``G`` (seed 003 sec. III-A) from the Markov parameters."""
    g = markov_parameters(A, B, C, N)
    return scipy.linalg.toeplitz(g, np.zeros(N))


def disk_lifted_model(prior, period: float, N: int) -> np.ndarray:
    """``G`` of the disk's prior ``K / (s (tau s + 1))``, ZOH at ``period``, output the angle."""
    A, B = discrete_model(prior, period)
    return lifted_matrix(A, B, np.array([1.0, 0.0]), N)


def _weight(value, name: str, *, positive: bool) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"ILC: {name} must be a finite number, got {value!r}")
    if (positive and not value > 0.0) or value < 0.0:
        raise ConfigError(f"ILC: {name} must be {'> 0' if positive else '>= 0'}, got {value!r}")
    return float(value)


class NormOptimalILC:
    """``u_{k+1} = u_k + L e_k``, ``L = (R + G' Q G)^-1 G' Q`` with ``Q = q I``, ``R = r I``."""

    name = "norm-optimal"

    def __init__(self, q: float = 1.0, r: float = 0.01) -> None:
        self.q, self.r = q, r

    def fit(self, G: np.ndarray) -> NormOptimalILC:
        """Factor ``R + G' Q G`` once (Cholesky); ConfigError if it is not positive definite."""
        q = _weight(self.q, "Q (q)", positive=True)
        r = _weight(self.r, "R (r)", positive=False)
        G = np.asarray(G, dtype=float)
        if G.ndim != 2 or G.shape[0] != G.shape[1] or not np.all(np.isfinite(G)):
            raise ConfigError(f"ILC: the lifted model must be a finite square matrix, got shape {G.shape}")
        N = G.shape[0]
        normal = r * np.eye(N) + q * G.T @ G
        try:
            factor = scipy.linalg.cho_factor(normal)
        except np.linalg.LinAlgError:
            raise ConfigError(f"ILC: R + G' Q G is not invertible (r = {r:g} with a singular G' Q G); use r > 0") from None
        self.G_ = G
        self.learning_matrix_ = scipy.linalg.cho_solve(factor, q * G.T)
        return self

    def contraction(self) -> float:
        """``||I - G L||_2`` of the fitted model: with ``Q = q I, R = r I`` it is ``r (r I + q G G')^-1``,
        whose norm is ``r / (r + q sigma_min(G)^2)`` (< 1 whenever ``G`` is invertible)."""
        smallest = float(scipy.linalg.eigvalsh(self.G_.T @ self.G_, subset_by_index=[0, 0])[0])
        return float(self.r) / (float(self.r) + float(self.q) * max(smallest, 0.0))

    def update(self, u: np.ndarray, e: np.ndarray) -> np.ndarray:
        """The next trial's input from this trial's input and error (both shape (N,))."""
        return np.asarray(u, dtype=float) + self.learning_matrix_ @ np.asarray(e, dtype=float)


class GradientILC:
    """``u_{k+1} = u_k + gamma G' e_k``; ``gamma = None``: seed 003's ``1 / ||G||_2^2``."""

    name = "gradient"

    def __init__(self, gamma: float | None = None) -> None:
        self.gamma = gamma

    def fit(self, G: np.ndarray) -> GradientILC:
        G = np.asarray(G, dtype=float)
        if G.ndim != 2 or G.shape[0] != G.shape[1] or not np.all(np.isfinite(G)):
            raise ConfigError(f"ILC: the lifted model must be a finite square matrix, got shape {G.shape}")
        norm = float(np.linalg.norm(G, 2))
        if not norm > 0.0:
            raise ConfigError("ILC: the lifted model is zero; no gradient step exists")
        self.gamma_ = 1.0 / norm**2 if self.gamma is None else _weight(self.gamma, "gamma", positive=True)
        self.G_ = G
        return self

    def contraction(self) -> float:
        """``||I - gamma G G'||_2 = max |1 - gamma sigma_i^2|`` over the singular values of ``G``."""
        sigma = scipy.linalg.svdvals(self.G_)
        return float(np.max(np.abs(1.0 - self.gamma_ * sigma**2)))

    def update(self, u: np.ndarray, e: np.ndarray) -> np.ndarray:
        return np.asarray(u, dtype=float) + self.gamma_ * (self.G_.T @ np.asarray(e, dtype=float))


UPDATES = ("norm-optimal", "gradient")


def make_learner(update: str, *, q: float = 1.0, r: float = 0.01) -> NormOptimalILC | GradientILC:
    """The named update: ``norm-optimal`` (weights ``q``, ``r``) or ``gradient`` (gamma = 1/||G||^2)."""
    if update == "norm-optimal":
        return NormOptimalILC(q=q, r=r)
    if update == "gradient":
        return GradientILC()
    raise ConfigError(f"ILC: unknown update {update!r}; expected one of: {', '.join(UPDATES)}")
