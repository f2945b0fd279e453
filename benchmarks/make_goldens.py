"""Regenerate tests/golden/scenarios.json: one golden record per built-in scenario.

Run it only when a scenario is added (or a new version of one): an existing scenario id must
never change behaviour, and tests/test_goldens.py fails when it does.

    python benchmarks/make_goldens.py            # all scenarios (about a minute)
    python benchmarks/make_goldens.py --only-missing
    python benchmarks/make_goldens.py --device qube_disk
"""

from __future__ import annotations

import argparse
import json
import pathlib

from furuta_bench.goldens import golden_record
from furuta_bench.scenarios import builtin_scenarios
from furuta_bench.suite import DEFAULT_SUITE

GOLDEN_FILE = pathlib.Path(__file__).resolve().parent.parent / "tests" / "golden" / "scenarios.json"


def reference_controller(scenario_id: str, device) -> str:
    """The suite's first controller for the scenario, else the device's reference controller."""
    for sid, controller in DEFAULT_SUITE:
        if sid == scenario_id:
            return controller
    return device.reference_controller


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only-missing", action="store_true", help="keep existing records, add the missing ones")
    parser.add_argument("--device", action="append", default=None, help="only this device's scenarios (repeatable)")
    args = parser.parse_args()
    records = json.loads(GOLDEN_FILE.read_text(encoding="utf-8")) if GOLDEN_FILE.exists() else {}
    for scenario_id, scenario in builtin_scenarios().items():
        if (args.only_missing and scenario_id in records) or (args.device and scenario.plant not in args.device):
            continue
        records[scenario_id] = golden_record(scenario, reference_controller(scenario_id, scenario.device))
        print(scenario_id, records[scenario_id]["controller"], records[scenario_id]["metrics"]["status"], flush=True)
    GOLDEN_FILE.parent.mkdir(parents=True, exist_ok=True)
    GOLDEN_FILE.write_text(json.dumps(dict(sorted(records.items())), indent=1) + "\n", encoding="utf-8")
    print(f"wrote {GOLDEN_FILE}")


if __name__ == "__main__":
    main()
