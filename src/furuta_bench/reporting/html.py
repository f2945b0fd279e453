"""The pieces every results page shares: the styles, the sortable table's script, the page frame.

Pages are plain files that open from the disk (``file://``) with no server and no network: the
styles and the script are inline, a table's data is embedded as JSON, and every other file is
linked by a relative path. The table script reads ``{"columns", "rows", "sort"}``: a column is
``{"key", "title", "type"}`` (``text``, ``integer``, ``number``, ``percent``, ``score``); a row is a
mapping of column keys to values, plus optional ``links`` (column key -> href), ``changed``
(column keys to highlight), ``differs`` (highlight the whole row), ``unverified`` (mark the whole
row: its episode folder does not verify against its manifest) and ``titles`` (column key ->
tooltip; such a cell is marked too: the reason a folder does not verify). Click a header to sort
(again to reverse); the filter box keeps the rows that contain its text; a ``#differs-only``
checkbox, where the page has one, keeps the highlighted rows.

**Embedded JSON** goes through :func:`embedded_json` only: ``<``, ``>`` and ``&`` (and U+2028,
U+2029) are written as ``\\u`` escapes, so no string of the data (a controller file's path, a
scenario name, a ``--set`` value, an ``--out`` folder) can end the ``<script>`` element early or
switch the HTML parser into its script-escape states (``<!--<script``), which would blank the table.

**Paths shown on pages** (:func:`shown_path`, :func:`shown_command`): a path inside the results
folder is written relative to it (a rerun command, the command that made the folder), so a page
names no local folder and still works when the folder is moved or published; a path outside it
stays as it was given.
"""

from __future__ import annotations

import html
import json
import os
import pathlib
import shlex
from collections.abc import Mapping, Sequence

from furuta_bench.core.io import json_safe

__all__ = [
    "STYLE",
    "TABLE_SCRIPT",
    "escape",
    "embedded_json",
    "shown_path",
    "shown_command",
    "integrity_summary",
    "page",
    "table_section",
    "definition_table",
]

STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em; color: #222; max-width: 90em; }
h1 { font-size: 1.3em; } h2 { font-size: 1.1em; margin-top: 1.4em; }
table { border-collapse: collapse; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.6em; text-align: right; }
th { background: #eef; }
table.sortable th { cursor: pointer; user-select: none; }
th.sorted-asc::after { content: " \\25B2"; } th.sorted-desc::after { content: " \\25BC"; }
td.text, th.text { text-align: left; }
tr:nth-child(even) td { background: #f7f7fb; }
tr.differs td { background: #fff4d6; }
td.changed, tr.differs td.changed { background: #ffc9b8; font-weight: bold; }
tr.unverified td { background: #fde2e2; }
td.flagged, .flagged { color: #a00000; font-weight: bold; cursor: help; text-decoration: underline dotted; }
#filter { margin: 0.6em 0; padding: 0.3em; width: 20em; }
code, pre { background: #f3f3f3; padding: 0.1em 0.3em; }
pre { padding: 0.6em; white-space: pre-wrap; word-break: break-all; }
.note { border-left: 4px solid #d90; padding: 0.3em 0.8em; background: #fff8e6; }
.ok { border-left: 4px solid #2a2; padding: 0.3em 0.8em; background: #eefbee; }
img.plot { max-width: 100%; height: auto; border: 1px solid #ddd; }
code { overflow-wrap: anywhere; }
.wide { max-width: 100%; overflow-x: auto; }
figure { margin: 0.8em 0; } figcaption { font-size: 0.85em; color: #555; max-width: 60em; }
.charts { display: flex; flex-wrap: wrap; gap: 1em; } .charts figure { margin: 0; max-width: 100%; }
td.level-result a, td.level-result span { white-space: nowrap; }
span.pass { color: #1a7f1a; font-weight: bold; } span.fail { color: #b00000; font-weight: bold; }
tr.score-row th, tr.score-row td { border-top: 2px solid #999; }
nav#contents { margin: 0.6em 0; line-height: 1.6; }
video { max-width: 100%; }
"""

TABLE_SCRIPT = """
(function () {
  const data = JSON.parse(document.getElementById("table-data").textContent);
  const head = document.querySelector("#board thead tr");
  const body = document.querySelector("#board tbody");
  const count = document.getElementById("count");
  const differsOnly = document.getElementById("differs-only");
  let sortKey = data.sort.key, descending = data.sort.descending;
  function cell(row, column) {
    const value = row[column.key];
    if (value === null || value === undefined) return "-";
    if (column.type === "percent") return (100 * value).toFixed(1);
    if (column.type === "score") return value.toFixed(3);
    if (column.type === "number") return typeof value === "number" ? Number(value).toPrecision(4) : String(value);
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
    let rows = data.rows.filter(r => data.columns.some(c => cell(r, c).toLowerCase().includes(needle)));
    if (differsOnly && differsOnly.checked) rows = rows.filter(r => r.differs);
    rows.sort(compare);
    body.replaceChildren(...rows.map(r => {
      const tr = document.createElement("tr");
      if (r.differs) tr.classList.add("differs");
      if (r.unverified) tr.classList.add("unverified");
      for (const c of data.columns) {
        const td = document.createElement("td");
        td.className = c.type === "text" ? "text" : "num";
        if (r.changed && r.changed.includes(c.key)) td.classList.add("changed");
        const tooltip = r.titles && r.titles[c.key];
        if (tooltip) { td.title = tooltip; td.classList.add("flagged"); }
        td.dataset.key = c.key;
        const href = (r.links && r.links[c.key]) || (c.key === data.columns[0].key ? r.link : undefined);
        if (href) {
          const a = document.createElement("a"); a.href = href; a.textContent = cell(r, c); td.appendChild(a);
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
    if (c.type === "text") th.classList.add("text");
    th.addEventListener("click", () => {
      if (sortKey === c.key) descending = !descending; else { sortKey = c.key; descending = c.type !== "text"; }
      draw();
    });
    head.appendChild(th);
  }
  document.getElementById("filter").addEventListener("input", draw);
  if (differsOnly) differsOnly.addEventListener("change", draw);
  draw();
})();
"""


def escape(value: object) -> str:
    return html.escape(str(value), quote=True)


_SCRIPT_SAFE = str.maketrans({"<": "\\u003c", ">": "\\u003e", "&": "\\u0026", "\u2028": "\\u2028", "\u2029": "\\u2029"})


def embedded_json(data: object) -> str:
    """``data`` as JSON safe to embed in a ``<script type="application/json">`` element of a page.

    ``<``, ``>``, ``&``, U+2028 and U+2029 can only occur inside JSON strings, where their ``\\uXXXX``
    escapes mean the same characters: ``JSON.parse`` gives back the original strings, and the HTML
    parser never sees ``</script`` or ``<!--`` in the data (either would end the element early or
    swallow the rest of the page, and the table would be blank). Every page writer embeds JSON
    through this function."""
    return json.dumps(json_safe(data), sort_keys=True, allow_nan=False).translate(_SCRIPT_SAFE)


def shown_path(path: str | os.PathLike, base: pathlib.Path) -> str:
    """``path`` as a page shows it: relative to the results folder ``base`` (POSIX separators)
    where it lies inside it, so pages name no local folder and survive a move; else as given."""
    given = pathlib.Path(path)
    try:
        inside = given.resolve().relative_to(pathlib.Path(base).resolve())
    except (ValueError, OSError, RuntimeError):
        return str(path)
    return inside.as_posix() or "."


def _shown_argument(argument: str, base: pathlib.Path) -> str:
    """One command-line argument with a path inside ``base`` made relative: an absolute path, the
    value of ``KEY=/path`` or ``--flag=/path``, or the file of a controller ``/path/FILE.py:FACTORY``."""
    if argument.startswith("/"):
        if ".py:" in argument:
            source, colon, factory = argument.rpartition(":")
            return f"{shown_path(source, base)}{colon}{factory}"
        return shown_path(argument, base)
    key, equals, value = argument.partition("=")
    if equals and value.startswith("/"):
        return f"{key}={_shown_argument(value, base)}"
    return argument


def shown_command(command: str | Sequence[str], base: pathlib.Path) -> str:
    """A command line as a page shows it: every path inside the results folder ``base`` relative to
    it (run the command from there), the others as given; a text that does not split as a shell
    line is returned unchanged."""
    if isinstance(command, str):
        try:
            command = shlex.split(command)
        except ValueError:
            return command
    return shlex.join(_shown_argument(argument, base) for argument in command)


def integrity_summary(unverified: int, checked: int) -> str:
    """The ``#integrity-summary`` line at the top of a page whose table lists episodes: how many of
    the ``checked`` episode folders do not verify against their manifest (``unverified``; their rows
    are marked), and what the check is worth. Empty when the page lists no episode folder."""
    if checked == 0:
        return ""
    worth = (
        "The manifest (manifest.json: sha256 and size of each file, written last) catches accidents and hand edits, "
        "not deliberate forgery: whoever edits a file can rewrite the manifest too."
    )
    if unverified:
        return (
            f'<p id="integrity-summary" class="note"><b>{unverified} of {checked} episodes do not verify</b> against their '
            f"folder's manifest or have an unknown schema_version: their rows are marked (hover a mark for the reason) and "
            f"their numbers are not to be trusted. {worth}</p>"
        )
    return f'<p id="integrity-summary" class="ok">All {checked} episodes verify against their folder\'s manifest. {worth}</p>'


def page(title: str, body: str) -> str:
    """A whole HTML document: ``body`` is trusted HTML (escape what goes into it)."""
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{escape(title)}</title>
<style>{STYLE}</style>
</head>
<body>
{body}
</body>
</html>
"""


def table_section(data: Mapping, *, differs_filter: bool = False) -> str:
    """The filter box, the sortable ``#board`` table of ``data`` and its script (one per page).

    Only what the script reads (``columns``, ``rows``, ``sort``) is embedded, through :func:`embedded_json`."""
    embedded = embedded_json({key: data[key] for key in ("columns", "rows", "sort")})
    checkbox = '<label><input id="differs-only" type="checkbox"> only rows that differ</label>' if differs_filter else ""
    return f"""<input id="filter" type="search" placeholder="filter rows" aria-label="filter rows">
{checkbox}
<span id="count"></span>
<table id="board" class="sortable"><thead><tr></tr></thead><tbody></tbody></table>
<script id="table-data" type="application/json">{embedded}</script>
<script>{TABLE_SCRIPT}</script>"""


def definition_table(rows: Mapping[str, object], *, table_id: str = "") -> str:
    """A static two-column table (name, value): metrics, settings."""
    ident = f' id="{escape(table_id)}"' if table_id else ""
    cells = "\n".join(f'<tr><th class="text">{escape(k)}</th><td class="text">{escape(_text(v))}</td></tr>' for k, v in rows.items())
    return f"<table{ident}>\n{cells}\n</table>" if rows else "<p>none</p>"


def _text(value: object) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (list, tuple)):
        return "; ".join(_text(v) for v in value) or "-"
    if isinstance(value, Mapping):
        return " ".join(f"{k}={_text(v)}" for k, v in value.items()) or "-"
    return str(value)
