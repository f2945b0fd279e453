"""Regenerate the measured tables of README.md (never edit them by hand).

    python benchmarks/update_readme.py                 # runs the default suite (about 2 minutes) and the QUBE fidelity report
    python benchmarks/update_readme.py --suite-dir out/suite   # reuse a finished `furuta-bench suite` folder

Each table sits between ``<!-- BEGIN name -->`` and ``<!-- END name -->`` markers; the text
around them is the README's. The suite table's deterministic columns are the same on every
supported CPU in the pinned numeric environment (docs/determinism.md; the script refuses to run
outside it); the columns marked * are this machine's timing.
"""

from __future__ import annotations

import argparse
import pathlib
import re
import sys
import tempfile
import time

from furuta_bench.fidelity import run_fidelity
from furuta_bench.suite import DEFAULT_SUITE, markdown_table, run_suite

README = pathlib.Path(__file__).resolve().parent.parent / "README.md"


def replace_block(text: str, name: str, body: str) -> str:
    pattern = re.compile(rf"(<!-- BEGIN {re.escape(name)} -->\n).*?(<!-- END {re.escape(name)} -->)", re.S)
    if not pattern.search(text):
        raise SystemExit(f"README.md has no <!-- BEGIN {name} --> ... <!-- END {name} --> block")
    return pattern.sub(lambda m: m.group(1) + body.rstrip("\n") + "\n" + m.group(2), text)


def suite_block(suite_dir: pathlib.Path | None) -> str:
    started = time.perf_counter()
    if suite_dir is None:
        suite_dir = pathlib.Path(tempfile.mkdtemp(prefix="furuta-suite-"))
    results = run_suite(DEFAULT_SUITE, suite_dir, rerun=False, videos="none", progress=sys.stderr)
    elapsed = time.perf_counter() - started
    successes = sum(r["success"] for r in results)
    return (
        f"{successes} of {len(results)} episodes meet their criteria "
        f"(this run: {elapsed:.0f} s wall time without recordings and videos, or read from a finished folder).\n\n" + markdown_table(results)
    )


def fidelity_block() -> str:
    report = run_fidelity("qube")
    lines = [
        "| episode | exact model: max error 1 s / 5 s (rad) | workbook model: max error 1 s / 5 s (rad) | workbook: time to 1 deg |",
        "|---|---|---|---|",
    ]
    for episode in report.episodes:
        exact, workbook = report.errors[episode.name]["exact"], report.errors[episode.name]["workbook"]
        to_1deg = "never" if workbook["time_to_1deg"] is None else f"{workbook['time_to_1deg']:.2f} s"
        lines.append(
            f"| {episode.description} | {exact['max_error_1s']:.1e} / {exact['max_error_full']:.1e} | "
            f"{workbook['max_error_1s']:.1e} / {workbook['max_error_full']:.1e} | {to_1deg} |"
        )
    lin = report.linearization
    lines += [
        "",
        f"Upright linearisation against `mjd_transitionFD` (largest relative entry error): exact "
        f"{max(lin['exact']['A']['max_rel_error'], lin['exact']['B']['max_rel_error']):.1e}, workbook "
        f"{max(lin['workbook']['A']['max_rel_error'], lin['workbook']['B']['max_rel_error']):.1e}.",
    ]
    return "\n".join(lines)


def main() -> None:
    from furuta_bench import numeric_env

    env = numeric_env.current()
    if not env["pinned"]:
        raise SystemExit(
            f"update_readme: not in the pinned numeric environment ({numeric_env.summary(env)}): the table would hold one machine's bits"
        )
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite-dir", type=pathlib.Path, default=None, help="a suite output folder to read (or resume)")
    args = parser.parse_args()
    text = README.read_text(encoding="utf-8")
    text = replace_block(text, "fidelity-qube", fidelity_block())
    text = replace_block(text, "suite-table", suite_block(args.suite_dir))
    README.write_text(text, encoding="utf-8")
    print(f"updated {README}")


if __name__ == "__main__":
    main()
