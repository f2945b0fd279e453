"""Episodes as units of work: run one, save its outputs, and run a whole suite with resume.

Each episode's results go to their own folder under the result-folder contract of
:mod:`furuta_bench.execution.results` (named by the scenario, controller, seed and a hash of everything
that determines the result; written whole or not at all; verified on resume). A suite run
again with the same output folder skips the episodes whose results are complete, so nothing is
lost or run twice; its tables (``suite.md``, ``suite.csv``, ``suite.json``) cover every
complete episode in the folder, so runs of different subsets add up instead of replacing each
other. A controller that fails in any way is a recorded fault of its episode; a person's Ctrl-C
stops the suite cleanly (the tables cover what finished) and the next run resumes.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import hashlib
import io
import json
import pathlib
import sys
import time
from collections.abc import Callable, Mapping, Sequence

from furuta_bench.core import numeric_env
from furuta_bench.core.errors import ConfigError
from furuta_bench.core.frozen import FrozenMap
from furuta_bench.core.interrupts import watch_sigint
from furuta_bench.core.io import ensure_output_dir, write_atomic, write_json_atomic
from furuta_bench.core.options import has_input_files, input_file_digests, settings_from_options
from furuta_bench.core.time_limit import check_time_limit
from furuta_bench.execution.controller_specs import ControllerSpec, check_supports, resolve_controller
from furuta_bench.execution.declarations import learn_controller
from furuta_bench.execution.folder_lock import folder_lock
from furuta_bench.execution.results import (
    SCHEMA_VERSION,
    check_numeric_environment,
    clean_output_dir,
    commit_staging,
    file_record,
    folder_name,
    run_key,
    staging_dir,
    verified_metrics,
)
from furuta_bench.sim.metrics import TIMING_KEYS, episode_metrics
from furuta_bench.sim.runner import controller_context, controller_options, run
from furuta_bench.sim.scenarios import Scenario, get_scenario
from furuta_bench.sim.settings import controller_settings
from furuta_bench.sim.trajectory import environment_metadata

__all__ = [
    "DEFAULT_SUITE",
    "Episode",
    "episode_key",
    "prepare_episode",
    "run_episode",
    "select_pairs",
    "run_suite",
    "SuiteInterrupted",
    "TABLE_COLUMNS",
    "TIMING_COLUMNS",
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


class SuiteInterrupted(KeyboardInterrupt):
    """A person stopped the suite (Ctrl-C); ``results`` are the episodes that finished."""

    def __init__(self, results: list[dict], out_dir: pathlib.Path) -> None:
        super().__init__("suite interrupted")
        self.results, self.out_dir = results, out_dir


@dataclasses.dataclass(frozen=True)
class Episode:
    """One run to do: scenario (with settings applied), controller and its options, seed.

    ``settings`` are the ``--set`` values that made ``scenario`` (shown in tables; their effect is
    already in the scenario's data and so in the key).
    """

    scenario: Scenario
    controller: str
    seed: int = 0
    controller_options: Mapping[str, object] = dataclasses.field(default_factory=FrozenMap)
    settings: Mapping[str, object] = dataclasses.field(default_factory=FrozenMap)
    source_sha256: str | None = None
    """sha256 of an own controller file (``file.py:factory``), so editing it is a different run."""
    input_sha256: Mapping[str, str] = dataclasses.field(default_factory=FrozenMap)
    """sha256 of each file a controller option names (an ``InputFile`` option: a policy, a GP
    model), by option: editing the file is a different run, as editing the controller is."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "controller_options", FrozenMap(self.controller_options))
        object.__setattr__(self, "settings", FrozenMap(self.settings))
        object.__setattr__(self, "input_sha256", FrozenMap(self.input_sha256))

    def key_options(self) -> dict[str, object]:
        """What the run key holds besides the scenario, controller and seed: the options the controller
        is built with (its device tuning included) and the hashes of the code and files it reads."""
        options = controller_options(self.scenario, self.controller_options, self.controller)
        if self.source_sha256:
            options["__source_sha256__"] = self.source_sha256
        if self.input_sha256:
            options["__input_sha256__"] = dict(self.input_sha256)
        return options

    # The key and the folder name are computed once per episode object (hashing the scenario's
    # data takes a few ms and a sweep asks for them several times); the episode is frozen, and a
    # pickled episode carries them to its worker.
    @functools.cached_property
    def key(self) -> str:
        return run_key(self.scenario.spec_hash(), self.controller, self.key_options(), self.seed)

    @functools.cached_property
    def directory_name(self) -> str:
        return folder_name(self.scenario.id, self.controller, self.seed, self.key)


def episode_key(episode: Episode) -> str:
    """sha256 of everything that determines the episode's result (:func:`furuta_bench.execution.results.run_key`)."""
    return episode.key


def _settings_text(settings: Mapping[str, object]) -> str:
    return " ".join(f"{k}={v}" for k, v in sorted(settings.items())) or "-"


def input_digests(spec: ControllerSpec, scenario: Scenario, options: Mapping[str, object]) -> dict[str, str]:
    """The sha256 of every file the controller's ``InputFile`` options name, by option ({} when its
    settings declare none); a bad option is the ConfigError its declaration words."""
    merged = controller_options(scenario, options, spec.name)
    if spec.factory is None:  # learned in a child process: its InputFile options and their defaults
        digests = {}
        for name, default in spec.facts.input_files.items():
            path = merged.get(name, default)
            if path:
                try:
                    digests[name] = hashlib.sha256(pathlib.Path(str(path)).expanduser().read_bytes()).hexdigest()
                except OSError as error:
                    raise ConfigError(f"controller {spec.name}: ctrl.{name}: cannot read {path!r} ({error.strerror or error})") from None
        return digests
    settings_type = getattr(spec.factory, "settings_type", None)
    if settings_type is None or not has_input_files(settings_type):
        return {}
    return input_file_digests(settings_from_options(settings_type(), merged, spec.name))


def prepare_episode(
    scenario: Scenario,
    controller: ControllerSpec | str,
    seed: int = 0,
    *,
    options: Mapping[str, object] | None = None,
    settings: Mapping[str, object] | None = None,
) -> tuple[Episode, ControllerSpec]:
    """Validate an episode before anything touches the disk: the seed, the device (the controller
    must declare it: :func:`~furuta_bench.execution.controller_specs.check_supports`), and the controller's
    options (a registered controller's factory is built once with the real context: a bad option is
    a ConfigError now; a file or module named by ``controller`` is learned, and its options checked,
    in a child process: :func:`~furuta_bench.execution.declarations.learn_controller`)."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"--seed: expected a whole number >= 0, got {seed!r}")
    if not isinstance(controller, ControllerSpec):
        controller = learn_controller(controller, [(scenario, options or {})])
    spec = controller
    check_supports(spec, scenario.plant)
    digests = input_digests(spec, scenario, options or {})
    episode = Episode(scenario, spec.name, seed, dict(options or {}), dict(settings or {}), spec.source_sha256, digests)
    if spec.factory is None:
        return episode, spec  # its options were checked where it was learned
    context = controller_context(scenario, episode.controller_options, spec.name)
    try:
        spec.factory(context)
    except ConfigError:
        raise
    except Exception as error:  # a factory that crashes is the controller's fault, found when the episode runs
        del error
    return episode, spec


def run_episode(
    episode: Episode,
    out_dir: pathlib.Path,
    *,
    rerun: bool = False,
    video: bool = False,
    plot: bool = True,
    log: Callable[[str], None] | None = None,
    factory=None,
) -> dict:
    """Run one episode, save trajectory + metrics (+ plot, recording, video); returns the metrics.

    All outputs are written into a staging folder and swapped in whole (:mod:`furuta_bench.execution.results`).
    Output problems (no GL for the video, no rerun-sdk) are reported in ``output_errors`` and
    never lose the results.
    """
    factory = factory if factory is not None else resolve_controller(episode.controller).factory
    started = time.perf_counter()
    trajectory = run(
        episode.scenario,
        factory,
        episode.seed,
        controller_name=episode.controller,
        controller_options=episode.controller_options,
    )
    elapsed = time.perf_counter() - started
    target = ensure_output_dir(out_dir) / episode.directory_name
    staging = staging_dir(target)
    trajectory.save(staging)
    metrics = episode_metrics(trajectory, episode.scenario)
    metrics.update(
        schema_version=SCHEMA_VERSION,
        settings=dict(episode.settings),
        controller_options=dict(episode.controller_options),
        **({"input_sha256": dict(episode.input_sha256)} if episode.input_sha256 else {}),
        wall_time_s=elapsed,
        real_time_factor=float(trajectory.t[-1] / elapsed) if elapsed > 0 else None,
        key=episode.key,
        output_dir=str(target),
        numeric_environment=numeric_env.tag(trajectory.metadata.get("numeric_environment")),
    )
    outputs = {"trajectory": "trajectory.npz"}
    errors: dict[str, str] = {}

    def attempt(name: str, make: Callable[[], pathlib.Path]) -> None:
        try:
            outputs[name] = make().name
        except Exception as error:  # an output problem never loses the results
            errors[name] = str(error) if isinstance(error, ConfigError) else f"{type(error).__name__}: {error}"
            if log and name == "video":
                log(f"  video skipped: {errors[name]}")

    if plot:
        from furuta_bench.outputs.plots import plot_run

        attempt("plot", lambda: plot_run(trajectory, staging / "plot.png", scenario=episode.scenario))
    if rerun:

        def recording() -> pathlib.Path:
            from furuta_bench.devices.mjcf import load_model
            from furuta_bench.outputs.recording import write_run_recording

            model, _ = load_model(episode.scenario.plant, episode.scenario.true_params())
            return write_run_recording(staging / "run.rrd", trajectory, model, recording_id=episode.directory_name)

        attempt("rerun", recording)
    if video:
        if log:
            log(f"  rendering video.mp4 ({trajectory.t[-1]:.0f} s of simulation) ...")

        def rendering() -> pathlib.Path:
            from furuta_bench.outputs.video import render_video

            return render_video(staging, staging / "video.mp4")

        attempt("video", rendering)
    files = ["trajectory.npz", "trajectory.json", *(outputs[k] for k in outputs if k != "trajectory")]
    metrics["files"] = {name: file_record(staging / name) for name in files}
    metrics["outputs"] = {name: str(target / file) for name, file in outputs.items()}
    metrics["output_errors"] = errors
    write_json_atomic(staging / "metrics.json", metrics)
    commit_staging(staging, target)
    return metrics


def select_pairs(
    *,
    plant: str | None = None,
    controllers: Sequence[str] = (),
    scenarios: Sequence[str] = (),
) -> tuple[tuple[str, str], ...]:
    """The (scenario, controller) pairs a suite runs.

    No filters: :data:`DEFAULT_SUITE` (``plant`` keeps one plant's). Only ``controllers`` or only
    ``scenarios``: the default suite's pairs with those. Both: every given controller on every
    given scenario (so your own controller runs on the scenarios you pick).
    """
    if controllers and scenarios:
        pairs = tuple((s, c) for s in scenarios for c in controllers)
    else:
        pairs = tuple(p for p in DEFAULT_SUITE if (not scenarios or p[0] in scenarios) and (not controllers or p[1] in controllers))
    if plant is not None:
        pairs = tuple(p for p in pairs if get_scenario(p[0]).plant == plant)
    if not pairs:
        raise ConfigError(
            "suite: no episodes match the --plant/--controller/--scenario filters (give both --controller and --scenario to run any pair)"
        )
    return pairs


def _options_for(spec: ControllerSpec, options: Mapping[str, object]) -> dict[str, object]:
    declared = spec.option_names
    return dict(options) if declared is None else {k: v for k, v in options.items() if k in declared}


def run_suite(
    pairs: Sequence[tuple[str, str]],
    out_dir: pathlib.Path,
    *,
    settings: Mapping[str, object] | None = None,
    seed: int = 0,
    rerun: bool = True,
    videos: str = "highlights",
    progress=sys.stderr,
    jobs: int = 1,
    allow_mixed_env: bool = False,
    break_lock: bool = False,
    episode_time_limit: float | None = None,
) -> list[dict]:
    """Run every (scenario, controller) pair; resume from ``out_dir``; write the folder's tables.

    ``ctrl.X`` settings go to the controllers that declare option ``X`` (an option no selected
    controller declares is a ConfigError). Everything is validated before the disk is touched.
    The episodes go through the sweep engine's executors, one path for any ``jobs``: a process pool
    of ``jobs`` workers (crash retry, ``worker_crash``), or for one job and only registered
    controllers the serial executor; a controller file or module is never imported here (it is
    learned in a child process, :func:`~furuta_bench.execution.declarations.learn_controller`) and
    runs on the pool even for one job. Each episode runs under ``episode_time_limit`` seconds of
    wall time (None: the default for its duration; :mod:`furuta_bench.core.time_limit`), past which
    it is a ``worker_timeout``. The results and tables are the same for any number of jobs.
    A folder holding episodes of another numeric environment is refused unless ``allow_mixed_env``.
    The folder is locked while the suite writes (:mod:`furuta_bench.execution.folder_lock`; ``break_lock``
    takes over a lock whose holder is gone).
    """
    if videos not in ("all", "highlights", "none"):
        raise ConfigError(f"videos: expected all, highlights or none, got {videos!r}")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ConfigError(f"--jobs: expected a whole number >= 1, got {jobs!r}")
    episode_time_limit = check_time_limit(episode_time_limit)
    settings = dict(settings or {})
    options = controller_settings(settings)
    scenarios_of: dict[str, list[Scenario]] = {}
    for scenario_id, controller in pairs:
        scenarios_of.setdefault(controller, []).append(get_scenario(scenario_id).with_settings(settings))
    specs = {controller: learn_controller(controller, [(s, options) for s in scenarios]) for controller, scenarios in scenarios_of.items()}
    episodes: list[tuple[Episode, ControllerSpec]] = []
    used_options: set[str] = set()
    for scenario_id, controller in pairs:
        spec = specs[controller]
        mine = _options_for(spec, options)
        used_options |= set(mine)
        scenario = get_scenario(scenario_id).with_settings(settings)
        episodes.append(prepare_episode(scenario, spec, seed, options=mine, settings=settings))
    unused = sorted(set(options) - used_options)
    if unused:
        raise ConfigError(
            f"--set {', '.join('ctrl.' + u for u in unused)}: no selected controller declares this option "
            f"(controllers: {', '.join(specs)}; see furuta-bench list --controller NAME)"
        )
    in_process = jobs == 1 and all(spec.factory is not None for spec in specs.values())
    expected = numeric_env.tag(numeric_env.current()) if in_process else numeric_env.expected_for_workers()
    check_numeric_environment(pathlib.Path(out_dir), expected, allow_mixed_env)
    out_dir = ensure_output_dir(out_dir)
    with folder_lock(out_dir, command=f"suite of {len(episodes)} episodes", break_lock=break_lock):
        clean_output_dir(out_dir)
        results: list[dict | None] = [None] * len(episodes)
        try:
            with watch_sigint():
                _run_episodes(episodes, out_dir, (rerun, videos), (jobs, in_process, episode_time_limit), progress, results)
        except KeyboardInterrupt:
            finished = [r for r in results if r is not None]
            _write_tables(out_dir, finished)
            raise SuiteInterrupted(finished, out_dir) from None
        finished = [r for r in results if r is not None]  # definition order, whatever order they finished in
        _write_tables(out_dir, finished)
    return finished


def _wants_video(episode: Episode, videos: str) -> bool:
    return videos == "all" or (videos == "highlights" and (episode.scenario.id, episode.controller) in VIDEO_HIGHLIGHTS)


def _already_done(out_dir: pathlib.Path, episode: Episode, rerun: bool, video: bool) -> dict | None:
    """The episode's verified metrics when its folder has every output this run asks for (or its reason why not)."""
    want = [name for name, on in (("rerun", rerun), ("video", video)) if on]
    done = verified_metrics(out_dir / episode.directory_name, episode.key)
    if done is not None and all(name in done.get("outputs", {}) or name in done.get("output_errors", {}) for name in want):
        return done
    return None


def _verdict(metrics: Mapping) -> str:
    """``success``, ``failed (status)``, or for an episode that ended early the reason (a controller's exception's last line)."""
    if metrics["success"]:
        return "success"
    early = next((r for r in metrics.get("failure_reasons") or [] if r.startswith("episode ended early: ") and " at t = " in r), None)
    return f"failed ({early.removeprefix('episode ended early: ')})" if early else f"failed ({metrics['status']})"


def _run_episodes(
    episodes, out_dir: pathlib.Path, outputs: tuple[bool, str], execution: tuple[int, bool, float | None], progress, results: list
) -> None:
    """The suite's episodes on the serial executor (``in_process``) or a process pool of ``jobs``
    (:mod:`furuta_bench.execution.sweeps.executors`), each under its time limit, each result put in its
    slot of ``results`` as it finishes (so an interrupt keeps the finished ones)."""
    rerun, videos = outputs
    jobs, in_process, time_limit = execution
    from furuta_bench.execution.sweeps.engine import outcome_metrics
    from furuta_bench.execution.sweeps.executors import run_tasks
    from furuta_bench.execution.sweeps.work import SweepEpisode, Task

    total = len(episodes)
    tasks = []
    for i, (episode, _spec) in enumerate(episodes):
        video = _wants_video(episode, videos)
        done = _already_done(out_dir, episode, rerun, video)
        if done is not None:
            print(f"[{i + 1}/{total}] {episode.scenario.id} x {episode.controller}: already done ({_verdict(done)})", file=progress, flush=True)
            results[i] = done
            continue
        # The nominal signal perturbation: the same key and folder as the suite's own episode.
        fields = {f.name: getattr(episode, f.name) for f in dataclasses.fields(Episode)}
        tasks.append(Task(i, SweepEpisode(**fields), plot=True, rerun=rerun, video=video, time_limit_s=time_limit))
    if not tasks:
        return
    where = "in this process" if in_process else f"on {jobs} worker process{'es' if jobs > 1 else ''}"
    print(f"{len(tasks)} episodes {where} ...", file=progress, flush=True)
    for count, (task, outcome) in enumerate(run_tasks(tasks, "serial" if in_process else "processes", jobs), start=1):
        metrics = results[task.index] = outcome_metrics(out_dir, task.episode, outcome)
        label = f"[{task.index + 1}/{total}] {task.episode.scenario.id} x {task.episode.controller}"
        wall = f", {metrics['wall_time_s']:.2f} s" if "wall_time_s" in metrics else ""
        print(f"{label}: {_verdict(metrics)}{wall} ({count} of {len(tasks)} finished)", file=progress, flush=True)


def folder_results(out_dir: pathlib.Path, first: Sequence[Mapping] = ()) -> list[dict]:
    """Every complete episode in ``out_dir``: ``first`` (this run's, in its order), then the others by folder name."""
    seen = {r.get("key") for r in first}
    others = []
    for directory in sorted(p for p in out_dir.iterdir() if p.is_dir() and not p.name.startswith(".")):
        try:
            key = json.loads((directory / "metrics.json").read_text(encoding="utf-8")).get("key")
        except (OSError, ValueError, AttributeError):
            continue
        if key in seen:
            continue
        metrics = verified_metrics(directory, key)
        if metrics is not None:
            others.append(metrics)
    return [dict(r) for r in first] + others


def _identity(row: Mapping) -> str:
    """What a person asked for: scenario, controller, seed and settings (not the key, which also holds code and files)."""
    return json.dumps([row.get("scenario"), row.get("controller"), row.get("seed"), row.get("settings") or {}], sort_keys=True, default=str)


def mark_currency(everything: Sequence[Mapping], current: Sequence[Mapping]) -> list[dict]:
    """Every row with ``current``: ``this run`` (one of ``current``), ``superseded`` (an earlier run of an
    episode this run asked for again, whose key no longer matches: the controller file, a default or
    the scenario changed) or ``earlier run`` (an episode this run did not ask for)."""
    keys = {row.get("key") for row in current}
    asked = {_identity(row) for row in current}
    marked = []
    for row in everything:
        state = "this run" if row.get("key") in keys else "superseded" if _identity(row) in asked else "earlier run"
        marked.append({**row, "current": state})
    return marked


def _write_tables(out_dir: pathlib.Path, results: Sequence[Mapping]) -> None:
    everything = mark_currency(folder_results(out_dir, results), results)
    write_json_atomic(out_dir / "suite.json", {"schema_version": SCHEMA_VERSION, "environment": environment_metadata(), "episodes": everything})
    write_atomic(out_dir / "suite.csv", lambda temp: temp.write_text(csv_text(everything), encoding="utf-8"))
    write_atomic(out_dir / "suite.md", lambda temp: temp.write_text(markdown_table(everything) + "\n", encoding="utf-8"))


TABLE_COLUMNS = (
    ("scenario", "scenario", "{}"),
    ("controller", "controller", "{}"),
    ("success", "success", "{}"),
    ("status", "status", "{}"),
    ("settling_time_balanced", "settle balanced (s, 2 deg)", "{:.2f}"),
    ("settling_time_tracked", "settle tracked (s)", "{:.2f}"),
    ("overshoot_percent", "overshoot (%)", "{:.1f}"),
    ("rms_tracked_error", "RMS tracked err (rad)", "{:.3f}"),
    ("max_abs_balanced", "max abs balanced (rad)", "{:.3f}"),
    ("control_effort_V2s", "effort (V^2 s)", "{:.1f}"),
    ("max_abs_voltage", "max abs V", "{:.1f}"),
    ("saturated_fraction", "saturated (%)", "{:.1%}"),
)
"""Deterministic columns: the same on every supported CPU in the pinned numeric environment (docs/determinism.md)."""
KNIFE_EDGE_COLUMN = ("knife_edge", "knife-edge (+-1/2 count start)", "{}")
"""Shown when the rows carry a :mod:`furuta_bench.execution.knife_edge` verdict (``suite --knife-edge``)."""
TIMING_COLUMNS = (
    ("compute_p99_us", "compute p99 (us) *", "{:.1f}"),
    ("deadline_misses_after_warmup", "deadline misses *", "{}"),
    ("realtime_success", "real time *", "{}"),
)
"""Machine-dependent columns (marked ``*`` in the tables), kept after the deterministic ones."""
TIMING_FOOTNOTE = "\\* machine-dependent (wall time of `step` on the machine that ran it; the first tick is warm-up and not counted)."


def _cell(value, fmt: str) -> str:
    return "-" if value is None else fmt.format(value)


def markdown_table(results: Sequence[Mapping]) -> str:
    """The results as a Markdown table (bands stated in the headers, timing columns marked)."""
    columns = list(TABLE_COLUMNS)
    if any(r.get("settings") for r in results):
        columns.insert(2, ("settings", "settings", "{}"))
    if any("knife_edge" in r for r in results):
        columns.insert(columns.index(("success", "success", "{}")) + 1, KNIFE_EDGE_COLUMN)
    if any(r.get("current") not in (None, "this run") for r in results):  # the folder holds other runs' episodes: say which row is which
        columns.insert(2, ("current", "current", "{}"))
    columns += TIMING_COLUMNS
    header = "| " + " | ".join(title for _, title, _ in columns) + " |"
    rule = "|" + "---|" * len(columns)
    rows = [
        "| " + " | ".join(_settings_text(r.get("settings") or {}) if key == "settings" else _cell(r.get(key), fmt) for key, _, fmt in columns) + " |"
        for r in results
    ]
    return "\n".join([header, rule, *rows, "", TIMING_FOOTNOTE])


def csv_text(results: Sequence[Mapping]) -> str:
    """All scalar metrics of every episode, one row each (timing columns last, marked ``*``)."""
    scalar = sorted({k for r in results for k, v in r.items() if not isinstance(v, (dict, list))})
    keys = [k for k in scalar if k not in TIMING_KEYS] + [k for k in scalar if k in TIMING_KEYS]
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([f"{k} *" if k in TIMING_KEYS else k for k in keys])
    for r in results:
        writer.writerow([r.get(k) for k in keys])
    return buffer.getvalue()
