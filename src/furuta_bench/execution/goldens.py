"""Golden records: a scenario id never changes behaviour, a contestant's behaviour is watched apart.

Two kinds of record, both made by ``python benchmarks/make_goldens.py`` in the pinned numeric
environment (:mod:`furuta_bench.core.numeric_env`):

* **scenario records** (``tests/golden/scenarios.json``): the scenario driven by a committed
  voltage sequence (``tests/golden/voltages/<scenario>.npz``, int16 millivolts per tick) through
  :class:`ReplayController`, a judge-owned open-loop source: no contestant's code or numerics
  decides these bits, only the plant, sensors, delay, disturbances and watchdogs of the scenario.
* **controller records** (``tests/golden/controllers.json``): the scenario's reference
  controller in closed loop, so a change of a contestant is seen too.

Each holds a fixed list of key metrics, a sha256 of the arrays ``x``, ``y`` and ``u_applied`` and
the numeric environment that made it. In that environment (the pinned one, the same on every
supported CPU) the arrays must be bit-identical. Elsewhere (a process where the pin could not
apply) only the metrics are compared, within :data:`METRIC_TOLERANCE`, with the status exact.
A change that alters a versioned scenario fails: bump the scenario's version instead.
"""

from __future__ import annotations

import hashlib
import math
import pathlib

import numpy as np

from furuta_bench.core import numeric_env
from furuta_bench.execution.registry import load_controller
from furuta_bench.sim.metrics import episode_metrics
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import Scenario

__all__ = [
    "KEY_METRICS",
    "METRIC_TOLERANCE",
    "MILLIVOLT",
    "ReplayController",
    "replay_factory",
    "quantised_voltages",
    "load_voltages",
    "array_hash",
    "record_of",
    "golden_record",
    "replay_record",
    "compare_records",
]

KEY_METRICS = (
    "status",
    "success",
    "duration_run",
    "settling_time_balanced",
    "settling_time_tracked",
    "rms_tracked_error",
    "max_abs_balanced",
    "max_abs_tracked",
    "control_effort_V2s",
    "max_abs_voltage",
)
METRIC_TOLERANCE = {"rel": 0.02, "abs": 0.02}
"""Outside the environment that made a record, numbers agree when ``|a - b| <= abs + rel |a|`` (s, rad,
V, V^2 s): loose enough for another numeric environment's last-bit differences to flip a few encoder
counts, tight enough to catch a changed scenario. In the record's own environment the arrays must be
bit-identical."""
MILLIVOLT = 1e-3
"""The unit of a committed voltage sequence (int16: +-32.767 V, beyond every device's limit)."""


class ReplayController:
    """Commands a fixed voltage sequence, one row per control tick, then 0 V: the judge's own source
    for the scenario records (no feedback, so no contestant and no BLAS call decides the input)."""

    def __init__(self, voltages: np.ndarray, n_inputs: int) -> None:
        self._voltages = np.asarray(voltages, dtype=np.float64).reshape(len(voltages), n_inputs)
        self._single = n_inputs == 1
        self._k = 0

    def reset(self) -> None:
        self._k = 0

    def step(self, y, t):
        k, self._k = self._k, self._k + 1
        if k >= len(self._voltages):
            return 0.0 if self._single else np.zeros(self._voltages.shape[1])
        row = self._voltages[k]
        return float(row[0]) if self._single else row.copy()


def replay_factory(voltages: np.ndarray):
    """A controller factory replaying ``voltages`` (V, shape (n,) or (n, n_inputs)) on any device."""

    def make(context):
        return ReplayController(voltages, context.n_inputs)

    return make


def quantised_voltages(u_cmd: np.ndarray) -> np.ndarray:
    """A trajectory's commanded voltages as the int16 millivolts a sequence file holds (no command: 0 V)."""
    u = np.nan_to_num(np.asarray(u_cmd, dtype=np.float64), nan=0.0)
    return np.clip(np.rint(u / MILLIVOLT), -32767, 32767).astype(np.int16)


def load_voltages(path: pathlib.Path) -> np.ndarray:
    """A committed sequence in volts (float64, exact multiples of a millivolt as float64 gives them)."""
    with np.load(path, allow_pickle=False) as data:
        return data["millivolts"].astype(np.float64) * MILLIVOLT


def array_hash(*arrays: np.ndarray) -> str:
    """sha256 of the arrays' float64 bytes (shape included), in order."""
    digest = hashlib.sha256()
    for array in arrays:
        a = np.ascontiguousarray(array, dtype="<f8")
        digest.update(repr(a.shape).encode())
        digest.update(a.tobytes())
    return digest.hexdigest()


def record_of(trajectory, scenario: Scenario, controller: str, seed: int) -> dict:
    """The golden record of a finished episode: key metrics, the arrays' hash, the numeric environment."""
    metrics = episode_metrics(trajectory, scenario)
    env = trajectory.metadata.get("numeric_environment") or numeric_env.current()
    return {
        "controller": controller,
        "seed": seed,
        "metrics": {key: metrics.get(key) for key in KEY_METRICS},
        "arrays_sha256": array_hash(trajectory.x, trajectory.y, trajectory.u_applied),
        "numeric_environment": numeric_env.tag(env),
    }


def golden_record(scenario: Scenario, controller: str, seed: int = 0) -> dict:
    """Run the registered ``controller`` on ``scenario``: a controller record."""
    trajectory = run(scenario, load_controller(controller), seed, controller_name=controller)
    return record_of(trajectory, scenario, controller, seed)


def replay_record(scenario: Scenario, voltages: np.ndarray, seed: int = 0) -> dict:
    """Drive ``scenario`` with the committed ``voltages`` (V): a scenario record."""
    trajectory = run(scenario, replay_factory(voltages), seed, controller_name="replay")
    return record_of(trajectory, scenario, "replay", seed)


def _identical(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


def _close(a, b) -> bool:
    if a is None or b is None or isinstance(a, (bool, str)) or isinstance(b, (bool, str)):
        return a == b
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= METRIC_TOLERANCE["abs"] + METRIC_TOLERANCE["rel"] * abs(a)


def compare_records(golden: dict, fresh: dict) -> list[str]:
    """What differs between a committed record and a fresh one (empty: it behaves as before). In the
    record's own numeric environment every metric and the arrays' hash must be identical; elsewhere the
    metrics must agree within :data:`METRIC_TOLERANCE` (the status exactly)."""
    same_environment = golden.get("numeric_environment", {}).get("id") == fresh["numeric_environment"]["id"]
    if same_environment:
        problems = [
            f"{key}: golden {golden['metrics'].get(key)!r}, now {fresh['metrics'].get(key)!r}"
            for key in KEY_METRICS
            if not _identical(golden["metrics"].get(key), fresh["metrics"].get(key))
        ]
        if golden["arrays_sha256"] != fresh["arrays_sha256"]:
            problems.append(
                f"arrays x, y, u_applied are not bit-identical in the numeric environment {fresh['numeric_environment']['id']} that made the record"
            )
        return problems
    return [
        f"{key}: golden {golden['metrics'].get(key)!r}, now {fresh['metrics'].get(key)!r}"
        for key in KEY_METRICS
        if not _close(golden["metrics"].get(key), fresh["metrics"].get(key))
    ]
