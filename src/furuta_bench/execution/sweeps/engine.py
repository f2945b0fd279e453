"""Run a list of episodes on any executor into one result folder, resumable, the same for any worker count.

The folder follows the result-folder contract of :mod:`furuta_bench.execution.results` (one sub-folder per
episode, named by its key, written into a staging folder and swapped in whole, verified on
resume). Only the client writes: workers return each episode folder's files as bytes
(:func:`furuta_bench.execution.sweeps.work.execute`), the client stages and commits them. So:

* **resume**: an episode whose folder verifies is not run again; a sweep killed at any moment
  (SIGINT or SIGKILL) leaves whole folders or none, and :func:`furuta_bench.execution.results.clean_output_dir`
  removes the staging left behind;
* **identical for any worker count and executor**: every episode's result depends only on its
  data and seed; the tables list episodes in definition order, never completion order;
* **one folder, one definition**: ``sweep.json`` records the definition's hash (the sorted
  episode keys); another definition in the same folder is refused with the reason;
* **failures recorded, the sweep goes on**: a controller fault is its episode's status (the
  runner's); a judge error on the worker is ``worker_error``; a worker process that dies on an
  episode twice is ``worker_crash``; an episode past its wall-time limit is ``worker_timeout``
  (machine-dependent). All count as failures; none has a folder, so a later run tries them again.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import pathlib
import sys
import time
from collections.abc import Mapping, Sequence

from furuta_bench.core import numeric_env
from furuta_bench.core.errors import ConfigError
from furuta_bench.core.io import ensure_output_dir, write_atomic, write_json_atomic
from furuta_bench.core.time_limit import check_time_limit
from furuta_bench.execution.folder_lock import folder_lock
from furuta_bench.execution.results import (
    SCHEMA_VERSION,
    check_numeric_environment,
    clean_output_dir,
    commit_staging,
    flush_to_disk,
    staging_dir,
    verified_metrics,
    write_staged_json,
)
from furuta_bench.execution.suite import csv_text, markdown_table
from furuta_bench.execution.sweeps.executors import WorkerCrash, WorkerTimeout, run_tasks
from furuta_bench.execution.sweeps.work import Outcome, SweepEpisode, Task

__all__ = ["SweepResult", "definition_hash", "outcome_metrics", "run_sweep", "FAILURE_STATUSES", "TIMEOUT_STATUS"]

TIMEOUT_STATUS = "worker_timeout"
"""The status of an episode stopped by its wall-time limit (:mod:`furuta_bench.core.time_limit`)."""
FAILURE_STATUSES = ("worker_crash", "worker_error", TIMEOUT_STATUS)
"""Statuses the engine gives an episode that produced no result; each counts as a failure in every
score, has no folder (so a later run tries it again); a ``worker_timeout`` also makes what it
enters machine-dependent (no golden record or board takes it)."""


@dataclasses.dataclass
class SweepResult:
    """Every episode's metrics in definition order (a failed one: ``{"status": ..., "success": False, ...}``)."""

    out_dir: pathlib.Path
    episodes: list[dict]
    ran: int
    resumed: int
    wall_time_s: float


def definition_hash(name: str, episodes: Sequence[SweepEpisode]) -> str:
    """sha256 of the sweep's name and the sorted set of its episode keys."""
    keys = sorted({e.key for e in episodes})
    return hashlib.sha256(json.dumps({"name": name, "keys": keys}).encode()).hexdigest()


def _check_definition(out_dir: pathlib.Path, name: str, digest: str, count: int) -> None:
    path = out_dir / "sweep.json"
    if not path.exists():
        return
    try:
        saved = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return  # an unreadable table is rewritten; the episode folders verify themselves
    if saved.get("definition_hash") != digest:
        raise ConfigError(
            f"--out {out_dir}: holds another sweep ({saved.get('name')!r}, {len(saved.get('episodes', []))} episodes, "
            f"definition {str(saved.get('definition_hash'))[:10]}); this one ({name!r}, {count} episodes) differs: use another folder"
        )


def _failure(episode: SweepEpisode, status: str, detail: str) -> dict:
    return {
        "schema_version": SCHEMA_VERSION,
        "scenario": episode.scenario.id,
        "controller": episode.controller,
        "seed": episode.seed,
        "settings": dict(episode.settings),
        "perturbation": episode.perturbation.changed(),
        "key": episode.key,
        "status": status,
        "success": False,
        "failure_reasons": [detail],
    }


def _commit(out_dir: pathlib.Path, episode: SweepEpisode, files: Mapping[str, bytes], worker: Mapping[str, object]) -> dict:
    """Write a worker's episode files into a staging folder, point metrics.json at the real folder, swap it in
    (no fsync per file: see :mod:`furuta_bench.execution.results`, durability; the sweep flushes its folder at the end)."""
    target = out_dir / episode.directory_name
    staging = staging_dir(target)
    metrics = json.loads(files["metrics.json"].decode("utf-8"))
    for name, data in files.items():
        if name != "metrics.json":
            (staging / name).write_bytes(data)
    metrics["output_dir"] = str(target)
    metrics["outputs"] = {kind: str(target / pathlib.Path(path).name) for kind, path in metrics.get("outputs", {}).items()}
    metrics["perturbation"] = episode.perturbation.changed()
    metrics["worker"] = dict(worker)
    write_staged_json(staging / "metrics.json", metrics)
    commit_staging(staging, target)
    return metrics


def _done(out_dir: pathlib.Path, episode: SweepEpisode, wanted: Sequence[str]) -> dict | None:
    """The episode's verified metrics, when its folder has every output in ``wanted`` (or the reason it could not be made)."""
    metrics = verified_metrics(out_dir / episode.directory_name, episode.key)
    if metrics is None or not all(name in metrics.get("outputs", {}) or name in metrics.get("output_errors", {}) for name in wanted):
        return None
    return metrics


def outcome_metrics(out_dir: pathlib.Path, episode: SweepEpisode, outcome: Outcome | WorkerCrash | WorkerTimeout) -> dict:
    """An executor's outcome as the episode's metrics: its folder committed into ``out_dir``, or the
    ``worker_crash`` / ``worker_error`` / ``worker_timeout`` failure (no folder) that counts as a
    failure everywhere. A ``worker_timeout`` is marked ``machine_dependent``: it says how fast this
    machine was, not how good the controller is."""
    if isinstance(outcome, WorkerCrash):
        return _failure(episode, "worker_crash", outcome.detail)
    if isinstance(outcome, WorkerTimeout) or outcome.timed_out:
        detail = outcome.detail if isinstance(outcome, WorkerTimeout) else str(outcome.error)
        return {**_failure(episode, TIMEOUT_STATUS, detail), "machine_dependent": True}
    if outcome.error is not None:
        return _failure(episode, "worker_error", outcome.error)
    return _commit(out_dir, episode, outcome.files, outcome.worker)


class _Progress:
    """One line per finished episode with the count, the rate and an ETA (to ``stream``; None: silent)."""

    def __init__(self, total: int, stream) -> None:
        self.total, self.stream, self.done, self.started = total, stream, 0, time.perf_counter()

    def update(self, label: str) -> None:
        self.done += 1
        if self.stream is None:
            return
        elapsed = time.perf_counter() - self.started
        eta = elapsed / self.done * (self.total - self.done)
        print(f"[{self.done}/{self.total}] {label}  {elapsed:.0f} s elapsed, ETA {eta:.0f} s", file=self.stream, flush=True)


def run_sweep(
    episodes: Sequence[SweepEpisode],
    out_dir: pathlib.Path,
    *,
    name: str = "sweep",
    executor: str = "processes",
    workers: int | None = None,
    address: str | None = None,
    plot: bool = False,
    rerun: bool = False,
    video: bool = False,
    progress=sys.stderr,
    extra: Mapping[str, object] | None = None,
    allow_mixed_env: bool = False,
    break_lock: bool = False,
    episode_time_limit: float | None = None,
) -> SweepResult:
    """Run every episode not already complete in ``out_dir``; write ``sweep.json/.csv/.md``.

    ``plot``, ``rerun`` and ``video`` add ``plot.png``, ``run.rrd`` and ``video.mp4`` to each
    episode's folder; an episode done before without an output asked for now runs again (an output
    that could not be made, e.g. no GL for the video, is in its ``output_errors`` and counts as
    done). ``extra`` is recorded in ``sweep.json`` (e.g. the command line that made the sweep).
    A folder holding episodes of another numeric environment than the workers' is refused unless
    ``allow_mixed_env`` (:func:`furuta_bench.execution.results.check_numeric_environment`). The folder is
    locked while the sweep writes (:mod:`furuta_bench.execution.folder_lock`; ``break_lock`` takes over
    a lock whose holder is gone). Each episode runs under ``episode_time_limit`` seconds of wall time
    (None: :func:`~furuta_bench.core.time_limit.default_time_limit` of its duration); past it, it is
    a ``worker_timeout``.
    """
    import multiprocessing

    if getattr(multiprocessing.current_process(), "_inheriting", False):
        # A spawned pool worker re-importing a main module that starts a sweep at its top level: leave
        # quietly (no traceback per worker); the client sees its workers die at start-up and says why
        # (executors.START_UP_FAILURE). ``_inheriting`` is the flag multiprocessing's own check reads.
        raise SystemExit(2)
    if multiprocessing.parent_process() is not None:
        raise ConfigError(
            "run_sweep was called inside a worker process: a script that starts a sweep needs `if __name__ == "
            "'__main__':` (spawn re-imports the main module)"
        )
    if not episodes:
        raise ConfigError("sweep: no episodes (an empty grid or no controller/scenario)")
    own = sorted({e.controller for e in episodes if ".py:" in e.controller})
    if address is not None and own:
        raise ConfigError(f"--controller {own[0]}: a controller file is not shipped to a remote cluster; install it there and give MODULE:FACTORY")
    keys = [e.key for e in episodes]
    if len(set(keys)) != len(keys):
        raise ConfigError("sweep: the same episode is listed twice (identical scenario, settings, controller and seed)")
    from furuta_bench.execution.sweeps.executors import check_executor

    check_executor(executor, workers, address)  # before the disk is touched
    episode_time_limit = check_time_limit(episode_time_limit, "episode_time_limit")
    expected = numeric_env.tag(numeric_env.current()) if executor == "serial" else numeric_env.expected_for_workers(local=address is None)
    check_numeric_environment(pathlib.Path(out_dir), expected, allow_mixed_env)
    started = time.perf_counter()
    digest = definition_hash(name, episodes)
    out_dir = ensure_output_dir(out_dir)
    with folder_lock(out_dir, command=f"{name} of {len(episodes)} episodes", break_lock=break_lock):
        outputs = (plot, rerun, video)
        return _run_locked(
            episodes, out_dir, name, digest, executor, workers, address, outputs, episode_time_limit, progress, extra, expected, started
        )


def _run_locked(episodes, out_dir, name, digest, executor, workers, address, outputs, time_limit, progress, extra, expected, started) -> SweepResult:
    """:func:`run_sweep` once the folder is locked: check the definition, clean, resume, run, write the tables."""
    _check_definition(out_dir, name, digest, len(episodes))
    clean_output_dir(out_dir)
    plot, rerun, video = outputs
    wanted = [name for name, on in (("plot", plot), ("rerun", rerun), ("video", video)) if on]
    results: list[dict | None] = [_done(out_dir, e, wanted) for e in episodes]
    tasks = [Task(i, e, plot, rerun, video, time_limit) for i, e in enumerate(episodes) if results[i] is None]
    resumed = len(episodes) - len(tasks)
    if progress is not None and resumed:
        print(f"sweep {name}: {resumed} of {len(episodes)} episodes already done in {out_dir}", file=progress, flush=True)
    meter = _Progress(len(tasks), progress)
    try:
        if tasks:
            for task, outcome in run_tasks(tasks, executor, workers, address):
                episode = task.episode
                done = results[task.index] = outcome_metrics(out_dir, episode, outcome)
                meter.update(f"{episode.scenario.id} x {episode.controller} seed {episode.seed}: {done['status']}")
    finally:
        finished = [r for r in results if r is not None]
        if tasks:
            flush_to_disk(out_dir)
        _write_tables(out_dir, name, digest, finished, extra)
    _say_foreign_environments([results[t.index] for t in tasks], expected, progress)
    return SweepResult(out_dir, [r for r in results if r is not None], len(tasks), resumed, time.perf_counter() - started)


def _say_foreign_environments(ran: Sequence[Mapping | None], expected: Mapping[str, object], stream) -> None:
    """One line when episodes of this run came back from workers of another numeric environment than
    expected (a remote worker started without the pin): recorded as they ran, never as pinned."""
    foreign = [
        r["numeric_environment"]
        for r in ran
        if r and isinstance(r.get("numeric_environment"), dict) and r["numeric_environment"].get("id") != expected.get("id")
    ]
    if foreign and stream is not None:
        print(
            f"sweep: {len(foreign)} episode(s) ran in numeric environment {foreign[0].get('summary')}, not {expected.get('id')}",
            file=stream,
            flush=True,
        )


def _write_tables(out_dir: pathlib.Path, name: str, digest: str, results: list[dict], extra) -> None:
    from furuta_bench.sim.trajectory import environment_metadata

    data = {
        "schema_version": SCHEMA_VERSION,
        "name": name,
        "definition_hash": digest,
        "environment": environment_metadata(),
        "episodes": results,
        **dict(extra or {}),
    }
    write_json_atomic(out_dir / "sweep.json", data)
    write_atomic(out_dir / "sweep.csv", lambda temp: temp.write_text(csv_text(results), encoding="utf-8"))
    write_atomic(out_dir / "sweep.md", lambda temp: temp.write_text(markdown_table(results) + "\n", encoding="utf-8"))
