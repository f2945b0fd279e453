"""What several subcommands' parsers share."""

from __future__ import annotations

import argparse

__all__ = ["SET_HELP", "add_set"]

SET_HELP = (
    "change a setting (repeatable): KEY changes the true plant only (mp=0.0264); prior.KEY the "
    "controller's model; ctrl.NAME a controller option; sensor.X, actuator.X, success.X, duration, "
    "control_period, tracked_limit, arm_trip the scenario"
)
"""The help of ``--set`` on ``run`` and ``suite`` (``suite`` adds how ``ctrl.X`` is routed)."""


def add_set(parser: argparse.ArgumentParser, help_text: str) -> None:
    """``--set KEY=VALUE`` (repeatable), parsed by :func:`furuta_bench.core.set_arguments.parse_set_arguments`."""
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help=help_text)
