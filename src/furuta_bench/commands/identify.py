"""``furuta-bench identify``: the identification study of one plant (seed 002 Algorithm 1), its report and model file."""

from __future__ import annotations

import argparse
import pathlib
import sys

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices import device_names

__all__ = ["NAME", "ADD_PARSER", "build_parser", "command"]

NAME = "identify"
ADD_PARSER = dict(
    help="identify the plant's linear model from simulated experiments (seed 002 Algorithm 1)",
    description="PRBS experiment about hanging with the realistic sensors, PO-MOESP, structure transform, "
    "output-error refinement, flip to upright; validation on square waves and coloured PRBS; errors against "
    "the true linearisation; LQR designed from the identified model on the plant. Writes identified_model.json "
    "and report.md.",
)
"""The subcommand's name, help and description in the CLI's table."""


def build_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The experiment's amplitude, duration and seed, and the output folder."""
    plants = device_names()
    parser.add_argument("--plant", required=True, choices=plants)
    parser.add_argument("--amplitude", type=float, default=1.0, help="PRBS amplitude, V")
    parser.add_argument("--duration", type=float, default=30.0, help="identification experiment, s")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=pathlib.Path, default=None, help="output directory (default: out/identify-PLANT)")
    return parser


def command(args: argparse.Namespace) -> int:
    """Run the identification study, print its report, write the model file, report and plot; exit 0."""
    from furuta_bench.core.io import ensure_output_dir, write_atomic, write_json_atomic

    try:
        from furuta_bench.studies.identification import (
            CALIBRATION_ARM_FRICTION,
            IdentificationSettings,
            identification_study,
            markdown_report,
            plot_validation,
        )
    except ImportError as error:  # the study calls the contestants' estimators
        raise ConfigError(f"system identification needs furuta_controllers: {error}") from None
    settings = IdentificationSettings(amplitude=args.amplitude, duration=args.duration, seed=args.seed)
    if args.plant not in CALIBRATION_ARM_FRICTION:
        raise ConfigError(f"--plant {args.plant}: the identification study is for {', '.join(sorted(CALIBRATION_ARM_FRICTION))}")
    out_dir = ensure_output_dir(args.out if args.out is not None else pathlib.Path("out") / f"identify-{args.plant}")  # validated: now the disk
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
