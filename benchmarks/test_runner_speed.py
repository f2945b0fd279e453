"""Cost of the closed loop against a bare mj_step loop on the same model.

Run:  pytest benchmarks/test_runner_speed.py --benchmark-columns=min,median,mean,max,rounds
Compare the medians of one run (the machine is shared: ratios, not absolute times).
Target: runner <= 1.3x the bare loop for an LQR episode (10 s at 10 ms control, 1 ms RK4).

Two more rows split the runner's number honestly: the same episode with the LQR's recorded
commands replayed (the runner without the controller's compute; bit-identical trajectory), and
the episode's physics alone (mj_step with the recorded voltages, no runner): the bare loop holds
the pendulum still at 0 V, the episode moves it.
"""

import time

import mujoco
import numpy as np
import pytest

from furuta_bench.execution.registry import load_controller
from furuta_bench.sim.plant import MujocoPlant
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import get_scenario

SCENARIO = get_scenario("qube/balance-v1")
GROUP = "episode: 10 s simulated, 10 ms control, 1 ms RK4"


def bare_loop(plant: MujocoPlant, n_ticks: int, n_sub: int) -> None:
    plant.reset(SCENARIO.initial_state)
    for _ in range(n_ticks):
        plant.data.ctrl[0] = 0.0
        mujoco.mj_step(plant.model, plant.data, nstep=n_sub)


@pytest.fixture(scope="module")
def recorded():
    """The LQR episode, recorded once."""
    return run(SCENARIO, load_controller("lqr"), 0)


@pytest.mark.benchmark(group=GROUP)
def test_bare_mj_step_loop(benchmark):
    plant = MujocoPlant("qube")
    benchmark.pedantic(bare_loop, args=(plant, 1000, 10), rounds=20, warmup_rounds=2)


@pytest.mark.benchmark(group=GROUP)
def test_runner_lqr_episode(benchmark):
    trajectory = benchmark.pedantic(run, args=(SCENARIO, load_controller("lqr"), 0), rounds=20, warmup_rounds=2)
    assert trajectory.status == "completed"


@pytest.mark.benchmark(group=GROUP)
def test_runner_replayed_lqr_commands(benchmark, recorded, replay_of):
    trajectory = benchmark.pedantic(run, args=(SCENARIO, replay_of(recorded.u_cmd), 0), rounds=20, warmup_rounds=2)
    assert np.array_equal(trajectory.x, recorded.x)  # the same episode


@pytest.mark.benchmark(group=GROUP)
def test_physics_of_the_lqr_episode(benchmark, recorded):
    plant = MujocoPlant("qube", SCENARIO.true_params())
    volts = recorded.u_applied.tolist()

    def physics() -> np.ndarray:
        plant.reset(SCENARIO.initial_state)
        for v in volts:
            plant.data.ctrl[0] = v
            mujoco.mj_step(plant.model, plant.data, nstep=10)
        return plant.state()

    assert np.array_equal(benchmark.pedantic(physics, rounds=20, warmup_rounds=2), recorded.x[-1])


@pytest.mark.benchmark(group="runner / bare, paired (alternating, one pair per round)")
def test_runner_to_bare_ratio_paired(benchmark):
    """The ratio on a shared machine: each round times one bare loop and one runner episode back
    to back (alternating which goes first), so a change of load between the rows above does not
    enter the ratio. ``extra_info``: the median and quartiles of the per-round ratios."""
    plant = MujocoPlant("qube")
    ratios = []

    def one_pair(first_bare: list) -> None:
        timings = {}
        for name in ("bare", "runner") if first_bare[0] else ("runner", "bare"):
            start = time.perf_counter()
            if name == "bare":
                bare_loop(plant, 1000, 10)
            else:
                assert run(SCENARIO, load_controller("lqr"), 0).status == "completed"
            timings[name] = time.perf_counter() - start
        first_bare[0] = not first_bare[0]
        ratios.append(timings["runner"] / timings["bare"])

    benchmark.pedantic(one_pair, args=([True],), rounds=20, warmup_rounds=1)
    ratios = ratios[1:]  # the warm-up pair
    quartiles = np.percentile(ratios, [25, 50, 75])
    benchmark.extra_info.update(ratio_median=float(quartiles[1]), ratio_q1=float(quartiles[0]), ratio_q3=float(quartiles[2]))
    print(f"\nQUBE runner / bare, paired over {len(ratios)} rounds: median {quartiles[1]:.3f} (quartiles {quartiles[0]:.3f}-{quartiles[2]:.3f})")
    assert len(ratios) == 20
