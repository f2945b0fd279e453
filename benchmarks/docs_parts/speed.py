"""docs/speed.md's derived numbers: the ratios and targets read from the committed pytest-benchmark JSON.

Every value here is machine-dependent (wall time on one machine), so the whole block is a table whose value
column is marked ``*`` and left out of the docs check; what the check does see is which ratios exist, their
targets and the files they come from. A ratio is always of two rows of one JSON file: one run, one load.
"""

from __future__ import annotations

import json
import pathlib

from docs_parts import DOCS, ROOT, Part

RESULTS = ROOT / "benchmarks" / "results"


def _benchmarks(path: pathlib.Path) -> dict[str, dict]:
    return {b["name"]: b for b in json.loads(path.read_text(encoding="utf-8")).get("benchmarks", [])} if path.exists() else {}


def _median(bench: dict | None) -> float | None:
    return None if bench is None else bench["stats"]["median"]


def _ratio(rows: dict[str, dict], top: str, bottom: str) -> float | None:
    a, b = _median(rows.get(top)), _median(rows.get(bottom))
    return None if a is None or b is None else a / b


def _cell(value: float | None, fmt: str) -> str:
    return "not in the committed JSON" if value is None else format(value, fmt)


MEDIAN_RATIOS = (
    # (quantity, file, numerator test, denominator test, target): a ratio of two rows' medians of one run
    ("QUBE LQR episode / bare `mj_step` loop, medians", "runner_and_render.json", "test_runner_lqr_episode", "test_bare_mj_step_loop", "<= 1.3"),
    (
        "QUBE replayed commands / bare loop (the runner without the controller)",
        "runner_and_render.json",
        "test_runner_replayed_lqr_commands",
        "test_bare_mj_step_loop",
        "-",
    ),
    ("QUBE episode's physics alone / bare loop", "runner_and_render.json", "test_physics_of_the_lqr_episode", "test_bare_mj_step_loop", "-"),
    ("NXT servo-LQR episode / bare loop, medians", "nxt.json", "test_nxt_runner_servo_lqr_episode", "test_nxt_bare_mj_step_loop", "<= 1.3"),
    ("NXT episode's physics alone / bare loop", "nxt.json", "test_nxt_physics_of_the_servo_lqr_episode", "test_nxt_bare_mj_step_loop", "-"),
)
PAIRED_RATIOS = (
    # (quantity, file, test, extra_info key, target): the median of per-round ratios, timed back to back
    ("QUBE LQR episode / bare loop, paired per round", "runner_and_render.json", "test_runner_to_bare_ratio_paired", "ratio_median", "<= 1.3"),
    ("NXT servo-LQR episode / bare loop, paired per round", "nxt.json", "test_nxt_runner_to_bare_ratio_paired", "servo_lqr_ratio_median", "<= 1.3"),
)


def _rows(machine: pathlib.Path) -> list[tuple[str, str, str, str]]:
    """(quantity, value, target, source) for one machine's folder."""
    runner = _benchmarks(machine / "runner_and_render.json")
    nxt = _benchmarks(machine / "nxt.json")
    gp = _benchmarks(machine / "gp.json")
    bare = _median(runner.get("test_bare_mj_step_loop"))
    files = {"runner_and_render.json": runner, "nxt.json": nxt}
    rows = [(label, _cell(_ratio(files[source], top, bottom), ".2f"), target, source) for label, source, top, bottom, target in MEDIAN_RATIOS]
    rows += [
        (label, _cell(files[source].get(test, {}).get("extra_info", {}).get(key), ".2f"), target, source)
        for label, source, test, key, target in PAIRED_RATIOS
    ]
    rows.append(
        (
            "bare RK4 loop, simulated time / wall time (10 s simulated)",
            _cell(None if bare is None else 10.0 / bare, ".0f"),
            "150",
            "runner_and_render.json",
        )
    )
    for plant in ("qube", "srv02"):
        frame = _median(runner.get(f"test_render_frame_640x480[{plant}]"))
        rows.append(
            (f"{plant} frames/s at 640x480 (llvmpipe)", _cell(None if frame is None else 1.0 / frame, ".0f"), ">= 60", "runner_and_render.json")
        )
    for kind in ("fitc", "exact"):
        info = gp.get(f"test_gp_mpc_step[{kind}]", {}).get("extra_info", {})
        wall, cpu = info.get("p99_us"), info.get("cpu_p99_us")
        rows.append(
            (f"`gp_mpc` step ({kind}), p99 wall ms", _cell(None if wall is None else wall / 1e3, ".2f"), "<= 10 (half the 20 ms period)", "gp.json")
        )
        rows.append((f"`gp_mpc` step ({kind}), p99 CPU ms", _cell(None if cpu is None else cpu / 1e3, ".2f"), "-", "gp.json"))
    fit = _median(gp.get("test_gp_fit_800_points"))
    rows.append(("one GP hyperparameter fit on 800 points, s", _cell(fit, ".1f"), "-", "gp.json"))
    return rows + _executor_rows(machine)


def _executor_rows(machine: pathlib.Path) -> list[tuple[str, str, str, str]]:
    """The sweep executors' medians over rounds (``benchmarks/test_sweep_speed.py``, ``test_dask_worker_cost.py``)."""
    sweep = _benchmarks(machine / "sweeps.json").get("test_process_pool_speedup_and_cluster_overhead", {}).get("extra_info", {})
    dask = _benchmarks(machine / "dask.json").get("test_dask_worker_cost", {}).get("extra_info", {})

    def median(info: dict, *path: str) -> float | None:
        for key in path:
            info = info.get(key, {}) if isinstance(info, dict) else {}
        return info.get("median") if isinstance(info, dict) else None

    rows = [
        ("2-worker process pool / serial, whole sweep (start-up included)", median(sweep, "speedup"), ".2f"),
        ("the same, steady state (start-up excluded)", median(sweep, "steady_speedup"), ".2f"),
        ("ceiling: two warm processes without a pool / one", median(sweep, "ceiling"), ".2f"),
        ("pool start-up, s", median(sweep, "pool_startup_s"), ".2f"),
    ]
    for cluster in ("dask_1", "dask_2", "ray_1", "ray_2"):
        executor, workers = cluster.split("_")
        rows.append(
            (
                f"{executor.capitalize()}, {workers} worker(s): overhead per episode / serial episode",
                median(sweep, "cluster_overhead", cluster, "overhead_fraction_of_serial_episode"),
                ".2f",
            )
        )
    rows += [
        ("a default Dask worker's CPU / `DASK_LOCAL_CONFIG`'s, per episode (paired)", median(dask, "defaults_over_config"), ".2f"),
        ("4 episodes as 4 Dask tasks / as one task of 4, CPU (paired)", median(dask, "singles_over_chunk"), ".2f"),
    ]
    return [(q, _cell(v, fmt), "-", "sweeps.json" if "Dask worker" not in q and "Dask tasks" not in q else "dask.json") for q, v, fmt in rows]


def _derived(check: bool) -> str:
    lines = [
        "Generated by `python benchmarks/regenerate_docs.py --part speed-derived` from the same committed JSON",
        "(`pytest benchmarks/test_runner_speed.py benchmarks/test_render_speed.py",
        "--benchmark-json=benchmarks/results/MACHINE/runner_and_render.json`,",
        "`pytest benchmarks/test_nxt_speed.py --benchmark-json=.../nxt.json`, `pytest benchmarks/test_gp_speed.py --benchmark-json=.../gp.json`).",
        "",
    ]
    for machine in sorted(p for p in RESULTS.iterdir() if p.is_dir()):
        lines += [f"### `{machine.name}`", "", "| quantity | value * | target | from |", "|---|---|---|---|"]
        lines += [f"| {q} | {v} | {t} | `{s}` |" for q, v, t, s in _rows(machine)]
        lines.append("")
    return "\n".join(lines)


PARTS = (Part("speed-derived", DOCS / "speed.md", "speed-derived", _derived, True, "ratios and targets from the committed benchmark JSON (instant)"),)
