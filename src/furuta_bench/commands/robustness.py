"""``furuta-bench robustness``: RealAIGym-style robustness scores per controller (docs/robustness.md)."""

from __future__ import annotations

from furuta_bench.studies import robustness as robustness_study

__all__ = ["NAME", "ADD_PARSER", "build_parser", "command"]

NAME = "robustness"
ADD_PARSER = dict(
    help="RealAIGym-style robustness scores per controller (docs/robustness.md)",
    description=robustness_study.__doc__.split("\n\n")[0],
)
build_parser, command = robustness_study.build_parser, robustness_study.command
