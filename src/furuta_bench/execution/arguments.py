"""Command-line arguments shared by every command that runs or compares episodes (sweep, robustness, suite, report).

They live with the executors and the result folders they configure, so a command, a study's own parser or a
report page builds them without importing another command.
"""

from __future__ import annotations

import argparse

__all__ = ["add_executor_arguments", "add_mixed_environment_argument", "add_break_lock_argument", "add_time_limit_argument"]


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    """``--executor``, ``--workers`` (alias ``--jobs``) and ``--address`` (shared with ``robustness``)."""
    from furuta_bench.execution.sweeps.executors import EXECUTORS

    parser.add_argument("--executor", default="processes", choices=EXECUTORS, help="where episodes run (default: a local process pool)")
    parser.add_argument("--workers", "--jobs", type=int, default=None, dest="workers", help="worker processes (default: all cores)")
    parser.add_argument("--address", default=None, help="a running dask scheduler (tcp://HOST:PORT) or ray cluster (HOST:PORT)")
    add_mixed_environment_argument(parser)
    add_break_lock_argument(parser)
    add_time_limit_argument(parser)


def add_time_limit_argument(parser: argparse.ArgumentParser) -> None:
    """``--episode-time-limit SECONDS`` (run, suite, sweep, robustness; :mod:`furuta_bench.core.time_limit`)."""
    parser.add_argument(
        "--episode-time-limit",
        type=float,
        default=None,
        metavar="SECONDS",
        help="wall time an episode may take before it is stopped as worker_timeout, a machine-dependent failure "
        "(default: 120 s + 50 x its simulated duration)",
    )


def add_break_lock_argument(parser: argparse.ArgumentParser) -> None:
    """``--break-lock`` (run, suite, sweep, robustness; :mod:`furuta_bench.execution.folder_lock`)."""
    parser.add_argument(
        "--break-lock",
        action="store_true",
        help="take over --out's lock although its holder cannot be seen to be gone (held on another host, or unreadable)",
    )


def add_mixed_environment_argument(parser: argparse.ArgumentParser) -> None:
    """``--allow-numeric-env-mismatch`` (sweep, robustness, suite, report; docs/determinism.md)."""
    from furuta_bench.execution.results import ALLOW_MIXED_FLAG

    parser.add_argument(
        ALLOW_MIXED_FLAG,
        action="store_true",
        dest="allow_mixed_env",
        help="accept results of another numeric environment in the same folder or comparison (their bits differ)",
    )
