"""Knife-edge verdicts: a suite row whose success flips under a change no encoder could see.

In the pinned numeric environment a row's bits are the same on every supported CPU
(``docs/determinism.md``), so a kernel variant cannot flip its verdict any more. What is left is
the row's own sensitivity: a closed loop through quantised encoders can turn a difference smaller
than one count into another trajectory. This check runs each row twice more, with every angle of
the initial state moved by +- half a count of a 2048-count encoder (:data:`HALF_COUNT_RAD`, the
QUBE's and the SRV02's resolution), and flags the row when either verdict differs from the
nominal one. It costs two episodes per row (``suite --knife-edge``; the docs' suite table has it).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

__all__ = ["HALF_COUNT_RAD", "OFFSETS", "shifted_scenario", "knife_edge_verdicts"]

HALF_COUNT_RAD = 0.5 * 2.0 * math.pi / 2048
"""Half a count of a 2048-count encoder, rad (1.53e-3): a change of the start no sensor resolves."""
OFFSETS = (+HALF_COUNT_RAD, -HALF_COUNT_RAD)


def shifted_scenario(scenario, offset: float):
    """``scenario`` with every angle channel of its initial state moved by ``offset`` rad."""
    state = list(scenario.initial_state)
    for i, channel in enumerate(scenario.device.state):
        if channel.angle:
            state[i] += offset
    return dataclasses.replace(scenario, initial_state=tuple(state))


_NOT_RERUN = ("worker_crash", "worker_error", "worker_timeout")


def knife_edge_verdicts(rows: Sequence[Mapping], default_seed: int = 0, offsets: Sequence[float] = OFFSETS) -> dict[str, str]:
    """For each finished suite row (its metrics, with ``key``, ``scenario``, ``controller``, ``settings``,
    ``controller_options``, ``success``): ``"flips at +-1/2 count"`` when a shifted start changes its
    success, else ``"-"``; keyed by the row's key. A shifted episode that cannot run is a flip; a row whose
    worker crashed or timed out is not run again here (its controller may end or hang the process)."""
    from furuta_bench.execution.controller_specs import resolve_controller
    from furuta_bench.execution.declarations import is_contestant_source
    from furuta_bench.sim.metrics import episode_metrics
    from furuta_bench.sim.runner import run
    from furuta_bench.sim.scenarios import get_scenario

    verdicts: dict[str, str] = {}
    for row in rows:
        if row.get("status") in _NOT_RERUN:  # its controller killed a worker: not run again in this process
            verdicts[row["key"]] = f"not checked ({row['status']})"
            continue
        seed = int(row["seed"]) if row.get("seed") is not None else default_seed
        scenario = get_scenario(row["scenario"]).with_settings(dict(row.get("settings") or {}))
        flipped = []
        options = dict(row.get("controller_options") or {})
        for offset in offsets:
            try:
                shifted = shifted_scenario(scenario, offset)
                if is_contestant_source(row["controller"]):  # never imported here: run in a worker process
                    met = _success_in_worker(shifted, row["controller"], seed, options, row.get("source_sha256"))
                else:
                    trajectory = run(
                        shifted,
                        resolve_controller(row["controller"]).factory,
                        seed,
                        controller_name=row["controller"],
                        controller_options=options or None,
                    )
                    met = bool(episode_metrics(trajectory, shifted)["success"])
            except Exception:  # noqa: BLE001 - a shifted start that cannot even run is not the same verdict
                met = not row["success"]
            if met != bool(row["success"]):
                flipped.append(f"{offset:+.2e} rad")
        verdicts[row["key"]] = f"flips at {', '.join(flipped)}" if flipped else "-"
    return verdicts


def _success_in_worker(scenario, controller: str, seed: int, options: Mapping, source_sha256: str | None) -> bool:
    """Whether a controller file's or module's episode on ``scenario`` succeeds, run in a worker process
    (as the suite runs it); a crash, a timeout or a worker error is a failure."""
    import json

    from furuta_bench.execution.sweeps.executors import run_tasks
    from furuta_bench.execution.sweeps.work import Outcome, SweepEpisode, Task

    episode = SweepEpisode(scenario, controller, seed, dict(options), {}, source_sha256)
    [(_, outcome)] = run_tasks([Task(0, episode)], "processes", 1)
    if not isinstance(outcome, Outcome) or outcome.files is None:
        return False
    return bool(json.loads(outcome.files["metrics.json"])["success"])
