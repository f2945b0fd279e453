"""``furuta-bench report``: a results folder as static web pages, or two folders compared."""

from __future__ import annotations

from furuta_bench.reporting import leaderboard

__all__ = ["NAME", "ADD_PARSER", "build_parser", "command"]

NAME = "report"
ADD_PARSER = dict(
    help="a robustness, sweep or suite folder as static web pages (DIR/index.html, a page per episode), or two folders compared",
    description=leaderboard.__doc__.split("\n\n")[0],
)
build_parser, command = leaderboard.build_parser, leaderboard.command
