"""NXT: cost of the closed loop against a bare mj_step loop on the same contact model.

Run:  pytest benchmarks/test_nxt_speed.py --benchmark-columns=min,median,mean,max,rounds
Compare the medians of one run (the machine is shared: ratios, not absolute times).
Target (issue 12): runner <= 1.3x the bare loop for a 10 s servo-LQR episode (4 ms control,
1 ms RK4, two wheel contacts). docs/nxt.md has the measured numbers.
"""

import mujoco
import pytest
from furuta_controllers.nxt.servo_lqr import make_nxt_servo_lqr

from furuta_bench.plant import MujocoPlant
from furuta_bench.runner import run
from furuta_bench.scenarios import get_scenario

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


@pytest.mark.benchmark(group=GROUP)
def test_nxt_bare_mj_step_loop(benchmark):
    plant = MujocoPlant("nxt")
    benchmark.pedantic(bare_loop, args=(plant, 2500, 4), rounds=10, warmup_rounds=1)


@pytest.mark.benchmark(group=GROUP)
def test_nxt_runner_servo_lqr_episode(benchmark):
    trajectory = benchmark.pedantic(run, args=(SCENARIO, make_nxt_servo_lqr, 0), rounds=10, warmup_rounds=1)
    assert trajectory.status == "completed"


@pytest.mark.benchmark(group=GROUP)
def test_nxt_runner_servo_lqr_gyro_integration_episode(benchmark):
    """The same LQR with the firmware's cheap gyro-integration estimate: the runner's own overhead."""
    trajectory = benchmark.pedantic(
        run, args=(SCENARIO, make_nxt_servo_lqr, 0), kwargs={"controller_options": {"estimator": "document"}}, rounds=10, warmup_rounds=1
    )
    assert trajectory.status == "completed"
