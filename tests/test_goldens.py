"""Scenario versions are enforced: every built-in scenario behaves as its committed golden records.

The records are made by `python benchmarks/make_goldens.py`; see src/furuta_bench/execution/goldens.py for what
is compared where (every bit in the pinned numeric environment that made them, on any supported CPU).
"""

import json
import pathlib

import numpy as np
import pytest

from furuta_bench.core import numeric_env
from furuta_bench.execution.goldens import ReplayController, compare_records, golden_record, load_voltages, replay_record
from furuta_bench.sim.scenarios import builtin_scenarios

FOLDER = pathlib.Path(__file__).parent / "golden"
SCENARIO_RECORDS = json.loads((FOLDER / "scenarios.json").read_text(encoding="utf-8"))
CONTROLLER_RECORDS = json.loads((FOLDER / "controllers.json").read_text(encoding="utf-8"))
SCENARIOS = builtin_scenarios()


def _voltages(scenario_id: str) -> np.ndarray:
    return load_voltages(FOLDER / "voltages" / SCENARIO_RECORDS[scenario_id]["voltages"])


def test_every_builtin_scenario_has_both_golden_records():
    for records in (SCENARIO_RECORDS, CONTROLLER_RECORDS):
        missing = sorted(set(SCENARIOS) - set(records))
        assert not missing, f"no golden record for {missing}: run python benchmarks/make_goldens.py --only-missing"
        assert not sorted(set(records) - set(SCENARIOS)), "golden records of scenarios that no longer exist"


def test_the_records_were_made_in_the_pinned_environment_this_session_runs():
    """The test session runs pinned (tests/conftest.py), and so did the records: then every bit is compared."""
    here = numeric_env.current()
    assert here["pinned"], numeric_env.summary(here)
    made = {r["numeric_environment"]["id"] for r in (*SCENARIO_RECORDS.values(), *CONTROLLER_RECORDS.values())}
    assert made == {here["id"]}, f"records made in {made}, this session runs {here['id']}: python benchmarks/make_goldens.py"


@pytest.mark.parametrize("scenario_id", sorted(SCENARIO_RECORDS))
def test_scenario_replays_its_voltages_as_recorded(scenario_id):
    golden = SCENARIO_RECORDS[scenario_id]
    fresh = replay_record(SCENARIOS[scenario_id], _voltages(scenario_id), golden["seed"])
    problems = compare_records(golden, fresh)
    assert not problems, f"{scenario_id} changed behaviour (bump its version instead): " + "; ".join(problems)


@pytest.mark.parametrize("scenario_id", sorted(CONTROLLER_RECORDS))
def test_reference_controller_behaves_as_recorded(scenario_id):
    golden = CONTROLLER_RECORDS[scenario_id]
    fresh = golden_record(SCENARIOS[scenario_id], golden["controller"], golden["seed"])
    problems = compare_records(golden, fresh)
    assert not problems, f"{golden['controller']} on {scenario_id} changed behaviour: " + "; ".join(problems)


def test_a_changed_scenario_is_caught():
    scenario_id = "qube/balance-v1"
    changed = SCENARIOS[scenario_id].with_settings({"mp": 0.03})
    assert compare_records(SCENARIO_RECORDS[scenario_id], replay_record(changed, _voltages(scenario_id)))
    assert compare_records(CONTROLLER_RECORDS[scenario_id], golden_record(changed, CONTROLLER_RECORDS[scenario_id]["controller"]))


def test_a_last_bit_change_is_caught_in_the_same_environment():
    """One millivolt more at one tick: the metrics may stay within tolerance, the bits do not."""
    scenario_id = "qube/step-v1"
    voltages = _voltages(scenario_id).copy()
    voltages[len(voltages) // 2] += 1e-3
    assert compare_records(SCENARIO_RECORDS[scenario_id], replay_record(SCENARIOS[scenario_id], voltages))


def test_replay_commands_the_sequence_then_zero():
    replay = ReplayController(np.array([[1.0, -1.0], [2.0, -2.0]]), 2)
    assert [list(replay.step(None, 0.0)) for _ in range(3)] == [[1.0, -1.0], [2.0, -2.0], [0.0, 0.0]]
    replay.reset()
    assert list(replay.step(None, 0.0)) == [1.0, -1.0]
    assert ReplayController(np.array([0.5]), 1).step(None, 0.0) == 0.5
