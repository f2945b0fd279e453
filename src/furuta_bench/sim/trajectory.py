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

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.events import Event, Status
from furuta_bench.core.io import write_atomic, write_json_atomic
from furuta_bench.devices.furuta.conventions import wrap_to_pi

__all__ = ["STATUSES", "Trajectory", "environment_metadata"]

STATUSES = tuple(s.value for s in Status)
_ARRAYS = ("t", "x", "y", "u_cmd", "u_applied", "reference", "compute_time")


@dataclasses.dataclass
class Trajectory:
    """One episode. ``n`` control ticks were run; states are sampled at each tick start and at the end.

    The column names of ``x``, ``y`` and ``u`` are the device's (``metadata["columns"]``; for the
    Furuta plants ``x = [theta, alpha, dtheta, dalpha]``, one motor).

    Attributes:
        t: (n+1,) times of the state samples, s.
        x: (n+1, n_state) true state in the device's layout.
        y: (n, n_measurements) measurements given to the controller.
        u_cmd: (n,) for a one-input device, else (n, n_inputs): controller outputs (NaN where the
            controller gave no valid command), V.
        u_applied: same shape: voltage on the motor terminals, V.
        reference: (n+1,) reference of the tracked channel at ``t``.
        compute_time: (n,) wall time of each ``controller.step``, s (machine-dependent).
        internals: name -> (n,) values the controller exposed (state estimate, mode...).
        events: what happened: faults, trips, divergence (:class:`~furuta_bench.core.events.Event`).
        status: ``Status.COMPLETED`` or why the episode ended early.
        metadata: scenario, device, columns, controller, seed, versions, git revision.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    u_cmd: np.ndarray
    u_applied: np.ndarray
    reference: np.ndarray
    compute_time: np.ndarray
    internals: dict[str, np.ndarray]
    events: list[Event]
    status: Status
    metadata: dict

    def __post_init__(self) -> None:
        self.status = Status(self.status)
        self.events = [e if isinstance(e, Event) else Event.from_dict(e) for e in self.events]

    @property
    def n(self) -> int:
        return len(self.u_cmd)

    @property
    def control_period(self) -> float:
        return float(self.metadata["scenario"]["control_period"])

    def save(self, directory: str | pathlib.Path) -> pathlib.Path:
        """Write ``trajectory.npz`` and ``trajectory.json`` into ``directory`` (atomically; made if missing).

        Besides the arrays, the ``.npz`` holds ``x_wrapped`` (the state with every angle channel
        wrapped to [-pi, pi): the pendulum from upright) and the column names ``x_columns``,
        ``y_columns``, ``u_columns`` (string arrays, loadable without pickle).
        """
        from furuta_bench.core.io import SCHEMA_VERSION

        directory = pathlib.Path(directory)
        try:
            directory.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise ConfigError(f"{directory}: cannot create the folder ({error.strerror or error})") from None
        arrays = {name: getattr(self, name) for name in _ARRAYS}
        arrays.update({f"internal.{k}": v for k, v in self.internals.items()})
        columns = self.metadata.get("columns", {})
        for name in ("x", "y", "u"):
            if name in columns:
                arrays[f"{name}_columns"] = np.array(columns[name], dtype=str)
        angles = self.metadata.get("angle_columns")
        if angles:
            wrapped = self.x.copy()
            wrapped[:, angles] = wrap_to_pi(wrapped[:, angles])
            arrays["x_wrapped"] = wrapped

        def write_npz(temp: pathlib.Path) -> None:
            with open(temp, "wb") as handle:
                np.savez_compressed(handle, **arrays)

        write_atomic(directory / "trajectory.npz", write_npz)
        write_json_atomic(
            directory / "trajectory.json",
            {
                "schema_version": SCHEMA_VERSION,
                "status": self.status.value,
                "events": [e.to_dict() for e in self.events],
                "metadata": self.metadata,
            },
        )
        return directory

    @classmethod
    def load(cls, directory: str | pathlib.Path) -> Trajectory:
        directory = pathlib.Path(directory)
        try:
            meta = json.loads((directory / "trajectory.json").read_text(encoding="utf-8"))
            with np.load(directory / "trajectory.npz", allow_pickle=False) as data:
                arrays = {name: data[name] for name in data.files}
        except (OSError, ValueError, KeyError, EOFError) as error:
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
        diff = subprocess.run(["git", "-C", str(source), "diff", "HEAD"], capture_output=True, timeout=5, check=True).stdout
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

    return tuple(
        {
            "furuta_bench": furuta_bench.__version__,
            "python": sys.version.split()[0],
            "numpy": np.__version__,
            "scipy": scipy.__version__,
            "mujoco": mujoco.__version__,
            "platform": platform.platform(),
            "machine": platform.machine(),
            "git": _git_revision(),
        }.items()
    )


def environment_metadata() -> dict[str, object]:
    """Versions and machine facts recorded with every result (computed once per process)."""
    return dict(_environment())
