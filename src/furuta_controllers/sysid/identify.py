"""The identification pipeline as a scikit-learn-style estimator, plus validation measures.

``StructuredIdentifier(period).fit(u, y)`` runs seed 002's Algorithm 1 on data recorded about
the hanging equilibrium (``y`` = arm angle and pendulum angle from hanging): PO-MOESP,
continuous-time conversion, the ``T = [C; CA]`` structure transform, output-error refinement,
and the flip to the upright model. Learned results end in ``_``.
"""

from __future__ import annotations

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_controllers.sysid.structured import flip_to_upright, refine_output_error, simulate, structured_form, to_continuous
from furuta_controllers.sysid.subspace import po_moesp

__all__ = ["check_data", "vaf", "residual_correlations", "StructuredIdentifier"]


def check_data(u, y, minimum: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """Validated float arrays ``u`` (N,) and ``y`` (N, 2); ConfigError says what is wrong."""
    u = np.asarray(u, dtype=float).reshape(-1)
    y = np.asarray(y, dtype=float)
    if y.ndim != 2 or y.shape[1] != 2 or len(y) != len(u):
        raise ConfigError(f"identification data: expected u (N,) and y (N, 2), got {u.shape} and {y.shape}")
    if len(u) < minimum:
        raise ConfigError(f"identification data too short: {len(u)} samples (need at least {minimum})")
    bad = ~(np.isfinite(u) & np.all(np.isfinite(y), axis=1))
    if bad.any():
        raise ConfigError(f"identification data: {int(bad.sum())} samples are NaN or infinite (first at index {int(np.argmax(bad))})")
    if np.std(u) < 1e-9:
        raise ConfigError("identification data: the input is constant, nothing can be identified (use a PRBS or chirp)")
    return u, y


def vaf(y: np.ndarray, y_hat: np.ndarray) -> np.ndarray:
    """Variance accounted for, % per output: ``100 (1 - var(y - y_hat) / var(y))``."""
    return 100.0 * (1.0 - np.var(y - y_hat, axis=0) / np.var(y, axis=0))


def residual_correlations(residuals: np.ndarray, u: np.ndarray, lags: int = 50) -> dict[str, np.ndarray | float]:
    """Normalised autocorrelation of each residual and cross-correlation with the input, lags 0..lags,
    with the 99 % confidence band ``2.58 / sqrt(N)`` of a white sequence (seed 002 Fig. 9b)."""
    e = residuals - residuals.mean(axis=0)
    v = u - u.mean()
    N = len(e)

    def corr(a, b):
        return np.array([np.dot(a[: N - k], b[k:]) for k in range(lags + 1)]) / (np.linalg.norm(a) * np.linalg.norm(b) + 1e-300)

    return {
        "autocorrelation": np.array([corr(e[:, i], e[:, i]) for i in range(e.shape[1])]),
        "cross_correlation": np.array([corr(v, e[:, i]) for i in range(e.shape[1])]),
        "band": 2.58 / np.sqrt(N),
    }


class StructuredIdentifier:
    """Seed 002 Algorithm 1. Settings in ``__init__``; ``fit`` returns self.

    Args:
        period: sampling period of the data, s.
        block_rows: PO-MOESP block rows ``s`` (past and future horizons).
        refine: run the output-error refinement (Algorithm 1 step 5).
    """

    def __init__(self, period: float, block_rows: int = 15, refine: bool = True) -> None:
        self.period = period
        self.block_rows = block_rows
        self.refine = refine

    def fit(self, u, y) -> StructuredIdentifier:
        u, y = check_data(u, y, minimum=2 * self.block_rows - 1 + 10 * 2 * self.block_rows * 3)
        A_d, B_d, C_d, D_d, sigma = po_moesp(u[:, None], y, 4, self.block_rows)
        self.subspace_ = {"A": A_d, "B": B_d, "C": C_d, "D": D_d}
        self.singular_values_ = sigma
        A_c, B_c = to_continuous(A_d, B_d, self.period)
        A_s, B_s, C_s = structured_form(A_c, B_c, C_d)
        self.transformed_ = {"A": A_s, "B": B_s, "C": C_s}
        if self.refine:
            A, B, x0, result = refine_output_error(A_s, B_s, u, y, self.period)
            self.refinement_cost_ = float(result.cost)
        else:
            A, B = A_s.copy(), B_s.copy()
            A[:2] = [[0, 0, 1, 0], [0, 0, 0, 1]]
            B[:2] = 0.0
            x0 = np.zeros(4)
            self.refinement_cost_ = float("nan")
        self.A_hanging_, self.B_hanging_, self.x0_ = A, B, x0
        self.A_upright_, self.B_upright_ = flip_to_upright(A, B)
        return self

    def predict(self, u, x0=None) -> np.ndarray:
        """Simulated angles (from hanging) of the identified model for input ``u``."""
        return simulate(self.A_hanging_, self.B_hanging_, np.asarray(u, dtype=float), self.period, x0)

    def score(self, u, y) -> np.ndarray:
        """VAF (%) of the free-run simulation per output (arm, pendulum), from rest."""
        u, y = check_data(u, y, minimum=10)
        return vaf(y, self.predict(u, np.concatenate([y[0], [0.0, 0.0]])))
