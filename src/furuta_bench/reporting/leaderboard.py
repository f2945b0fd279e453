"""The results as web pages: ``DIR/index.html``, one page per episode, and two folders compared.

Made from saved files only (``robustness.json``, else ``sweep.json``, else ``suite.json``); nothing
is run. Every page opens from the disk (``file://``) with no server and no network: the table's
data is embedded as JSON, the script and the styles are inline (:mod:`furuta_bench.reporting.html`),
other files are relative links. ``leaderboard.json`` beside the index holds its data for programs.

* a robustness folder: one row per controller (the six criterion scores in %, the overall score,
  CVaR0.5 of the RMS tracking error, the failure rate), sorted by overall score, best first, and
  a link to ``episodes/index.html``, the table of its episodes; then the level set (quick, full or
  custom), the score's definition, each criterion's plot and per-level table (pass or fail, success
  fraction and episode links per controller) and the reproducing command
  (:mod:`furuta_bench.reporting.robustness`; its data under ``robustness`` in ``leaderboard.json``);
* a sweep or suite folder: one row per episode (its deterministic metrics; the machine-dependent
  ones are left out), linked to the episode's page ``episodes/<episode-folder>.html``
  (:mod:`furuta_bench.reporting.episodes`: metrics, plot, video, reproducing command, rerun link).

**Integrity.** Every table that lists episodes marks each row whose episode folder does not verify
against its ``manifest.json`` (a flipped ``success``, a swapped ``trajectory.npz``, no manifest, a
folder gone) or whose ``metrics.json`` (or table entry) is of an unknown ``schema_version`` (its
values are then left out: they are not data this version can read); the mark's tooltip gives the
reason, the row is highlighted, and a line at the top of the page counts them ("N of M episodes
do not verify"). A robustness row (a controller) says how many of its episodes do not verify.
A whole table (``robustness.json``, ``sweep.json``, ``suite.json``) of an unknown ``schema_version``
is refused: one ConfigError line (exit 2 from the CLI). The manifest catches accidents and hand
edits, not deliberate forgery (:data:`furuta_bench.execution.results.MANIFEST`).

Click a column header to sort by it (again to reverse); type in the filter box to keep the rows
that contain the text. ``furuta-bench report DIR`` is :func:`command`; ``furuta-bench report DIR_A
DIR_B [--out DIR]`` compares two folders (:mod:`furuta_bench.reporting.compare`).
"""

from __future__ import annotations

import argparse
import json
import pathlib
from collections.abc import Mapping, Sequence

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.io import write_atomic, write_json_atomic
from furuta_bench.reporting.compare import DEFAULT_ATOL, DEFAULT_OVERLAYS, DEFAULT_RTOL, write_comparison
from furuta_bench.reporting.episodes import (
    EPISODE_PAGES,
    UNVERIFIED,
    check_table_schema,
    results_table,
    saved_episodes,
    unknown_schema,
    write_episode_pages,
)
from furuta_bench.reporting.html import escape, integrity_summary, page, shown_command, table_section
from furuta_bench.reporting.robustness import render_sections, robustness_details

__all__ = ["VERIFIES", "episode_integrity", "leaderboard_data", "episode_rows", "render_html", "write_leaderboard", "build_parser", "command"]

VERIFIES = "verifies"
"""The integrity cell of a row whose episode folder verifies against its manifest."""

_ROBUSTNESS_COLUMNS = (
    ("controller", "Controller", "text"),
    ("model", "Model [%]", "percent"),
    ("velocity_noise", "Velocity noise [%]", "percent"),
    ("voltage_noise", "Voltage noise [%]", "percent"),
    ("actuator_response", "Actuator response [%]", "percent"),
    ("delay", "Delay [%]", "percent"),
    ("perturbations", "Perturbations [%]", "percent"),
    ("overall", "Overall", "score"),
    ("cvar_0.5_rms_tracked_error", "CVaR0.5 RMS tracked err (rad)", "number"),
    ("failure_rate", "Failure rate [%]", "percent"),
    ("integrity", "Integrity", "text"),
)
_EPISODE_COLUMNS = (
    ("scenario", "Scenario", "text"),
    ("controller", "Controller", "text"),
    ("seed", "Seed", "integer"),
    ("settings", "Settings", "text"),
    ("success", "Success", "text"),
    ("status", "Status", "text"),
    ("integrity", "Integrity", "text"),
    ("rms_tracked_error", "RMS tracked err (rad)", "number"),
    ("max_abs_balanced", "max abs balanced (rad)", "number"),
    ("settling_time_balanced", "Settle alpha (s)", "number"),
    ("control_effort_V2s", "Effort (V^2 s)", "number"),
    ("max_abs_voltage", "max abs V", "number"),
)


_IDENTIFYING = frozenset({"scenario", "controller", "seed", "settings", "integrity"})
"""The columns an episode row keeps when its values are of an unknown schema (so the row can be found)."""


def _load(path: pathlib.Path) -> dict:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise ConfigError(f"report: cannot read {path} ({error})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"report: {path} is not a results table")
    check_table_schema(path, data)
    return data


def episode_integrity(directory: pathlib.Path, entries: Sequence[Mapping]) -> list[tuple[str | None, str | None]]:
    """``(mark, reason)`` per table entry: ``(VERIFIES, None)`` for a folder that verifies against its
    manifest; ``(UNVERIFIED, why)`` for one that does not, or whose folder is gone; ``("unknown
    schema_version N", why)`` for an entry or ``metrics.json`` this version cannot read; ``(None,
    None)`` for an entry that never had a folder (``worker_crash``, ``worker_error``)."""
    directory = pathlib.Path(directory)
    complete = {e.name: e for e in saved_episodes(directory, entries)}
    marks = []
    for entry in entries:
        folder = pathlib.Path(str(entry.get("output_dir") or "")).name
        schema = unknown_schema(entry.get("schema_version"))
        episode = complete.get(folder)
        if schema:
            marks.append((schema, f"its entry in the results table has {schema}; its values are not shown"))
        elif episode is not None:
            marks.append((episode.integrity_mark or VERIFIES, episode.integrity_problem))
        elif folder:
            marks.append((UNVERIFIED, f"its folder {folder} is missing or incomplete (no readable metrics.json and trajectory.json)"))
        else:
            marks.append((None, None))
    return marks


def _settings_text(entry: Mapping) -> str:
    parts = {**dict(entry.get("settings") or {}), **dict(entry.get("perturbation") or {})}
    return " ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in sorted(parts.items())) or "-"


def episode_rows(directory: pathlib.Path, entries: Sequence[Mapping], link_prefix: str) -> list[dict]:
    """One table row per episode entry (deterministic metrics only); ``link`` to its page where its folder is complete.

    A row whose folder does not verify is marked (:func:`episode_integrity`: ``unverified``, the
    ``integrity`` cell's mark and its reason as tooltip); one of an unknown schema keeps only the
    columns that identify it."""
    complete = {e.name for e in saved_episodes(directory, entries)}
    rows = []
    for entry, (mark, reason) in zip(entries, episode_integrity(directory, entries), strict=True):
        row = {key: entry.get(key) for key, _, _ in _EPISODE_COLUMNS}
        row["settings"] = _settings_text(entry)
        row["success"] = "yes" if entry.get("success") else "no"
        row["integrity"] = mark
        if mark not in (None, VERIFIES):
            row["unverified"], row["titles"] = True, {"integrity": reason}
            if mark != UNVERIFIED:  # an unknown schema: not data this version can read
                row.update({key: None for key, _, _ in _EPISODE_COLUMNS if key not in _IDENTIFYING})
        folder = pathlib.Path(str(entry.get("output_dir") or "")).name
        if folder in complete:
            row["link"] = f"{link_prefix}{folder}.html"
        rows.append(row)
    return rows


def _integrity_counts(rows: Sequence[Mapping]) -> dict[str, int]:
    """How many episode rows were checked against their folder and how many of them do not verify."""
    return {"checked": sum(r.get("integrity") is not None for r in rows), "unverified": sum(bool(r.get("unverified")) for r in rows)}


def _controller_integrity(
    directory: pathlib.Path, entries: Sequence[Mapping], marks: Sequence[tuple[str | None, str | None]] | None = None
) -> tuple[dict[str, tuple[str, str | None]], dict[str, int]]:
    """controller -> (its robustness row's integrity cell, the reasons), and the counts over every episode
    (``marks``: :func:`episode_integrity` of ``entries``, computed here when not given)."""
    per: dict[str, list[tuple[str | None, str | None]]] = {}
    marks = episode_integrity(directory, entries) if marks is None else marks
    for entry, mark in zip(entries, marks, strict=True):
        per.setdefault(str(entry.get("controller")), []).append(mark)
    cells = {}
    for controller, marks in per.items():
        checked = [m for m in marks if m[0] is not None]
        bad = [m for m in checked if m[0] != VERIFIES]
        if not bad:
            cells[controller] = (VERIFIES if checked else None, None)
            continue
        reasons = "; ".join(dict.fromkeys(str(reason) for _, reason in bad))
        cells[controller] = (f"{len(bad)} of {len(checked)} episodes do not verify", reasons)
    counts = {
        "checked": sum(m[0] is not None for marks in per.values() for m in marks),
        "unverified": sum(m[0] not in (None, VERIFIES) for marks in per.values() for m in marks),
    }
    return cells, counts


def _episode_table(title: str, rows: list[dict], command: object) -> dict:
    return {
        "title": title,
        "kind": "episodes",
        "columns": [dict(key=k, title=t, type=ty) for k, t, ty in _EPISODE_COLUMNS],
        "rows": rows,
        "sort": {"key": "scenario", "descending": False},
        "command": command,
        "integrity": _integrity_counts(rows),
    }


def leaderboard_data(directory: pathlib.Path) -> dict:
    """The page's table from the folder's saved results: ``{"title", "kind", "columns", "rows", "sort"}``.

    Episode rows link to their pages (``episodes/<episode-folder>.html``, written by
    :func:`write_leaderboard`); a robustness folder's page links to ``episodes/index.html``, the
    table of its episodes.
    """
    directory = pathlib.Path(directory)
    if (directory / "robustness.json").is_file():
        data = _load(directory / "robustness.json")
        board = data.get("controllers") or {}
        entries = results_table(directory)[1]["episodes"] if (directory / "sweep.json").is_file() else []
        marks = episode_integrity(directory, entries)
        cells, counts = _controller_integrity(directory, entries, marks)
        rows = []
        for name, entry in board.items():
            row = {key: entry.get(key) for key, _, _ in _ROBUSTNESS_COLUMNS}
            row["integrity"], reason = cells.get(str(entry.get("controller", name)), (None, None))
            if reason:
                row["unverified"], row["titles"] = True, {"integrity": reason}
            rows.append(row)
        rows.sort(key=lambda r: (-(r["overall"] or 0.0), str(r["controller"])))
        columns = [
            c
            for c in _ROBUSTNESS_COLUMNS
            if c[0] in ("controller", "overall", "cvar_0.5_rms_tracked_error", "failure_rate") or any(r.get(c[0]) is not None for r in rows)
        ]
        title = f"Robustness leaderboard: {data.get('scenario')} ({data.get('distinct_episodes')} episodes)"
        result = {
            "title": title,
            "kind": "robustness",
            "columns": [dict(key=k, title=t, type=ty) for k, t, ty in columns],
            "rows": rows,
            "sort": {"key": "overall", "descending": True},
            "command": data.get("command"),
            "integrity": counts,
            "timed_out": {str(e.get("controller", n)): int(e.get("worker_timeouts") or 0) for n, e in board.items() if e.get("worker_timeouts")},
        }
        if (directory / "sweep.json").is_file():
            result["episodes_page"] = f"{EPISODE_PAGES}/index.html"
        result["robustness"] = robustness_details(directory, data, entries, marks)
        return result
    try:
        name, data = results_table(directory)
    except ConfigError:
        if any((directory / name).is_file() for name in ("sweep.json", "suite.json")):
            raise  # there, but not readable or not a table: its own message says which file and why
        raise ConfigError(
            f"report {directory}: no robustness.json, sweep.json or suite.json there (run furuta-bench robustness, sweep or suite first)"
        ) from None
    rows = episode_rows(directory, data["episodes"], f"{EPISODE_PAGES}/")
    return _episode_table(f"{name.split('.')[0].title()}: {len(rows)} episodes", rows, data.get("command"))


def render_html(data: Mapping, results: pathlib.Path | None = None) -> str:
    """The self-contained page for :func:`leaderboard_data`'s ``data``: the integrity line, the command
    that made the folder (paths inside the results folder ``results`` relative to it), the table."""
    command_line = ""
    if data.get("command"):
        shown = shown_command(str(data["command"]), results) if results is not None else str(data["command"])
        where = (
            f" (paths relative to the results folder <code>{escape(results.name)}</code>)" if results is not None and shown != data["command"] else ""
        )
        command_line = f"<p>Made by <code>{escape(shown)}</code>{where}</p>"
    episodes = (
        f'<p><a id="episodes-link" href="{escape(data["episodes_page"])}">Every episode</a> (a page each)</p>' if data.get("episodes_page") else ""
    )
    up = f'<p><a href="{escape(data["up"])}">&larr; back</a></p>' if data.get("up") else ""
    counts = data.get("integrity") or {}
    summary = integrity_summary(counts.get("unverified", 0), counts.get("checked", 0))
    before, after = render_sections(data["robustness"]) if data.get("robustness") else ("", "")
    timed_out = data.get("timed_out") or {}
    if timed_out:  # a worker_timeout measures this machine's speed: such a score is no board entry until a rerun has none
        listed = ", ".join(f"{escape(name)} ({count})" for name, count in sorted(timed_out.items()))
        summary += (
            f'\n<p id="machine-dependent" class="note">Episodes ended as worker_timeout (machine-dependent: the wall-time '
            f"limit, not the controller, ended them): {listed}. These scores depend on this machine; run the study again "
            "(it retries them) before publishing them.</p>"
        )
    heading = f"{up}<h1>{escape(data['title'])}</h1>\n{summary}\n{command_line}\n{before}\n{episodes}"
    if after:
        heading += '\n<h2 id="leaderboard">Leaderboard</h2>'
    return page(data["title"], f"{heading}\n{table_section(data)}\n{after}")


def write_leaderboard(directory: pathlib.Path, *, draw: bool = True) -> pathlib.Path:
    """Write ``index.html``, ``leaderboard.json`` and the episode pages into ``directory``; returns the page's path.

    ``draw``: draw a plot from ``trajectory.npz`` for an episode without ``plot.png`` (cached in ``episodes/``).
    """
    directory = pathlib.Path(directory)
    data = leaderboard_data(directory)
    tables = results_table(directory) if data["kind"] == "robustness" and data.get("episodes_page") else None
    entries = tables[1]["episodes"] if tables else results_table(directory)[1]["episodes"]
    write_episode_pages(directory, saved_episodes(directory, entries), draw=draw)
    if tables:
        rows = episode_rows(directory, entries, "")
        listing = _episode_table(f"{data['title']}: every episode", rows, tables[1].get("command"))
        listing["up"] = "../index.html"
        text = render_html(listing, directory)
        write_atomic(directory / EPISODE_PAGES / "index.html", lambda temp: temp.write_text(text, encoding="utf-8"))
    write_json_atomic(directory / "leaderboard.json", data)
    index = directory / "index.html"
    text = render_html(data, directory)
    write_atomic(index, lambda temp: temp.write_text(text, encoding="utf-8"))
    return index


def build_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    """The arguments of ``furuta-bench report`` (on ``parser``, e.g. a CLI sub-command's)."""
    parser = parser or argparse.ArgumentParser(prog="furuta-bench report", description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "directories",
        nargs="+",
        type=pathlib.Path,
        metavar="DIR",
        help="one robustness, sweep or suite results folder (its pages), or two (their comparison)",
    )
    parser.add_argument(
        "--out",
        type=pathlib.Path,
        default=None,
        help="comparison only: its folder (default: compare-A-vs-B beside DIR_A; never DIR_A or DIR_B themselves)",
    )
    parser.add_argument("--rtol", type=float, default=DEFAULT_RTOL, help=f"comparison: relative tolerance of a metric (default {DEFAULT_RTOL:g})")
    parser.add_argument("--atol", type=float, default=DEFAULT_ATOL, help=f"comparison: absolute tolerance of a metric (default {DEFAULT_ATOL:g})")
    parser.add_argument(
        "--overlays",
        type=int,
        default=DEFAULT_OVERLAYS,
        help=f"comparison: at most this many overlay plots, differing first (default {DEFAULT_OVERLAYS})",
    )
    parser.add_argument("--no-draw", action="store_true", help="do not draw plots from trajectory.npz for episodes saved without plot.png")
    from furuta_bench.execution.arguments import add_mixed_environment_argument

    add_mixed_environment_argument(parser)
    return parser


def check_comparable(dir_a: pathlib.Path, dir_b: pathlib.Path, allow: bool) -> None:
    """Two folders are compared only when their episodes ran in the same numeric environment(s): otherwise
    their differences are the machines', not the controllers' (docs/determinism.md)."""
    from furuta_bench.execution.results import ALLOW_MIXED_FLAG, folder_numeric_environments

    if allow:
        return
    env_a, env_b = folder_numeric_environments(dir_a), folder_numeric_environments(dir_b)
    if env_a and env_b and set(env_a) != set(env_b):
        name_a = ", ".join(f"{k} ({v[0]})" for k, v in env_a.items())
        name_b = ", ".join(f"{k} ({v[0]})" for k, v in env_b.items())
        raise ConfigError(f"report: {dir_a} ran in numeric environment {name_a}, {dir_b} in {name_b}: {ALLOW_MIXED_FLAG} compares them anyway")


def command(args: argparse.Namespace) -> int:
    """One folder: its pages. Two: their comparison. ConfigError propagates (the caller prints it, exit 2)."""
    directories: Sequence[pathlib.Path] = args.directories
    if len(directories) == 1:
        if args.out is not None:
            raise ConfigError("report --out: only for a comparison of two folders (the pages of one folder go into it)")
        print(write_leaderboard(directories[0], draw=not args.no_draw))
        return 0
    if len(directories) != 2:
        raise ConfigError(f"report: give one results folder (its pages) or two (their comparison), not {len(directories)}")
    check_comparable(directories[0], directories[1], args.allow_mixed_env)
    print(write_comparison(directories[0], directories[1], args.out, rtol=args.rtol, atol=args.atol, overlays=args.overlays))
    return 0
