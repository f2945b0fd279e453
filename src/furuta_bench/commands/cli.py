"""The ``furuta-bench`` command line: list, run, suite, fidelity.

Bad input (unknown names, malformed ``--set``, unwritable output directory) gives one clear
line on stderr and exit code 2; nothing is half-written.
"""

from __future__ import annotations

import argparse
import pathlib
import shlex
import sys
from collections.abc import Sequence

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.set_arguments import parse_set_arguments
from furuta_bench.devices import all_devices, device_names
from furuta_bench.outputs.recording import rerun_command
from furuta_bench.sim.scenarios import scenario_id

__all__ = ["main", "parse_set_arguments", "build_parser"]


def _list(args: argparse.Namespace) -> int:
    from furuta_bench.execution.registry import controller_statuses
    from furuta_bench.sim.scenarios import builtin_scenarios

    if args.controller:
        return _describe_controller(args.controller)
    print("plants:")
    for name, device in all_devices().items():
        print(f"  {name:10s} {device.describe()}")
    print("controllers (options: furuta-bench list --controller NAME):")
    for name, status in controller_statuses().items():
        if status.error is not None:
            print(f"  {name:22s} BROKEN: {status.error}")
            continue
        doc = (status.factory.__doc__ or "").strip().splitlines()
        print(f"  {name:22s} {doc[0] if doc else ''}")
    print("scenarios (--seed changes only those marked 'seeded': the others have no noise):")
    for name, scenario in builtin_scenarios().items():
        seeded = " [seeded]" if getattr(scenario.sensor, "angle_noise_std", 0.0) or _has_noise(scenario.sensor) else ""
        print(f"  {name:28s} {scenario.description}{seeded}")
    return 0


def _has_noise(sensor) -> bool:
    """Whether a sensor spec draws random numbers (any field named *noise* or *std* above 0)."""
    import dataclasses

    return any(
        ("noise" in f.name or f.name.endswith("_std")) and isinstance(getattr(sensor, f.name), (int, float)) and getattr(sensor, f.name) > 0
        for f in dataclasses.fields(sensor)
    )


def _describe_controller(name: str) -> int:
    from furuta_bench.core.options import describe_settings, format_options
    from furuta_bench.execution.controller_specs import resolve_controller
    from furuta_bench.interfaces import supports_of

    spec = resolve_controller(name)
    doc = (spec.factory.__doc__ or "").strip()
    print(f"{spec.name}: {doc.splitlines()[0] if doc else '(no description)'}")
    print(f"  supports: {supports_of(spec.factory).describe()}")
    settings_type = getattr(spec.factory, "settings_type", None)
    if settings_type is None:
        print("  options: not declared (the factory checks --set ctrl.X itself)")
        return 0
    infos = describe_settings(settings_type)
    print(format_options(infos) if infos else "  no options")
    return 0


def _run(args: argparse.Namespace) -> int:
    from furuta_bench.core.io import ensure_output_dir
    from furuta_bench.execution.suite import markdown_table, prepare_episode, run_episode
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
    options = {k.removeprefix("ctrl."): v for k, v in settings.items() if k.startswith("ctrl.")}
    if args.rerun:
        from furuta_bench.outputs.recording import require_rerun

        require_rerun()
    episode, spec = prepare_episode(scenario, args.controller[0], args.seed, options=options, settings=settings)
    from furuta_bench.execution.perturb_option import with_perturbation

    episode, factory = with_perturbation(episode, spec.factory, args.perturb)
    out = ensure_output_dir(args.out)  # everything is validated: only now is the disk touched
    print(f"running {scenario.id} x {spec.name} ({scenario.duration:g} s simulated) ...", file=sys.stderr, flush=True)
    metrics = run_episode(episode, out, rerun=args.rerun, video=args.video, factory=factory, log=lambda m: print(m, file=sys.stderr, flush=True))
    print(markdown_table([metrics]))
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
        print(f"{name} not written: {error}", file=sys.stderr)
    return 0 if metrics["success"] else 1


def _suite(args: argparse.Namespace) -> int:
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
    print(markdown_table(everything))
    successes = sum(1 for r in results if r["success"])
    print(f"\n{successes}/{len(results)} episodes of this run met their success criteria.")
    if len(everything) > len(results):
        print(f"The tables cover all {len(everything)} complete episodes in {args.out}/ (earlier runs included).")
    print(f"Table: {args.out / 'suite.md'}; all metrics: {args.out / 'suite.csv'} and {args.out / 'suite.json'}")
    print(f"Each episode's folder in {args.out}/ has metrics.json, trajectory.npz, plot.png" + ("" if args.no_rerun else " and run.rrd"))
    recordings = [r["outputs"]["rerun"] for r in results if "rerun" in r["outputs"]]
    if recordings:
        print(f"Open a recording with: {rerun_command()} {recordings[0]}  (headless: {rerun_command()} --web-viewer FILE)")
    videos = [r["outputs"]["video"] for r in results if "video" in r["outputs"]]
    for path in videos:
        print(f"Video: {path}")
    skipped = {e for r in results for e in r["output_errors"].values()}
    for error in sorted(skipped):
        print(f"not written: {error}", file=sys.stderr)
    return 0


def _folder_table(out_dir: pathlib.Path) -> list[dict]:
    import json

    try:
        return json.loads((out_dir / "suite.json").read_text(encoding="utf-8"))["episodes"]
    except (OSError, ValueError, KeyError):
        return []


def _fidelity(args: argparse.Namespace) -> int:
    from furuta_bench.core.io import ensure_output_dir, write_json_atomic
    from furuta_bench.devices import get_device
    from furuta_bench.devices.furuta.params import FurutaParams
    from furuta_bench.sim.fidelity.furuta import run_fidelity

    overrides = parse_set_arguments(args.set)
    get_device(args.plant).params.replace(overrides)  # a bad parameter fails before anything is written
    if not args.no_rerun:
        from furuta_bench.outputs.recording import require_rerun

        require_rerun()  # fail before the work, not after
    out_dir = ensure_output_dir(args.out if args.out is not None else pathlib.Path("out") / f"fidelity-{args.plant}")
    if isinstance(get_device(args.plant).params, FurutaParams):
        report = run_fidelity(args.plant, overrides=overrides)
    else:  # any other device: its analytic variants against MuJoCo through the Plant protocol
        from furuta_bench.sim.fidelity import run_device_fidelity

        if get_device(args.plant).analytic is None:
            raise ConfigError(f"fidelity: device {args.plant} has no analytic model to compare")
        report = run_device_fidelity(args.plant, overrides=overrides)
    print(report.markdown())
    json_path = write_json_atomic(out_dir / "fidelity.json", report.to_dict())
    print(f"\nwrote {json_path}")
    if not args.no_rerun:
        from furuta_bench.outputs.recording import write_timeseries_recording

        series, views = report.recording_series()
        rrd_path = write_timeseries_recording(
            out_dir / "fidelity.rrd",
            application_id="furuta_bench_fidelity",
            recording_id=f"fidelity-{args.plant}",
            series=series,
            views=views,
        )
        print(f"wrote {rrd_path}  (open it with: {rerun_command()} {rrd_path})")
    return 0 if all(report.targets().values()) else 1


def _identify(args: argparse.Namespace) -> int:
    from furuta_bench.core.io import ensure_output_dir, write_atomic, write_json_atomic

    try:
        from furuta_bench.studies.identification import (
            IdentificationSettings,
            identification_study,
            markdown_report,
            plot_validation,
        )
    except ImportError as error:  # the study calls the contestants' estimators
        raise ConfigError(f"system identification needs furuta_controllers: {error}") from None
    if not args.amplitude > 0.0 or not args.duration > 0.0:
        raise ConfigError("--amplitude and --duration must be > 0")
    out_dir = ensure_output_dir(args.out if args.out is not None else pathlib.Path("out") / f"identify-{args.plant}")
    settings = IdentificationSettings(amplitude=args.amplitude, duration=args.duration, seed=args.seed)
    report = identification_study(args.plant, settings, progress=lambda m: print(m, file=sys.stderr, flush=True))
    text = markdown_report(report)
    print(text)
    plot_path = out_dir / "validation.png"
    try:
        plot_validation(report, plot_path)
    except ImportError:
        plot_path = None
        print('validation plot skipped: matplotlib missing (pip install "furuta-bench[viz]")', file=sys.stderr)
    report.pop("_curves")
    json_path = write_json_atomic(out_dir / "identified_model.json", report)
    md_path = write_atomic(out_dir / "report.md", lambda temp: temp.write_text(text + "\n", encoding="utf-8"))
    print(f"\nwrote {json_path}, {md_path}" + (f" and {plot_path}" if plot_path else ""))
    return 0


def _add_set(parser: argparse.ArgumentParser, help_text: str) -> None:
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help=help_text)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="furuta-bench",
        description="Benchmark suite for rotary inverted (Furuta) pendulum controllers on MuJoCo plants.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    plants = device_names()

    listing = commands.add_parser("list", help="list plants, controllers and scenarios")
    listing.add_argument("--controller", default=None, metavar="NAME", help="describe one controller's options (types, defaults, docs)")
    listing.set_defaults(handler=_list)

    set_help = (
        "change a setting (repeatable): KEY changes the true plant only (mp=0.0264); prior.KEY the "
        "controller's model; ctrl.NAME a controller option; sensor.X, actuator.X, success.X, duration, "
        "control_period, theta_limit, arm_trip the scenario"
    )
    run_cmd = commands.add_parser("run", help="run one controller on one scenario", description="Run one episode.")
    run_cmd.add_argument("--plant", choices=plants, default=None, help="plant (needed when --scenario is a short name)")
    run_cmd.add_argument("--controller", required=True, action="append", help="a registered controller (see list), FILE.py:FACTORY or MODULE:FACTORY")
    run_cmd.add_argument("--scenario", required=True, help="scenario: NAME with --plant, PLANT/NAME, or FILE.toml:NAME")
    _add_set(run_cmd, set_help)
    run_cmd.add_argument(
        "--seed",
        type=int,
        default=0,
        help="random seed of the sensor noise (only scenarios marked 'seeded' in list have noise); same seed, same result",
    )
    run_cmd.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/runs"), help="output directory")
    run_cmd.add_argument("--video", action="store_true", help="also render an MP4 (needs EGL or OSMesa)")
    run_cmd.add_argument("--rerun", action="store_true", help="also write a rerun recording (.rrd)")
    from furuta_bench.execution.perturb_option import PERTURB_HELP

    run_cmd.add_argument("--perturb", action="append", default=[], metavar="KEY=VALUE", help=PERTURB_HELP)
    run_cmd.set_defaults(handler=_run)

    suite = commands.add_parser(
        "suite",
        help="run the default set of controller x scenario episodes",
        description="Run the default suite (or a filtered one) with progress; prints a Markdown table, writes suite.md, "
        "suite.csv, suite.json (covering every complete episode in --out) and each episode's outputs. Re-running with "
        "the same --out resumes; Ctrl-C stops cleanly.",
    )
    suite.add_argument("--plant", choices=plants, default=None, help="only this plant's scenarios")
    suite.add_argument(
        "--controller",
        action="append",
        default=[],
        help="only these controllers (repeatable); with --scenario: every given controller on every given scenario",
    )
    suite.add_argument("--scenario", action="append", default=[], help="only these scenarios (repeatable): NAME with --plant, or PLANT/NAME")
    _add_set(suite, set_help + " (ctrl.X goes to the controllers that declare option X)")
    suite.add_argument("--seed", type=int, default=0, help="random seed of the sensor noise (see run --seed)")
    suite.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/suite"), help="output directory")
    suite.add_argument("--videos", choices=("highlights", "all", "none"), default="highlights", help="which episodes get an MP4")
    suite.add_argument(
        "--jobs",
        "--workers",
        dest="jobs",
        type=int,
        default=1,
        metavar="N",
        help="run the episodes on a local process pool of N workers (default 1: in this process); the same results and tables",
    )
    suite.add_argument("--no-rerun", action="store_true", help="do not write rerun recordings")
    suite.add_argument(
        "--knife-edge",
        action="store_true",
        help="also run every row from starts shifted by +-1/2 encoder count and flag the rows whose success flips (3x the episodes)",
    )
    from furuta_bench.execution.arguments import add_mixed_environment_argument

    add_mixed_environment_argument(suite)
    suite.set_defaults(handler=_suite)

    identify = commands.add_parser(
        "identify",
        help="identify the plant's linear model from simulated experiments (seed 002 Algorithm 1)",
        description="PRBS experiment about hanging with the realistic sensors, PO-MOESP, structure transform, "
        "output-error refinement, flip to upright; validation on square waves and coloured PRBS; errors against "
        "the true linearisation; LQR designed from the identified model on the plant. Writes identified_model.json "
        "and report.md.",
    )
    identify.add_argument("--plant", required=True, choices=plants)
    identify.add_argument("--amplitude", type=float, default=1.0, help="PRBS amplitude, V")
    identify.add_argument("--duration", type=float, default=30.0, help="identification experiment, s")
    identify.add_argument("--seed", type=int, default=0)
    identify.add_argument("--out", type=pathlib.Path, default=None, help="output directory (default: out/identify-PLANT)")
    identify.set_defaults(handler=_identify)

    from furuta_bench.studies import ilc_trials  # imports no contestant code until it runs

    ilc = commands.add_parser(
        "ilc",
        help="iterative learning control trials on the QUBE inertia disk (seed 003 part III)",
        description="Repeated trials of one reference on the MuJoCo plant; norm-optimal ILC between trials; writes ilc.json, ilc.png and ilc.rrd.",
    )
    ilc_trials.build_parser(ilc)
    ilc.set_defaults(handler=ilc_trials.command)

    from furuta_bench.studies import reproduce as reproduce_study  # imports no contestant code until it runs

    reproduce = commands.add_parser(
        "reproduce",
        help="each seed paper's headline numbers on its own model and on MuJoCo, with verdicts",
        description="Paper value, paper-model / MuJoCo-with-paper-parameters / cited-MuJoCo columns, tested "
        "explanations and a verdict per row; writes reproduce.json, reproduce.md (or --markdown PATH) and figures/.",
    )
    reproduce_study.build_parser(reproduce)
    reproduce.set_defaults(handler=reproduce_study.command)

    from furuta_bench.commands import sweep as sweep_command
    from furuta_bench.reporting import leaderboard
    from furuta_bench.studies import robustness

    sweep = commands.add_parser(
        "sweep",
        help="a grid of settings x scenarios x controllers x seeds on a process pool, Dask or Ray",
        description=sweep_command.__doc__.split("\n\n")[0],
    )
    sweep_command.build_parser(sweep)
    sweep.set_defaults(handler=sweep_command.command)
    robust = commands.add_parser(
        "robustness",
        help="RealAIGym-style robustness scores per controller (docs/robustness.md)",
        description=robustness.__doc__.split("\n\n")[0],
    )
    robustness.build_parser(robust)
    robust.set_defaults(handler=robustness.command)
    report = commands.add_parser(
        "report",
        help="a robustness, sweep or suite folder as static web pages (DIR/index.html, a page per episode), or two folders compared",
        description=leaderboard.__doc__.split("\n\n")[0],
    )
    leaderboard.build_parser(report)
    report.set_defaults(handler=leaderboard.command)

    from furuta_bench.studies import gp_data  # imports no contestant code until it runs

    gp_train = commands.add_parser(
        "gp-train",
        help="seed 004's data experiment (eq. 25) and the GP models of eq. (13), for the gp_mpc controller",
        description="Excite the QUBE in the +-pi/3 band at 100 Hz, differentiate the encoder angles, fit the two GP "
        "models; writes gp_data.npz and gp_model.npz (use it with --controller gp_mpc --set ctrl.model=OUT/gp_model.npz).",
    )
    gp_data.build_parser(gp_train)
    gp_train.set_defaults(handler=gp_data.command)

    fidelity = commands.add_parser(
        "fidelity",
        help="compare the analytic models with the MuJoCo simulation",
        description="Open-loop episodes on MuJoCo and on each analytic model; prints a table, writes "
        "fidelity.json and a rerun recording fidelity.rrd. Exit code 1 if a fidelity target fails.",
    )
    fidelity.add_argument("--plant", required=True, choices=plants, help="which plant")
    _add_set(fidelity, "override a plant parameter (repeatable), e.g. mp=0.026")
    fidelity.add_argument("--out", type=pathlib.Path, default=None, help="output directory (default: out/fidelity-PLANT)")
    fidelity.add_argument("--no-rerun", action="store_true", help="do not write the .rrd recording")
    fidelity.set_defaults(handler=_fidelity)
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
    try:
        return args.handler(args)
    except ConfigError as error:
        print(f"furuta-bench: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("furuta-bench: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
