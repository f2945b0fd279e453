"""Saved episodes of a results folder, the command that reproduces each, and one web page per episode.

A suite, sweep or robustness folder lists its episodes in ``suite.json`` or ``sweep.json`` (a
robustness folder has a ``sweep.json`` too); each complete episode has its own folder (the
result-folder contract of :mod:`furuta_bench.execution.results`) with ``metrics.json`` and
``trajectory.json`` (whose metadata holds the scenario's full data and hash). Nothing is run.

**The reproducing command.** :func:`reproduction` builds ``furuta-bench run --plant P --scenario S
--controller C --seed N --set K=V ...`` from the episode's recorded ``settings`` (the ``--set``
values that made it; ``ctrl.X`` taken from its ``controller_options``, so a suite's option meant
for another controller is not passed) plus any scenario value the settings do not account for,
found by comparing the saved scenario data with the rebuilt one (a robustness study sets its
episode ``duration`` without recording it). Floats are written with ``repr`` (exact round trip).
The command is then checked: its arguments go through ``run``'s own steps
(``parse_set_arguments``, the settings model, ``ctrl.`` options, ``--perturb``) and must rebuild
the episode's key (scenario data hash, controller, options, seed): then the command runs the same
episode, and determinism gives the same metrics. A robustness signal perturbation (velocity or
voltage noise, actuator lag) is given as ``--perturb KEY=VALUE``
(:mod:`furuta_bench.execution.perturb_option`); added torque pulses have no ``run`` option: such a
command is marked unverified, with the reason.

**Pages** (:func:`write_episode_pages`): ``DIR/episodes/<episode-folder>.html``, so the result
folders themselves are never written to. A page shows the deterministic metrics (the
machine-dependent ones apart), the settings, the plot (the episode's ``plot.png``; without one a
plot is drawn from ``trajectory.npz`` by :func:`furuta_bench.outputs.plots.plot_run` into
``DIR/episodes/<episode-folder>.png``), the video (``video.mp4``), the reproducing command, and the
``rerun`` command and a file link for ``run.rrd``. All links are relative: the pages open from the
disk with no server and make no network request; the commands a page shows name paths inside the
results folder relative to it (run them there: :func:`furuta_bench.reporting.html.shown_command`).

**Integrity.** Each episode folder is checked against its ``manifest.json``
(:func:`furuta_bench.execution.results.manifest_problem`) and its ``metrics.json``'s
``schema_version`` against the versions this code reads (:data:`~furuta_bench.execution.results.READABLE_SCHEMAS`):
:attr:`SavedEpisode.integrity_problem` says why a folder does not verify, :attr:`SavedEpisode.integrity_mark`
is the short mark every table shows for it. A page of a folder that does not verify says so at its top;
a folder of an unknown ``schema_version`` is not shown as data at all (its page lists its files only).
A results table (``sweep.json``, ``suite.json``) of an unknown ``schema_version`` is refused
(:func:`check_table_schema`: one ConfigError line, exit 2 from the CLI). The manifest catches
accidents and hand edits, not deliberate forgery: whoever edits a file can rewrite the manifest too.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
import pathlib
import shlex
from collections.abc import Mapping, Sequence

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.io import json_safe, write_atomic
from furuta_bench.execution.results import READABLE_SCHEMAS, manifest_problem
from furuta_bench.reporting.html import definition_table, escape, page, shown_command, shown_path
from furuta_bench.sim.metrics import TIMING_KEYS, with_current_names
from furuta_bench.sim.scenarios import current_names
from furuta_bench.sim.settings import controller_settings, recorded_settings

__all__ = [
    "EPISODE_PAGES",
    "SavedEpisode",
    "Reproduction",
    "UNVERIFIED",
    "unknown_schema",
    "check_table_schema",
    "results_table",
    "saved_episodes",
    "entries_without_folder",
    "deterministic_metrics",
    "timing_metrics",
    "reproduction",
    "episode_page_name",
    "write_episode_pages",
]

EPISODE_PAGES = "episodes"
"""The sub-folder of a results folder that holds the episode pages (and the plots drawn for them)."""

_BOOKKEEPING = frozenset(
    {"schema_version", "settings", "controller_options", "key", "output_dir", "outputs", "files", "output_errors", "worker", "perturbation"}
)
_TOP_LEVEL = ("duration", "control_period", "tracked_limit", "physics_timestep", "deadline", "simulator")
_SECTIONS = ("sensor", "actuator", "success")
_EXPRESSIBLE = frozenset({*_TOP_LEVEL, *_SECTIONS, "true_overrides", "prior_overrides", "watchdog_limits"})

UNVERIFIED = "does not verify"
"""The mark of a table row whose episode folder does not verify against its manifest (the reason is its tooltip)."""


def unknown_schema(version: object) -> str | None:
    """``unknown schema_version N`` when results of schema ``version`` cannot be read here, else None."""
    return None if version in READABLE_SCHEMAS else f"unknown schema_version {version!r}"


def check_table_schema(path: pathlib.Path, data: Mapping) -> None:
    """Refuse a whole results table (``sweep.json``, ``suite.json``, ``robustness.json``) of a
    ``schema_version`` this version cannot read: its fields may mean something else, so none is published."""
    version = data.get("schema_version")
    if version not in READABLE_SCHEMAS:
        raise ConfigError(
            f"report: {path}: schema_version is {version!r}, expected one of {', '.join(map(str, READABLE_SCHEMAS))} "
            "(written by another version of furuta-bench?)"
        )


@dataclasses.dataclass(frozen=True)
class SavedEpisode:
    """One complete episode folder: its ``metrics.json`` and ``trajectory.json``'s metadata; or
    (``folder`` None) a table entry with no folder, such as a ``worker_crash`` (``metrics`` the entry)."""

    folder: pathlib.Path | None
    metrics: Mapping
    metadata: Mapping

    @property
    def name(self) -> str:
        return self.folder.name if self.folder is not None else f"no-folder-{str(self.metrics.get('key'))[:10]}"

    @functools.cached_property
    def integrity_problem(self) -> str | None:
        """Why the folder does not verify (its manifest, an unknown ``schema_version``), or None;
        the page says it (catches accidents and hand edits, not forgery: :data:`~furuta_bench.execution.results.MANIFEST`)."""
        if self.folder is None:
            return None
        version = self.metrics.get("schema_version")
        if version not in READABLE_SCHEMAS:
            return f"metrics.json has schema_version {version!r}; this version reads {', '.join(map(str, READABLE_SCHEMAS))}"
        return manifest_problem(self.folder)

    @property
    def schema_problem(self) -> str | None:
        """``unknown schema_version N`` when the folder's ``metrics.json`` is of a schema this version
        cannot read (then none of its values is shown as data), else None."""
        return None if self.folder is None else unknown_schema(self.metrics.get("schema_version"))

    @property
    def integrity_mark(self) -> str | None:
        """The short mark a table shows for the folder: the :attr:`schema_problem`, :data:`UNVERIFIED`,
        or None when it verifies (or has no folder)."""
        if self.integrity_problem is None:
            return None
        return self.schema_problem or UNVERIFIED

    def file(self, name: str) -> pathlib.Path | None:
        if self.folder is None:
            return None
        path = self.folder / name
        return path if path.is_file() else None


def results_table(directory: pathlib.Path) -> tuple[str, dict]:
    """``(file name, data)`` of the folder's episode table: ``sweep.json``, else ``suite.json``."""
    directory = pathlib.Path(directory)
    for name in ("sweep.json", "suite.json"):
        path = directory / name
        if path.is_file():
            try:
                data = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as error:
                raise ConfigError(f"report: cannot read {path} ({error})") from None
            if not isinstance(data, dict) or not isinstance(data.get("episodes"), list):
                raise ConfigError(f"report: {path} is not a results table (no 'episodes' list)")
            check_table_schema(path, data)
            data["episodes"] = [with_current_names(e) if isinstance(e, dict) else e for e in data["episodes"]]  # schema 2's names
            return name, data
    raise ConfigError(f"report {directory}: no sweep.json or suite.json there (run furuta-bench suite, sweep or robustness first)")


def _read_json(path: pathlib.Path) -> dict | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def saved_episodes(directory: pathlib.Path, entries: Sequence[Mapping] | None = None) -> list[SavedEpisode]:
    """The complete episodes of the folder's table, in its order (entries without a folder, such as
    ``worker_crash``, are left out). The folder is found by name inside ``directory``, so a results
    folder that was moved still works."""
    directory = pathlib.Path(directory)
    if entries is None:
        entries = results_table(directory)[1]["episodes"]
    episodes = []
    for entry in entries:
        name = pathlib.Path(str(entry.get("output_dir") or "")).name
        if not name:
            continue
        metrics = _read_json(directory / name / "metrics.json")
        trajectory = _read_json(directory / name / "trajectory.json")
        if metrics is None or trajectory is None:
            continue
        episodes.append(SavedEpisode(directory / name, with_current_names(metrics), trajectory.get("metadata") or {}))
    return episodes


def entries_without_folder(directory: pathlib.Path, entries: Sequence[Mapping]) -> list[SavedEpisode]:
    """The table's entries that have no complete folder (``worker_crash``, ``worker_error``), as
    :class:`SavedEpisode` with ``folder`` None."""
    complete = {e.name for e in saved_episodes(directory, entries)}
    return [
        SavedEpisode(None, dict(entry), {})
        for entry in entries
        if entry.get("key") and pathlib.Path(str(entry.get("output_dir") or "")).name not in complete
    ]


def _is_scalar(value: object) -> bool:
    return value is None or isinstance(value, (bool, int, float, str))


def deterministic_metrics(metrics: Mapping) -> dict[str, object]:
    """The metrics that are the same on every machine (scalars and ``failure_reasons``), in saved order."""
    return {k: v for k, v in metrics.items() if k not in TIMING_KEYS and k not in _BOOKKEEPING and (_is_scalar(v) or k == "failure_reasons")}


def timing_metrics(metrics: Mapping) -> dict[str, object]:
    """The machine-dependent metrics (wall time of ``step``; :data:`furuta_bench.sim.metrics.TIMING_KEYS`)."""
    return {k: metrics[k] for k in TIMING_KEYS if k in metrics}


@dataclasses.dataclass(frozen=True)
class Reproduction:
    """The ``furuta-bench run`` command of a saved episode and whether it was checked to rebuild it."""

    argv: tuple[str, ...]
    """The arguments after ``furuta-bench``."""
    settings: Mapping[str, object]
    """Every ``--set`` value of the command (``ctrl.X`` included), as the episode had them."""
    verified: bool
    """The command's arguments, taken as ``run`` takes them, rebuild the episode's key."""
    notes: tuple[str, ...] = ()
    """Why the command is not verified, or what else to know."""

    @property
    def text(self) -> str:
        return "furuta-bench " + shlex.join(self.argv)


def _format_value(value: object) -> str | None:
    """``--set`` text that parses back to ``value`` (None if there is none)."""
    if isinstance(value, bool) or value is None:
        return None
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else None
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str) and value.strip() == value and value:
        return value
    return None


def _plain(data: object) -> object:
    return json.loads(json.dumps(json_safe(data), sort_keys=True, default=str))


def _scenario_differences(stored: Mapping, rebuilt: Mapping) -> tuple[dict[str, object], list[str]]:
    """``--set`` values that turn ``rebuilt`` into ``stored`` (both ``Scenario.to_dict`` data), and
    what no ``--set`` can express. A field the saved data lacks (added to scenarios since) is left to the key check."""
    extra: dict[str, object] = {}
    missing: list[str] = []
    for key in _TOP_LEVEL:
        if stored.get(key) != rebuilt.get(key):
            extra[key] = stored.get(key)
    for section in _SECTIONS:
        saved, built = stored.get(section) or {}, rebuilt.get(section) or {}
        for field in sorted(set(saved) | set(built)):
            if saved.get(field) != built.get(field):
                extra[f"{section}.{field}"] = saved.get(field)
    for section, prefix in (("true_overrides", ""), ("prior_overrides", "prior."), ("watchdog_limits", "")):
        saved, built = stored.get(section) or {}, rebuilt.get(section) or {}
        for field in sorted(set(saved) | set(built)):
            if field not in saved:
                missing.append(f"{section} without {field}")
            elif saved[field] != built.get(field):
                extra[prefix + field] = saved[field]
    if stored.get("disturbances") != rebuilt.get("disturbances"):
        count = len(stored.get("disturbances") or []) - len(rebuilt.get("disturbances") or [])
        missing.append(f"its disturbances ({count:+d} torque pulses against the scenario's own)" if count else "its disturbances")
    for key in sorted(set(stored) | set(rebuilt)):
        if key in stored and key not in _EXPRESSIBLE and key != "disturbances" and stored[key] != rebuilt.get(key):
            missing.append(f"scenario field {key}")
    return extra, missing


def _command_key(plant: str, scenario: str, controller: str, seed: int, set_texts: Sequence[str], perturb_texts: Sequence[str]) -> str:
    """The key of the episode ``furuta-bench run`` runs with these arguments, found by the same
    functions as ``run`` (``parse_set_arguments`` on the ``--set`` texts, the settings model, the
    ``--perturb`` option), without running it. That the command's argv parses into these
    arguments is the CLI's own test (``tests/test_report_pages.py``)."""
    from furuta_bench.core.set_arguments import parse_set_arguments
    from furuta_bench.execution.perturb_option import with_perturbation
    from furuta_bench.execution.suite import Episode
    from furuta_bench.sim.scenarios import get_scenario, scenario_id

    settings = parse_set_arguments(set_texts)
    built = get_scenario(scenario_id(plant, scenario)).with_settings(settings)
    episode = with_perturbation(Episode(built, controller, seed, controller_settings(settings), settings), list(perturb_texts))
    return episode.key


def reproduction(episode: SavedEpisode) -> Reproduction:
    """The command that runs ``episode`` again (see the module docstring), checked against its key."""
    from furuta_bench.sim.scenarios import get_scenario

    metrics, notes = episode.metrics, []
    scenario_id = str(metrics.get("scenario") or episode.metadata.get("scenario_id"))
    controller, seed = str(metrics.get("controller")), int(metrics.get("seed") or 0)
    settings = recorded_settings(metrics)
    stored = episode.metadata.get("scenario")
    try:
        base = get_scenario(scenario_id)
        if isinstance(stored, Mapping):
            extra, missing = _scenario_differences(_plain(current_names(stored)), _plain(base.with_settings(settings).to_dict()))
            settings.update(extra)
            notes += [f"no furuta-bench run option sets {what}: the command runs the episode without it" for what in missing]
    except ConfigError as error:
        notes.append(f"the scenario is not a built-in one ({error}); give --scenario FILE.toml:NAME")
    perturbation = {k: float(v) for k, v in (metrics.get("perturbation") or {}).items()}
    perturb_texts = [f"{k}={perturbation[k]!r}" for k in sorted(perturbation)]
    plant, _, short = scenario_id.partition("/")
    argv = ["run", "--plant", plant, "--scenario", short, "--controller", controller, "--seed", str(seed)]
    set_texts = []
    for key in sorted(settings):
        text = _format_value(settings[key])
        if text is None:
            notes.append(f"--set {key}: the value {settings[key]!r} cannot be given on the command line")
            continue
        set_texts.append(f"{key}={text}")
    argv += [part for text in set_texts for part in ("--set", text)]
    argv += [part for text in perturb_texts for part in ("--perturb", text)]
    if ".py:" in controller:
        notes.append("the controller is a file: the key holds its source hash, so the command reproduces it only with the same file")
    if metrics.get("input_sha256"):
        files = ", ".join(f"ctrl.{name}" for name in sorted(metrics["input_sha256"]))
        notes.append(f"the controller reads files ({files}): the key holds their sha256, so the command reproduces it only with the same bytes")
    verified = False
    if not notes:
        try:
            verified = _command_key(plant, short, controller, seed, set_texts, perturb_texts) == metrics.get("key")
        except ConfigError as error:
            notes.append(f"the command does not parse here ({error})")
        else:
            if not verified:
                notes.append("the command's episode key differs from the saved one (a scenario or tuning default changed since it ran?)")
    return Reproduction(tuple(argv), settings, verified, tuple(notes))


def episode_page_name(episode: SavedEpisode) -> str:
    """``<episode-folder>.html`` (inside ``DIR/episodes/``)."""
    return f"{episode.name}.html"


def _relative(path: pathlib.Path, start: pathlib.Path) -> str:
    return pathlib.Path(os.path.relpath(path, start)).as_posix()


def _plot_for(episode: SavedEpisode, pages: pathlib.Path, scenario, draw: bool) -> pathlib.Path | None:
    """The episode's ``plot.png``, else one drawn from its trajectory (kept while newer than it)."""
    saved = episode.file("plot.png")
    if saved is not None:
        return saved
    drawn = pages / f"{episode.name}.png"
    trajectory_file = episode.file("trajectory.npz")
    if trajectory_file is None:
        return None
    if drawn.is_file() and drawn.stat().st_mtime >= trajectory_file.stat().st_mtime:
        return drawn
    if not draw:
        return None
    from furuta_bench.outputs.plots import plot_run
    from furuta_bench.sim.trajectory import Trajectory

    return plot_run(Trajectory.load(episode.folder), drawn, scenario=scenario)


def _scenario_of(reproduce: Reproduction, episode: SavedEpisode):
    """The episode's scenario rebuilt from the command's settings (for the plot's verdict and voltage axis), or None.

    A robustness perturbation is not part of the scenario, so its verdict is the same; added torque
    pulses do not enter the success criteria either."""
    from furuta_bench.sim.scenarios import get_scenario

    try:
        return get_scenario(str(episode.metrics["scenario"])).with_settings(reproduce.settings)
    except ConfigError:
        return None


def episode_title(metrics: Mapping) -> str:
    return f"{metrics.get('scenario')} x {metrics.get('controller')}, seed {metrics.get('seed')}"


def _integrity_note(episode: SavedEpisode) -> str:
    if not episode.integrity_problem:
        return ""
    return (
        f'<p id="integrity" class="note">These results do not verify: {escape(episode.integrity_problem)}. '
        "(The manifest catches accidents and hand edits, not deliberate forgery.)</p>"
    )


def _file_list(episode: SavedEpisode, pages: pathlib.Path) -> str:
    return "".join(
        f'<li><a href="{escape(_relative(episode.folder / n, pages))}">{escape(n)}</a></li>'
        for n in sorted(p.name for p in episode.folder.iterdir() if p.is_file())
    )


def render_unreadable_page(episode: SavedEpisode, pages: pathlib.Path) -> str:
    """The page of a folder whose ``metrics.json`` is of an unknown ``schema_version``: the note and
    its files, none of its values (their meaning in that schema is not known here)."""
    parts = [
        '<p><a href="../index.html">&larr; all results</a></p>',
        f"<h1>{escape(episode.name)}</h1>",
        _integrity_note(episode),
        "<p>Its values are not shown: this version of furuta-bench cannot read that schema.</p>",
        "<h2>Files</h2>",
        f"<ul>{_file_list(episode, pages)}</ul>",
    ]
    return page(episode.name, "\n".join(parts))


def render_episode_page(episode: SavedEpisode, reproduce: Reproduction, pages: pathlib.Path, plot: pathlib.Path | None, rerun: str) -> str:
    """The HTML of one episode's page (written into ``pages``; every link relative to it; a command's
    paths inside the results folder, the episode folder's parent, relative to that folder)."""
    m = episode.metrics
    results = episode.folder.parent
    command = shown_command(reproduce.argv, results)
    verdict = "success" if m.get("success") else "not a success"
    reasons = "".join(f"<li>{escape(r)}</li>" for r in m.get("failure_reasons") or [])
    parts = [
        '<p><a href="../index.html">&larr; all results</a></p>',
        f"<h1>{escape(episode_title(m))}</h1>",
        f'<p id="verdict">status <b>{escape(m.get("status"))}</b>, <b>{verdict}</b></p>',
        f"<ul>{reasons}</ul>" if reasons else "",
        _integrity_note(episode),
        "<h2>Reproduce</h2>",
        f'<pre id="command">{escape("furuta-bench " + command)}</pre>',
    ]
    if command != shlex.join(reproduce.argv):
        parts.append(f"<p>Paths inside the results folder are relative to it: run the command in <code>{escape(results.name)}</code>.</p>")
    if reproduce.verified:
        parts.append(
            '<p class="ok" id="command-check">Checked: these arguments, parsed as the CLI parses them, rebuild this '
            "episode's key (scenario data, controller, options, seed); the run is deterministic, so it gives the same metrics.</p>"
        )
    else:
        notes = "".join(f"<li>{escape(n)}</li>" for n in reproduce.notes)
        parts.append(f'<div class="note" id="command-check">Not the same episode:<ul>{notes}</ul></div>')
    parts.append("<h2>Plot</h2>")
    if plot is not None:
        parts.append(f'<img id="plot" class="plot" src="{escape(_relative(plot, pages))}" alt="plot of the episode">')
    else:
        parts.append("<p>No plot saved (run the report without --no-draw to draw one from trajectory.npz).</p>")
    video = episode.file("video.mp4")
    if video is not None:
        parts += ["<h2>Video</h2>", f'<video id="video" controls preload="metadata" src="{escape(_relative(video, pages))}"></video>']
    recording = episode.file("run.rrd")
    if recording is not None:
        viewer = f"{rerun} {shlex.quote(shown_path(recording, results))}"
        parts += [
            "<h2>Recording</h2>",
            f"<p>Open it in the rerun viewer, in the results folder <code>{escape(results.name)}</code> (the one holding index.html):</p>",
            f'<pre id="rerun-command">{escape(viewer)}</pre>',
            f"<p>(on a headless machine: <code>{escape(rerun)} --web-viewer FILE</code>); the file: "
            f'<a id="rerun-file" href="{escape(_relative(recording, pages))}">{escape(recording.name)}</a></p>',
        ]
    parts += ["<h2>Metrics</h2>", definition_table(deterministic_metrics(m), table_id="metrics")]
    parts += ["<h2>Settings</h2>", definition_table(_settings_rows(m), table_id="settings")]
    parts += ["<h2>Machine-dependent (timing)</h2>", definition_table(timing_metrics(m), table_id="timing")]
    parts += ["<h2>Files</h2>", f"<ul>{_file_list(episode, pages)}</ul>", f"<p>key <code>{escape(m.get('key'))}</code></p>"]
    return page(episode_title(m), "\n".join(p for p in parts if p))


def _settings_rows(metrics: Mapping) -> dict[str, object]:
    rows = {f"--set {k}": v for k, v in sorted((metrics.get("settings") or {}).items())}
    rows.update({f"controller option {k}": v for k, v in sorted((metrics.get("controller_options") or {}).items())})
    rows.update({f"perturbation {k}": v for k, v in sorted((metrics.get("perturbation") or {}).items())})
    return rows


def write_episode_pages(directory: pathlib.Path, episodes: Sequence[SavedEpisode], *, draw: bool = True) -> dict[str, pathlib.Path]:
    """Write ``DIR/episodes/<folder>.html`` for each episode; returns folder name -> page path."""
    from furuta_bench.core.io import ensure_output_dir
    from furuta_bench.outputs.recording import rerun_command

    pages = ensure_output_dir(pathlib.Path(directory) / EPISODE_PAGES)
    rerun = rerun_command()
    written = {}
    for episode in episodes:
        if episode.schema_problem:
            text = render_unreadable_page(episode, pages)
        else:
            reproduce = reproduction(episode)
            plot = _plot_for(episode, pages, _scenario_of(reproduce, episode), draw)
            text = render_episode_page(episode, reproduce, pages, plot, rerun)
        path = pages / episode_page_name(episode)
        written[episode.name] = write_atomic(path, lambda temp, text=text: temp.write_text(text, encoding="utf-8"))
    return written
