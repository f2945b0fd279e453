"""The ``furuta-bench`` command line: the table of its subcommands (one module each, in this package) and ``main``.

Bad input (unknown names, malformed ``--set``, unwritable output directory) gives one clear
line on stderr and exit code 2; nothing is half-written.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Sequence

from furuta_bench.commands import fidelity, gp_train, identify, ilc, listing, report, reproduce, robustness, run, suite, sweep
from furuta_bench.core.errors import ConfigError
from furuta_bench.core.set_arguments import parse_set_arguments

__all__ = ["SUBCOMMANDS", "main", "parse_set_arguments", "build_parser"]

SUBCOMMANDS = (listing, run, suite, identify, ilc, reproduce, sweep, robustness, report, gp_train, fidelity)
"""Every subcommand, in ``furuta-bench --help`` order: each module has ``NAME``, ``ADD_PARSER`` (help,
description), ``build_parser(parser)`` and ``command(args) -> exit code``."""


def build_parser() -> argparse.ArgumentParser:
    """The ``furuta-bench`` parser: one subparser per entry of :data:`SUBCOMMANDS`, in that order."""
    parser = argparse.ArgumentParser(
        prog="furuta-bench",
        description="Benchmark suite for rotary inverted (Furuta) pendulum controllers on MuJoCo plants.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in SUBCOMMANDS:
        sub = commands.add_parser(module.NAME, **module.ADD_PARSER)
        module.build_parser(sub)
        sub.set_defaults(handler=module.command)
    return parser


_SIMULATING = frozenset({"run", "suite", "sweep", "robustness", "fidelity", "identify", "ilc", "gp-train", "reproduce"})


def main(argv: Sequence[str] | None = None) -> int:
    if argv is None:  # the process's own command line: start it in the pinned numeric environment
        from furuta_bench.core import numeric_env

        numeric_env.exec_pinned_if_needed()
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    args.command_line = "furuta-bench " + " ".join(shlex.quote(a) for a in argv)  # recorded in the results of sweep and robustness
    from furuta_bench.core.mujoco_log import route_mujoco_log_to_logging

    route_mujoco_log_to_logging()  # no MUJOCO_LOG.TXT in the current directory when a simulation blows up
    if args.command in _SIMULATING:  # the start-up check: say in one line when the pin is not in force
        from furuta_bench.core import numeric_env

        numeric_env.notice_once(numeric_env.current())
    from furuta_bench.core.interrupts import watch_sigint

    try:
        with watch_sigint():  # Ctrl-C and SIGTERM stop any command cleanly (exit 130); a controller's own KeyboardInterrupt is its fault
            return args.handler(args)
    except ConfigError as error:
        print(f"furuta-bench: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("furuta-bench: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
