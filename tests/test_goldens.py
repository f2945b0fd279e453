"""Scenario versions are enforced: every built-in scenario behaves as its committed golden record.

The records are made by `python benchmarks/make_goldens.py`; see furuta_bench/goldens.py for
what is compared where (bit hashes only on the platform that made them).
"""

import json
import pathlib

import pytest

from furuta_bench.goldens import compare_records, golden_record
from furuta_bench.scenarios import builtin_scenarios

GOLDEN = json.loads((pathlib.Path(__file__).parent / "golden" / "scenarios.json").read_text(encoding="utf-8"))
SCENARIOS = builtin_scenarios()


def test_every_builtin_scenario_has_a_golden_record():
    missing = sorted(set(SCENARIOS) - set(GOLDEN))
    assert not missing, f"no golden record for {missing}: run python benchmarks/make_goldens.py --only-missing"
    assert not sorted(set(GOLDEN) - set(SCENARIOS)), "golden records of scenarios that no longer exist"


@pytest.mark.parametrize("scenario_id", sorted(GOLDEN))
def test_scenario_behaves_as_its_golden_record(scenario_id):
    golden = GOLDEN[scenario_id]
    fresh = golden_record(SCENARIOS[scenario_id], golden["controller"], golden["seed"])
    problems = compare_records(golden, fresh)
    assert not problems, f"{scenario_id} changed behaviour (bump its version instead): " + "; ".join(problems)


def test_a_changed_scenario_is_caught():
    scenario_id = "qube/balance-v1"
    golden = GOLDEN[scenario_id]
    changed = SCENARIOS[scenario_id].with_settings({"mp": 0.03})
    assert compare_records(golden, golden_record(changed, golden["controller"]))
