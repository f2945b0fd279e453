"""``furuta-bench run``: one controller on one scenario, its outputs, and a one-row table."""

from __future__ import annotations

import argparse
import pathlib
import sys

from furuta_bench.commands.common import SET_HELP, add_set
from furuta_bench.core.errors import ConfigError
from furuta_bench.core.set_arguments import parse_set_arguments
from furuta_bench.devices import device_names
from furuta_bench.outputs.recording import rerun_command
from furuta_bench.sim.scenarios import scenario_id
from furuta_bench.sim.settings import controller_settings

__all__ = ["NAME", "ADD_PARSER", "build_parser", "command"]

NAME = "run"
ADD_PARSER = dict(help="run one controller on one scenario", description="Run one episode.")
"""The subcommand's name, help and description in the CLI's table."""


def build_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """One episode's options: plant, controller, scenario, ``--set``, seed, outputs, ``--perturb``."""
    plants = device_names()
    parser.add_argument("--plant", choices=plants, default=None, help="plant (needed when --scenario is a short name)")
    parser.add_argument("--controller", required=True, action="append", help="a registered controller (see list), FILE.py:FACTORY or MODULE:FACTORY")
    parser.add_argument("--scenario", required=True, help="scenario: NAME with --plant, PLANT/NAME, or FILE.toml:NAME")
    add_set(parser, SET_HELP)
    parser.add_argument(
        "--seed",
        type=int,
        default=0,
        help="random seed of the sensor noise (only scenarios marked 'seeded' in list have noise); same seed, same result",
    )
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/runs"), help="output directory")
    parser.add_argument("--video", action="store_true", help="also render an MP4 (needs EGL or OSMesa)")
    parser.add_argument("--rerun", action="store_true", help="also write a rerun recording (.rrd)")
    from furuta_bench.execution.arguments import add_break_lock_argument, add_time_limit_argument
    from furuta_bench.execution.perturb_option import PERTURB_HELP

    parser.add_argument("--perturb", action="append", default=[], metavar="KEY=VALUE", help=PERTURB_HELP)
    add_break_lock_argument(parser)
    add_time_limit_argument(parser)
    return parser


def command(args: argparse.Namespace) -> int:
    """Run one episode and write its folder; exit 0 if it met its success criteria, 1 if not.

    The episode runs in a worker process (a process pool of one), which this one waits for under
    the episode's wall-time limit; a controller file or module is never imported here (it is
    learned, and its options checked, in a child process). So a controller that exits, kills its
    process or never returns gives a ``worker_crash`` or ``worker_timeout`` row and exit 1, never
    a silent exit or a hang (:mod:`furuta_bench.core.time_limit`). The worker runs in the pinned
    numeric environment, as this process does: the same bits as in the process.
    """
    from furuta_bench.core.io import ensure_output_dir
    from furuta_bench.core.time_limit import check_time_limit
    from furuta_bench.execution.folder_lock import folder_lock
    from furuta_bench.execution.suite import markdown_table, prepare_episode
    from furuta_bench.execution.sweeps.engine import outcome_metrics
    from furuta_bench.execution.sweeps.executors import run_tasks
    from furuta_bench.execution.sweeps.work import Task
    from furuta_bench.sim.scenarios import get_scenario

    if len(args.controller) != 1:
        raise ConfigError(
            f"--controller given {len(args.controller)} times: run takes one controller "
            "(several: furuta-bench suite --controller A --controller B --scenario S)"
        )
    settings = parse_set_arguments(args.set)
    scenario = get_scenario(scenario_id(args.plant, args.scenario))
    if args.plant is not None and scenario.plant != args.plant:
        raise ConfigError(f"scenario {scenario.id} is for plant {scenario.plant}, not {args.plant}")
    scenario = scenario.with_settings(settings)
    options = controller_settings(settings)
    if args.rerun:
        from furuta_bench.outputs.recording import require_rerun

        require_rerun()
    time_limit = check_time_limit(args.episode_time_limit)
    episode, spec = prepare_episode(scenario, args.controller[0], args.seed, options=options, settings=settings)
    from furuta_bench.execution.perturb_option import with_perturbation

    episode = with_perturbation(episode, args.perturb)
    task = Task(0, episode, plot=True, rerun=args.rerun, video=args.video, time_limit_s=time_limit)
    out = ensure_output_dir(args.out)  # everything is validated: only now is the disk touched
    with folder_lock(out, command=f"run {scenario.id} x {spec.name}", break_lock=args.break_lock):
        print(f"running {scenario.id} x {spec.name} ({scenario.duration:g} s simulated) in a worker process ...", file=sys.stderr, flush=True)
        if args.video:
            print(f"  and rendering video.mp4 ({scenario.duration:g} s of simulation) ...", file=sys.stderr, flush=True)
        [(_, outcome)] = run_tasks([task], "processes", 1)
        metrics = outcome_metrics(out, episode, outcome)
    print(markdown_table([metrics]))
    if "output_dir" not in metrics:  # worker_crash / worker_timeout / worker_error: no folder
        print(f"no result: {metrics['status']}: {'; '.join(metrics['failure_reasons'])}")
        return 1
    if metrics["failure_reasons"]:
        print("not a success: " + "; ".join(metrics["failure_reasons"]))
    print(f"\nresults in {metrics['output_dir']}/ (metrics.json, trajectory.npz/.json, plot.png)")
    outputs = metrics["outputs"]
    if "rerun" in outputs:
        print(
            f"recording: {outputs['rerun']}  (open it with: {rerun_command()} {outputs['rerun']}, or "
            f"{rerun_command()} --web-viewer FILE on a headless machine)"
        )
    if "video" in outputs:
        print(f"video: {outputs['video']}")
    for name, error in metrics["output_errors"].items():
        print(f"{name} skipped: {error}", file=sys.stderr)
    return 0 if metrics["success"] else 1
