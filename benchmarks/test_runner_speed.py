"""Cost of the closed loop against a bare mj_step loop on the same model.

Run:  pytest benchmarks/test_runner_speed.py --benchmark-columns=min,median,mean,max,rounds
Compare the two medians of one run (the machine is shared: ratios, not absolute times).
Target: runner <= 1.3x the bare loop for an LQR episode (10 s at 10 ms control, 1 ms RK4).
"""

import mujoco
import pytest
from furuta_controllers.lqr import make_lqr

from furuta_bench.plant import MujocoPlant
from furuta_bench.runner import run
from furuta_bench.scenarios import get_scenario

SCENARIO = get_scenario("qube/balance-v1")


def bare_loop(plant: MujocoPlant, n_ticks: int, n_sub: int) -> None:
    plant.reset(SCENARIO.initial_state)
    for _ in range(n_ticks):
        plant.data.ctrl[0] = 0.0
        mujoco.mj_step(plant.model, plant.data, nstep=n_sub)


@pytest.mark.benchmark(group="episode: 10 s simulated, 10 ms control, 1 ms RK4")
def test_bare_mj_step_loop(benchmark):
    plant = MujocoPlant("qube")
    benchmark.pedantic(bare_loop, args=(plant, 1000, 10), rounds=20, warmup_rounds=2)


@pytest.mark.benchmark(group="episode: 10 s simulated, 10 ms control, 1 ms RK4")
def test_runner_lqr_episode(benchmark):
    trajectory = benchmark.pedantic(run, args=(SCENARIO, make_lqr, 0), rounds=20, warmup_rounds=2)
    assert trajectory.status == "completed"
