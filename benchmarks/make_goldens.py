"""Regenerate the golden records (tests/golden/): a scenario record and a controller record per built-in scenario.

Run it when a scenario is added (or a new version of one), or when the pinned numeric environment
changes (docs/determinism.md): an existing scenario id must never change behaviour, and
tests/test_goldens.py fails when it does. A scenario's voltage sequence (tests/golden/voltages/) is
made once, from its reference controller's commands, and then kept: ``--new-voltages`` remakes it.

    python benchmarks/make_goldens.py            # all scenarios (about two minutes)
    python benchmarks/make_goldens.py --only-missing
    python benchmarks/make_goldens.py --device qube_disk
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

from furuta_bench.core import numeric_env
from furuta_bench.execution.goldens import golden_record, load_voltages, quantised_voltages, replay_record
from furuta_bench.execution.registry import load_controller
from furuta_bench.execution.suite import DEFAULT_SUITE
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import builtin_scenarios

GOLDEN = pathlib.Path(__file__).resolve().parent.parent / "tests" / "golden"
SCENARIO_FILE, CONTROLLER_FILE, VOLTAGES = GOLDEN / "scenarios.json", GOLDEN / "controllers.json", GOLDEN / "voltages"


def reference_controller(scenario_id: str, device) -> str:
    """The suite's first controller for the scenario, else the device's reference controller."""
    for sid, controller in DEFAULT_SUITE:
        if sid == scenario_id:
            return controller
    return device.reference_controller


def voltage_file(scenario_id: str) -> pathlib.Path:
    return VOLTAGES / (scenario_id.replace("/", "__") + ".npz")


def _read(path: pathlib.Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8")) if path.exists() else {}


def _write(path: pathlib.Path, records: dict) -> None:
    path.write_text(json.dumps(dict(sorted(records.items())), indent=1) + "\n", encoding="utf-8")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only-missing", action="store_true", help="keep existing records, add the missing ones")
    parser.add_argument("--device", action="append", default=None, help="only this device's scenarios (repeatable)")
    parser.add_argument("--new-voltages", action="store_true", help="remake the voltage sequences from the reference controllers")
    args = parser.parse_args()
    env = numeric_env.current()
    if not env["pinned"]:
        sys.exit(f"make_goldens: not in the pinned numeric environment ({numeric_env.summary(env)}): records would hold one machine's bits")
    import numpy as np

    scenarios, controllers = _read(SCENARIO_FILE), _read(CONTROLLER_FILE)
    VOLTAGES.mkdir(parents=True, exist_ok=True)
    for scenario_id, scenario in builtin_scenarios().items():
        if (args.only_missing and scenario_id in scenarios and scenario_id in controllers) or (args.device and scenario.plant not in args.device):
            continue
        name = reference_controller(scenario_id, scenario.device)
        path = voltage_file(scenario_id)
        if args.new_voltages or not path.exists():
            trajectory = run(scenario, load_controller(name), 0, controller_name=name)
            np.savez_compressed(path, millivolts=quantised_voltages(trajectory.u_cmd))
        scenarios[scenario_id] = {**replay_record(scenario, load_voltages(path)), "voltages": path.name, "voltages_from": name}
        controllers[scenario_id] = golden_record(scenario, name)
        print(scenario_id, name, scenarios[scenario_id]["metrics"]["status"], controllers[scenario_id]["metrics"]["status"], flush=True)
    _write(SCENARIO_FILE, scenarios)
    _write(CONTROLLER_FILE, controllers)
    print(f"wrote {SCENARIO_FILE}, {CONTROLLER_FILE} and {VOLTAGES}/ in {numeric_env.summary(env)}")


if __name__ == "__main__":
    main()
