"""Learned policies as contestants: a policy ``obs -> action`` run by the benchmark's runner.

A policy trained in the Gymnasium environment (:mod:`furuta_bench.gym`) sees an observation
built from the sensor reading ``y`` (cos/sin of the angle channels, the other channels raw,
the tracking error when the scenario has a reference) and returns an action in [-1, 1] per
motor; volts = action x the scenario's voltage limit. :class:`PolicyController` rebuilds the
same float32 observation from ``step(y, t)`` with the same numpy operations, so the policy
acts in ``furuta-bench run`` exactly as it acted in the environment: same seed, same
trajectory, bit for bit (tests/test_gym.py). The observation labels a policy was trained on
are stored with it and checked against the device when it is loaded.

Policy files (no pickle, no deep-learning stack): ``.npz`` or ``.json`` holding
``format = "furuta-bench-policy-1"``, ``device``, ``measurement_labels``,
``observation_labels``, the layers ``weights_0, biases_0, ...`` (``weights_i`` of shape
(out, in)), optionally ``features`` (a fixed :class:`ProductFeatures` map applied to the
observation before the first layer) and an ``info`` record (training command, seed,
scores). The network is ``tanh`` on every hidden layer, linear at the output, clipped to
[-1, 1] and rounded to float32 (the action space's type); one layer is a linear policy
``a = W obs + b`` (or ``a = W phi(obs) + b`` with features).

Use::

    furuta-bench run --scenario qube/balance-v1 --controller furuta_controllers.learned:make_learned --set ctrl.policy=my_policy.npz

(``--controller furuta_controllers.learned:make_learned`` needs no registration), or
``policy_factory(policy)`` for a policy held in memory.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import json
import pathlib
import re
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import InputFile, option
from furuta_bench.interfaces import ControllerContext, RegisteredController, Supports, controller

__all__ = [
    "POLICY_FORMAT",
    "CommittedPolicySettings",
    "LearnedSettings",
    "ObservationEncoder",
    "Policy",
    "PolicyController",
    "ProductFeatures",
    "load_policy",
    "ars_balance",
    "ars_swingup",
    "learned",
    "make_learned",
    "policy_factory",
    "save_policy",
]

POLICY_FORMAT = "furuta-bench-policy-1"
_TRIG = re.compile(r"^(cos|sin)\((\w+)\)$")
_ERROR = re.compile(r"^(\w+) - ref$")


GATE, UNGATE, ENERGY = "gate", "1-gate", "energy"
"""The derived factors of :class:`ProductFeatures` (besides the observation's own labels)."""


@dataclasses.dataclass(frozen=True)
class ProductFeatures:
    """A fixed feature map ``phi(obs)``: each feature is the product of named factors.

    A factor is an observation label (``sin(theta)``, ``dalpha``...) or one of three
    quantities of the balanced angle ``a`` (``angle``), read from the observation's
    ``cos(a)`` and ``da`` entries:

    - ``energy``: ``e = cos a - 1 + c da^2``, the pendulum's energy about its pivot over
      ``mp g lp`` (``FurutaDynamics.pendulum_energy``): 0 at rest upright, -2 at rest
      hanging; ``c = (Jp + mp lp^2) / (2 mp g lp)`` (``energy_coefficient``, s^2) is fixed
      from the prior model when the policy is made;
    - ``gate``: ``g = ((1 + cos a) / 2)^p`` (``gate_power``): 1 upright, 0 hanging (p = 40:
      0.93 at 5 deg, 0.06 at 30 deg, 1e-12 at 90 deg), a smooth catch region;
    - ``1-gate``: ``1 - g``.

    So ``("gate", "sin(alpha)")`` is a balance term switched on near upright and
    ``("1-gate", "energy", "dalpha", "cos(alpha)")`` the energy pump ``(E - E_up) dalpha
    cos(alpha)`` switched off there: seed 002 sec. VII eq. (2) (Astrom and Furuta's energy
    control, as ``swingup.py``) with ``sgn(dalpha cos alpha)`` replaced by ``dalpha cos alpha``,
    the form whose Lyapunov derivative ``-k ((E - E_up) dalpha cos alpha)^2`` it states. The
    map is structure, chosen by hand; only the weights on the features are learned.
    """

    products: tuple[tuple[str, ...], ...]
    angle: str = "alpha"
    energy_coefficient: float = 0.0
    gate_power: float = 1.0

    def __post_init__(self) -> None:
        try:
            products = tuple(tuple(str(f) for f in product) for product in self.products)
        except TypeError:
            raise ConfigError(f"policy: features.products: expected a list of factor lists, got {self.products!r}") from None
        object.__setattr__(self, "products", products)
        for name in ("energy_coefficient", "gate_power"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise ConfigError(f"policy: features.{name}: expected a number, got {value!r}")
            object.__setattr__(self, name, float(value))
        object.__setattr__(self, "angle", str(self.angle))
        if not products or any(not product for product in products):
            raise ConfigError("policy: features.products: expected a non-empty list of non-empty factor lists")
        if not (np.isfinite(self.energy_coefficient) and self.energy_coefficient >= 0.0):
            raise ConfigError(f"policy: features.energy_coefficient: expected a finite value >= 0, got {self.energy_coefficient!r}")
        if not (np.isfinite(self.gate_power) and self.gate_power > 0.0):
            raise ConfigError(f"policy: features.gate_power: expected a finite value > 0, got {self.gate_power!r}")

    @property
    def size(self) -> int:
        return len(self.products)

    @property
    def labels(self) -> tuple[str, ...]:
        """One label per feature: its factors joined by ``*``."""
        return tuple("*".join(product) for product in self.products)

    def compile(self, observation_labels: Sequence[str]) -> Callable[[np.ndarray], np.ndarray]:
        """``obs -> phi(obs)`` (float64) for observations with ``observation_labels``; ConfigError
        for a factor the observation does not have."""
        labels = list(observation_labels)
        derived = (GATE, UNGATE, ENERGY)
        names = labels + list(derived) + ["1"]
        needs_angle = any(f in derived for product in self.products for f in product)
        if needs_angle:
            for label in (f"cos({self.angle})", f"d{self.angle}"):
                if label not in labels:
                    raise ConfigError(f"policy: features: the derived factors need the observation entry {label!r} (angle {self.angle!r})")
        cos_index = labels.index(f"cos({self.angle})") if needs_angle else 0
        rate_index = labels.index(f"d{self.angle}") if needs_angle else 0
        longest = max(len(product) for product in self.products)
        index = np.full((self.size, longest), len(names) - 1, dtype=int)  # padded with the constant 1
        for i, product in enumerate(self.products):
            for j, factor in enumerate(product):
                if factor not in names[:-1]:
                    raise ConfigError(f"policy: features: unknown factor {factor!r} (expected an observation label, {', '.join(derived)})")
                index[i, j] = names.index(factor)
        n, c, p, width = len(labels), self.energy_coefficient, self.gate_power, len(names)

        def phi(observation: np.ndarray) -> np.ndarray:
            base = np.ones(width)  # per call: a policy shared by several controllers keeps no state
            base[:n] = observation
            cos_a, rate = base[cos_index], base[rate_index]
            gate = (0.5 * (1.0 + cos_a)) ** p
            base[n], base[n + 1], base[n + 2] = gate, 1.0 - gate, cos_a - 1.0 + c * rate * rate
            return base[index].prod(axis=1)

        return phi

    def as_dict(self) -> dict[str, object]:
        return {
            "products": [list(p) for p in self.products],
            "angle": self.angle,
            "energy_coefficient": self.energy_coefficient,
            "gate_power": self.gate_power,
        }

    @classmethod
    def from_dict(cls, record: Mapping[str, object]) -> ProductFeatures:
        unknown = sorted(set(record) - {"products", "angle", "energy_coefficient", "gate_power"})
        if unknown:
            raise ConfigError(f"policy: features: unknown key {unknown[0]!r}")
        if "products" not in record:
            raise ConfigError("policy: features: missing 'products'")
        products = record["products"]
        if not isinstance(products, (list, tuple)) or not all(isinstance(p, (list, tuple)) for p in products):
            raise ConfigError(f"policy: features.products: expected a list of factor lists, got {products!r}")
        return cls(
            products=tuple(tuple(p) for p in products),
            angle=str(record.get("angle", "alpha")),
            energy_coefficient=record.get("energy_coefficient", 0.0),
            gate_power=record.get("gate_power", 1.0),
        )


@dataclasses.dataclass(frozen=True, eq=False)
class Policy:
    """A tanh network (one layer: a linear policy), optionally on fixed features of the
    observation, and the observation layout it was trained on."""

    weights: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...]
    device: str
    measurement_labels: tuple[str, ...]
    observation_labels: tuple[str, ...]
    info: Mapping[str, object] = dataclasses.field(default_factory=dict)
    features: ProductFeatures | None = None

    def __post_init__(self) -> None:
        weights = tuple(np.array(w, dtype=np.float64) for w in self.weights)
        biases = tuple(np.array(b, dtype=np.float64).reshape(-1) for b in self.biases)
        object.__setattr__(self, "weights", weights)
        object.__setattr__(self, "biases", biases)
        object.__setattr__(self, "measurement_labels", tuple(self.measurement_labels))
        object.__setattr__(self, "observation_labels", tuple(self.observation_labels))
        if not weights or len(weights) != len(biases):
            raise ConfigError(f"policy: expected as many weight matrices as bias vectors (>= 1), got {len(weights)} and {len(biases)}")
        if self.features is not None and not isinstance(self.features, ProductFeatures):
            raise ConfigError(f"policy: features: expected ProductFeatures or None, got {type(self.features).__name__}")
        phi = self.features.compile(self.observation_labels) if self.features is not None else None
        object.__setattr__(self, "_phi", phi)
        width = len(self.observation_labels) if phi is None else self.features.size
        for i, (w, b) in enumerate(zip(weights, biases)):
            if w.ndim != 2 or w.shape[1] != width or b.shape != (w.shape[0],):
                raise ConfigError(f"policy: layer {i}: weights {w.shape} and biases {b.shape} do not fit an input of {width}")
            if not (np.all(np.isfinite(w)) and np.all(np.isfinite(b))):
                raise ConfigError(f"policy: layer {i}: weights and biases must be finite")
            width = w.shape[0]

    @property
    def n_outputs(self) -> int:
        return self.weights[-1].shape[0]

    def act(self, observation: np.ndarray) -> np.ndarray:
        """The action (float32, in [-1, 1]) for one float32 observation."""
        h = np.asarray(observation, dtype=np.float64)
        if self._phi is not None:
            h = self._phi(h)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = w @ h + b
            if i < last:
                h = np.tanh(h)
        return np.clip(h, -1.0, 1.0).astype(np.float32)

    __call__ = act


class ObservationEncoder:
    """``y, t -> observation``: :mod:`furuta_bench.gym.observation` rebuilt from its labels.

    The labels come in the environment's order: ``cos(a), sin(a)`` per angle, then raw
    measurement names, then at most one ``name - ref`` or ``-ref``.
    """

    def __init__(self, observation_labels: Sequence[str], measurement_labels: Sequence[str]) -> None:
        labels, measured = list(observation_labels), list(measurement_labels)
        where = "policy: observation_labels"

        def index(name: str) -> int:
            if name not in measured:
                raise ConfigError(f"{where}: {name!r} is not a measurement of the device ({', '.join(measured)})")
            return measured.index(name)

        trig: list[int] = []
        i = 0
        while i + 1 < len(labels) and _TRIG.match(labels[i]):
            first, second = _TRIG.match(labels[i]), _TRIG.match(labels[i + 1])
            if not (second and first.group(1) == "cos" and second.group(1) == "sin" and first.group(2) == second.group(2)):
                raise ConfigError(f"{where}: expected cos(NAME), sin(NAME) pairs, got {labels[i]!r}, {labels[i + 1]!r}")
            trig.append(index(first.group(2)))
            i += 2
        raw: list[int] = []
        while i < len(labels) and labels[i] in measured:
            raw.append(index(labels[i]))
            i += 1
        self.with_reference, self.tracked_index = False, None
        if i < len(labels):
            error = _ERROR.match(labels[i])
            if labels[i] != "-ref" and not error:
                raise ConfigError(f"{where}: unexpected label {labels[i]!r} (expected cos(NAME), sin(NAME), NAME, NAME - ref or -ref)")
            self.with_reference = True
            self.tracked_index = index(error.group(1)) if error else None
            i += 1
        if i != len(labels):
            raise ConfigError(f"{where}: nothing may follow the reference entry, got {labels[i:]!r}")
        self.trig_index, self.raw_index = np.array(trig, dtype=int), np.array(raw, dtype=int)
        self.size = len(labels)

    def encode(self, y: np.ndarray, reference_value: float) -> np.ndarray:
        """The float32 observation, computed as the environment computes it."""
        angles = y[self.trig_index]
        cosines, sines = np.cos(angles), np.sin(angles)
        trig = np.empty(2 * len(angles))
        trig[0::2], trig[1::2] = cosines, sines
        parts = [trig, y[self.raw_index]]
        if self.with_reference:
            tracked = 0.0 if self.tracked_index is None else y[self.tracked_index]
            parts.append(np.array([tracked - reference_value]))
        return np.concatenate(parts).astype(np.float32)


class PolicyController:
    """Runs a policy as a benchmark controller: ``step(y, t)`` -> volts."""

    def __init__(self, policy: Callable[[np.ndarray], np.ndarray], encoder: ObservationEncoder, context: ControllerContext) -> None:
        self.policy, self.encoder = policy, encoder
        self.reference = context.reference
        self.voltage_limit = float(context.voltage_limit)
        self.single = context.n_inputs == 1
        self.n_inputs = context.n_inputs

    def reset(self) -> None:
        pass

    def step(self, y, t: float):
        observation = self.encoder.encode(np.asarray(y, dtype=np.float64), self.reference(t))
        action = np.asarray(self.policy(observation), dtype=np.float32).reshape(-1)
        if action.shape != (self.n_inputs,):
            raise ValueError(f"the policy returned {action.shape[0]} actions for a device with {self.n_inputs} input(s)")
        volts = action.astype(np.float64) * self.voltage_limit
        return float(volts[0]) if self.single else volts


def _check_device(policy: Policy, context: ControllerContext) -> None:
    if policy.device != context.device:
        raise ConfigError(f"policy: trained for device {policy.device!r}, the scenario's device is {context.device!r}")
    if policy.n_outputs != context.n_inputs:
        raise ConfigError(f"policy: {policy.n_outputs} output(s), the device {context.device} has {context.n_inputs} input(s)")


def policy_factory(policy: Policy):
    """A controller factory for ``policy`` (in memory): the adapter every learned contestant uses."""

    def make(context: ControllerContext) -> PolicyController:
        _check_device(policy, context)
        encoder = ObservationEncoder(policy.observation_labels, policy.measurement_labels)
        return PolicyController(policy.act, encoder, context)

    return make


# --- files -------------------------------------------------------------------------------------
def _record(policy: Policy) -> dict[str, object]:
    record: dict[str, object] = {
        "format": POLICY_FORMAT,
        "device": policy.device,
        "measurement_labels": list(policy.measurement_labels),
        "observation_labels": list(policy.observation_labels),
        "info": dict(policy.info),
    }
    if policy.features is not None:
        record["features"] = policy.features.as_dict()
    for i, (w, b) in enumerate(zip(policy.weights, policy.biases)):
        record[f"weights_{i}"], record[f"biases_{i}"] = w, b
    return record


def save_policy(path: str | pathlib.Path, policy: Policy) -> pathlib.Path:
    """Write ``policy`` as ``.npz`` or ``.json`` (by the suffix); returns the path."""
    path = pathlib.Path(path)
    record = _record(policy)
    if path.suffix == ".json":
        plain = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in record.items()}
        path.write_text(json.dumps(plain, indent=1) + "\n", encoding="utf-8")
    elif path.suffix == ".npz":
        arrays = {k: (v if isinstance(v, np.ndarray) else np.array(json.dumps(v) if isinstance(v, dict) else v)) for k, v in record.items()}
        np.savez(path, **arrays)
    else:
        raise ConfigError(f"policy file {path}: expected a .npz or .json name")
    return path


def load_policy(path: str | pathlib.Path) -> Policy:
    """Read a policy file written by :func:`save_policy` (ConfigError naming what is wrong)."""
    path = pathlib.Path(path)
    try:
        if path.suffix == ".json":
            record = json.loads(path.read_text(encoding="utf-8"))
        elif path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as data:
                record = {k: data[k] for k in data.files}
            for key in ("format", "device"):
                if key in record:
                    record[key] = str(record[key])
            for key in ("measurement_labels", "observation_labels"):
                if key in record:
                    record[key] = [str(v) for v in record[key]]
            record["info"] = json.loads(str(record["info"])) if "info" in record else {}
            if "features" in record:
                record["features"] = json.loads(str(record["features"]))
        else:
            raise ConfigError(f"policy file {path}: expected a .npz or .json file")
    except OSError as error:
        raise ConfigError(f"policy file {path}: cannot read ({error.strerror or error})") from None
    except (ValueError, KeyError) as error:
        raise ConfigError(f"policy file {path}: not a policy file ({type(error).__name__}: {error})") from None
    if not isinstance(record, dict) or record.get("format") != POLICY_FORMAT:
        raise ConfigError(f"policy file {path}: format: expected {POLICY_FORMAT!r}")
    for key in ("device", "measurement_labels", "observation_labels"):
        if key not in record:
            raise ConfigError(f"policy file {path}: missing {key!r}")
    n_layers = sum(1 for key in record if key.startswith("weights_"))
    try:
        weights = tuple(np.asarray(record[f"weights_{i}"], dtype=np.float64) for i in range(n_layers))
        biases = tuple(np.asarray(record[f"biases_{i}"], dtype=np.float64) for i in range(n_layers))
    except KeyError as error:
        raise ConfigError(f"policy file {path}: missing {error.args[0]!r}") from None
    features = record.get("features")
    if features is not None and not isinstance(features, Mapping):
        raise ConfigError(f"policy file {path}: features: expected a mapping, got {type(features).__name__}")
    features = ProductFeatures.from_dict(features) if features is not None else None
    return Policy(weights, biases, record["device"], record["measurement_labels"], record["observation_labels"], record.get("info") or {}, features)


@dataclasses.dataclass(frozen=True)
class LearnedSettings:
    """The policy file to run."""

    policy: InputFile | None = option(None, "path of the policy file (.npz or .json, see furuta_controllers.learned; its bytes enter the run key)")


def learned(context: ControllerContext, settings: LearnedSettings) -> PolicyController:
    """A saved policy (``ctrl.policy=FILE``) as a controller."""
    if settings.policy is None:
        raise ConfigError("controller learned: ctrl.policy: expected the path of a policy file (.npz or .json)")
    return policy_factory(load_policy(settings.policy))(context)


make_learned = RegisteredController("learned", learned, LearnedSettings)
"""The factory of :func:`learned`, not registered (it needs ``ctrl.policy``, so it is no built-in):
``--controller furuta_controllers.learned:make_learned --set ctrl.policy=FILE``."""


@dataclasses.dataclass(frozen=True)
class CommittedPolicySettings:
    """A committed policy takes no options (any ``ctrl.NAME`` is rejected)."""


def _committed(name: str, context: ControllerContext) -> PolicyController:
    resource = importlib.resources.files("furuta_controllers").joinpath(f"policies/{name}.json")
    with importlib.resources.as_file(resource) as path:
        policy = load_policy(path)
    return policy_factory(policy)(context)


@controller("ars_balance", settings=CommittedPolicySettings, supports=Supports(devices=("qube",), tasks=("balance",)))
def ars_balance(context: ControllerContext, settings: CommittedPolicySettings) -> PolicyController:
    """The committed ARS linear policy for QUBE balance (``policies/ars_balance.json``; its
    ``info`` record holds the training command, seed and scores)."""
    return _committed("ars_balance", context)


@controller("ars_swingup", settings=CommittedPolicySettings, supports=Supports(devices=("qube",), tasks=("swingup",)))
def ars_swingup(context: ControllerContext, settings: CommittedPolicySettings) -> PolicyController:
    """The committed ARS feature policy for QUBE swing-up and catch (``policies/ars_swingup.json``:
    ARS-learned weights on fixed energy/gate features; its ``info`` holds command, seed, scores)."""
    return _committed("ars_swingup", context)
