"""``furuta-bench fidelity``: the analytic models against MuJoCo, a table, fidelity.json and a recording."""

from __future__ import annotations

import argparse
import pathlib

from furuta_bench.commands.common import add_set
from furuta_bench.core.errors import ConfigError
from furuta_bench.core.set_arguments import parse_set_arguments
from furuta_bench.devices import device_names
from furuta_bench.outputs.recording import rerun_command

__all__ = ["NAME", "ADD_PARSER", "build_parser", "command"]

NAME = "fidelity"
ADD_PARSER = dict(
    help="compare the analytic models with the MuJoCo simulation",
    description="Open-loop episodes on MuJoCo and on each analytic model; prints a table, writes "
    "fidelity.json and a rerun recording fidelity.rrd. Exit code 1 if a fidelity target fails.",
)
"""The subcommand's name, help and description in the CLI's table."""


def build_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The plant, parameter overrides and outputs."""
    plants = device_names()
    parser.add_argument("--plant", required=True, choices=plants, help="which plant")
    add_set(parser, "override a plant parameter (repeatable), e.g. mp=0.026")
    parser.add_argument("--out", type=pathlib.Path, default=None, help="output directory (default: out/fidelity-PLANT)")
    parser.add_argument("--no-rerun", action="store_true", help="do not write the .rrd recording")
    return parser


def command(args: argparse.Namespace) -> int:
    """Run the fidelity episodes, print the table, write fidelity.json (and the recording); exit 1 if a target fails."""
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
