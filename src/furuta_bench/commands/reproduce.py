"""``furuta-bench reproduce``: each seed paper's headline numbers on its own model and on MuJoCo, with verdicts."""

from __future__ import annotations

from furuta_bench.studies import reproduce as reproduce_study  # imports no contestant code until it runs

__all__ = ["NAME", "ADD_PARSER", "build_parser", "command"]

NAME = "reproduce"
ADD_PARSER = dict(
    help="each seed paper's headline numbers on its own model and on MuJoCo, with verdicts",
    description="Paper value, paper-model / MuJoCo-with-paper-parameters / cited-MuJoCo columns, tested "
    "explanations and a verdict per row; writes reproduce.json, reproduce.md (or --markdown PATH) and figures/.",
)
build_parser, command = reproduce_study.build_parser, reproduce_study.command
