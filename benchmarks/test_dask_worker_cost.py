"""What a Dask worker costs a sweep episode: its monitors and profiler, and one task per episode against chunks (issue 13).

Two one-worker LocalClusters on loopback at once, both warm (each worker has run an
episode): one with Dask's defaults (but one retry), one with
:data:`furuta_bench.execution.sweeps.executors.DASK_LOCAL_CONFIG`; 10 s LQR balance episodes
(``qube/balance-v1``, distinct true ``mp``). This VM's speed drifts by tens of percent within a
minute, so every measurement is a *pair* taken back to back, and the result is the median of the
pairs' ratios:

* ``defaults_over_config``: CPU of the worker process (every thread: the profiler, the event
  loop's tick, the monitors) while its task runs one episode, default worker over configured one;
* ``worker_over_in_process``: the configured worker's CPU for one episode over the same kind of
  episode run by ``work.execute`` in this process's main thread (``time.thread_time``: this
  process also runs the schedulers' threads);
* ``singles_over_chunk``: CPU of this process (client, scheduler) plus the configured cluster's
  processes for 4 episodes sent one per task, over 4 episodes sent as one task of 4.

Run: ``.venv/bin/pytest benchmarks/test_dask_worker_cost.py -s --benchmark-disable``
(``FURUTA_DASK_PAIRS``, 24, changes the number of pairs).
"""

import os
import resource
import time

import numpy as np
import pytest

pytest.importorskip("distributed")

from furuta_bench.execution.sweeps import SweepDefinition, build_episodes, parse_grid  # noqa: E402
from furuta_bench.execution.sweeps.work import Task, execute, execute_chunk  # noqa: E402

PAIRS = int(os.environ.get("FURUTA_DASK_PAIRS", "24"))


def _in_worker(task) -> float:
    """Worker-process CPU seconds (every thread) while this task runs its episode."""
    started = time.process_time()
    assert execute(task).error is None
    return time.process_time() - started


def _cpu_of_all() -> float:
    """This process and every live descendant (the cluster's nannies and workers): user + system seconds."""
    import psutil

    own = resource.getrusage(resource.RUSAGE_SELF)
    total = own.ru_utime + own.ru_stime
    for process in psutil.Process().children(recursive=True):
        try:
            times = process.cpu_times()
        except psutil.Error:
            continue
        total += times.user + times.system
    return total


class Episodes:
    def __init__(self) -> None:
        self.used = 0

    def tasks(self, count: int) -> list[Task]:
        values = ",".join(f"{0.020 + 1e-6 * (self.used + i):.6f}" for i in range(count))
        self.used += count
        episodes = build_episodes(SweepDefinition(("qube/balance-v1",), ("lqr",), parse_grid([f"mp={values}"])))
        return [Task(i, e) for i, e in enumerate(episodes)]


def _pairs(defaults, configured, supply: Episodes) -> dict:
    ratios: dict[str, list[float]] = {"defaults_over_config": [], "worker_over_in_process": [], "singles_over_chunk": []}
    for _ in range(PAIRS):
        default_cpu = defaults.submit(_in_worker, supply.tasks(1)[0], pure=False).result()
        configured_cpu = configured.submit(_in_worker, supply.tasks(1)[0], pure=False).result()
        started = time.thread_time()
        assert execute(supply.tasks(1)[0]).error is None
        in_process = time.thread_time() - started
        ratios["defaults_over_config"].append(default_cpu / configured_cpu)
        ratios["worker_over_in_process"].append(configured_cpu / in_process)
        tasks = supply.tasks(4)
        before = _cpu_of_all()
        configured.gather([configured.submit(execute_chunk, (task,), pure=False) for task in tasks])
        singles = _cpu_of_all() - before
        tasks = supply.tasks(4)
        before = _cpu_of_all()
        configured.gather(configured.submit(execute_chunk, tuple(tasks), pure=False))
        ratios["singles_over_chunk"].append(singles / (_cpu_of_all() - before))
    return ratios


def test_dask_worker_cost(benchmark):
    import dask
    from distributed import Client, LocalCluster

    from furuta_bench.core.numeric_env import pinned_variables
    from furuta_bench.execution.sweeps.executors import local_dask_cluster

    supply = Episodes()
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        plain = LocalCluster(
            n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None, env=pinned_variables(), silence_logs=40
        )
    with plain, local_dask_cluster(1) as tuned, Client(plain) as defaults, Client(tuned) as configured:
        for client in (defaults, configured):
            client.submit(execute, supply.tasks(1)[0], pure=False).result()  # warm: imports, compiled model
        ratios = _pairs(defaults, configured, supply)
    summary = {
        key: {"median": float(np.median(v)), "p99": float(np.percentile(v, 99)), "min": float(np.min(v)), "pairs": v} for key, v in ratios.items()
    }
    for key, v in summary.items():
        print(f"{key}: median {v['median']:.3f} (min {v['min']:.3f}, p99 {v['p99']:.3f}) over {PAIRS} pairs", flush=True)
    benchmark.extra_info.update(summary)
    benchmark.pedantic(lambda: None, rounds=1, iterations=1)  # the numbers are in extra_info
    assert all(np.isfinite(r) and r > 0 for v in ratios.values() for r in v)
