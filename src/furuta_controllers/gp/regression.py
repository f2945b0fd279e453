"""One zero-mean Gaussian process: hyperparameters by scikit-learn, prediction in NumPy.

Kernel (seed 004 gives none; this is the usual choice of its refs. [12], [19])::

    k(x, z) = s2 exp(-1/2 sum_d (x_d - z_d)^2 / l_d^2)  +  sn2 [x == z]

an ARD squared exponential times a constant plus white noise, fitted by maximising the log
marginal likelihood with scikit-learn's ``GaussianProcessRegressor`` (L-BFGS). The mean is
kept at zero, as seed 004 sec. III-A asks (far from the data ``mu -> 0`` and the inner loop
falls back to its PD law); the outputs are only scaled by their RMS, the inputs by their
standard deviation, so one set of initial values and bounds suits every data set.

Prediction, for a basis ``Z`` (m, d), weights ``w`` (m,) and a factor ``R`` (r, m)::

    mean(x) = k(x, Z) w                 var(x) = s2 - |R k(Z, x)|^2        (latent f, no noise)

with ``A = R'R``:

- exact (eq. 26): ``Z = X``, ``w = (K + sn2 I)^-1 y``, ``A = (K + sn2 I)^-1``, ``R = L^-1`` of
  its Cholesky factor (scikit-learn's own form: the variance is a difference of two nearly
  equal numbers, and ``|L^-1 k|^2`` keeps it accurate where ``k' A k`` would not);
- sparse, FITC (Quinonero-Candela & Rasmussen 2005, Snelson & Ghahramani 2006): ``Z`` the
  inducing points (k-means centroids in length-scale units), ``Lambda = diag(K_ff - Q_ff) + sn2``,
  ``Sigma = (K_uu + K_uf Lambda^-1 K_fu)^-1``, ``w = Sigma K_uf Lambda^-1 y``,
  ``A = K_uu^-1 - Sigma`` (``R`` from its eigen-decomposition). With ``Z = X`` FITC is the
  exact GP (a test checks it).

The gradients are closed-form: ``d mean/dx = (K_w Z - x sum K_w) / l^2`` with ``K_w = k .* w``
and ``d var/dx = -2 (dk/dx)' A k``. They are what the planner's Gauss-Newton steps and the
linearised covariance propagation of eq. (21) need.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from typing import Literal

import numpy as np
import scipy.linalg
import scipy.linalg.blas
import scipy.spatial.distance

from furuta_bench.core.errors import ConfigError

__all__ = ["GPKind", "GaussianProcess", "Hyperparameters", "exact_gp", "fit_gp", "fit_hyperparameters", "fitc_gp", "kmeans_inducing"]

GPKind = Literal["exact", "fitc"]
_JITTER = 1e-10  # scikit-learn's default ``alpha``, added to the training covariance's diagonal
_INDUCING_JITTER = 1e-8  # relative to s2, keeps K_uu positive definite for close centroids
MIN_POINTS = 20
"""Fewer training points than this is refused (a 5-input ARD kernel has 7 hyperparameters)."""


@dataclasses.dataclass(frozen=True)
class Hyperparameters:
    """Fitted hyperparameters in the data's own units: length scales (d,), signal and noise variance.

    ``output_scale`` is the RMS of the training outputs the fit was scaled by; the diagonal
    jitter (scikit-learn's ``alpha = 1e-10``) is in those scaled units.
    """

    length_scales: np.ndarray
    signal_variance: float
    noise_variance: float
    log_marginal_likelihood: float
    output_scale: float = 1.0

    @property
    def jitter(self) -> float:
        return _JITTER * self.output_scale**2


@dataclasses.dataclass(frozen=True, eq=False)
class GaussianProcess:
    """A fitted GP ready to predict: ``mean = k(x, Z) w``, ``var = s2 - |R k(Z, x)|^2``.

    ``k`` is the unit-amplitude ARD exponential; the amplitude ``s2`` is folded into ``weights``
    and ``variance_factor``. ``predict`` and ``predict_with_gradients`` take ``x`` of shape (d,)
    or (k, d); variances are of the latent function (add ``noise_variance`` for an observation).
    """

    kind: GPKind
    hyperparameters: Hyperparameters
    basis: np.ndarray
    weights: np.ndarray
    variance_factor: np.ndarray

    def __post_init__(self) -> None:
        h = self.hyperparameters
        object.__setattr__(self, "_inv_l2", 1.0 / np.asarray(h.length_scales, dtype=float) ** 2)
        object.__setattr__(self, "_inv_l", 1.0 / np.asarray(h.length_scales, dtype=float))
        object.__setattr__(self, "_scaled_basis", self.basis / np.asarray(h.length_scales))
        object.__setattr__(self, "_half_neg_sq_basis", -0.5 * np.einsum("md,md->m", self._scaled_basis, self._scaled_basis))
        # the exact GP's R = s2 L^-1 is lower triangular: BLAS trmm halves the variance's products
        # (28 x 800 x 800, the exact GP's cost; 3x faster measured than the dense matmul)
        R = np.asarray(self.variance_factor, dtype=float)
        triangular = self.kind == "exact" and R.shape[0] == R.shape[1] and not np.any(np.triu(R, 1))
        object.__setattr__(self, "_lower_factor", np.asfortranarray(R) if triangular else None)
        object.__setattr__(self, "_factor_t", np.ascontiguousarray(R.T))

    def factor_rows(self, k: np.ndarray) -> np.ndarray:
        """``k R'`` for kernel rows ``k`` (n, m): ``var = s2 - |row|^2``."""
        if self._lower_factor is None:
            return k @ self._factor_t
        return scipy.linalg.blas.dtrmm(1.0, self._lower_factor, k.T, side=0, lower=1).T

    def factor_back(self, rk: np.ndarray) -> np.ndarray:
        """``rk R`` (n, m): with ``rk = k R'`` this is ``A k``, ``A = R'R``, of the variance's gradient."""
        if self._lower_factor is None:
            return rk @ self.variance_factor
        return scipy.linalg.blas.dtrmm(1.0, self._lower_factor, rk.T, side=0, lower=1, trans_a=1).T

    @property
    def input_dim(self) -> int:
        return int(self.basis.shape[1])

    @property
    def noise_variance(self) -> float:
        return float(self.hyperparameters.noise_variance)

    def _kernel(self, x: np.ndarray) -> np.ndarray:
        """Unit-amplitude kernel between ``x`` (k, d) and the basis, (k, m)."""
        # direct differences, not |a|^2 + |b|^2 - 2 a.b: the variance is a small difference of
        # large numbers and the expanded form costs it five digits (measured against scikit-learn)
        diff = (x / self.hyperparameters.length_scales)[:, None, :] - self._scaled_basis[None, :, :]
        return np.exp(-0.5 * np.einsum("kmd,kmd->km", diff, diff))

    def mean_at(self, x: np.ndarray) -> float:
        """The mean at one point ``x`` (d,): the planner's sequential rollout.

        The exponent ``-|x - z|^2 / 2`` is formed as ``-|z|^2/2 + z.x - |x|^2/2`` (summed before
        ``exp``, so nothing overflows): 1.5x faster than the differences, and its rounding
        (~1e-16 of ``|x|^2``) is harmless for the mean, unlike for the variance (``_kernel``).
        """
        xs = x * self._inv_l
        return float(np.exp(self._half_neg_sq_basis + self._scaled_basis @ xs - 0.5 * (xs @ xs)) @ self.weights)

    def predict_point(self, x: np.ndarray, gradient: bool = False) -> tuple[float, float, np.ndarray | None]:
        """Mean, latent variance and (with ``gradient``) the variance's gradient (d,) at one point ``x`` (d,).

        The planner's ``Sigma_d`` and the inner loop's ``mu_alpha`` (once or twice a step): the
        exponent in ``mean_at``'s expanded form, 1-D products only (a few microseconds against tens
        for the batched ``predict_with_gradients`` at one point); its rounding moves the variance by
        < 1e-8 absolute on the shipped model (measured), harmless for a cost term.
        """
        xs = x * self._inv_l
        k = np.exp(self._half_neg_sq_basis + self._scaled_basis @ xs - 0.5 * (xs @ xs))
        mean = float(k @ self.weights)
        rk = self.variance_factor @ k
        var = max(self.hyperparameters.signal_variance - float(rk @ rk), 0.0)
        if not gradient:
            return mean, var, None
        kak = k * (rk @ self.variance_factor)
        return mean, var, 2.0 * (x * kak.sum() - kak @ self.basis) * self._inv_l2

    def predict(self, x) -> tuple[np.ndarray, np.ndarray]:
        """Mean and latent variance at ``x`` (k, d) -> ((k,), (k,)); a (d,) input gives scalars' arrays of shape (1,)."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        k = self._kernel(x)
        mean = k @ self.weights
        rk = self.factor_rows(k)
        var = self.hyperparameters.signal_variance - np.einsum("ij,ij->i", rk, rk)
        return mean, np.maximum(var, 0.0)

    def mean_gradients(self, x) -> np.ndarray:
        """Gradient of the mean with respect to ``x`` (k, d) -> (k, d)."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        kw = self._kernel(x) * self.weights
        return (kw @ self.basis - x * kw.sum(1)[:, None]) * self._inv_l2

    def predict_with_gradients(self, x) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Mean (k,), latent variance (k,) and their gradients with respect to ``x``, (k, d) each."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        k = self._kernel(x)
        kw = k * self.weights
        mean = kw.sum(1)
        d_mean = (kw @ self.basis - x * mean[:, None]) * self._inv_l2
        rk = self.factor_rows(k)
        var = self.hyperparameters.signal_variance - np.einsum("ij,ij->i", rk, rk)
        kak = k * self.factor_back(rk)
        # d var / dx = -2 sum_j (dk_j/dx) (A k)_j, dk_j/dx = -k_j (x - z_j) / l^2
        d_var = 2.0 * (x * kak.sum(1)[:, None] - kak @ self.basis) * self._inv_l2
        return mean, np.maximum(var, 0.0), d_mean, d_var


def _check_data(X, y, name: str) -> tuple[np.ndarray, np.ndarray]:
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float)
    if X.ndim != 2 or y.shape != (X.shape[0],):
        raise ConfigError(f"{name}: expected inputs (n, d) and outputs (n,), got {X.shape} and {y.shape}")
    if X.shape[0] < MIN_POINTS:
        raise ConfigError(f"{name}: {X.shape[0]} training points; a GP needs at least {MIN_POINTS}")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(y))):
        raise ConfigError(f"{name}: training data contain NaN or inf")
    if np.any(np.std(X, axis=0) == 0.0) or np.std(y) == 0.0:
        raise ConfigError(f"{name}: an input or the output is constant over the data; nothing to learn")
    return X, y


def fit_hyperparameters(X, y, *, seed: int = 0, restarts: int = 0, name: str = "gp", fixed_length_scales: dict[int, float] | None = None):
    """Maximise the log marginal likelihood with scikit-learn; returns ``(Hyperparameters, regressor)``.

    The regressor (fitted on the scaled data ``X / std(X)``, ``y / rms(y)``) is returned for
    the tests that compare predictions with scikit-learn's own. One BLAS thread: the fit is then
    bit-identical run to run (and on the 2-core machine faster, see docs/gp.md).
    ``fixed_length_scales`` (input index -> length scale in the data's units) holds those
    length scales at the given values while the rest is fitted (the rho experiment of
    ``reproduce_seed004``: a ``ddalpha`` length scale as short as the data's spread).
    """
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
    from threadpoolctl import threadpool_limits

    X, y = _check_data(X, y, name)
    x_scale = np.std(X, axis=0)
    y_scale = float(np.sqrt(np.mean(y * y)))
    d = X.shape[1]
    initial, bounds = np.ones(d), np.tile([1e-2, 1e3], (d, 1))
    for index, length in (fixed_length_scales or {}).items():
        if not (isinstance(index, int) and 0 <= index < d) or not (isinstance(length, (int, float)) and math.isfinite(length) and length > 0):
            raise ConfigError(f"{name}: fixed length scale {index!r}: {length!r}; expected an input index in 0..{d - 1} and a length > 0")
        initial[index] = length / x_scale[index]
        bounds[index] = initial[index]
    kernel = ConstantKernel(1.0, (1e-3, 1e3)) * RBF(initial, bounds) + WhiteKernel(1e-2, (1e-8, 1.0))
    regressor = GaussianProcessRegressor(kernel, alpha=_JITTER, normalize_y=False, n_restarts_optimizer=restarts, random_state=seed)
    with threadpool_limits(1), warnings.catch_warnings():
        # A length scale at its upper bound means an input the output does not depend on
        # (e.g. the arm angle): expected, not a failure.
        warnings.filterwarnings("ignore", category=ConvergenceWarning)
        regressor.fit(X / x_scale, y / y_scale)
    fitted = regressor.kernel_
    s2 = float(fitted.k1.k1.constant_value)
    length = np.asarray(fitted.k1.k2.length_scale, dtype=float) * x_scale
    noise = float(fitted.k2.noise_level)
    hyper = Hyperparameters(
        length_scales=length,
        signal_variance=s2 * y_scale**2,
        noise_variance=noise * y_scale**2,
        log_marginal_likelihood=float(regressor.log_marginal_likelihood_value_),
        output_scale=y_scale,
    )
    return hyper, regressor


def _unit_kernel(A: np.ndarray, B: np.ndarray, length: np.ndarray) -> np.ndarray:
    return np.exp(-0.5 * scipy.spatial.distance.cdist(A / length, B / length, "sqeuclidean"))


def exact_gp(X, y, hyper: Hyperparameters) -> GaussianProcess:
    """The exact posterior of eq. (26): ``w = (K + sn2 I)^-1 y``, ``A = (K + sn2 I)^-1``."""
    X, y = _check_data(X, y, "exact GP")
    s2, sn2 = hyper.signal_variance, hyper.noise_variance
    K = s2 * _unit_kernel(X, X, hyper.length_scales)
    K[np.diag_indices_from(K)] += sn2 + hyper.jitter
    factor = scipy.linalg.cho_factor(K, lower=True)
    weights = scipy.linalg.cho_solve(factor, y)
    inverse_factor = scipy.linalg.solve_triangular(factor[0], np.eye(len(y)), lower=True)
    # fold the amplitude s2 of k(x, X) into w and R
    return GaussianProcess("exact", hyper, X.copy(), s2 * weights, s2 * inverse_factor)


def kmeans_inducing(X, hyper: Hyperparameters, count: int, seed: int = 0) -> np.ndarray:
    """``count`` inducing points: k-means centroids of the inputs measured in length scales."""
    from sklearn.cluster import KMeans
    from threadpoolctl import threadpool_limits

    X = np.asarray(X, dtype=float)
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= X.shape[0]:
        raise ConfigError(f"inducing points: expected a whole number in 1..{X.shape[0]}, got {count!r}")
    with threadpool_limits(1):
        km = KMeans(n_clusters=count, n_init=4, random_state=seed).fit(X / hyper.length_scales)
    return km.cluster_centers_ * hyper.length_scales


def fitc_gp(X, y, hyper: Hyperparameters, inducing: np.ndarray) -> GaussianProcess:
    """FITC posterior on the inducing points ``inducing`` (m, d), same hyperparameters as the exact GP."""
    X, y = _check_data(X, y, "sparse GP")
    Z = np.asarray(inducing, dtype=float)
    s2, sn2 = hyper.signal_variance, hyper.noise_variance
    m = Z.shape[0]
    Kuu = s2 * _unit_kernel(Z, Z, hyper.length_scales) + (_INDUCING_JITTER * s2) * np.eye(m)
    Kuf = s2 * _unit_kernel(Z, X, hyper.length_scales)
    Luu = scipy.linalg.cholesky(Kuu, lower=True)
    V = scipy.linalg.solve_triangular(Luu, Kuf, lower=True)  # (m, n), Q_ff = V' V
    lam = np.maximum(s2 - (V * V).sum(0), 0.0) + sn2 + hyper.jitter
    Vl = V / lam
    B = np.eye(m) + Vl @ V.T
    LB = scipy.linalg.cholesky(B, lower=True)
    # w = Luu^-T B^-1 V Lambda^-1 y ;  A = Kuu^-1 - Sigma = Luu^-T (I - B^-1) Luu^-1
    c = scipy.linalg.cho_solve((LB, True), Vl @ y)
    weights = scipy.linalg.solve_triangular(Luu.T, c, lower=False)
    Binv = scipy.linalg.cho_solve((LB, True), np.eye(m))
    Linv = scipy.linalg.solve_triangular(Luu, np.eye(m), lower=True)
    # I - B^-1 is positive semidefinite (B >= I): R = diag(sqrt(lambda)) U' Luu^-1
    eigenvalues, U = np.linalg.eigh(0.5 * ((np.eye(m) - Binv) + (np.eye(m) - Binv).T))
    R = (np.sqrt(np.maximum(eigenvalues, 0.0))[:, None] * U.T) @ Linv
    return GaussianProcess("fitc", hyper, Z.copy(), s2 * weights, s2 * R)


def fit_gp(X, y, *, kind: GPKind = "fitc", inducing: int = 40, seed: int = 0, name: str = "gp") -> GaussianProcess:
    """Hyperparameters by scikit-learn, then the exact or the FITC posterior."""
    hyper, _ = fit_hyperparameters(X, y, seed=seed, name=name)
    if kind == "exact":
        return exact_gp(X, y, hyper)
    if kind == "fitc":
        count = min(inducing, np.asarray(X).shape[0])
        return fitc_gp(X, y, hyper, kmeans_inducing(X, hyper, count, seed))
    raise ConfigError(f"{name}: kind must be 'exact' or 'fitc', got {kind!r}")
