"""The results as a web page: ``DIR/index.html`` + ``DIR/leaderboard.json`` from a saved results folder.

Made from saved files only (``robustness.json``, else ``sweep.json``, else ``suite.json``); nothing
is run. The page is one self-contained HTML file: the table's data is embedded as JSON and the
sorting and filtering script and the styles are inline, so it opens from the disk (``file://``)
with no server and no network. ``leaderboard.json`` beside it holds the same data for programs.

* a robustness folder: one row per controller (the six criterion scores in %, the overall score,
  CVaR0.5 of the RMS tracking error, the failure rate), sorted by overall score, best first;
* a sweep or suite folder: one row per episode (its deterministic metrics; the machine-dependent
  ones are left out), with a link to the episode's ``plot.png`` where one was saved.

Click a column header to sort by it (again to reverse); type in the filter box to keep the rows
that contain the text. ``furuta-bench report DIR`` is :func:`command`.
"""

from __future__ import annotations

import argparse
import html
import json
import pathlib
from collections.abc import Mapping, Sequence

from furuta_bench.errors import ConfigError
from furuta_bench.io import json_safe, write_atomic, write_json_atomic

__all__ = ["leaderboard_data", "render_html", "write_leaderboard", "build_parser", "command"]

_ROBUSTNESS_COLUMNS = (
    ("controller", "Controller", "text"),
    ("model", "Model [%]", "percent"),
    ("velocity_noise", "Velocity noise [%]", "percent"),
    ("voltage_noise", "Voltage noise [%]", "percent"),
    ("actuator_response", "Actuator response [%]", "percent"),
    ("delay", "Delay [%]", "percent"),
    ("perturbations", "Perturbations [%]", "percent"),
    ("overall", "Overall", "score"),
    ("cvar_0.5_rms_theta_error", "CVaR0.5 RMS theta err (rad)", "number"),
    ("failure_rate", "Failure rate [%]", "percent"),
)
_EPISODE_COLUMNS = (
    ("scenario", "Scenario", "text"),
    ("controller", "Controller", "text"),
    ("seed", "Seed", "integer"),
    ("settings", "Settings", "text"),
    ("success", "Success", "text"),
    ("status", "Status", "text"),
    ("rms_theta_error", "RMS theta err (rad)", "number"),
    ("max_abs_alpha", "max abs alpha (rad)", "number"),
    ("settling_time_pendulum", "Settle alpha (s)", "number"),
    ("control_effort_V2s", "Effort (V^2 s)", "number"),
    ("max_abs_voltage", "max abs V", "number"),
)


def _load(path: pathlib.Path) -> dict:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise ConfigError(f"report: cannot read {path} ({error})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"report: {path} is not a results table")
    return data


def _settings_text(entry: Mapping) -> str:
    parts = {**dict(entry.get("settings") or {}), **dict(entry.get("perturbation") or {})}
    return " ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in sorted(parts.items())) or "-"


def leaderboard_data(directory: pathlib.Path) -> dict:
    """The page's table from the folder's saved results: ``{"title", "kind", "columns", "rows", "sort"}``."""
    directory = pathlib.Path(directory)
    if (directory / "robustness.json").is_file():
        data = _load(directory / "robustness.json")
        board = data.get("controllers") or {}
        rows = [{key: entry.get(key) for key, _, _ in _ROBUSTNESS_COLUMNS} for entry in board.values()]
        rows.sort(key=lambda r: (-(r["overall"] or 0.0), str(r["controller"])))
        columns = [
            c
            for c in _ROBUSTNESS_COLUMNS
            if c[0] in ("controller", "overall", "cvar_0.5_rms_theta_error", "failure_rate") or any(r.get(c[0]) is not None for r in rows)
        ]
        title = f"Robustness leaderboard: {data.get('scenario')} ({data.get('distinct_episodes')} episodes)"
        return {
            "title": title,
            "kind": "robustness",
            "columns": [dict(key=k, title=t, type=ty) for k, t, ty in columns],
            "rows": rows,
            "sort": {"key": "overall", "descending": True},
            "command": data.get("command"),
        }
    for name in ("sweep.json", "suite.json"):
        if (directory / name).is_file():
            data = _load(directory / name)
            rows = []
            for entry in data.get("episodes") or []:
                row = {key: entry.get(key) for key, _, _ in _EPISODE_COLUMNS}
                row["settings"] = _settings_text(entry)
                row["success"] = "yes" if entry.get("success") else "no"
                folder = pathlib.Path(str(entry.get("output_dir") or ""))
                if folder.name and (directory / folder.name / "plot.png").is_file():
                    row["link"] = f"{folder.name}/plot.png"
                rows.append(row)
            return {
                "title": f"{name.split('.')[0].title()}: {len(rows)} episodes",
                "kind": "episodes",
                "columns": [dict(key=k, title=t, type=ty) for k, t, ty in _EPISODE_COLUMNS],
                "rows": rows,
                "sort": {"key": "scenario", "descending": False},
                "command": data.get("command"),
            }
    raise ConfigError(f"report {directory}: no robustness.json, sweep.json or suite.json there (run furuta-bench robustness, sweep or suite first)")


_STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em; color: #222; }
h1 { font-size: 1.3em; }
table { border-collapse: collapse; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.6em; text-align: right; }
th { background: #eef; cursor: pointer; user-select: none; }
th.sorted-asc::after { content: " \\25B2"; } th.sorted-desc::after { content: " \\25BC"; }
td.text { text-align: left; }
tr:nth-child(even) td { background: #f7f7fb; }
#filter { margin: 0.6em 0; padding: 0.3em; width: 20em; }
code { background: #f3f3f3; padding: 0.1em 0.3em; }
"""

_SCRIPT = """
(function () {
  const data = JSON.parse(document.getElementById("leaderboard-data").textContent);
  const head = document.querySelector("#board thead tr");
  const body = document.querySelector("#board tbody");
  const count = document.getElementById("count");
  let sortKey = data.sort.key, descending = data.sort.descending;
  function cell(row, column) {
    const value = row[column.key];
    if (value === null || value === undefined) return "-";
    if (column.type === "percent") return (100 * value).toFixed(1);
    if (column.type === "score") return value.toFixed(3);
    if (column.type === "number") return Number(value).toPrecision(4);
    return String(value);
  }
  function compare(a, b) {
    const x = a[sortKey], y = b[sortKey];
    if (x === y) return 0;
    if (x === null || x === undefined) return 1;
    if (y === null || y === undefined) return -1;
    const order = (typeof x === "number" && typeof y === "number") ? x - y : String(x).localeCompare(String(y));
    return descending ? -order : order;
  }
  function draw() {
    const needle = document.getElementById("filter").value.toLowerCase();
    const rows = data.rows.filter(r => data.columns.some(c => cell(r, c).toLowerCase().includes(needle)));
    rows.sort(compare);
    body.replaceChildren(...rows.map(r => {
      const tr = document.createElement("tr");
      for (const c of data.columns) {
        const td = document.createElement("td");
        td.className = c.type === "text" ? "text" : "num";
        td.dataset.key = c.key;
        if (c.key === data.columns[0].key && r.link) {
          const a = document.createElement("a"); a.href = r.link; a.textContent = cell(r, c); td.appendChild(a);
        } else { td.textContent = cell(r, c); }
        tr.appendChild(td);
      }
      return tr;
    }));
    for (const th of head.children) {
      th.classList.toggle("sorted-asc", th.dataset.key === sortKey && !descending);
      th.classList.toggle("sorted-desc", th.dataset.key === sortKey && descending);
    }
    count.textContent = rows.length + " of " + data.rows.length + " rows";
  }
  for (const c of data.columns) {
    const th = document.createElement("th");
    th.textContent = c.title; th.dataset.key = c.key;
    th.addEventListener("click", () => {
      if (sortKey === c.key) descending = !descending; else { sortKey = c.key; descending = c.type !== "text"; }
      draw();
    });
    head.appendChild(th);
  }
  document.getElementById("filter").addEventListener("input", draw);
  draw();
})();
"""


def render_html(data: Mapping) -> str:
    """The self-contained page for :func:`leaderboard_data`'s ``data``."""
    embedded = json.dumps(json_safe(data), sort_keys=True, allow_nan=False).replace("</", "<\\/")
    command_line = f"<p>Made by <code>{html.escape(str(data['command']))}</code></p>" if data.get("command") else ""
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{html.escape(data["title"])}</title>
<style>{_STYLE}</style>
</head>
<body>
<h1>{html.escape(data["title"])}</h1>
{command_line}
<input id="filter" type="search" placeholder="filter rows" aria-label="filter rows">
<span id="count"></span>
<table id="board"><thead><tr></tr></thead><tbody></tbody></table>
<script id="leaderboard-data" type="application/json">{embedded}</script>
<script>{_SCRIPT}</script>
</body>
</html>
"""


def write_leaderboard(directory: pathlib.Path) -> pathlib.Path:
    """Write ``index.html`` and ``leaderboard.json`` into ``directory``; returns the page's path."""
    directory = pathlib.Path(directory)
    data = leaderboard_data(directory)
    write_json_atomic(directory / "leaderboard.json", data)
    page = directory / "index.html"
    text = render_html(data)
    write_atomic(page, lambda temp: temp.write_text(text, encoding="utf-8"))
    return page


def build_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    """The arguments of ``furuta-bench report`` (on ``parser``, e.g. a CLI sub-command's)."""
    parser = parser or argparse.ArgumentParser(prog="furuta-bench report", description=__doc__.split("\n\n")[0])
    parser.add_argument("directories", nargs="+", type=pathlib.Path, metavar="DIR", help="a robustness, sweep or suite results folder")
    return parser


def command(args: argparse.Namespace) -> int:
    """Write each folder's page; ConfigError propagates (the caller prints it, exit 2)."""
    pages: Sequence[pathlib.Path] = [write_leaderboard(d) for d in args.directories]
    for page in pages:
        print(page)
    return 0
