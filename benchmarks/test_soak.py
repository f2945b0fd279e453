"""Memory soak: thousands of episodes in one process must not grow the resident memory.

Issue 16, item 21: a long suite or sweep runs every episode in one process, so a few
kilobytes kept per episode add up (the report measured 120 -> 254 MB over 1,432 episodes).
Here each episode goes through the same path as ``furuta-bench run`` / ``suite`` (controller
from the registry, the fixed-rate loop, metrics, trajectory and metrics files), cycling
through controllers of different families (LQR, observer, PID, condensed MPC on DAQP and
OSQP) on 0.5 s scenarios; every fifth episode also writes its rerun recording (as ``suite``
does by default: rerun-sdk 0.41 leaked 1.3 MB and two threads per recording before
``furuta_bench.outputs.recording`` closed its streams) and every 25th its PNG plot. The resident
set size after a warm-up must stay within +50 MB.

Measured on the 2-core dev machine (shared), episode path with a rerun recording each time:
1,357 KB/episode before the fix, 50 KB/episode after (300 episodes each); without
recordings 0.6 KB/episode.

Run:  pytest benchmarks/test_soak.py -m slow -s            (5,000 episodes; add --soak-episodes=500 for a short run)
RSS is read from psutil when installed, else /proc/self/statm (Linux).
"""

from __future__ import annotations

import gc
import os

import numpy as np
import pytest

from furuta_bench.execution.suite import Episode, run_episode
from furuta_bench.sim.scenarios import get_scenario

WARM_UP_EPISODES = 200
BUDGET_MB = 50.0
DURATION_S = 0.5
# (scenario, controller) in turn: one episode of each per cycle.
ROTATION = (
    ("qube/balance-v1", "lqr"),
    ("qube/balance-v1", "lqr_kalman"),
    ("qube/balance-v1", "pid"),
    ("qube/step-v1", "mpc"),
    ("qube/step-v1", "mpc_osqp"),
)


def resident_mb() -> float:
    """The process's resident set size now, in MiB."""
    try:
        import psutil
    except ImportError:
        with open("/proc/self/statm") as statm:
            return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    return psutil.Process().memory_info().rss / 2**20


@pytest.fixture
def soak_episodes(request) -> int:
    return request.config.getoption("--soak-episodes")


@pytest.mark.slow
def test_resident_memory_stays_flat_over_thousands_of_episodes(soak_episodes, tmp_path):
    assert soak_episodes > WARM_UP_EPISODES, f"--soak-episodes must exceed the {WARM_UP_EPISODES}-episode warm-up"
    scenarios = {sid: get_scenario(sid).with_settings({"duration": DURATION_S}) for sid, _ in ROTATION}
    samples: list[tuple[int, float]] = []
    for k in range(soak_episodes):
        scenario_id, controller = ROTATION[k % len(ROTATION)]
        record, plot = k % len(ROTATION) == 0, k % (5 * len(ROTATION)) == 0
        # A few seeds only, so the folders are reused (the disk use stays bounded).
        episode = Episode(scenarios[scenario_id], controller, seed=k // len(ROTATION) % 3)
        metrics = run_episode(episode, tmp_path, plot=plot, rerun=record)
        assert not record or "rerun" in metrics["outputs"], metrics["output_errors"]
        if k + 1 >= WARM_UP_EPISODES and (k + 1 - WARM_UP_EPISODES) % 100 == 0:
            gc.collect()
            samples.append((k + 1, resident_mb()))
    gc.collect()
    samples.append((soak_episodes, resident_mb()))

    episodes, rss = np.array(samples).T
    baseline = rss[0]
    growth = rss.max() - baseline
    slope_kb = float(np.polyfit(episodes, rss, 1)[0] * 1024) if len(samples) > 2 else float("nan")
    print(
        f"\nsoak: {soak_episodes} episodes, RSS after {WARM_UP_EPISODES}-episode warm-up {baseline:.1f} MB, "
        f"max {rss.max():.1f} MB, end {rss[-1]:.1f} MB (+{growth:.1f} MB; fitted {slope_kb:.2f} KB/episode)"
    )
    assert growth <= BUDGET_MB, f"RSS grew {growth:.1f} MB after warm-up (budget {BUDGET_MB:.0f} MB; {slope_kb:.2f} KB/episode)"
