"""The committed robustness leaderboard (issue 13): every registered QUBE controller, one study each.

Run (each controller has its own folder and its own saved result in ``docs/leaderboard/``: a
controller with a saved result is not run again unless ``--only`` names it):

    python benchmarks/robustness_leaderboard.py --work /tmp/leaderboard [--workers 2] [--only NAME ...]

Which controllers and scenarios: every registered controller whose ``supports`` declares the
``qube`` (a controller written for the QUBE and the SRV02 runs on the QUBE: one board, one plant);
``balance`` controllers on ``qube/balance-v1``, ``swingup`` controllers on ``qube/swingup-v1``
(a controller declaring both appears on both boards). Controllers whose ticks take milliseconds
(:data:`REDUCED`) run the stated reduced level set, as the issue allows; the table says so.

Each study is one ``furuta-bench robustness`` command (its folder keeps ``robustness.json`` with
the command and its wall time). The script then writes ``docs/leaderboard.md`` (the tables,
sorted by overall score, with the commands and wall times) and ``docs/leaderboard/*.json`` (each
study's ``robustness.json`` without its episode folders), all regenerated, never hand-edited.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import subprocess
import sys

from furuta_bench.execution.registry import controller_statuses
from furuta_bench.interfaces import supports_of

ROOT = pathlib.Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "leaderboard.md"
DATA = ROOT / "docs" / "leaderboard"
PLANT = "qube"
SCENARIOS = {"balance": "balance-v1", "swingup": "swingup-v1"}

REDUCED_ARGS = ("--levels", "6", "--repetitions", "4", "--perturbation-episodes", "10")
"""The reduced level set: 6 levels per criterion (delay: the 5 whole-period levels), 4 repetitions per noise level, 10 pulse episodes."""
REDUCED = {"mpc_osqp_sparse", "nmpc", "nmpc_ipopt", "tvmpc_case_a", "tvmpc_case_b", "gp_mpc", "eic"}
"""Controllers of 1 ms or more per tick (docs/speed.md: MPC solve times; docs/suite.md: `compute p99`): 737
ten-second episodes would take an hour or more each here."""

CRITERIA = ("model", "velocity_noise", "voltage_noise", "actuator_response", "delay", "perturbations")


def studies() -> list[tuple[str, str]]:
    """(task, controller) for every registered controller that declares the QUBE, sorted."""
    out = []
    for name, status in controller_statuses().items():
        if status.factory is None:
            continue
        supports = supports_of(status.factory)
        if supports.devices is None or PLANT not in supports.devices:
            continue  # written for another device, or for any (the zero baseline is added below)
        out.extend((task, name) for task in supports.tasks if task in SCENARIOS)
    out.extend((task, "zero") for task in SCENARIOS)  # the 0 V baseline on both boards
    return sorted(out, key=lambda study: (study[1] in REDUCED, study))  # the quick studies first


def run_study(task: str, controller: str, work: pathlib.Path, workers: int) -> dict:
    """One ``furuta-bench robustness`` command (resumes a finished or interrupted folder)."""
    out = work / f"{task}__{controller}"
    command = [
        "furuta-bench",
        "robustness",
        "--plant",
        PLANT,
        "--scenario",
        SCENARIOS[task],
        "--controller",
        controller,
        "--workers",
        str(workers),
        "--no-plot",
        *(REDUCED_ARGS if controller in REDUCED else ()),
        "--out",
        str(out),
    ]
    done = subprocess.run([sys.executable, "-P", "-m", "furuta_bench", *command[1:]], check=False)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)}: exit {done.returncode}")
    result = json.loads((out / "robustness.json").read_text())
    timed_out = sum(entry.get("worker_timeouts", 0) for entry in result["controllers"].values())
    if timed_out:  # a timeout measures this machine's speed, not the controller: no board entry (run again to retry them)
        raise SystemExit(
            f"{' '.join(command)}: {timed_out} episode(s) ended as worker_timeout (machine-dependent); run it again before it enters the board"
        )
    result["leaderboard_command"] = " ".join(command).replace(str(work), "DIR")
    result["leaderboard_wall_time_s"] = result["wall_time_s"]  # the study's own clock (robustness.json)
    from furuta_bench.execution.results import folder_numeric_environments

    # the numeric environment(s) its episodes ran in (docs/determinism.md): one board, one environment
    result["numeric_environments"] = {k: v[0] for k, v in folder_numeric_environments(out).items()}
    return result


def _percent(value) -> str:
    return "-" if value is None else f"{100.0 * value:.1f}"


def board(task: str, results: list[dict]) -> list[str]:
    rows = []
    for result in results:
        ((name, scores),) = result["controllers"].items()
        reduced = result["plan"]["levels"] != 21
        rows.append((scores["overall"], name, scores, reduced, result))
    rows.sort(key=lambda r: (-r[0], r[1]))
    head = "| Controller | " + " | ".join(c.replace("_", " ").title() + " [%]" for c in CRITERIA)
    lines = [
        head + " | Overall | CVaR0.5 RMS tracked err (rad) | Failure rate [%] | Episodes | Level set | Study wall time (s) * |",
        "|" + "---|" * (len(CRITERIA) + 7),
    ]
    for overall, name, scores, reduced, result in rows:
        cells = [_percent(scores[c]) for c in CRITERIA]
        cvar = scores["cvar_0.5_rms_tracked_error"]
        lines.append(
            f"| {name} | "
            + " | ".join(cells)
            + f" | {overall:.3f} | {'-' if cvar is None else f'{cvar:.4f}'} | {_percent(scores['failure_rate'])} | "
            + f"{sum(scores['episodes'].values())} | {'reduced' if reduced else 'full'} | {result['leaderboard_wall_time_s']:.0f} |"
        )
    return lines


def _environment_lines(results: dict[str, list[dict]]) -> list[str]:
    """Which numeric environments the studies' episodes ran in: the scores hold on every supported CPU
    only for the pinned one (docs/determinism.md); a study saved before environments were recorded says so."""
    found: dict[str, list[str]] = {}
    for task_results in results.values():
        for result in task_results:
            (name,) = result["controllers"]
            for identity, text in (result.get("numeric_environments") or {"unrecorded": "made before numeric environments were recorded"}).items():
                found.setdefault(f"{identity}: {text}", []).append(name)
    if not found:
        return []
    if len(found) == 1:
        return [f"Numeric environment of every study: {next(iter(found))}.", ""]
    return (
        ["Numeric environments (the studies differ: compare rows of one environment only):", ""]
        + [f"- {k} ({', '.join(sorted(v))})" for k, v in found.items()]
        + [""]
    )


def write_docs(results: dict[str, list[dict]], workers: int, missing: list[tuple[str, str]]) -> None:
    """docs/leaderboard.md and each study's docs/leaderboard/<task>__<controller>.json."""
    DATA.mkdir(parents=True, exist_ok=True)
    for task_results in results.values():
        for result in task_results:
            (name,) = result["controllers"]
            task = next(t for t, rs in results.items() if result in rs)
            (DATA / f"{task}__{name}.json").write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    DOC.write_text(render_docs(results, workers, missing))


def saved_studies() -> tuple[dict[str, list[dict]], list[tuple[str, str]]]:
    """The committed studies of every planned (task, controller) and the planned ones without one."""
    results: dict[str, list[dict]] = {}
    missing = []
    for task, controller in studies():
        saved = DATA / f"{task}__{controller}.json"
        if saved.is_file():
            results.setdefault(task, []).append(json.loads(saved.read_text()))
        else:
            missing.append((task, controller))
    return results, missing


def render_docs(results: dict[str, list[dict]], workers: int, missing: list[tuple[str, str]]) -> str:
    """The text of docs/leaderboard.md (the ``Machine:`` line and the ``*`` column are this machine's)."""
    lines = [
        "# Robustness leaderboard (QUBE-Servo 2)",
        "",
        "Regenerated by `python benchmarks/robustness_leaderboard.py --work DIR` (never hand-edited); the",
        "criteria, levels and scores are defined in [robustness.md](robustness.md) (RealAIGym's robustness",
        "benchmark mapped onto the Furuta plants). Every registered controller that declares the QUBE",
        "(`furuta-bench list --controller NAME` prints `supports`) is on the board of each task it declares,",
        "with the 0 V `zero` baseline on both. Full level set: 21 levels, 10 repetitions per noise level,",
        "50 pulse episodes (748 balance episodes). Reduced (controllers of a millisecond or more per tick,",
        f"`{' '.join(REDUCED_ARGS)}`): 6 levels, 4 repetitions, 10 pulse episodes. Scores of the two level",
        "sets are fractions of different level grids: compare a reduced row with a full one only roughly.",
        "",
        f"Machine: {platform.node() or 'unknown'} ({os.cpu_count()} cores, Python {platform.python_version()}), "
        f"{workers} workers; `*` wall times are machine- and load-dependent (a shared 2-core machine here).",
        "",
        *_environment_lines(results),
    ]
    for task, scenario in SCENARIOS.items():
        if not results.get(task):
            continue
        lines += [f"## `{task}`: `{PLANT}/{scenario}`", ""]
        lines += board(task, results[task])
        lines += ["", "Commands (each resumable):", "", "```"]
        lines += sorted(r["leaderboard_command"] for r in results[task])
        lines += ["```", ""]
    if missing:
        lines += [
            "## Not on the board yet",
            "",
            "Registered QUBE controllers whose study has not been run (the command above for each, then this script):",
            "",
        ]
        lines += [f"- `{name}` ({task}{', reduced level set' if name in REDUCED else ''})" for task, name in missing]
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--work", type=pathlib.Path, required=True, help="folder for the studies' episode folders (resumable)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--only", action="append", default=[], help="(re)run only these controllers; the board keeps the others' saved studies")
    args = parser.parse_args(argv)
    plan = studies()
    results: dict[str, list[dict]] = {}
    done: set[tuple[str, str]] = set()
    for task, controller in plan:
        saved = DATA / f"{task}__{controller}.json"
        if saved.is_file() and controller not in args.only:
            result = json.loads(saved.read_text())  # a finished study: keep its numbers and the wall time it took
        elif args.only and controller not in args.only:
            continue
        else:
            print(f"== {task}: {controller}", flush=True)
            result = run_study(task, controller, args.work, args.workers)
            if result["episodes_resumed"]:
                print(f"   note: {result['episodes_resumed']} episodes resumed: the wall time covers the rest only", flush=True)
            DATA.mkdir(parents=True, exist_ok=True)
            saved.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")  # kept at once: a later crash loses no study
        results.setdefault(task, []).append(result)
        done.add((task, controller))
        write_docs(results, args.workers, [study for study in plan if study not in done])  # the board as it stands
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
