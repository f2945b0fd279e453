"""Two results folders compared: ``furuta-bench report DIR_A DIR_B [--out DIR]``.

**Matching.** Two episodes are the same episode when they agree on what a person asked for:
scenario id, controller name (a file controller ``dir/FILE.py:FACTORY`` by ``FILE.py:FACTORY``,
so two versions of one controller file in two folders compare), seed, the ``--set`` values (``ctrl.X`` taken from the controller's
options, so a suite, which hands every controller the whole ``--set`` list, matches a sweep), the
robustness signal perturbation, and two things of the saved scenario data that a study sets
without a ``--set`` entry: the duration and the disturbances (torque pulses). Numbers compare as
floats (``2`` and ``2.0`` are one value). The key (the hash of the scenario's full data) is *not*
part of the match, so the same episode run by two code versions, or with changed defaults, is
still compared; a different key is shown as a difference. Two episodes of one folder that agree on
all of this (not made by the suite, sweep or robustness commands) are matched in folder order. A
table entry without a folder (``worker_crash``, ``worker_error``: no saved scenario data) is
matched by its key, so an episode that completed in A and crashed its worker in B is one row.

**Differences.** A matched pair differs when its status or success differ, or when a deterministic
metric (:func:`furuta_bench.reporting.episodes.deterministic_metrics`; the machine-dependent timing
ones are never compared) differs by more than ``atol + rtol * max(|a|, |b|)``, or is a number on
one side and missing on the other. Differing pairs are highlighted (the row, and each changed
cell), listed first in the overlays, and kept by the page's "only rows that differ" box.

**Integrity.** Each side's episode folder is checked against its ``manifest.json`` and its
``metrics.json``'s ``schema_version`` (:attr:`furuta_bench.reporting.episodes.SavedEpisode.integrity_mark`):
the table's ``Integrity A`` / ``Integrity B`` cells mark a side that does not verify (the reason
as tooltip), the row is highlighted, the episodes only in one folder are marked the same way, and
the summary counts them ("N of M episodes do not verify"). A side of an unknown ``schema_version``
is not compared: its values are left out and the pair differs by its ``schema_version``. The
manifest catches accidents and hand edits, not deliberate forgery.

**Outputs** (never inside DIR_A or DIR_B's results: the default folder is ``compare-A-vs-B``
beside DIR_A; ``--out`` may not be DIR_A, DIR_B, an episode folder or a folder holding results):
``index.html`` (the summary, the side-by-side table, the episodes only in A and only in B, the
overlay plots), ``compare.json`` (the same data) and ``overlay-<n>.png`` (both trajectories on one
figure). Everything is checked before anything is written: a missing folder or one without
results is one ConfigError line (exit 2 from the CLI).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pathlib
from collections.abc import Mapping, Sequence

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.io import ensure_output_dir, safe_name, write_atomic, write_json_atomic
from furuta_bench.reporting.episodes import (
    EPISODE_PAGES,
    SavedEpisode,
    deterministic_metrics,
    entries_without_folder,
    episode_page_name,
    results_table,
    saved_episodes,
)
from furuta_bench.reporting.html import escape, integrity_summary, page, table_section
from furuta_bench.sim.settings import recorded_settings

__all__ = [
    "DEFAULT_RTOL",
    "DEFAULT_ATOL",
    "DEFAULT_OVERLAYS",
    "episode_identity",
    "Pair",
    "Comparison",
    "compare_folders",
    "integrity_counts",
    "metric_differences",
    "default_out",
    "plot_overlay",
    "write_comparison",
]

DEFAULT_RTOL = 1e-6
DEFAULT_ATOL = 1e-12
DEFAULT_OVERLAYS = 24
_RESULT_FILES = ("robustness.json", "sweep.json", "suite.json", "metrics.json")
_SIDE_METRICS = (
    ("rms_tracked_error", "RMS tracked err (rad)"),
    ("max_abs_balanced", "max abs balanced (rad)"),
    ("settling_time_balanced", "Settle alpha (s)"),
    ("control_effort_V2s", "Effort (V^2 s)"),
)


def _number_or_text(value: object) -> object:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return value
    return float(value)


def _controller_name(spec: str) -> str:
    """A file controller (``path/to/FILE.py:FACTORY``) by its file name and factory: two versions of one file compare."""
    if ".py:" not in spec:
        return spec
    path, _, factory = spec.rpartition(":")
    return f"{pathlib.PurePath(path).name}:{factory}"


def episode_identity(episode: SavedEpisode) -> str:
    """What makes two saved episodes the same episode (see the module docstring), as canonical JSON."""
    m = episode.metrics
    settings = {k: _number_or_text(v) for k, v in recorded_settings(m).items()}
    scenario = episode.metadata.get("scenario") or {}
    data = {
        "scenario": m.get("scenario"),
        "controller": _controller_name(str(m.get("controller"))),
        "seed": m.get("seed"),
        "settings": settings,
        "perturbation": {k: _number_or_text(v) for k, v in (m.get("perturbation") or {}).items()},
        "duration": _number_or_text(scenario.get("duration")),
        "disturbances": scenario.get("disturbances") or [],
    }
    return json.dumps(data, sort_keys=True, default=str)


def _identities(episodes: Sequence[SavedEpisode]) -> dict[tuple[str, int], SavedEpisode]:
    seen: dict[str, int] = {}
    out = {}
    for episode in episodes:
        identity = episode_identity(episode)
        n = seen[identity] = seen.get(identity, -1) + 1
        out[(identity, n)] = episode
    return out


def metric_differences(a: Mapping, b: Mapping, rtol: float, atol: float) -> dict[str, tuple[object, object]]:
    """The deterministic metrics of two episodes' ``metrics.json`` that differ beyond the tolerance: name -> (a, b)."""
    da, db = deterministic_metrics(a), deterministic_metrics(b)
    out = {}
    for key in [*da, *(k for k in db if k not in da)]:
        if key == "controller":
            continue  # part of the match (a file controller's folder may differ)
        x, y = da.get(key), db.get(key)
        numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (x, y))
        if numbers:
            if not (math.isfinite(x) and math.isfinite(y)):
                if not (x == y or (math.isnan(x) and math.isnan(y))):
                    out[key] = (x, y)
            elif abs(x - y) > atol + rtol * max(abs(x), abs(y)):
                out[key] = (x, y)
        elif x != y:
            out[key] = (x, y)
    return out


def _pair_differences(a: SavedEpisode, b: SavedEpisode, rtol: float, atol: float) -> dict[str, tuple[object, object]]:
    """:func:`metric_differences` of the pair; a side of an unknown ``schema_version`` is not compared
    (its values are not data this version can read): the pair differs by that version only."""
    if a.schema_problem or b.schema_problem:
        return {"schema_version": (a.metrics.get("schema_version"), b.metrics.get("schema_version"))}
    return metric_differences(a.metrics, b.metrics, rtol, atol)


@dataclasses.dataclass(frozen=True)
class Pair:
    """The same episode in both folders, and how its results differ."""

    a: SavedEpisode
    b: SavedEpisode
    differences: Mapping[str, tuple[object, object]]
    same_key: bool

    @property
    def differs(self) -> bool:
        return bool(self.differences)


@dataclasses.dataclass(frozen=True)
class Comparison:
    """Matched pairs (in DIR_A's order) and the episodes only one folder has."""

    dir_a: pathlib.Path
    dir_b: pathlib.Path
    pairs: tuple[Pair, ...]
    only_a: tuple[SavedEpisode, ...]
    only_b: tuple[SavedEpisode, ...]
    rtol: float
    atol: float


def _episodes(directory: pathlib.Path, label: str) -> tuple[list[SavedEpisode], list[SavedEpisode]]:
    """The folder's complete episodes and its table entries without a folder (``worker_crash`` ...)."""
    if not directory.is_dir():
        raise ConfigError(f"report {label} {directory}: no such folder")
    try:
        _, data = results_table(directory)
    except ConfigError as error:
        raise ConfigError(f"report {label}: {str(error).removeprefix('report ')}") from None
    complete, folderless = saved_episodes(directory, data["episodes"]), entries_without_folder(directory, data["episodes"])
    if not complete and not folderless:
        raise ConfigError(f"report {label} {directory}: its table lists no episode (nothing to compare)")
    return complete, folderless


def compare_folders(dir_a: pathlib.Path, dir_b: pathlib.Path, *, rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL) -> Comparison:
    """Match the two folders' episodes and find their differences (reads only)."""
    for name, value in (("--rtol", rtol), ("--atol", atol)):
        if not (math.isfinite(value) and value >= 0.0):
            raise ConfigError(f"report {name}: expected a finite number >= 0, got {value!r}")
    dir_a, dir_b = pathlib.Path(dir_a), pathlib.Path(dir_b)
    (complete_a, folderless_a), (complete_b, folderless_b) = _episodes(dir_a, "DIR_A"), _episodes(dir_b, "DIR_B")
    if dir_a.resolve() == dir_b.resolve():
        raise ConfigError(f"report: DIR_A and DIR_B are the same folder ({dir_a}); compare two different results folders")
    by_a, by_b = _identities(complete_a), _identities(complete_b)
    matched = [(a, by_b[identity]) for identity, a in by_a.items() if identity in by_b]
    left_a = [a for identity, a in by_a.items() if identity not in by_b] + folderless_a
    left_b = [b for identity, b in by_b.items() if identity not in by_a] + folderless_b
    # an entry without a folder has no saved scenario data: it is matched by its key
    keys_b = {}
    for b in left_b:
        keys_b.setdefault(b.metrics.get("key"), b)
    for a in list(left_a):
        b = keys_b.pop(a.metrics.get("key"), None)
        if b is not None and (a.folder is None or b.folder is None):
            matched.append((a, b))
            left_a.remove(a)
            left_b.remove(b)
    order = {id(a): i for i, a in enumerate([*complete_a, *folderless_a])}
    matched.sort(key=lambda pair: order[id(pair[0])])
    pairs = tuple(Pair(a, b, _pair_differences(a, b, rtol, atol), a.metrics.get("key") == b.metrics.get("key")) for a, b in matched)
    return Comparison(dir_a, dir_b, pairs, tuple(left_a), tuple(left_b), rtol, atol)


def default_out(dir_a: pathlib.Path, dir_b: pathlib.Path) -> pathlib.Path:
    """``compare-<A>-vs-<B>`` beside DIR_A (so neither folder is written to)."""
    dir_a, dir_b = pathlib.Path(dir_a).resolve(), pathlib.Path(dir_b).resolve()
    return dir_a.parent / f"compare-{safe_name(dir_a.name)}-vs-{safe_name(dir_b.name)}"


def _check_out(out: pathlib.Path, dir_a: pathlib.Path, dir_b: pathlib.Path) -> None:
    resolved = out.resolve()
    for label, directory in (("DIR_A", dir_a), ("DIR_B", dir_b)):
        if resolved == directory.resolve():
            raise ConfigError(f"report --out {out}: that is {label}; the comparison never writes over a results folder (give another --out)")
    for folder in (resolved, *resolved.parents):
        if folder.is_dir() and (folder / "metrics.json").is_file():
            raise ConfigError(f"report --out {out}: inside the episode folder {folder}; give a folder outside the results")
    if resolved.is_dir():
        held = [name for name in _RESULT_FILES if (resolved / name).is_file()]
        if held:
            raise ConfigError(f"report --out {out}: it holds results ({held[0]}); give an empty or new folder")


def _settings_text(episode: SavedEpisode) -> str:
    identity = json.loads(episode_identity(episode))
    parts = {**identity["settings"], **identity["perturbation"]}
    text = " ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in sorted(parts.items()))
    if identity["disturbances"]:
        text += f" +{len(identity['disturbances'])} disturbances"
    return text or "-"


def _link_to(episode: SavedEpisode, out: pathlib.Path) -> str | None:
    """The episode's page where the folder's report was made, else its folder; relative to ``out`` (None: no folder)."""
    if episode.folder is None:
        return None
    page_path = episode.folder.parent / EPISODE_PAGES / episode_page_name(episode)
    target = page_path if page_path.is_file() else episode.folder
    return pathlib.Path(os.path.relpath(target.resolve(), out.resolve())).as_posix()


def _delta_text(key: str, a: object, b: object) -> str:
    if key == "schema_version":
        return f"schema_version {a} -> {b} (a schema this version cannot read: not compared)"
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (a, b)):
        relative = f" ({(b - a) / abs(a):+.1%})" if a and math.isfinite(a) and math.isfinite(b) else ""
        return f"{key} {a:.6g} -> {b:.6g}{relative}"
    if isinstance(a, list) or isinstance(b, list):
        return f"{key} changed"
    return f"{key} {a} -> {b}"


def comparison_table(comparison: Comparison, out: pathlib.Path, overlays: Mapping[int, str]) -> dict:
    """The side-by-side table's data (for :func:`furuta_bench.reporting.html.table_section`)."""
    columns = [
        ("scenario", "Scenario", "text"),
        ("controller", "Controller", "text"),
        ("seed", "Seed", "integer"),
        ("settings", "Settings", "text"),
        ("status_a", "Status A", "text"),
        ("status_b", "Status B", "text"),
        ("success_a", "Success A", "text"),
        ("success_b", "Success B", "text"),
    ]
    for key, title in _SIDE_METRICS:
        columns += [(f"{key}_a", f"{title} A", "number"), (f"{key}_b", f"{title} B", "number")]
    columns += [("integrity_a", "Integrity A", "text"), ("integrity_b", "Integrity B", "text"), ("differences", "Differences", "text")]
    rows = []
    for index, pair in enumerate(comparison.pairs):
        a, b = pair.a.metrics, pair.b.metrics
        row = {
            "scenario": a.get("scenario"),
            "controller": a.get("controller"),
            "seed": a.get("seed"),
            "settings": _settings_text(pair.a),
            "status_a": a.get("status"),
            "status_b": b.get("status"),
            "success_a": "yes" if a.get("success") else "no",
            "success_b": "yes" if b.get("success") else "no",
            "differences": "; ".join(_delta_text(k, *v) for k, v in pair.differences.items()) or "-",
            "differs": pair.differs,
            "links": {k: v for k, v in (("status_a", _link_to(pair.a, out)), ("status_b", _link_to(pair.b, out))) if v is not None},
        }
        if not pair.same_key:
            row["differences"] += "; scenario data or options differ (another key)"
        for key, _ in _SIDE_METRICS:
            row[f"{key}_a"], row[f"{key}_b"] = a.get(key), b.get(key)
        for side, episode in (("a", pair.a), ("b", pair.b)):
            row[f"integrity_{side}"] = _integrity_cell(episode)
            if episode.integrity_mark:
                row["unverified"] = True
                row.setdefault("titles", {})[f"integrity_{side}"] = episode.integrity_problem
            if episode.schema_problem:  # not data this version can read
                row.update({f"{key}_{side}": None for key in ("status", "success", *(k for k, _ in _SIDE_METRICS))})
        changed = [f"{k}_{side}" for k in pair.differences for side in ("a", "b")]
        changed += [c for c in ("status_a", "status_b") if "status" in pair.differences]
        changed += [c for c in ("success_a", "success_b") if "success" in pair.differences]
        row["changed"] = [*changed, "differences"] if pair.differs else []
        if index in overlays:
            row["links"]["scenario"] = f"#overlay-{index}"
        rows.append(row)
    return {
        "columns": [dict(key=k, title=t, type=ty) for k, t, ty in columns],
        "rows": rows,
        "sort": {"key": "scenario", "descending": False},
    }


def _integrity_cell(episode: SavedEpisode) -> str | None:
    """``verifies``, the episode's integrity mark, or None for a table entry without a folder."""
    if episode.folder is None:
        return None
    return episode.integrity_mark or "verifies"


def integrity_counts(comparison: Comparison) -> dict[str, int]:
    """How many episode folders of both sides (pairs and the episodes only in one folder) were checked
    against their manifests, and how many of them do not verify."""
    folders = [e for e in _all_episodes(comparison) if e.folder is not None]
    return {"checked": len(folders), "unverified": sum(e.integrity_mark is not None for e in folders)}


def plot_overlay(pair: Pair, path: pathlib.Path, labels: tuple[str, str]) -> pathlib.Path:
    """Both trajectories of a pair on one figure: tracked channel (+ reference), balanced channel, voltage."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from furuta_bench.devices import get_device
    from furuta_bench.devices.furuta.conventions import wrap_to_pi
    from furuta_bench.sim.trajectory import Trajectory

    runs = [Trajectory.load(pair.a.folder), Trajectory.load(pair.b.folder)]
    device = get_device(runs[0].metadata.get("device", "qube"))
    top = device.tracked_index if device.tracked is not None else 0
    second = device.balanced_index if device.balanced is not None else top + device.n_state // 2
    figure, axes = plt.subplots(3, 1, sharex=True, figsize=(9, 7), constrained_layout=True)
    for run, label, style in zip(runs, labels, ("-", "--"), strict=True):
        for ax, index in ((axes[0], top), (axes[1], second)):
            channel = device.state[index]
            values = run.x[:, index]
            if channel.angle:
                values = np.degrees(wrap_to_pi(values) if index == second and device.balanced is not None else values)
            ax.plot(run.t, values, linestyle=style, label=f"{channel.name} {label}")
        u = run.u_applied if run.u_applied.ndim == 2 else run.u_applied[:, None]
        for i, name in enumerate(device.inputs):
            axes[2].step(run.t[:-1], u[:, i], where="post", linestyle=style, label=f"{name} {label}")
    if device.tracked is not None:
        axes[0].plot(
            runs[0].t,
            np.degrees(runs[0].reference) if device.state[top].angle else runs[0].reference,
            color="tab:red",
            linestyle=":",
            label="reference A",
        )
    for ax, index in ((axes[0], top), (axes[1], second)):
        channel = device.state[index]
        ax.set_ylabel(f"{channel.name} ({'deg' if channel.angle else channel.unit})")
    axes[2].set_ylabel("voltage (V)")
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    m = pair.a.metrics
    axes[0].set_title(f"{m.get('scenario')} / {m.get('controller')} seed {m.get('seed')}: {labels[0]} (solid) vs {labels[1]} (dashed)", fontsize=9)
    try:
        return write_atomic(path, lambda temp: figure.savefig(temp, format="png", dpi=90))
    finally:
        plt.close(figure)


def _overlay_order(pairs: Sequence[Pair], limit: int) -> list[int]:
    drawable = [
        i for i, p in enumerate(pairs) if p.a.folder is not None and p.b.folder is not None and not (p.a.schema_problem or p.b.schema_problem)
    ]
    differing = [i for i in drawable if pairs[i].differs]
    same = [i for i in drawable if not pairs[i].differs]
    return (differing + same)[: max(limit, 0)]


def _only_list(episodes: Sequence[SavedEpisode], out: pathlib.Path, ident: str) -> str:
    if not episodes:
        return f'<p id="{ident}">none</p>'
    items = []
    for e in episodes:
        label = f"{escape(e.metrics.get('scenario'))} x {escape(e.metrics.get('controller'))}, seed {escape(e.metrics.get('seed'))}"
        link = _link_to(e, out)
        label = f'<a href="{escape(link)}">{label}</a>' if link else f"{label} (no folder)"
        mark = f' <span class="flagged" title="{escape(e.integrity_problem)}">{escape(e.integrity_mark)}</span>' if e.integrity_mark else ""
        status = "" if e.schema_problem else f": {escape(e.metrics.get('status'))}"
        items.append(f"<li>{label} ({escape(_settings_text(e))}){status}{mark}</li>")
    return f'<ul id="{ident}">{"".join(items)}</ul>'


def _all_episodes(comparison: Comparison) -> list[SavedEpisode]:
    """Every episode of the comparison: both sides of each pair, then the ones only in A and only in B."""
    return [e for p in comparison.pairs for e in (p.a, p.b)] + [*comparison.only_a, *comparison.only_b]


def _folder_link(folder: pathlib.Path, out: pathlib.Path) -> str:
    """A link to a compared folder (its index.html where its report was made), relative to the page's folder ``out``."""
    target = folder / "index.html" if (folder / "index.html").is_file() else folder
    text = pathlib.Path(os.path.relpath(folder, out.resolve())).as_posix()
    return f'<a href="{escape(pathlib.Path(os.path.relpath(target, out.resolve())).as_posix())}"><code>{escape(text)}</code></a>'


def write_comparison(
    dir_a: pathlib.Path,
    dir_b: pathlib.Path,
    out: pathlib.Path | None = None,
    *,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    overlays: int = DEFAULT_OVERLAYS,
) -> pathlib.Path:
    """Compare the folders and write ``OUT/index.html``, ``compare.json`` and the overlays; returns the page's path."""
    if isinstance(overlays, bool) or not isinstance(overlays, int) or overlays < 0:
        raise ConfigError(f"report --overlays: expected a whole number >= 0, got {overlays!r}")
    comparison = compare_folders(dir_a, dir_b, rtol=rtol, atol=atol)
    out = pathlib.Path(out) if out is not None else default_out(comparison.dir_a, comparison.dir_b)
    _check_out(out, comparison.dir_a, comparison.dir_b)
    out = ensure_output_dir(out)  # everything is checked: only now is the disk touched
    labels = ("A", "B")
    drawn: dict[int, str] = {}
    for index in _overlay_order(comparison.pairs, overlays):
        drawn[index] = plot_overlay(comparison.pairs[index], out / f"overlay-{index}.png", labels).name
    table = comparison_table(comparison, out, drawn)
    differing = sum(p.differs for p in comparison.pairs)
    name_a, name_b = comparison.dir_a.resolve(), comparison.dir_b.resolve()
    counts = integrity_counts(comparison)
    title = f"Comparison: {name_a.name} (A) vs {name_b.name} (B)"
    summary = (
        f'<p id="summary">{len(comparison.pairs)} episodes in both, <b>{differing} differ</b>; {len(comparison.only_a)} only in A, '
        f"{len(comparison.only_b)} only in B. A metric differs beyond |a - b| &gt; {atol:g} + {rtol:g} max(|a|, |b|) "
        "(deterministic metrics only; timing ones are machine-dependent and never compared).</p>"
    )
    figures = "".join(
        f'<h3 id="overlay-{i}">{escape(comparison.pairs[i].a.metrics.get("scenario"))} x {escape(comparison.pairs[i].a.metrics.get("controller"))}, '
        f"seed {escape(comparison.pairs[i].a.metrics.get('seed'))} ({escape(_settings_text(comparison.pairs[i].a))})"
        f"{' - differs' if comparison.pairs[i].differs else ''}</h3>"
        f'<img class="plot overlay" src="{escape(name)}" alt="overlay of A and B">'
        for i, name in sorted(drawn.items())
    )
    left = len(comparison.pairs) - len(drawn)
    body = "\n".join(
        [
            f"<h1>{escape(title)}</h1>",
            f"<p>A: {_folder_link(name_a, out)}<br>B: {_folder_link(name_b, out)} (relative to this page's folder)</p>",
            summary,
            integrity_summary(counts["unverified"], counts["checked"]),
            "<p>Same episode: scenario, controller, seed, --set values (ctrl.X from the controller's options), robustness "
            "perturbation, duration and disturbances. Status links open each side's episode page.</p>",
            "<h2>Side by side</h2>",
            table_section(table, differs_filter=True),
            "<h2>Only in A</h2>",
            _only_list(comparison.only_a, out, "only-a"),
            "<h2>Only in B</h2>",
            _only_list(comparison.only_b, out, "only-b"),
            "<h2>Overlays</h2>",
            figures or "<p>none</p>",
            f"<p>{left} more pairs without an overlay (--overlays N).</p>" if left else "",
        ]
    )
    data = {
        "dir_a": str(name_a),
        "dir_b": str(name_b),
        "rtol": rtol,
        "atol": atol,
        "pairs": [
            {
                "a": p.a.name,
                "b": p.b.name,
                "differs": p.differs,
                "same_key": p.same_key,
                "differences": {k: list(v) for k, v in p.differences.items()},
                "overlay": drawn.get(i),
                "integrity_a": p.a.integrity_problem,
                "integrity_b": p.b.integrity_problem,
            }
            for i, p in enumerate(comparison.pairs)
        ],
        "only_a": [e.name for e in comparison.only_a],
        "only_b": [e.name for e in comparison.only_b],
        "integrity": {**counts, "unverified_episodes": sorted({e.name for e in _all_episodes(comparison) if e.integrity_mark})},
    }
    write_json_atomic(out / "compare.json", data)
    text = page(title, body)
    return write_atomic(out / "index.html", lambda temp: temp.write_text(text, encoding="utf-8"))
