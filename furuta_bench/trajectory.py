"""The record of one episode: arrays plus metadata, saved as ``.npz`` + JSON (never pickle).

Metrics, rerun recordings, videos and plots are all made from a Trajectory afterwards, so any
run can be re-rendered from its files.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import pathlib
import platform
import subprocess
import sys

import numpy as np

from furuta_bench.errors import ConfigError
from furuta_bench.io import write_atomic, write_json_atomic

__all__ = ["STATUSES", "Trajectory", "environment_metadata"]

STATUSES = ("completed", "arm_trip", "diverged", "controller_fault")
_ARRAYS = ("t", "x", "y", "u_cmd", "u_applied", "reference", "compute_time")


@dataclasses.dataclass
class Trajectory:
    """One episode. ``n`` control ticks were run; states are sampled at each tick start and at the end.

    Attributes:
        t: (n+1,) times of the state samples, s.
        x: (n+1, 4) true state ``[theta, alpha, dtheta, dalpha]``.
        y: (n, 4) measurements given to the controller.
        u_cmd: (n,) controller outputs before any guard (NaN if the controller gave one), V.
        u_applied: (n,) voltage on the motor terminals, V.
        reference: (n+1,) arm-angle reference at ``t``, rad.
        compute_time: (n,) wall time of each ``controller.step``, s.
        internals: name -> (n,) values the controller exposed (state estimate, mode...).
        events: what happened (``{"time", "kind", "detail"}``): faults, trips, switches.
        status: ``completed`` or why the episode ended early.
        metadata: scenario, controller, seed, versions, git revision.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    u_cmd: np.ndarray
    u_applied: np.ndarray
    reference: np.ndarray
    compute_time: np.ndarray
    internals: dict[str, np.ndarray]
    events: list[dict]
    status: str
    metadata: dict

    @property
    def n(self) -> int:
        return len(self.u_cmd)

    @property
    def control_period(self) -> float:
        return float(self.metadata["scenario"]["control_period"])

    def save(self, directory: str | pathlib.Path) -> pathlib.Path:
        """Write ``trajectory.npz`` and ``trajectory.json`` into ``directory`` (atomically)."""
        directory = pathlib.Path(directory)
        arrays = {name: getattr(self, name) for name in _ARRAYS}
        arrays.update({f"internal.{k}": v for k, v in self.internals.items()})

        def write_npz(temp: pathlib.Path) -> None:
            with open(temp, "wb") as handle:
                np.savez_compressed(handle, **arrays)

        write_atomic(directory / "trajectory.npz", write_npz)
        write_json_atomic(
            directory / "trajectory.json", {"status": self.status, "events": self.events, "metadata": self.metadata}
        )
        return directory

    @classmethod
    def load(cls, directory: str | pathlib.Path) -> Trajectory:
        directory = pathlib.Path(directory)
        try:
            meta = json.loads((directory / "trajectory.json").read_text(encoding="utf-8"))
            with np.load(directory / "trajectory.npz", allow_pickle=False) as data:
                arrays = {name: data[name] for name in data.files}
        except (OSError, ValueError, KeyError) as error:
            raise ConfigError(f"{directory}: not a saved trajectory ({error})") from None
        internals = {k.removeprefix("internal."): v for k, v in arrays.items() if k.startswith("internal.")}
        return cls(
            **{name: arrays[name] for name in _ARRAYS},
            internals=internals,
            events=meta["events"],
            status=meta["status"],
            metadata=meta["metadata"],
        )


@functools.lru_cache(maxsize=1)
def _git_revision() -> dict[str, object] | None:
    source = pathlib.Path(__file__).resolve().parent.parent
    try:
        revision = subprocess.run(
            ["git", "-C", str(source), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5, check=True
        ).stdout.strip()
        diff = subprocess.run(
            ["git", "-C", str(source), "diff", "HEAD"], capture_output=True, timeout=5, check=True
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    info: dict[str, object] = {"revision": revision, "dirty": bool(diff)}
    if diff:  # uncommitted edits: identify them, so results of different edits never mix
        info["diff_sha256"] = hashlib.sha256(diff).hexdigest()
    return info


@functools.lru_cache(maxsize=1)
def _environment() -> tuple[tuple[str, object], ...]:
    import mujoco
    import scipy

    import furuta_bench

    return tuple({
        "furuta_bench": furuta_bench.__version__,
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "mujoco": mujoco.__version__,
        "platform": platform.platform(),
        "machine": platform.machine(),
        "git": _git_revision(),
    }.items())


def environment_metadata() -> dict[str, object]:
    """Versions and machine facts recorded with every result (computed once per process)."""
    return dict(_environment())
