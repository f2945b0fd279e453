"""``furuta-bench list``: the plants, the controllers (or one controller's options) and the scenarios."""

from __future__ import annotations

import argparse
import dataclasses

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices import all_devices

__all__ = ["NAME", "ADD_PARSER", "build_parser", "command"]

NAME = "list"
ADD_PARSER = dict(help="list plants, controllers and scenarios")
"""The subcommand's name, help and description in the CLI's table."""


def build_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """``--controller NAME`` (or ``FILE.py[:NAME]``, ``MODULE:NAME``) describes controllers instead of listing everything."""
    parser.add_argument(
        "--controller",
        default=None,
        metavar="NAME",
        help="describe a controller's options (types, defaults, docs): a registered NAME, FILE.py (all it declares), FILE.py:NAME or MODULE:NAME",
    )
    parser.add_argument(
        "--settings",
        default=None,
        metavar="SCENARIO",
        help="every --set key of a scenario (e.g. qube/balance-v1): type, stated range, the scenario's value, meaning",
    )
    return parser


def command(args: argparse.Namespace) -> int:
    """Print the plants, controllers and scenarios (or one controller's typed options); exit 0."""
    from furuta_bench.execution.registry import controller_statuses
    from furuta_bench.sim.scenarios import builtin_scenarios

    if args.controller and args.settings:
        raise ConfigError("list: give --controller or --settings, not both")
    if args.controller:
        return describe_controller(args.controller)
    if args.settings:
        return describe_scenario_settings(args.settings)
    print("plants:")
    for name, device in all_devices().items():
        print(f"  {name:10s} {device.describe()}")
    print("controllers (options: furuta-bench list --controller NAME):")
    for name, status in controller_statuses().items():
        if status.error is not None:
            print(f"  {name:22s} BROKEN: {status.error}")
            continue
        doc = (status.factory.__doc__ or "").strip().splitlines()
        print(f"  {name:22s} {doc[0] if doc else ''}")
    print("scenarios (--seed changes only those marked 'seeded': the others have no noise):")
    for name, scenario in builtin_scenarios().items():
        seeded = " [seeded]" if getattr(scenario.sensor, "angle_noise_std", 0.0) or _has_noise(scenario.sensor) else ""
        print(f"  {name:28s} {scenario.description}{seeded}")
    return 0


def _has_noise(sensor) -> bool:
    """Whether a sensor spec draws random numbers (any field named *noise* or *std* above 0)."""
    return any(
        ("noise" in f.name or f.name.endswith("_std")) and isinstance(getattr(sensor, f.name), (int, float)) and getattr(sensor, f.name) > 0
        for f in dataclasses.fields(sensor)
    )


def describe_scenario_settings(scenario_name: str) -> int:
    """Every ``--set`` key of one scenario, from the declarations that check them (exit 0)."""
    from furuta_bench.core.caps import COUNT_CAPS
    from furuta_bench.core.options import format_options
    from furuta_bench.sim.scenarios import get_scenario
    from furuta_bench.sim.settings import describe_keys

    scenario = get_scenario(scenario_name)
    print(f"{scenario.id}: --set KEY=VALUE keys (prior.NAME: a parameter in the controller's model; ctrl.NAME: list --controller NAME)")
    infos = [dataclasses.replace(info, name=key) for key, info in describe_keys(scenario)]
    print(format_options(infos, prefix="", default_word="value"))
    print("count caps (one command): " + ", ".join(f"{what} {cap:,}" for what, cap in COUNT_CAPS.items()))
    return 0


def describe_controller(name: str) -> int:
    """Print each controller ``name`` names; a file's or module's declarations come from a child process (its code never runs here)."""
    from furuta_bench.core.options import format_options
    from furuta_bench.execution.declarations import controller_declarations

    declarations = controller_declarations(name)
    for declaration in declarations:
        label = name if len(declarations) == 1 and ":" in name else declaration.name
        print(f"{label}: {declaration.summary or '(no description)'}")
        print(f"  supports: {declaration.supports.describe()}")
        if declaration.options is None:
            print("  options: not declared (the factory checks --set ctrl.X itself)")
        else:
            print(format_options(list(declaration.options)) if declaration.options else "  no options")
    return 0
