"""NXT: cost of the closed loop against a bare mj_step loop on the same contact model.

Run:  pytest benchmarks/test_nxt_speed.py --benchmark-columns=min,median,mean,max,rounds
Compare the medians of one run (the machine is shared: ratios, not absolute times).
Target (issue 12): runner <= 1.3x the bare loop for a 10 s servo-LQR episode (4 ms control,
1 ms RK4, two wheel contacts). docs/nxt.md has the measured numbers.

Besides the servo LQR (Kalman filter) and its cheap gyro-integration variant, two rows split the
number: the same episode with the LQR's recorded commands replayed (the runner without the
controller's compute; bit-identical trajectory) and the episode's physics alone (mj_step with the
recorded voltages, no runner). The bare loop balances at rest, where the contact solver needs no
iteration; the episode's robot moves, and its physics alone costs more than the bare loop.
Against that row (a bare mj_step loop of the same motion) the runner meets the 1.3x; against the
robot standing still it does not (docs/nxt.md has both).
"""

import time

import mujoco
import numpy as np
import pytest

from furuta_bench.execution.registry import load_controller
from furuta_bench.sim.plant import MujocoPlant
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import get_scenario

SCENARIO = get_scenario("nxt/balance-v1")
GROUP = "NXT episode: 10 s simulated, 4 ms control, 1 ms RK4, wheel contacts"


def bare_loop(plant: MujocoPlant, n_ticks: int, n_sub: int) -> None:
    # Exactly upright at 0 V the robot stays up (symmetric), so the floor carries the same two
    # wheel contacts as in the balanced episodes; from the scenario's 0.1 rad it would fall and
    # the chassis contacts would make the bare loop the more expensive one.
    plant.reset((0.0,) * 6)
    for _ in range(n_ticks):
        plant.data.ctrl[:] = 0.0
        mujoco.mj_step(plant.model, plant.data, nstep=n_sub)


@pytest.fixture(scope="module")
def recorded():
    """The servo-LQR episode, recorded once."""
    return run(SCENARIO, load_controller("nxt_servo_lqr"), 0)


@pytest.mark.benchmark(group=GROUP)
def test_nxt_bare_mj_step_loop(benchmark):
    plant = MujocoPlant("nxt")
    benchmark.pedantic(bare_loop, args=(plant, 2500, 4), rounds=10, warmup_rounds=1)


@pytest.mark.benchmark(group=GROUP)
def test_nxt_runner_servo_lqr_episode(benchmark):
    trajectory = benchmark.pedantic(run, args=(SCENARIO, load_controller("nxt_servo_lqr"), 0), rounds=10, warmup_rounds=1)
    assert trajectory.status == "completed"


@pytest.mark.benchmark(group=GROUP)
def test_nxt_runner_servo_lqr_gyro_integration_episode(benchmark):
    """The same LQR with the firmware's cheap gyro-integration estimate."""
    trajectory = benchmark.pedantic(
        run,
        args=(SCENARIO, load_controller("nxt_servo_lqr"), 0),
        kwargs={"controller_options": {"estimator": "document"}},
        rounds=10,
        warmup_rounds=1,
    )
    assert trajectory.status == "completed"


@pytest.mark.benchmark(group=GROUP)
def test_nxt_runner_replayed_servo_lqr_commands(benchmark, recorded, replay_of):
    trajectory = benchmark.pedantic(run, args=(SCENARIO, replay_of(recorded.u_cmd), 0), rounds=10, warmup_rounds=1)
    assert np.array_equal(trajectory.x, recorded.x)  # the same episode


@pytest.mark.benchmark(group=GROUP)
def test_nxt_physics_of_the_servo_lqr_episode(benchmark, recorded):
    plant = MujocoPlant("nxt", SCENARIO.true_params())
    volts = list(recorded.u_applied)

    def physics() -> np.ndarray:
        plant.reset(SCENARIO.initial_state)
        for v in volts:
            plant.data.ctrl[:] = v
            mujoco.mj_step(plant.model, plant.data, nstep=4)
        return plant.state()

    assert np.array_equal(benchmark.pedantic(physics, rounds=10, warmup_rounds=1), recorded.x[-1])


@pytest.mark.benchmark(group="NXT runner / bare, paired (alternating, one pair per round)")
def test_nxt_runner_to_bare_ratio_paired(benchmark, replay_of):
    """The ratios on a shared machine: each round times one bare loop, one servo-LQR episode and
    one replayed episode back to back (the order rotating), so a change of load between the rows
    above does not enter the ratios. ``extra_info``: the median of the per-round ratios."""
    plant = MujocoPlant("nxt")
    recorded = run(SCENARIO, load_controller("nxt_servo_lqr"), 0)
    jobs = {
        "bare": lambda: bare_loop(plant, 2500, 4),
        "servo_lqr": lambda: run(SCENARIO, load_controller("nxt_servo_lqr"), 0),
        "replayed": lambda: run(SCENARIO, replay_of(recorded.u_cmd), 0),
    }
    rounds = []

    def one_round(turn: list) -> None:
        names = list(jobs)
        names = names[turn[0] % 3 :] + names[: turn[0] % 3]
        turn[0] += 1
        timings = {}
        for name in names:
            start = time.perf_counter()
            jobs[name]()
            timings[name] = time.perf_counter() - start
        rounds.append(timings)

    benchmark.pedantic(one_round, args=([0],), rounds=9, warmup_rounds=1)
    rounds = rounds[1:]  # the warm-up round
    for name in ("servo_lqr", "replayed"):
        median = float(np.median([r[name] / r["bare"] for r in rounds]))
        benchmark.extra_info[f"{name}_ratio_median"] = median
        print(f"\nNXT {name} / bare, paired over {len(rounds)} rounds: median {median:.3f}")
    assert len(rounds) == 9
