"""The learned model of seed 004 eq. (13): two independent zero-mean GPs, saved as one ``.npz``.

For the Furuta pendulum (m = n = 1, no free input u_f) both GPs take the input

    z = (theta, dtheta, alpha, dalpha, ddalpha)                                   (eq. 13)

    gp_theta(z) ~ ddtheta              the arm's acceleration
    gp_alpha(z) ~ V - ddalpha          the pendulum's unknown part kappa_alpha

so that the inverse-dynamics law (14) is ``V = v + mu_alpha(theta, dtheta, alpha, dalpha, v)``.

The file holds the training data, the fitted hyperparameters and the k-means inducing points
of both GPs, plus a JSON header (plant, true parameters, settings, seed, versions). Building the
posterior from it (exact or FITC) needs NumPy and SciPy only; scikit-learn is needed to *fit*.
``np.load(allow_pickle=False)``: nothing in the file can run code.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import tempfile

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_controllers.gp.regression import (
    GaussianProcess,
    GPKind,
    Hyperparameters,
    exact_gp,
    fit_hyperparameters,
    fitc_gp,
    kmeans_inducing,
)

__all__ = ["INPUT_NAMES", "MODEL_FORMAT", "MODEL_VERSION", "LearnedModel", "fit_learned_model", "model_inputs"]

INPUT_NAMES = ("theta", "dtheta", "alpha", "dalpha", "ddalpha")
MODEL_FORMAT = "furuta-bench-gp-model"
MODEL_VERSION = 1
_GPS = ("theta", "alpha")


def model_inputs(theta, dtheta, alpha, dalpha, ddalpha) -> np.ndarray:
    """Stack the five inputs of eq. (13) column-wise, (n, 5)."""
    return np.column_stack([np.asarray(v, dtype=float) for v in (theta, dtheta, alpha, dalpha, ddalpha)])


@dataclasses.dataclass(frozen=True, eq=False)
class LearnedModel:
    """Training data + hyperparameters + inducing points of ``gp_theta`` and ``gp_alpha``.

    Attributes:
        inputs: (n, 5) in ``INPUT_NAMES`` order (rad, rad/s, rad/s^2).
        theta_dd: (n,) arm acceleration, rad/s^2.
        residual: (n,) ``V - ddalpha`` (the paper adds volts and rad/s^2; so do we).
        hyperparameters: per GP name (``theta``, ``alpha``).
        inducing: per GP name, (m, 5).
        metadata: JSON-able header: plant, true parameters, data settings, seed, versions.
    """

    inputs: np.ndarray
    theta_dd: np.ndarray
    residual: np.ndarray
    hyperparameters: dict[str, Hyperparameters]
    inducing: dict[str, np.ndarray]
    metadata: dict

    @property
    def points(self) -> int:
        return int(self.inputs.shape[0])

    def targets(self, name: str) -> np.ndarray:
        return self.theta_dd if name == "theta" else self.residual

    def posterior(self, kind: GPKind) -> tuple[GaussianProcess, GaussianProcess]:
        """``(gp_theta, gp_alpha)`` as exact (eq. 26) or FITC posteriors."""
        if kind not in ("exact", "fitc"):
            raise ConfigError(f"gp kind: expected 'exact' or 'fitc', got {kind!r}")
        gps = []
        for name in _GPS:
            hyper = self.hyperparameters[name]
            if kind == "exact":
                gps.append(exact_gp(self.inputs, self.targets(name), hyper))
            else:
                gps.append(fitc_gp(self.inputs, self.targets(name), hyper, self.inducing[name]))
        return gps[0], gps[1]

    def save(self, path) -> pathlib.Path:
        """Write ``path`` (.npz) atomically (temp file + ``os.replace``); returns the path."""
        path = pathlib.Path(path)
        arrays: dict[str, np.ndarray] = {
            "header": np.array(json.dumps({"format": MODEL_FORMAT, "version": MODEL_VERSION, **self.metadata}, sort_keys=True)),
            "inputs": self.inputs,
            "theta_dd": self.theta_dd,
            "residual": self.residual,
        }
        for name in _GPS:
            h = self.hyperparameters[name]
            arrays[f"{name}_length_scales"] = np.asarray(h.length_scales, dtype=float)
            arrays[f"{name}_variances"] = np.array([h.signal_variance, h.noise_variance, h.log_marginal_likelihood, h.output_scale])
            arrays[f"{name}_inducing"] = self.inducing[name]
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(suffix=".npz", dir=path.parent)
        os.close(fd)
        try:
            np.savez(tmp, **arrays)
            os.chmod(tmp, 0o644)  # mkstemp makes it private; a model file is meant to be shared
            os.replace(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
        return path

    @classmethod
    def load(cls, path, plant: str | None = None) -> LearnedModel:
        """Read a model file; ConfigError (one line) if missing, not a model, another version or another plant."""
        path = pathlib.Path(path)
        if not path.is_file():
            raise ConfigError(f"gp model {path}: no such file (make one with: python -m furuta_bench.studies.gp_data --out DIR)")
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
            header = json.loads(str(arrays["header"]))
        except (OSError, ValueError, KeyError) as error:
            raise ConfigError(f"gp model {path}: not a furuta-bench GP model ({error})") from None
        if header.get("format") != MODEL_FORMAT:
            raise ConfigError(f"gp model {path}: not a furuta-bench GP model (format {header.get('format')!r})")
        if header.get("version") != MODEL_VERSION:
            raise ConfigError(f"gp model {path}: format version {header.get('version')!r}, this code reads version {MODEL_VERSION}")
        if plant is not None and header.get("plant") != plant:
            raise ConfigError(f"gp model {path}: trained on plant {header.get('plant')!r}, not {plant!r}")
        try:
            hyper, inducing = {}, {}
            for name in _GPS:
                v = np.asarray(arrays[f"{name}_variances"], dtype=float)
                hyper[name] = Hyperparameters(
                    np.asarray(arrays[f"{name}_length_scales"], dtype=float), float(v[0]), float(v[1]), float(v[2]), float(v[3])
                )
                inducing[name] = np.asarray(arrays[f"{name}_inducing"], dtype=float)
            model = cls(
                inputs=np.asarray(arrays["inputs"], dtype=float),
                theta_dd=np.asarray(arrays["theta_dd"], dtype=float),
                residual=np.asarray(arrays["residual"], dtype=float),
                hyperparameters=hyper,
                inducing=inducing,
                metadata={k: v for k, v in header.items() if k not in ("format", "version")},
            )
        except (KeyError, IndexError, ValueError) as error:
            raise ConfigError(f"gp model {path}: incomplete model file ({error})") from None
        if not all(np.all(np.isfinite(a)) for a in (model.inputs, model.theta_dd, model.residual)):
            raise ConfigError(f"gp model {path}: training data contain NaN or inf")
        return model


def fit_learned_model(
    inputs, theta_dd, voltage, *, inducing: int = 100, seed: int = 0, restarts: int = 0, metadata: dict | None = None
) -> LearnedModel:
    """Fit both GPs of eq. (13) from recorded data (inputs (n, 5), ``theta_dd`` and ``V`` (n,)).

    Hyperparameters by scikit-learn (``fit_hyperparameters``, ``restarts`` extra L-BFGS starts
    drawn from the bounds with ``seed``; 0, one start, made the shipped model), ``inducing``
    k-means points per GP for the FITC posterior. ConfigError for too little data or NaN.
    """
    inputs = np.asarray(inputs, dtype=float)
    if inputs.ndim != 2 or inputs.shape[1] != len(INPUT_NAMES):
        raise ConfigError(f"gp training inputs: expected shape (n, {len(INPUT_NAMES)}) ({', '.join(INPUT_NAMES)}), got {inputs.shape}")
    theta_dd = np.asarray(theta_dd, dtype=float)
    residual = np.asarray(voltage, dtype=float) - inputs[:, 4]
    hyper, points = {}, {}
    for name, y in (("theta", theta_dd), ("alpha", residual)):
        hyper[name], _ = fit_hyperparameters(inputs, y, seed=seed, restarts=restarts, name=f"gp_{name}")
        points[name] = kmeans_inducing(inputs, hyper[name], min(inducing, inputs.shape[0]), seed)
    return LearnedModel(inputs.copy(), theta_dd.copy(), residual, hyper, points, dict(metadata or {}))
