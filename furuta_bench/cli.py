"""The ``furuta-bench`` command line.

Bad input (unknown names, malformed ``--set``, unwritable output directory) gives one clear
line on stderr and exit code 2; nothing is half-written.
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys
from collections.abc import Sequence

from furuta_bench.errors import ConfigError
from furuta_bench.params import PRESETS

__all__ = ["main", "parse_set_arguments"]


def parse_set_arguments(items: Sequence[str]) -> dict[str, float]:
    """``["mp=0.026", "Dr=1e-3"]`` -> ``{"mp": 0.026, "Dr": 0.001}``; ConfigError on malformed items."""
    overrides: dict[str, float] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"--set {item!r}: expected key=value, e.g. --set mp=0.026")
        try:
            value = float(text)
        except ValueError:
            raise ConfigError(f"--set {item!r}: value {text!r} is not a number") from None
        if not math.isfinite(value):
            raise ConfigError(f"--set {item!r}: value must be finite")
        if key in overrides:
            raise ConfigError(f"--set {key}: given twice")
        overrides[key] = value
    return overrides


def rerun_command() -> str:
    """How to start the rerun viewer from here: ``rerun`` if on PATH, else the venv's own."""
    import shutil

    beside_python = pathlib.Path(sys.executable).parent / "rerun"
    if shutil.which("rerun") or not beside_python.exists():
        return "rerun"
    return str(beside_python)


def _fidelity(args: argparse.Namespace) -> int:
    from furuta_bench.fidelity import run_fidelity
    from furuta_bench.io import ensure_output_dir, write_json_atomic

    overrides = parse_set_arguments(args.set)
    out_dir = ensure_output_dir(args.out if args.out is not None else pathlib.Path("out") / f"fidelity-{args.plant}")
    if not args.no_rerun:
        from furuta_bench.viz.recording import require_rerun

        require_rerun()  # fail before the work, not after
    report = run_fidelity(args.plant, overrides=overrides)
    print(report.markdown())
    json_path = write_json_atomic(out_dir / "fidelity.json", report.to_dict())
    print(f"\nwrote {json_path}")
    if not args.no_rerun:
        from furuta_bench.viz.recording import write_timeseries_recording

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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="furuta-bench",
        description="Benchmark suite for rotary inverted (Furuta) pendulum controllers on MuJoCo plants.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    fidelity = commands.add_parser(
        "fidelity",
        help="compare the analytic models with the MuJoCo simulation",
        description="Open-loop episodes on MuJoCo and on each analytic model; prints a table, writes "
        "fidelity.json and a rerun recording fidelity.rrd. Exit code 1 if a fidelity target fails.",
    )
    fidelity.add_argument("--plant", required=True, choices=sorted(PRESETS), help="which plant")
    fidelity.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a plant parameter (repeatable), e.g. mp=0.026"
    )
    fidelity.add_argument("--out", type=pathlib.Path, default=None, help="output directory (default: out/fidelity-PLANT)")
    fidelity.add_argument("--no-rerun", action="store_true", help="do not write the .rrd recording")
    fidelity.set_defaults(handler=_fidelity)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except ConfigError as error:
        print(f"furuta-bench: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
