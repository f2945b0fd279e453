"""Sweep throughput: the process pool against serial, its start-up, and the Dask/Ray per-episode overhead (issue 13).

Episodes are 10 s LQR balance episodes (``qube/balance-v1`` with one true-plant ``mp`` each, no
plot), run into fresh folders, never two alike. Serial and 2-worker process-pool rounds alternate
in one run, so a change in the machine's load hits both; each round has enough episodes (192 by
default) that the pool's start-up (spawn + imports in each worker) is a small part of it. Measured
per round:

* the speedup ``serial wall / pool wall``, the pool's start-up included (the serial process is
  warm after the first round, the pool's workers start cold every round);
* the steady-state speedup: episodes per second between the 4th and the last finished episode
  (read from the progress stream's timestamps), pool over serial: the pool's start-up excluded,
  everything else (worker IPC, the client's commits) included;
* the pool's start-up: time to its first finished chunk minus that chunk's episodes run serially;
* the ceiling: two independent warm processes running episodes through ``work.execute`` during
  the same 8 s window (no pool, no IPC, no client; the sum of their rates) against one alone; the
  pool's steady state over it is the share of what this machine allows for two simulations at
  once that the pool reaches;
* CPU seconds per episode: serial (the process) and pool (client + workers, from ``getrusage``);
  on a loaded machine the wall-time ratios fall with the share of the cores the run gets, the
  CPU per episode does not;
* the 1-minute load average before and after the round (other sessions share the machine).

Dask and Ray: the per-episode overhead of the executor, ``(executor wall - serial wall / W) / N``,
as a fraction of the serial episode, for W = 1 and W = 2 workers. The cluster is started and
warmed before the clock (every worker has run an episode: imports and compiled models loaded, as
on a cluster that serves many sweeps), so the number is the executor's own per-episode cost
(scheduling, pickling, the result's transfer) plus, for W = 2, what two simulations at once cost
this VM (the same cost the process pool pays: compare with its steady state). Serial and executor
rounds alternate, ``FURUTA_CLUSTER_ROUNDS`` of them (4) per executor and worker count.
``FURUTA_SWEEP_EPISODES`` (192), ``FURUTA_SWEEP_ROUNDS`` (3) and ``FURUTA_CLUSTER_EPISODES`` (48)
change the sizes (``FURUTA_CLUSTER_ROUNDS=0``: the pool only).

Run: ``.venv/bin/pytest benchmarks/test_sweep_speed.py -s --benchmark-disable``.
"""

import os
import resource
import time

import numpy as np

from furuta_bench.execution.sweeps import SweepDefinition, build_episodes, parse_grid, run_sweep
from furuta_bench.execution.sweeps.executors import chunk_size

EPISODES = int(os.environ.get("FURUTA_SWEEP_EPISODES", "192"))
ROUNDS = int(os.environ.get("FURUTA_SWEEP_ROUNDS", "3"))
CLUSTER_EPISODES = int(os.environ.get("FURUTA_CLUSTER_EPISODES", "48"))
CLUSTER_ROUNDS = int(os.environ.get("FURUTA_CLUSTER_ROUNDS", "4"))
WORKERS = 2
SKIP = 4
"""Finished episodes left out of the steady-state rate (the pool's warm-up)."""


class Masses:
    """Distinct true pendulum masses in 0.020-0.028 kg, handed out in order (every episode balances;
    no two episodes of the run alike, so none is resumed from another round's folder)."""

    STEP = 1e-6

    def __init__(self) -> None:
        self.used = 0

    def episodes(self, count: int):
        values = ",".join(f"{0.020 + self.STEP * (self.used + i):.6f}" for i in range(count))
        self.used += count
        assert 0.020 + self.STEP * self.used <= 0.028
        return build_episodes(SweepDefinition(("qube/balance-v1",), ("lqr",), parse_grid([f"mp={values}"])))


class Clock:
    """A progress stream that keeps the time of every finished episode (one ``[i/N] ...`` line each)."""

    def __init__(self) -> None:
        self.times: list[float] = []

    def write(self, text: str) -> None:
        if text.startswith("["):
            self.times.append(time.perf_counter())

    def flush(self) -> None:
        pass


def cpu_seconds() -> tuple[float, float]:
    """(this process, every other process it started) user + system CPU seconds: the waited-for
    children (a process pool's workers, once shut down) and the live descendants (a Dask cluster's
    nannies and workers, Ray's raylet, GCS and workers), whose CPU the kernel reports only at exit."""
    import psutil  # a dependency of distributed, which this benchmark needs anyway

    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    live = 0.0
    for process in psutil.Process().children(recursive=True):
        try:
            times = process.cpu_times()
        except psutil.Error:  # ended meanwhile: counted in RUSAGE_CHILDREN once waited for
            continue
        live += times.user + times.system
    return own.ru_utime + own.ru_stime, children.ru_utime + children.ru_stime + live


def timed(episodes, out, **kwargs) -> dict:
    clock = Clock()
    load_before = os.getloadavg()[0]
    cpu_before = cpu_seconds()
    started = time.perf_counter()
    result = run_sweep(episodes, out, progress=clock, **kwargs)
    wall = time.perf_counter() - started
    cpu_after = cpu_seconds()
    assert result.ran == len(episodes) and all(e["status"] == "completed" for e in result.episodes)
    times = clock.times
    assert len(times) == len(episodes)
    return {
        "wall_s": wall,
        "first_s": times[0] - started,
        "steady_rate": (len(times) - 1 - SKIP) / (times[-1] - times[SKIP]) if len(times) > SKIP + 1 else float("nan"),
        "cpu_per_episode_s": (cpu_after[0] - cpu_before[0] + cpu_after[1] - cpu_before[1]) / len(episodes),
        "client_cpu_per_episode_s": (cpu_after[0] - cpu_before[0]) / len(episodes),
        "episode_walls": [e["wall_time_s"] for e in result.episodes],
        "load": (load_before, os.getloadavg()[0]),
    }


CEILING_SECONDS = float(os.environ.get("FURUTA_CEILING_SECONDS", "8"))
CEILING_MAX_EPISODES = 400
"""Masses reserved per ceiling process (more than it can run in the window)."""

INDEPENDENT = (
    """
import json, sys, time
from furuta_bench.execution.sweeps import SweepDefinition, build_episodes, parse_grid
from furuta_bench.execution.sweeps.work import Task, execute
first, count, window = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
values = ",".join(f"{0.020 + %r * (first + i):.6f}" for i in range(count))
episodes = build_episodes(SweepDefinition(("qube/balance-v1",), ("lqr",), parse_grid([f"mp={values}"])))
execute(Task(0, episodes[0]))  # imports, compiled model: warm, as a pool worker after its first episode
print("ready", flush=True)
sys.stdin.readline()  # wait until every process is warm
started = time.perf_counter()
done = 0
for i, episode in enumerate(episodes[1:]):
    assert execute(Task(i, episode)).error is None
    done += 1
    if time.perf_counter() - started >= window:
        break
print(json.dumps({"episodes": done, "seconds": time.perf_counter() - started}), flush=True)
"""
    % Masses.STEP
)


def independent_rate(masses: Masses, processes: int) -> float:
    """Episodes per second of ``processes`` independent warm Python processes running episodes
    through ``work.execute`` during the same window of :data:`CEILING_SECONDS` (no pool, no IPC, no
    client writing results): the sum of their rates. One process gives the machine's serial rate,
    two its ceiling for two simulations at once (a window, not a count, so that a process slowed by
    the other's neighbour is weighed by what it did, as a pool's dynamic chunks weigh it)."""
    import json
    import subprocess
    import sys

    children = []
    for _ in range(processes):
        first = masses.used
        masses.used += CEILING_MAX_EPISODES
        assert 0.020 + Masses.STEP * masses.used <= 0.028
        command = [sys.executable, "-c", INDEPENDENT, str(first), str(CEILING_MAX_EPISODES), str(CEILING_SECONDS)]
        children.append(subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True))
    try:
        for child in children:  # wait until every child is warm, then start them together
            assert child.stdout.readline().strip() == "ready"
        for child in children:
            child.stdin.write("go\n")
            child.stdin.flush()
        reports = [json.loads(child.communicate(timeout=1200)[0].strip().splitlines()[-1]) for child in children]
    finally:
        for child in children:
            if child.poll() is None:
                child.kill()
    assert all(child.returncode == 0 for child in children)
    assert all(r["episodes"] < CEILING_MAX_EPISODES - 1 for r in reports)  # the window ended the loop, not the masses
    return sum(r["episodes"] / r["seconds"] for r in reports)


def summary(values) -> dict:
    return {"median": float(np.median(values)), "p99": float(np.percentile(values, 99)), "min": float(np.min(values))}


def test_process_pool_speedup_and_cluster_overhead(benchmark, tmp_path):
    masses = Masses()
    rounds = []
    for r in range(ROUNDS):
        episodes = masses.episodes(EPISODES)
        serial = timed(episodes, tmp_path / f"serial{r}", executor="serial")
        pool = timed(episodes, tmp_path / f"pool{r}", executor="processes", workers=WORKERS)
        ceiling = independent_rate(masses, WORKERS) / independent_rate(masses, 1)
        row = {
            "ceiling": ceiling,
            "steady_speedup_over_ceiling": pool["steady_rate"] / serial["steady_rate"] / ceiling,
            "speedup": serial["wall_s"] / pool["wall_s"],
            "steady_speedup": pool["steady_rate"] / serial["steady_rate"],
            # The first result comes back with the first chunk: its episodes are not start-up.
            "pool_startup_s": pool["first_s"] - chunk_size(len(episodes), WORKERS) * serial["wall_s"] / len(episodes),
            "serial_cpu_per_episode_s": serial["cpu_per_episode_s"],
            "pool_cpu_per_episode_s": pool["cpu_per_episode_s"],
            "serial_episodes_per_s": len(episodes) / serial["wall_s"],
            "pool_episodes_per_s": len(episodes) / pool["wall_s"],
            "load_1min": [*serial["load"], *pool["load"]],
            "serial_episode_walls": serial["episode_walls"],
            "pool_episode_walls": pool["episode_walls"],
        }
        rounds.append(row)
        print(
            f"round {r}: serial {serial['wall_s']:.1f} s, pool {pool['wall_s']:.1f} s -> {row['speedup']:.2f}x "
            f"(steady state {row['steady_speedup']:.2f}x, pool start-up {row['pool_startup_s']:.1f} s; two independent "
            f"processes {ceiling:.2f}x one); CPU per episode "
            f"serial {row['serial_cpu_per_episode_s'] * 1e3:.0f} ms, pool {row['pool_cpu_per_episode_s'] * 1e3:.0f} ms; "
            f"load {' -> '.join(f'{v:.1f}' for v in row['load_1min'])}",
            flush=True,
        )
    overhead = {}
    for executor in ("dask", "ray") if CLUSTER_ROUNDS > 0 else ():
        for workers in (1, WORKERS):
            with _cluster(executor, workers) as address:
                warm = masses.episodes(2 * workers)
                timed(warm, tmp_path / f"warm-{executor}{workers}", executor=executor, workers=workers, address=address)
                fractions = []
                for r in range(CLUSTER_ROUNDS):
                    serial = timed(masses.episodes(CLUSTER_EPISODES), tmp_path / f"serial-{executor}{workers}-{r}", executor="serial")
                    total = timed(
                        masses.episodes(CLUSTER_EPISODES), tmp_path / f"{executor}{workers}-{r}", executor=executor, workers=workers, address=address
                    )
                    excess = (total["wall_s"] - serial["wall_s"] / workers) / CLUSTER_EPISODES
                    fractions.append(
                        {
                            "per_episode_overhead_s": excess,
                            "serial_episode_s": serial["wall_s"] / CLUSTER_EPISODES,
                            "overhead_fraction_of_serial_episode": excess / (serial["wall_s"] / CLUSTER_EPISODES),
                            "steady_speedup": total["steady_rate"] / serial["steady_rate"],
                            "serial_cpu_per_episode_s": serial["cpu_per_episode_s"],
                            "cpu_per_episode_s": total["cpu_per_episode_s"],
                            "client_cpu_per_episode_s": total["client_cpu_per_episode_s"],
                            "cpu_overhead_fraction": total["cpu_per_episode_s"] / serial["cpu_per_episode_s"] - 1.0,
                            "load_1min": [*serial["load"], *total["load"]],
                        }
                    )
                    print(f"{executor} {workers} worker(s), round {r}: {fractions[-1]}", flush=True)
            overhead[f"{executor}_{workers}"] = {
                "overhead_fraction_of_serial_episode": summary([f["overhead_fraction_of_serial_episode"] for f in fractions]),
                "per_episode_overhead_s": summary([f["per_episode_overhead_s"] for f in fractions]),
                "cpu_overhead_fraction": summary([f["cpu_overhead_fraction"] for f in fractions]),
                "rounds": fractions,
            }
    info = {
        "episodes_per_round": EPISODES,
        "rounds": ROUNDS,
        "workers": WORKERS,
        "speedup": summary([r["speedup"] for r in rounds]),
        "steady_speedup": summary([r["steady_speedup"] for r in rounds]),
        "ceiling": summary([r["ceiling"] for r in rounds]),
        "steady_speedup_over_ceiling": summary([r["steady_speedup_over_ceiling"] for r in rounds]),
        "pool_startup_s": summary([r["pool_startup_s"] for r in rounds]),
        "serial_cpu_per_episode_s": summary([r["serial_cpu_per_episode_s"] for r in rounds]),
        "pool_cpu_per_episode_s": summary([r["pool_cpu_per_episode_s"] for r in rounds]),
        "serial_episode_wall_s": summary([w for r in rounds for w in r["serial_episode_walls"]]),
        "pool_episode_wall_s": summary([w for r in rounds for w in r["pool_episode_walls"]]),
        "load_1min": [r["load_1min"] for r in rounds],
        "cluster_overhead": overhead,
    }
    benchmark.extra_info.update(info)
    print({k: v for k, v in info.items() if k != "cluster_overhead"})
    for name, value in overhead.items():
        print(name, "wall overhead, fraction of a serial episode", value["overhead_fraction_of_serial_episode"])
        print(name, "CPU overhead (client + cluster against serial)", value["cpu_overhead_fraction"])
    benchmark.pedantic(lambda: None, rounds=1, iterations=1)  # the numbers are in extra_info
    assert len(rounds) == ROUNDS and all(np.isfinite(r["speedup"]) and r["steady_speedup"] > 0 for r in rounds)
    assert all(np.isfinite(f["per_episode_overhead_s"]) for v in overhead.values() for f in v["rounds"])


class _cluster:
    """The executor's own local cluster, started before the clock: a Dask ``LocalCluster`` (its
    scheduler's address) or a local Ray (None: run_sweep joins it)."""

    def __init__(self, executor: str, workers: int) -> None:
        self.executor, self.workers = executor, workers

    def __enter__(self):
        from furuta_bench.execution.sweeps.executors import local_dask_cluster, start_local_ray

        if self.executor == "dask":
            self._context = local_dask_cluster(self.workers)
            return self._context.__enter__().scheduler_address
        start_local_ray(self.workers)
        return None

    def __exit__(self, *exc) -> None:
        if self.executor == "dask":
            self._context.__exit__(None, None, None)
        else:
            import ray

            ray.shutdown()
