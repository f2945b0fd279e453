"""``furuta-bench ilc``: iterative learning control trials on the QUBE inertia disk (seed 003 part III)."""

from __future__ import annotations

from furuta_bench.studies import ilc_trials  # imports no contestant code until it runs

__all__ = ["NAME", "ADD_PARSER", "build_parser", "command"]

NAME = "ilc"
ADD_PARSER = dict(
    help="iterative learning control trials on the QUBE inertia disk (seed 003 part III)",
    description="Repeated trials of one reference on the MuJoCo plant; norm-optimal ILC between trials; writes ilc.json, ilc.png and ilc.rrd.",
)
build_parser, command = ilc_trials.build_parser, ilc_trials.command
