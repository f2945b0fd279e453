"""``furuta-bench suite``: the default (or a filtered) set of episodes, resumable, with its tables."""

from __future__ import annotations

import argparse
import pathlib
import sys

from furuta_bench.commands.common import SET_HELP, add_set
from furuta_bench.core.set_arguments import parse_set_arguments
from furuta_bench.devices import device_names
from furuta_bench.outputs.recording import rerun_command
from furuta_bench.sim.scenarios import scenario_id

__all__ = ["NAME", "ADD_PARSER", "build_parser", "command"]

NAME = "suite"
ADD_PARSER = dict(
    help="run the default set of controller x scenario episodes",
    description="Run the default suite (or a filtered one) with progress; prints a Markdown table, writes suite.md, "
    "suite.csv, suite.json (covering every complete episode in --out) and each episode's outputs. Re-running with "
    "the same --out resumes; Ctrl-C stops cleanly.",
)
"""The subcommand's name, help and description in the CLI's table."""


def build_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Filters of the default suite, ``--set``, seed, outputs, ``--jobs``, ``--knife-edge``."""
    plants = device_names()
    parser.add_argument("--plant", choices=plants, default=None, help="only this plant's scenarios")
    parser.add_argument(
        "--controller",
        action="append",
        default=[],
        help="only these controllers (repeatable); with --scenario: every given controller on every given scenario",
    )
    parser.add_argument("--scenario", action="append", default=[], help="only these scenarios (repeatable): NAME with --plant, or PLANT/NAME")
    add_set(parser, SET_HELP + " (ctrl.X goes to the controllers that declare option X)")
    parser.add_argument("--seed", type=int, default=0, help="random seed of the sensor noise (see run --seed)")
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/suite"), help="output directory")
    parser.add_argument("--videos", choices=("highlights", "all", "none"), default="highlights", help="which episodes get an MP4")
    parser.add_argument(
        "--jobs",
        "--workers",
        dest="jobs",
        type=int,
        default=1,
        metavar="N",
        help="run the episodes on a local process pool of N workers (default 1: in this process, but a controller file always runs "
        "in a worker); the same results and tables",
    )
    parser.add_argument("--no-rerun", action="store_true", help="do not write rerun recordings")
    parser.add_argument(
        "--knife-edge",
        action="store_true",
        help="also run every row from starts shifted by +-1/2 encoder count and flag the rows whose success flips (3x the episodes)",
    )
    from furuta_bench.execution.arguments import add_break_lock_argument, add_mixed_environment_argument, add_time_limit_argument

    add_mixed_environment_argument(parser)
    add_break_lock_argument(parser)
    add_time_limit_argument(parser)
    return parser


def command(args: argparse.Namespace) -> int:
    """Run the (filtered) suite into ``--out``, resuming what is done; exit 0 when it ran."""
    from furuta_bench.execution.suite import SuiteInterrupted, markdown_table, run_suite, select_pairs

    settings = parse_set_arguments(args.set)
    scenarios = [scenario_id(args.plant, s) for s in args.scenario]
    pairs = select_pairs(plant=args.plant, controllers=args.controller, scenarios=scenarios)
    if not args.no_rerun:
        from furuta_bench.outputs.recording import require_rerun

        require_rerun()
    try:
        results = run_suite(
            pairs,
            args.out,
            settings=settings,
            seed=args.seed,
            rerun=not args.no_rerun,
            videos=args.videos,
            jobs=args.jobs,
            allow_mixed_env=args.allow_mixed_env,
            break_lock=args.break_lock,
            episode_time_limit=args.episode_time_limit,
        )
    except SuiteInterrupted as stop:
        print(
            f"\ninterrupted after {len(stop.results)} of {len(pairs)} episodes; the tables in {stop.out_dir}/ cover what "
            "finished. Run the same command again to resume.",
            file=sys.stderr,
        )
        return 130
    everything = _folder_table(args.out)
    if args.knife_edge:
        from furuta_bench.core.io import write_atomic
        from furuta_bench.execution.knife_edge import knife_edge_verdicts

        print(f"knife-edge check: {2 * len(everything)} more episodes (every row from a start shifted by +-1/2 count) ...", file=sys.stderr)
        verdicts = knife_edge_verdicts(everything, default_seed=args.seed)
        everything = [dict(r, knife_edge=verdicts[r["key"]]) for r in everything]
        table = markdown_table(everything)
        write_atomic(args.out / "suite.md", lambda temp: temp.write_text(table + "\n", encoding="utf-8"))
    by_key = {r.get("key"): r for r in everything}
    print(markdown_table([{k: v for k, v in by_key.get(r["key"], r).items() if k != "current"} for r in results]))  # what was asked
    successes = sum(1 for r in results if r["success"])
    print(f"\n{successes}/{len(results)} episodes of this run met their success criteria.")
    if len(everything) > len(results):
        superseded = sum(1 for r in everything if r.get("current") == "superseded")
        note = f"; {superseded} superseded by this run (column current)" if superseded else ""
        print(f"The folder's tables cover all {len(everything)} complete episodes in {args.out}/ (earlier runs included{note}).")
    print(f"Table: {args.out / 'suite.md'}; all metrics: {args.out / 'suite.csv'} and {args.out / 'suite.json'}")
    print(f"Each episode's folder in {args.out}/ has metrics.json, trajectory.npz, plot.png" + ("" if args.no_rerun else " and run.rrd"))
    from furuta_bench.execution.sweeps.engine import FAILURE_STATUSES

    for r in results:  # a worker_crash / worker_error / worker_timeout row has no folder and no outputs: say why
        if r.get("status") in FAILURE_STATUSES:
            print(f"{r['scenario']} x {r['controller']}: {r['status']}: {'; '.join(r.get('failure_reasons') or [])}", file=sys.stderr)
    recordings = [r["outputs"]["rerun"] for r in results if "rerun" in r.get("outputs", {})]
    if recordings:
        print(f"Open a recording with: {rerun_command()} {recordings[0]}  (headless: {rerun_command()} --web-viewer FILE)")
    videos = [r["outputs"]["video"] for r in results if "video" in r.get("outputs", {})]
    for path in videos:
        print(f"Video: {path}")
    skipped = {e for r in results for e in r.get("output_errors", {}).values()}
    for error in sorted(skipped):
        print(f"not written: {error}", file=sys.stderr)
    return 0


def _folder_table(out_dir: pathlib.Path) -> list[dict]:
    import json

    try:
        from furuta_bench.sim.metrics import with_current_names

        return [with_current_names(e) for e in json.loads((out_dir / "suite.json").read_text(encoding="utf-8"))["episodes"]]
    except (OSError, ValueError, KeyError):
        return []
