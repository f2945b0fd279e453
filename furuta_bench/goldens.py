"""Golden results: a scenario id must never change behaviour.

For every built-in scenario a small record is committed (``tests/golden/scenarios.json``, made
by ``python benchmarks/make_goldens.py``): the reference controller, a fixed list of key
metrics, and a sha256 of the arrays ``x``, ``y`` and ``u_applied`` with the platform that made
them. The test compares the hash only on the same platform (a bit pattern does not survive
another CPU, BLAS or wheel) and the metrics everywhere, within :data:`METRIC_TOLERANCE`.
A change that alters a versioned scenario fails it: bump the scenario's version instead.
"""

from __future__ import annotations

import hashlib
import math
import platform

import numpy as np

from furuta_bench.metrics import episode_metrics
from furuta_bench.registry import load_controller
from furuta_bench.runner import run
from furuta_bench.scenarios import Scenario

__all__ = ["KEY_METRICS", "METRIC_TOLERANCE", "platform_fingerprint", "array_hash", "golden_record", "compare_records"]

KEY_METRICS = (
    "status",
    "success",
    "duration_run",
    "settling_time_pendulum",
    "settling_time_arm",
    "rms_theta_error",
    "max_abs_alpha",
    "max_abs_theta",
    "control_effort_V2s",
    "max_abs_voltage",
)
METRIC_TOLERANCE = {"rel": 0.02, "abs": 0.02}
"""Numbers agree when ``|a - b| <= abs + rel |a|`` (s, rad, V, V^2 s): loose enough for another
platform's last-bit differences to flip a few encoder counts, tight enough to catch a changed
scenario. On the platform that made the record the arrays must be bit-identical."""


def platform_fingerprint() -> dict[str, str]:
    """What a bit-identical result depends on: CPU, OS architecture and the numeric wheels."""
    import mujoco
    import scipy

    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            cpu = next((line.split(":", 1)[1].strip() for line in handle if line.startswith("model name")), cpu)
    except OSError:
        pass
    return {
        "machine": platform.machine(),
        "system": platform.system(),
        "cpu": cpu,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "mujoco": mujoco.__version__,
    }


def array_hash(*arrays: np.ndarray) -> str:
    """sha256 of the arrays' float64 bytes (shape included), in order."""
    digest = hashlib.sha256()
    for array in arrays:
        a = np.ascontiguousarray(array, dtype="<f8")
        digest.update(repr(a.shape).encode())
        digest.update(a.tobytes())
    return digest.hexdigest()


def golden_record(scenario: Scenario, controller: str, seed: int = 0) -> dict:
    """Run ``controller`` on ``scenario`` and summarise the result for the golden file."""
    trajectory = run(scenario, load_controller(controller), seed, controller_name=controller)
    metrics = episode_metrics(trajectory, scenario)
    return {
        "controller": controller,
        "seed": seed,
        "metrics": {key: metrics.get(key) for key in KEY_METRICS},
        "arrays_sha256": array_hash(trajectory.x, trajectory.y, trajectory.u_applied),
        "platform": platform_fingerprint(),
    }


def _close(a, b) -> bool:
    if a is None or b is None or isinstance(a, (bool, str)) or isinstance(b, (bool, str)):
        return a == b
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= METRIC_TOLERANCE["abs"] + METRIC_TOLERANCE["rel"] * abs(a)


def compare_records(golden: dict, fresh: dict) -> list[str]:
    """What differs between a committed record and a fresh one (empty: the scenario behaves as before)."""
    problems = [
        f"{key}: golden {golden['metrics'].get(key)!r}, now {fresh['metrics'].get(key)!r}"
        for key in KEY_METRICS
        if not _close(golden["metrics"].get(key), fresh["metrics"].get(key))
    ]
    if golden["platform"] == fresh["platform"] and golden["arrays_sha256"] != fresh["arrays_sha256"]:
        problems.append("arrays x, y, u_applied are not bit-identical on the platform that made the golden record")
    return problems
