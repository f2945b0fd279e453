"""One MPC solve (``controller.step``) per round, at states taken from a closed-loop run.

The problem is built outside the timed part; consecutive rounds see consecutive closed-loop
states, so warm starts see real state changes. QUBE upright model, Ts = 10 ms, |V| <= 10 V,
|theta| <= pi/2, states from an LQR run of qube/disturbance-v1 (flicks and voltage pulses,
2000 states). Each benchmark records p99 and the number of unsolved QPs in ``extra_info``;
``python benchmarks/summarize.py RESULTS.json`` prints the median / p99 / max table. The timing
loop is the ``solve_each_state`` fixture of ``benchmarks/conftest.py`` (shared with TV-MPC).

Run:  pytest benchmarks/test_mpc_speed.py --benchmark-json=benchmarks/results/<machine>/mpc.json
"""

import pytest

from furuta_bench.execution.registry import load_controller
from furuta_bench.sim.runner import controller_context, run
from furuta_bench.sim.scenarios import get_scenario


@pytest.fixture(scope="module")
def states_10ms():
    scenario = get_scenario("qube/disturbance-v1")
    return scenario, run(scenario, load_controller("lqr"), 0).y


@pytest.fixture(scope="module")
def states_20ms():
    scenario = get_scenario("qube/seed001-v1")
    return scenario, run(scenario, load_controller("lifted_mpc"), 0).y


@pytest.mark.benchmark(group="constrained MPC, DAQP, condensed")
@pytest.mark.parametrize("warm", [1.0, 0.0], ids=["warm", "cold"])
@pytest.mark.parametrize("horizon", [10, 20, 40, 80])
def test_constrained_mpc_daqp(solve_each_state, states_10ms, horizon, warm):
    scenario, states = states_10ms
    controller = load_controller("mpc")(controller_context(scenario, {"horizon": float(horizon), "warm_start": warm}))
    info = solve_each_state(controller, scenario, states)
    assert info["unsolved"] == 0


@pytest.mark.benchmark(group="constrained MPC, OSQP, condensed")
@pytest.mark.parametrize("warm", [1.0, 0.0], ids=["warm", "cold"])
@pytest.mark.parametrize("horizon", [10, 20, 40, 80])
def test_constrained_mpc_osqp_condensed(solve_each_state, states_10ms, horizon, warm):
    scenario, states = states_10ms
    controller = load_controller("mpc_osqp")(controller_context(scenario, {"horizon": float(horizon), "warm_start": warm}))
    solve_each_state(controller, scenario, states)


@pytest.mark.benchmark(group="constrained MPC, OSQP, sparse")
@pytest.mark.parametrize("horizon", [20, 40])
def test_constrained_mpc_osqp_sparse(solve_each_state, states_10ms, horizon):
    scenario, states = states_10ms
    controller = load_controller("mpc_osqp_sparse")(controller_context(scenario, {"horizon": float(horizon)}))
    solve_each_state(controller, scenario, states[:1000])


@pytest.mark.benchmark(group="seed 001 lifted MPC (T = 20 ms, N = 50)")
@pytest.mark.parametrize("name", ["lifted_mpc", "lifted_mpc_integral", "lifted_mpc_compensated"])
def test_lifted_mpc(solve_each_state, states_20ms, name):
    scenario, states = states_20ms
    controller = load_controller(name)(controller_context(scenario))
    solve_each_state(controller, scenario, states)


@pytest.mark.benchmark(group="nonlinear MPC (RTI: one Gauss-Newton step + DAQP; IPOPT: converged)")
@pytest.mark.parametrize(("name", "horizon", "count"), [("nmpc", 20, 2000), ("nmpc", 40, 1000), ("nmpc_ipopt", 20, 300)])
def test_nonlinear_mpc(solve_each_state, states_10ms, name, horizon, count):
    pytest.importorskip("casadi")
    scenario, states = states_10ms
    controller = load_controller(name)(controller_context(scenario, {"horizon": float(horizon)}))
    solve_each_state(controller, scenario, states[:count])
