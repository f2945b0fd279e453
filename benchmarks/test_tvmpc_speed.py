"""TV-MPC (seed 000) compute time per period, and how it grows with the number of Laguerre terms.

States from a Case B run on srv02/tvmpc-case-b-v1 (the problem is rebuilt at every state:
decomposition, SDRE, Omega and psi, as the controller does). Target: p99 < 2 ms at N_l = 50.
"""

import pytest

from furuta_bench.execution.registry import load_controller
from furuta_bench.sim.runner import controller_context, run
from furuta_bench.sim.scenarios import get_scenario


@pytest.fixture(scope="module")
def case_b_states():
    scenario = get_scenario("srv02/tvmpc-case-b-v1")
    return scenario, run(scenario, load_controller("tvmpc_case_b"), 0).y[::4]


@pytest.mark.benchmark(group="TV-MPC Case B per period")
@pytest.mark.parametrize("n_laguerre", [10, 20, 30, 50])
def test_tvmpc_case_b_step(solve_each_state, case_b_states, n_laguerre):
    scenario, states = case_b_states
    controller = load_controller("tvmpc_case_b")(controller_context(scenario, {"n_laguerre": float(n_laguerre)}))
    solve_each_state(controller, scenario, states)
