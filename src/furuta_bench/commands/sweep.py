"""``furuta-bench sweep``: a grid of settings x scenarios x controllers x seeds into one result folder.

Example::

    furuta-bench sweep --plant qube --scenario balance-v1 --controller lqr --controller pid \\
        --grid mp=0.020:0.028:9 --grid Dr=0.0003,0.0006 --seeds 2 --executor processes --workers 2 --out DIR

Writes one folder per episode (the result-folder contract) plus ``sweep.json``, ``sweep.csv`` and
``sweep.md``; run it again to resume. Exit 0 when it ran (whatever the results), 2 on bad input.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

from furuta_bench.core.caps import check_count
from furuta_bench.core.errors import ConfigError
from furuta_bench.execution.arguments import add_executor_arguments

__all__ = ["NAME", "ADD_PARSER", "build_parser", "command"]

NAME = "sweep"
ADD_PARSER = dict(
    help="a grid of settings x scenarios x controllers x seeds on a process pool, Dask or Ray",
    description=__doc__.split("\n\n")[0],
)


def build_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    """The arguments of ``furuta-bench sweep`` (on ``parser``, e.g. a CLI sub-command's)."""
    parser = parser or argparse.ArgumentParser(prog="furuta-bench sweep", description=__doc__.split("\n\n")[0])
    parser.add_argument("--file", type=pathlib.Path, default=None, help="a TOML sweep definition (scenarios, controllers, grid, seeds, set)")
    parser.add_argument("--plant", default=None, help="device name; lets --scenario be a short name")
    parser.add_argument("--scenario", action="append", default=[], help="scenario (repeatable)")
    parser.add_argument("--controller", action="append", default=[], help="controller: a name, FILE.py:FACTORY or MODULE:FACTORY (repeatable)")
    parser.add_argument("--grid", action="append", default=[], metavar="KEY=START:STOP:COUNT|A,B", help="a swept setting (repeatable: product)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a fixed setting for every episode")
    parser.add_argument("--seeds", type=int, default=None, help="run seeds 0..N-1 (default: seed 0)")
    parser.add_argument("--plot", action="store_true", help="also save plot.png per episode (slower)")
    parser.add_argument("--rerun", action="store_true", help="also save a rerun recording (run.rrd) per episode (needs rerun-sdk)")
    parser.add_argument("--video", action="store_true", help="also render video.mp4 per episode (slow; needs a headless GL library)")
    add_executor_arguments(parser)
    parser.add_argument("--out", type=pathlib.Path, required=True, help="output directory (one per sweep definition)")
    return parser


def command(args: argparse.Namespace) -> int:
    """Run the sweep for parsed arguments; ConfigError propagates (the caller prints it, exit 2)."""
    from furuta_bench.core.set_arguments import parse_set_arguments
    from furuta_bench.execution.sweeps.engine import run_sweep
    from furuta_bench.execution.sweeps.grid import SweepDefinition, build_episodes, load_sweep_file, parse_grid
    from furuta_bench.sim.scenarios import scenario_id

    if args.file is not None:
        definition = load_sweep_file(args.file)
        if args.scenario or args.controller or args.grid:
            raise ConfigError("--file: give the scenarios, controllers and grid in the file or on the command line, not both")
    else:
        if args.seeds is not None:
            check_count("seeds", args.seeds, "--seeds")
        definition = SweepDefinition(
            scenarios=tuple(scenario_id(args.plant, s) for s in args.scenario),
            controllers=tuple(args.controller),
            grid=parse_grid(args.grid),
            seeds=tuple(range(args.seeds if args.seeds is not None else 1)),
            settings=parse_set_arguments(args.set),
        )
    episodes = build_episodes(definition)
    if args.rerun:
        from furuta_bench.outputs.recording import require_rerun

        require_rerun()
    try:
        result = run_sweep(
            episodes,
            args.out,
            name="sweep",
            executor=args.executor,
            workers=args.workers,
            address=args.address,
            plot=args.plot,
            rerun=args.rerun,
            video=args.video,
            extra={"command": getattr(args, "command_line", None)},
            allow_mixed_env=args.allow_mixed_env,
            break_lock=args.break_lock,
            episode_time_limit=args.episode_time_limit,
        )
    except KeyboardInterrupt:
        print(f"sweep interrupted; the tables in {args.out} cover the finished episodes; run the same command again to resume", file=sys.stderr)
        return 130
    successes = sum(1 for e in result.episodes if e.get("success"))
    print(
        f"{len(result.episodes)} episodes ({result.ran} run, {result.resumed} resumed), {successes} successful, "
        f"{result.wall_time_s:.1f} s; tables in {result.out_dir / 'sweep.md'}"
    )
    return 0
