"""Episodes as units of work: run one, save its outputs, and run a whole suite with resume.

Each episode's results go to their own directory, named after the scenario, controller and
seed, and keyed by a hash of everything that determines the result (scenario data with the
resolved parameters, controller name and options, seed, code and MuJoCo versions). An
interrupted suite run again with the same output directory skips the episodes whose results
are complete and current, so nothing is lost or run twice. Every file is written atomically.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import json
import pathlib
import sys
import time
from collections.abc import Callable, Mapping, Sequence

from furuta_bench.errors import ConfigError
from furuta_bench.io import ensure_output_dir, write_atomic, write_json_atomic
from furuta_bench.metrics import episode_metrics
from furuta_bench.registry import load_controller
from furuta_bench.runner import controller_context, run
from furuta_bench.scenarios import Scenario, get_scenario
from furuta_bench.trajectory import environment_metadata

__all__ = [
    "DEFAULT_SUITE",
    "Episode",
    "episode_key",
    "run_episode",
    "run_suite",
    "TABLE_COLUMNS",
    "markdown_table",
    "csv_text",
]

# The default suite: every controller on the scenarios it is built for.
_BALANCE = ("lqr", "lqr_integral", "lqr_kalman", "pid")
DEFAULT_SUITE: tuple[tuple[str, str], ...] = (
    *(("qube/balance-v1", c) for c in (*_BALANCE, "zero")),
    *(("qube/step-v1", c) for c in (*_BALANCE, "mpc")),
    *(("qube/square-v1", c) for c in (*_BALANCE, "mpc", "nmpc")),
    *(("qube/ramp-v1", c) for c in ("lqr", "mpc", "nmpc")),
    *(("qube/sinusoid-v1", c) for c in ("lqr", "pid", "mpc")),
    *(("qube/disturbance-v1", c) for c in (*_BALANCE, "mpc", "mpc_disturbance")),
    *(("qube/input-pulses-v1", c) for c in ("lqr", "mpc", "mpc_disturbance")),
    *(("qube/seed001-v1", c) for c in ("lifted_mpc", "lifted_mpc_integral", "lifted_mpc_compensated")),
    ("qube/swingup-v1", "swingup_lqr"),
    *(("srv02/balance-v1", c) for c in _BALANCE),
    *(("srv02/step-v1", c) for c in ("lqr", "pid", "mpc")),
    *(("srv02/cubic-v1", c) for c in ("lqr", "lqr_integral", "mpc")),
    *(("srv02/disturbance-v1", c) for c in ("lqr", "pid")),
    ("srv02/tvmpc-case-a-v1", "tvmpc_case_a"),
    ("srv02/tvmpc-case-b-v1", "tvmpc_case_b"),
    ("srv02/swingup-v1", "swingup_lqr"),
)
"""(scenario id, controller) pairs; videos of the suite are made for the swing-ups."""
VIDEO_HIGHLIGHTS = frozenset({("qube/swingup-v1", "swingup_lqr"), ("srv02/swingup-v1", "swingup_lqr")})


@dataclasses.dataclass(frozen=True)
class Episode:
    """One run to do: scenario (with settings applied), controller name and options, seed."""

    scenario: Scenario
    controller: str
    seed: int = 0
    controller_options: Mapping[str, float] = dataclasses.field(default_factory=dict)

    @property
    def directory_name(self) -> str:
        return f"{self.scenario.id.replace('/', '__')}__{self.controller}__seed{self.seed}"


def episode_key(episode: Episode) -> str:
    """sha256 of everything that determines the episode's result."""
    env = environment_metadata()
    data = {
        "scenario": episode.scenario.spec_hash(),
        "controller": episode.controller,
        "options": dict(sorted(episode.controller_options.items())),
        "seed": episode.seed,
        "versions": [env["furuta_bench"], env["mujoco"], env["numpy"], env["scipy"], env.get("git")],
    }
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def run_episode(
    episode: Episode,
    out_dir: pathlib.Path,
    *,
    rerun: bool = False,
    video: bool = False,
    plot: bool = True,
    log: Callable[[str], None] | None = None,
) -> dict:
    """Run one episode, save trajectory + metrics (+ plot, recording, video); returns the metrics.

    Output problems (no GL for the video, no rerun-sdk) are reported in the metrics'
    ``output_errors`` and never lose the results already written.
    """
    factory = load_controller(episode.controller)
    directory = ensure_output_dir(out_dir / episode.directory_name)
    # metrics.json marks a complete episode: remove the old one before anything is overwritten
    (directory / "metrics.json").unlink(missing_ok=True)
    started = time.perf_counter()
    trajectory = run(
        episode.scenario,
        factory,
        episode.seed,
        controller_name=episode.controller,
        controller_options=episode.controller_options,
    )
    elapsed = time.perf_counter() - started
    trajectory.save(directory)
    metrics = episode_metrics(trajectory, episode.scenario)
    metrics["wall_time_s"] = elapsed
    metrics["real_time_factor"] = float(trajectory.t[-1] / elapsed) if elapsed > 0 else None
    metrics["key"] = episode_key(episode)
    metrics["output_dir"] = str(directory)
    metrics["outputs"] = {"trajectory": str(directory / "trajectory.npz")}
    errors: dict[str, str] = {}
    if plot:
        try:
            from furuta_bench.viz.plots import plot_run

            metrics["outputs"]["plot"] = str(plot_run(trajectory, directory / "plot.png"))
        except Exception as error:  # an output problem never loses the results
            errors["plot"] = f"{type(error).__name__}: {error}" if not isinstance(error, ConfigError) else str(error)
    if rerun:
        try:
            from furuta_bench.mjcf import load_model
            from furuta_bench.viz.recording import write_run_recording

            model, _ = load_model(episode.scenario.plant, episode.scenario.true_params())
            path = write_run_recording(directory / "run.rrd", trajectory, model, recording_id=episode.directory_name)
            metrics["outputs"]["rerun"] = str(path)
        except Exception as error:
            errors["rerun"] = f"{type(error).__name__}: {error}" if not isinstance(error, ConfigError) else str(error)
    if video:
        try:
            from furuta_bench.viz.video import render_video

            metrics["outputs"]["video"] = str(render_video(directory, directory / "video.mp4"))
        except Exception as error:
            errors["video"] = f"{type(error).__name__}: {error}" if not isinstance(error, ConfigError) else str(error)
            if log:
                log(f"  video skipped: {error}")
    metrics["output_errors"] = errors
    write_json_atomic(directory / "metrics.json", metrics)
    return metrics


def _completed(directory: pathlib.Path, key: str, want: Sequence[str]) -> dict | None:
    """The saved metrics if this episode's results are complete and current."""
    try:
        metrics = json.loads((directory / "metrics.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if metrics.get("key") != key or not (directory / "trajectory.npz").is_file():
        return None
    if any(name not in metrics.get("outputs", {}) and name not in metrics.get("output_errors", {}) for name in want):
        return None
    return metrics


def run_suite(
    pairs: Sequence[tuple[str, str]],
    out_dir: pathlib.Path,
    *,
    settings: Mapping[str, float] | None = None,
    seed: int = 0,
    rerun: bool = True,
    videos: str = "highlights",
    progress=sys.stderr,
) -> list[dict]:
    """Run every (scenario, controller) pair; resume from ``out_dir``; write suite.json and suite.csv."""
    if videos not in ("all", "highlights", "none"):
        raise ConfigError(f"videos: expected all, highlights or none, got {videos!r}")
    settings = dict(settings or {})
    options = {k.removeprefix("ctrl."): v for k, v in settings.items() if k.startswith("ctrl.")}
    episodes = []
    for scenario_id, controller in pairs:
        episode = Episode(get_scenario(scenario_id).with_settings(settings), controller, seed, options)
        # fail on unknown names and options before any work (building a controller is cheap)
        load_controller(controller)(controller_context(episode.scenario, options, controller))
        episodes.append(episode)
    out_dir = ensure_output_dir(out_dir)
    results = []
    for i, episode in enumerate(episodes, start=1):
        label = f"[{i}/{len(episodes)}] {episode.scenario.id} x {episode.controller}"
        video = videos == "all" or (videos == "highlights" and (episode.scenario.id, episode.controller) in VIDEO_HIGHLIGHTS)
        want = [name for name, on in (("rerun", rerun), ("video", video)) if on]
        done = _completed(out_dir / episode.directory_name, episode_key(episode), want)
        if done is not None:
            results.append(done)
            print(f"{label}: already done ({'success' if done['success'] else 'failed'})", file=progress, flush=True)
            continue
        print(f"{label} ...", end="", file=progress, flush=True)
        metrics = run_episode(
            episode, out_dir, rerun=rerun, video=video, log=lambda m: print(m, file=progress, flush=True)
        )
        results.append(metrics)
        verdict = "success" if metrics["success"] else f"failed ({metrics['status']})"
        print(f" {verdict}, {metrics['wall_time_s']:.2f} s", file=progress, flush=True)
    write_json_atomic(out_dir / "suite.json", {"environment": environment_metadata(), "episodes": results})
    write_atomic(out_dir / "suite.csv", lambda temp: temp.write_text(csv_text(results), encoding="utf-8"))
    write_atomic(out_dir / "suite.md", lambda temp: temp.write_text(markdown_table(results) + "\n", encoding="utf-8"))
    return results


TABLE_COLUMNS = (
    ("scenario", "scenario", "{}"),
    ("controller", "controller", "{}"),
    ("success", "success", "{}"),
    ("status", "status", "{}"),
    ("settling_time_pendulum", "settle alpha (s, 2 deg)", "{:.2f}"),
    ("settling_time_arm", "settle theta (s)", "{:.2f}"),
    ("overshoot_percent", "overshoot (%)", "{:.1f}"),
    ("rms_theta_error", "RMS theta err (rad)", "{:.3f}"),
    ("max_abs_alpha", "max abs alpha (rad)", "{:.3f}"),
    ("control_effort_V2s", "effort (V^2 s)", "{:.1f}"),
    ("max_abs_voltage", "max abs V", "{:.1f}"),
    ("saturated_fraction", "saturated (%)", "{:.1%}"),
    ("compute_p99_us", "compute p99 (us)", "{:.1f}"),
    ("deadline_misses", "deadline misses", "{}"),
)


def _cell(value, fmt: str) -> str:
    return "-" if value is None else fmt.format(value)


def markdown_table(results: Sequence[Mapping]) -> str:
    """The suite's results as a Markdown table (bands stated in the headers)."""
    header = "| " + " | ".join(title for _, title, _ in TABLE_COLUMNS) + " |"
    rule = "|" + "---|" * len(TABLE_COLUMNS)
    rows = [
        "| " + " | ".join(_cell(r.get(key), fmt) for key, _, fmt in TABLE_COLUMNS) + " |" for r in results
    ]
    return "\n".join([header, rule, *rows])


def csv_text(results: Sequence[Mapping]) -> str:
    """All scalar metrics of every episode, one row each."""
    keys = sorted({k for r in results for k, v in r.items() if not isinstance(v, (dict, list))})
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=keys, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for r in results:
        writer.writerow({k: r.get(k) for k in keys})
    return buffer.getvalue()
