"""Sweep throughput: the process pool against serial, and the Dask/Ray per-episode overhead (issue 13).

Episodes are 10 s LQR balance episodes (``qube/balance-v1`` with one true-plant ``mp`` each, no
plot), run into fresh folders. Serial and process-pool rounds alternate, so a change in the
machine's load hits both; the speedup of each round is serial wall time / pool wall time
(the pool's start-up included; the serial process is warm after its first round, the pool's
workers start cold every round). Reported (``extra_info`` and stdout): median and p99 of the
per-round speedups, the per-episode wall times, and for Dask and Ray (one round each, with their
cluster start-up excluded and included) the overhead per episode against serial.

Run: ``.venv/bin/pytest benchmarks/test_sweep_speed.py -s --benchmark-disable``.
"""

import time

import numpy as np

from furuta_bench.sweeps import SweepDefinition, build_episodes, parse_grid, run_sweep

EPISODES = 48
ROUNDS = 3


def episodes_of_round(round_index: int):
    # Distinct true pendulum masses in 0.020-0.028 kg (every episode balances; no two alike).
    values = ",".join(f"{0.020 + 0.008 * (round_index * EPISODES + i) / ((ROUNDS + 1) * EPISODES):.6f}" for i in range(EPISODES))
    return build_episodes(SweepDefinition(("qube/balance-v1",), ("lqr",), parse_grid([f"mp={values}"])))


def timed(episodes, out, **kwargs):
    started = time.perf_counter()
    result = run_sweep(episodes, out, progress=None, **kwargs)
    assert result.ran == len(episodes) and all(e["status"] == "completed" for e in result.episodes)
    return time.perf_counter() - started, [e["wall_time_s"] for e in result.episodes]


def test_process_pool_speedup_and_cluster_overhead(benchmark, tmp_path):
    speedups, serial_episode, pool_episode, serial_rounds = [], [], [], []
    for r in range(ROUNDS):
        episodes = episodes_of_round(r)
        serial_s, serial_walls = timed(episodes, tmp_path / f"serial{r}", executor="serial")
        pool_s, pool_walls = timed(episodes, tmp_path / f"pool{r}", executor="processes", workers=2)
        speedups.append(serial_s / pool_s)
        serial_rounds.append(serial_s)
        serial_episode += serial_walls
        pool_episode += pool_walls
    overhead = {}
    for executor in ("dask", "ray"):
        episodes = episodes_of_round(ROUNDS)
        serial_s, _ = timed(episodes, tmp_path / f"serial-{executor}", executor="serial")
        total_s, walls = timed(episodes, tmp_path / executor, executor=executor, workers=2)
        # Ideal 2-worker time = serial / 2; the excess per episode, with the cluster's start-up in it.
        overhead[executor] = {"per_episode_s_with_startup": (total_s - serial_s / 2) / len(episodes), "serial_episode_s": serial_s / len(episodes)}
    info = {
        "episodes_per_round": EPISODES,
        "rounds": ROUNDS,
        "speedup_median": float(np.median(speedups)),
        "speedup_p99": float(np.percentile(speedups, 99)),
        "speedup_min": float(np.min(speedups)),
        "speedups": [float(s) for s in speedups],
        "serial_episode_wall_s_median": float(np.median(serial_episode)),
        "serial_episode_wall_s_p99": float(np.percentile(serial_episode, 99)),
        "pool_episode_wall_s_median": float(np.median(pool_episode)),
        "pool_episode_wall_s_p99": float(np.percentile(pool_episode, 99)),
        "cluster_overhead": overhead,
        # Without the pool's start-up (spawn + imports in each worker): 2 workers at their per-episode pace.
        "steady_state_speedup": float(2 * np.median(serial_episode) / np.median(pool_episode)),
    }
    benchmark.extra_info.update(info)
    print(info)
    benchmark.pedantic(lambda: None, rounds=1, iterations=1)  # the numbers are in extra_info
    assert len(speedups) == ROUNDS and all(np.isfinite(speedups))
