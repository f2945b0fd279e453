"""The robustness study's page sections: each criterion's plot and per-level results, the level set, the score.

Made from the folder's saved files only (``robustness.json``, ``sweep.json``, the episode folders'
``trajectory.json``); nothing is run and the study's code is not imported (the judge's layers never
import :mod:`furuta_bench.studies`: ``tests/test_layering.py``).

**Per-level results.** ``robustness.json`` records the plan, each criterion's levels
(``[quantity, value]``), the scores and, since it was added, ``level_episodes``: per controller and
criterion, ``[quantity, value, episode key]`` of every episode, so :func:`level_results` reads which
episode served which level. For a study written before that (no ``level_episodes``) it matches each
level to the distinct episodes ``sweep.json`` lists (``settings``, ``perturbation``, ``seed``,
``success``) the way the study builds them (``src/furuta_bench/studies/robustness.py``, ``variations``):

* ``model`` ``(parameter, value)``: seed 0, ``settings`` ``{parameter: value}``;
* ``velocity_noise`` / ``voltage_noise`` ``(sigma, value)``: seeds ``0 .. repetitions-1``, the
  perturbation ``velocity_noise_std`` / ``voltage_noise_std`` = value (level 0: the nominal episode);
* ``actuator_response`` ``(k_resp, value)``: seed 0, the perturbation ``actuator_response`` = value;
* ``delay`` ``(delay_s, value)``: seed 0, ``settings`` ``{"actuator.delay_periods": value / control period}``
  (the scenario's own delay: the nominal episode, which the study runs once for both);
* ``perturbations`` ``(episode, r)``: seed r, the nominal settings with added torque pulses (told
  from the nominal episode of the same seed by the longer ``disturbances`` list of its saved scenario).

An episode serving two levels (noise level 0 of both noise criteria) is listed under both, as
the study counts it. The criterion scores are then recomputed from the matched levels (the
definition below, :data:`SCORE_DEFINITION`) and compared with the ones ``robustness.json``
records: the page says where they differ or a level's episode is not found, so a wrong match
cannot pass for a result (``tests/test_robustness_page.py`` also rebuilds the study's plan and
matches it by episode key).

**Level set.** ``plan`` in ``robustness.json`` is the full set (:data:`FULL_PLAN`: 21 levels, 10
repetitions, 50 perturbation episodes), the quick one (:data:`QUICK_PLAN`, ``--quick``) or a custom
one (the fields that differ from the nearer of the two are named); :data:`QUICK_PLAN` and
:data:`FULL_PLAN` are the study's ``StudyPlan.quick()`` and ``StudyPlan()`` (checked by a test).
"""

from __future__ import annotations

import math
import pathlib
import re
import shlex
from collections.abc import Mapping, Sequence

from furuta_bench.core.io import safe_name
from furuta_bench.reporting.episodes import EPISODE_PAGES, saved_episodes
from furuta_bench.reporting.html import escape, shown_command

__all__ = [
    "QUICK_PLAN",
    "FULL_PLAN",
    "SCORE_DEFINITION",
    "NOISE_CRITERIA",
    "level_set",
    "level_results",
    "reproducing_command",
    "robustness_details",
    "render_sections",
]

FULL_PLAN = {"levels": 21, "repetitions": 10, "perturbation_episodes": 50, "delay_periods": 4, "duration": None, "parameters": None}
"""The full study's plan (``StudyPlan()`` without its criteria)."""
QUICK_PLAN = {
    "levels": 3,
    "repetitions": 2,
    "perturbation_episodes": 3,
    "delay_periods": 4,
    "duration": 3.0,
    "parameters": ["mp", "Jp", "Rm", "kt", "Dr", "arm_friction"],
}
"""``--quick`` (``StudyPlan.quick()`` without its criteria)."""
QUICK_NOTE = (
    "The 3 s episode is short for the balance scenario's 2 s arm-settling window, so quick scores are lower than full ones: "
    "quick mode checks the pipeline, it does not rank controllers."
)
"""docs/robustness.md on ``--quick``."""
NOISE_CRITERIA = ("velocity_noise", "voltage_noise")
_NOISE_FIELD = {"velocity_noise": "velocity_noise_std", "voltage_noise": "voltage_noise_std"}

SCORE_DEFINITION = (
    "**Success** is the scenario's own success criteria (`success` in the scenario, the same judgement as everywhere in the project; "
    'for `swingup-v1` "held upright to the end" is the analogue of RealAIGym\'s final-state check).',
    "`model`, `actuator_response`, `delay`, `perturbations`: the fraction of the criterion's episodes that succeed;",
    "`velocity_noise`, `voltage_noise`: a level succeeds when **more than half** of its repetitions succeed; "
    "the score is the fraction of successful levels;",
    "`overall` = the mean of the criterion scores, rounded to three decimals;",
    "secondary (safe-control-gym's `worst_case_rmse_at_0.5` and `failure_rate`): `cvar_0.5_rms_tracked_error` = the mean of the worse half "
    "(rounded up) of the RMS arm-tracking errors `rms_tracked_error` over all the controller's episodes (episodes without a value, "
    "e.g. a worker crash, are left out of it); `failure_rate` = the fraction of the controller's episodes that fail (a `worker_crash` "
    "or `worker_error` is a failure: a controller cannot raise its score by killing its worker).",
)
"""The score's definition, copied from docs/robustness.md ("Success", "Scores"; markdown: `code`, **bold**)."""

_PLAN_WORDS = {
    "levels": "levels per criterion",
    "repetitions": "repetitions per noise level",
    "perturbation_episodes": "perturbation episodes",
    "delay_periods": "largest delay (control periods)",
    "duration": "episode duration (s; none: the scenario's)",
    "parameters": "model parameters (none: every one the device has)",
}


def level_set(plan: Mapping) -> dict:
    """``{"name": "quick" | "full" | "custom", "differences": [(field, value, the nearer set's value)], "nearer"}`` of a recorded plan."""
    fields = {k: (list(v) if isinstance(v, (list, tuple)) else v) for k, v in plan.items() if k in FULL_PLAN}
    differences = {}
    for name, reference in (("quick", QUICK_PLAN), ("full", FULL_PLAN)):
        differences[name] = [(k, fields.get(k), v) for k, v in reference.items() if fields.get(k) != v]
    for name in ("quick", "full"):
        if not differences[name]:
            return {"name": name, "differences": [], "nearer": name}
    nearer = min(("quick", "full"), key=lambda n: len(differences[n]))
    return {"name": "custom", "differences": differences[nearer], "nearer": nearer}


def _number(value: object) -> object:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else value


def _items(mapping: Mapping | None) -> tuple:
    return tuple(sorted((str(k), _number(v)) for k, v in dict(mapping or {}).items()))


def _disturbances(metadata: Mapping) -> list | None:
    scenario = metadata.get("scenario") if isinstance(metadata, Mapping) else None
    found = scenario.get("disturbances") if isinstance(scenario, Mapping) else None
    return list(found) if isinstance(found, list) else None


def _pulses(entries: Sequence[Mapping], disturbances: Mapping[str, list | None], criteria: Sequence[str]) -> dict[int, bool | None]:
    """Entry index -> whether its saved scenario has added torque pulses (None: no saved scenario).

    Per controller, the study's other episodes keep the scenario's own disturbances; a pulse episode
    has more. When every saved list is as long, all are pulse episodes only in a study of the
    ``perturbations`` criterion alone."""
    out: dict[int, bool | None] = {}
    by_controller: dict[str, list[int]] = {}
    for i, entry in enumerate(entries):
        by_controller.setdefault(str(entry.get("controller")), []).append(i)
    for indices in by_controller.values():
        lengths = {i: len(d) for i in indices if (d := disturbances.get(_folder(entries[i]))) is not None}
        shortest = min(lengths.values(), default=0)
        everything_pulses = set(criteria) == {"perturbations"}
        for i in indices:
            if i not in lengths:
                out[i] = None
            elif len(set(lengths.values())) > 1:
                out[i] = lengths[i] > shortest
            else:
                out[i] = everything_pulses
    return out


def _folder(entry: Mapping) -> str:
    return pathlib.Path(str(entry.get("output_dir") or "")).name


def _wanted(criterion: str, quantity: str, value: float, plan: Mapping, control_period: float | None) -> list[tuple] | None:
    """The level's episodes as ``(seed, settings items, perturbation items, pulses)``; None for a criterion this page does not know."""
    if criterion == "model":
        return [(0, _items({quantity: value}), (), False)]
    if criterion in NOISE_CRITERIA:
        perturbation = _items({_NOISE_FIELD[criterion]: value} if value != 0.0 else {})
        return [(r, (), perturbation, False) for r in range(int(plan.get("repetitions") or 1))]
    if criterion == "actuator_response":
        return [(0, (), _items({"actuator_response": value} if value != 1.0 else {}), False)]
    if criterion == "delay":
        if not control_period:
            return [(0, (("actuator.delay_periods", math.nan),), (), False)]
        return [(0, _items({"actuator.delay_periods": round(value / control_period)}), (), False)]
    if criterion == "perturbations":
        return [(int(value), (), (), True)]
    return None


def level_results(
    directory: pathlib.Path, data: Mapping, entries: Sequence[Mapping], marks: Sequence[tuple[str | None, str | None]] | None = None
) -> list[dict]:
    """Per criterion (the plan's order): its levels, each with, per controller, its episodes (seed,
    success, status, episode-page link, integrity mark) and whether it passed; the score recomputed
    from them beside the recorded one. ``marks``: :func:`furuta_bench.reporting.leaderboard.episode_integrity` of ``entries``."""
    directory = pathlib.Path(directory)
    plan = data.get("plan") or {}
    levels = data.get("levels") or {}
    board = data.get("controllers") or {}
    controllers = list(data.get("leaderboard") or board)
    marks = list(marks) if marks is not None else [(None, None)] * len(entries)
    saved = {e.name: e for e in saved_episodes(directory, entries)}
    disturbances = {name: _disturbances(e.metadata) for name, e in saved.items()}
    criteria = [c for c in (plan.get("criteria") or []) if c in levels] + [c for c in levels if c not in (plan.get("criteria") or [])]
    pulses = _pulses(entries, disturbances, criteria)
    control_period, nominal_delay = None, None
    for entry in entries:
        scenario = (saved[_folder(entry)].metadata.get("scenario") or {}) if _folder(entry) in saved else {}
        control_period = control_period or scenario.get("control_period")
        if nominal_delay is None and "actuator.delay_periods" not in (entry.get("settings") or {}):
            nominal_delay = (scenario.get("actuator") or {}).get("delay_periods")  # the scenario's own delay
    own_delay = ("actuator.delay_periods", _number(nominal_delay)) if nominal_delay is not None else None

    def canonical(settings: tuple) -> tuple:
        # The scenario's own delay is the nominal scenario: one episode, whichever level the study built first.
        return tuple(item for item in settings if item != own_delay)

    index: dict[tuple, list[int]] = {}
    for i, entry in enumerate(entries):
        settings = canonical(_items(entry.get("settings")))
        index.setdefault((str(entry.get("controller")), int(entry.get("seed") or 0), settings, _items(entry.get("perturbation"))), []).append(i)

    def find(controller: str, seed: int, settings: tuple, perturbation: tuple, wants_pulses: bool) -> int | None:
        found = index.get((controller, seed, canonical(settings), perturbation), [])
        for accept in (wants_pulses, None):
            chosen = [i for i in found if pulses.get(i) is accept]
            if chosen:
                return chosen[0]
        return None

    recorded_levels = data.get("level_episodes")  # which episode served which level (studies since it was recorded)
    by_key = {str(e.get("key")): i for i, e in enumerate(entries)}

    def located(controller: str, criterion: str, quantity: str, value: float, wanted) -> list[int | None]:
        """The entries of one level's episodes (None: not in the table), from the recorded keys where the
        study recorded them, else matched by what the study varies (:func:`_wanted`)."""
        if isinstance(recorded_levels, Mapping):
            listed = (recorded_levels.get(controller) or {}).get(criterion) or []
            return [by_key.get(str(key)) for q, v, key in listed if str(q) == quantity and float(v) == value]
        return [find(controller, seed, settings, perturbation, wants_pulses) for seed, settings, perturbation, wants_pulses in wanted or []]

    out = []
    for criterion in criteria:
        rows = []
        for quantity, value in levels[criterion]:
            wanted = _wanted(criterion, str(quantity), float(value), plan, control_period)
            cells = {}
            for controller in controllers:
                episodes, missing = [], 0
                for i in located(controller, criterion, str(quantity), float(value), wanted):
                    if i is None:
                        missing += 1
                        continue
                    entry = entries[i]
                    seed = int(entry.get("seed") or 0)
                    mark, reason = marks[i]
                    folder = _folder(entry)
                    episodes.append(
                        {
                            "seed": seed,
                            "key": entry.get("key"),
                            "success": bool(entry.get("success")),
                            "status": entry.get("status"),
                            "link": f"{EPISODE_PAGES}/{folder}.html" if folder in saved else None,
                            "integrity": mark,
                            "integrity_reason": reason,
                        }
                    )
                successes = sum(e["success"] for e in episodes)
                count = len(episodes)
                if missing or not count:
                    passed = None
                elif criterion in NOISE_CRITERIA:
                    passed = successes > count / 2
                else:
                    passed = successes == count
                cells[controller] = {"episodes": episodes, "successes": successes, "count": count, "missing": missing, "passed": passed}
            known = wanted is not None or isinstance(recorded_levels, Mapping)
            rows.append({"quantity": str(quantity), "value": float(value), "known": known, "results": cells})
        scores = {}
        for controller in controllers:
            cells = [r["results"][controller] for r in rows]
            recorded = (board.get(controller) or {}).get(criterion)
            if not cells or any(c["passed"] is None for c in cells):
                recomputed = None
            elif criterion in NOISE_CRITERIA:
                recomputed = sum(c["passed"] for c in cells) / len(cells)
            else:
                recomputed = sum(c["successes"] for c in cells) / sum(c["count"] for c in cells)
            agrees = recomputed is not None and recorded is not None and abs(recomputed - float(recorded)) < 1e-9
            scores[controller] = {"recorded": recorded, "recomputed": recomputed, "agrees": agrees}
        plot = f"criterion_{criterion}.png"
        out.append(
            {
                "criterion": criterion,
                "quantities": list(dict.fromkeys(r["quantity"] for r in rows)),
                "episodes_per_controller": (data.get("episodes_per_criterion") or {}).get(criterion),
                "plot": plot if (directory / plot).is_file() else None,
                "levels": rows,
                "scores": scores,
            }
        )
    return out


def reproducing_command(command: str | None, results: pathlib.Path) -> str | None:
    """The study's recorded command as the page shows it: paths inside the results folder relative
    to it (:func:`~furuta_bench.reporting.html.shown_command`) and ``--out`` the folder itself
    (``.``: the study wrote its results there, so run the command from it to resume)."""
    if not command:
        return None
    shown = shown_command(str(command), results)
    try:
        argv = shlex.split(shown)
    except ValueError:
        return shown
    for i, argument in enumerate(argv):
        if argument == "--out" and i + 1 < len(argv):
            argv[i + 1] = "."
        elif argument.startswith("--out="):
            argv[i] = "--out=."
    return shlex.join(argv)


def robustness_details(directory: pathlib.Path, data: Mapping, entries: Sequence[Mapping], marks: Sequence[tuple] | None = None) -> dict:
    """What the robustness page shows beyond its leaderboard table (JSON-safe; also in ``leaderboard.json``)."""
    directory = pathlib.Path(directory)
    plan = dict(data.get("plan") or {})
    controllers = list(data.get("leaderboard") or data.get("controllers") or {})
    charts = [{"controller": c, "plot": f"scores_{safe_name(c)}.png"} for c in controllers if (directory / f"scores_{safe_name(c)}.png").is_file()]
    return {
        "plan": plan,
        "level_set": level_set(plan),
        "controllers": controllers,
        "criteria": level_results(directory, data, entries, marks),
        "score_charts": charts,
        "reproduce": reproducing_command(data.get("command"), directory),
        "recorded_command": data.get("command"),
        "scenario": data.get("scenario"),
    }


def _markdown(text: str) -> str:
    """The little markdown :data:`SCORE_DEFINITION` uses (`code`, **bold**) as HTML, the rest escaped."""
    html = escape(text)
    html = re.sub(r"`([^`]+)`", r"<code>\1</code>", html)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", html)


def _value(value: float) -> str:
    return f"{value:.6g}"


def _id(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]", "-", text)


def _percent(value: object) -> str:
    return "-" if value is None else f"{100.0 * float(value):.1f} %"


def _plan_text(plan: Mapping) -> str:
    parts = []
    for key, words in _PLAN_WORDS.items():
        value = plan.get(key)
        shown = "none" if value is None else (", ".join(map(str, value)) if isinstance(value, (list, tuple)) else _value(value))
        parts.append(f'<tr><th class="text">{escape(words)}</th><td class="text"><code>{escape(key)}</code> = {escape(shown)}</td></tr>')
    return '<table id="plan">\n' + "\n".join(parts) + "\n</table>"


def _level_set_section(details: Mapping) -> str:
    chosen = details["level_set"]
    plan = details["plan"]
    criteria = list(plan.get("criteria") or [])
    if chosen["name"] == "quick":
        what = f"<b>quick</b> (<code>--quick</code>: the study's short level set). {escape(QUICK_NOTE)}"
    elif chosen["name"] == "full":
        what = "<b>full</b> (the study's default level set, RealAIGym v2: 21 levels, 10 repetitions, 50 perturbation episodes)."
    else:
        changed = "; ".join(f"<code>{escape(k)}</code> {escape(v)} ({escape(chosen['nearer'])}: {escape(r)})" for k, v, r in chosen["differences"])
        what = f"<b>custom</b>: neither the quick nor the full level set; it differs from the {escape(chosen['nearer'])} one in {changed}."
    rows = []
    for item in details["criteria"]:
        by_quantity: dict[str, list[str]] = {}
        for level in item["levels"]:
            by_quantity.setdefault(level["quantity"], []).append(_value(level["value"]))
        varied = "; ".join(f"<code>{escape(q)}</code>: {escape(', '.join(v))}" for q, v in by_quantity.items())
        repetitions = f" x {plan.get('repetitions')} repetitions" if item["criterion"] in NOISE_CRITERIA else ""
        rows.append(
            f'<tr data-criterion="{escape(item["criterion"])}"><td class="text"><a href="#criterion-{_id(item["criterion"])}">'
            f"{escape(item['criterion'])}</a></td><td>{len(item['levels'])}{escape(repetitions)}</td>"
            f"<td>{escape(item['episodes_per_controller'] if item['episodes_per_controller'] is not None else '-')}</td>"
            f'<td class="text">{varied}</td></tr>'
        )
    table = (
        '<div class="wide"><table id="level-summary"><thead><tr><th class="text">Criterion</th><th>Levels</th>'
        '<th>Episodes per controller</th><th class="text">Values</th></tr></thead><tbody>\n' + "\n".join(rows) + "\n</tbody></table></div>"
    )
    return (
        f'<section id="level-set"><h2>Level set: {escape(chosen["name"])}</h2>\n<p id="level-set-name" data-level-set="{escape(chosen["name"])}">'
        f"This study ran the {what} Criteria: {escape(', '.join(criteria) or '-')} (of the six).</p>\n{_plan_text(plan)}\n{table}</section>"
    )


def _definition_section() -> str:
    success, *bullets = SCORE_DEFINITION
    items = "\n".join(f"<li>{_markdown(b)}</li>" for b in bullets)
    return (
        '<section id="score-definition"><h2>What the scores mean</h2>\n'
        "<p>Each criterion is a set of episodes of one scenario in which one thing differs from nominal; the controller always keeps "
        f"the nominal prior. {_markdown(success)}</p>\n<ul>\n{items}\n</ul>\n"
        "<p>(From docs/robustness.md, the study's documentation; RealAIGym's <code>benchmark_scores.py</code>.)</p></section>"
    )


def _cell(result: Mapping, criterion: str) -> str:
    if result["passed"] is None:
        text = f"not found ({result['missing']} of {result['missing'] + result['count']} episodes not in sweep.json)"
        return f'<td class="text missing flagged" title="no episode of sweep.json matches this level">{escape(text)}</td>'
    verdict = "pass" if result["passed"] else "fail"
    links = []
    for episode in result["episodes"]:
        label = f"seed {episode['seed']}" if criterion != "perturbations" else f"episode {episode['seed']}"
        outcome = "succeeded" if episode["success"] else f"failed ({episode['status']})"
        title = f"{label}: {outcome}"
        flag = ""
        if episode["integrity"] not in (None, "verifies"):
            title += f"; {episode['integrity']}: {episode['integrity_reason']}"
            flag = ' class="flagged"'
        mark = "&#10003;" if episode["success"] else "&#10007;"
        if episode["link"]:
            links.append(f'<a{flag} href="{escape(episode["link"])}" title="{escape(title)}">{escape(label)} {mark}</a>')
        else:
            links.append(f'<span{flag} title="{escape(title)}">{escape(label)} {mark} (no folder)</span>')
    return (
        f'<td class="text level-result" data-passed="{str(result["passed"]).lower()}" data-successes="{result["successes"]}" '
        f'data-count="{result["count"]}"><span class="{verdict}">{verdict}</span> {result["successes"]}/{result["count"]}: {" ".join(links)}</td>'
    )


def _criterion_section(item: Mapping, controllers: Sequence[str]) -> str:
    criterion = item["criterion"]
    ident = _id(criterion)
    scores = item["scores"]
    recorded = ", ".join(f"{escape(c)} {_percent(scores[c]['recorded'])}" for c in controllers)
    if item["plot"]:
        figure = (
            f'<figure><img class="plot" id="plot-{ident}" src="{escape(item["plot"])}" alt="robustness plot of the {escape(criterion)} criterion">'
            f"<figcaption>{escape(item['plot'])}: the success fraction (top) and the mean RMS tracked error (bottom) of each level against "
            f"the varied quantity ({escape(', '.join(item['quantities']))}), one line per controller; drawn by the study.</figcaption></figure>"
        )
    else:
        figure = f'<p class="note">No plot: {escape(f"criterion_{criterion}.png")} is not in the folder (the study ran with --no-plot).</p>'
    head = "".join(f'<th class="text">{escape(c)}</th>' for c in controllers)
    body = []
    for level in item["levels"]:
        cells = "".join(_cell(level["results"][c], criterion) for c in controllers)
        body.append(
            f'<tr class="level" data-quantity="{escape(level["quantity"])}" data-value="{level["value"]!r}">'
            f'<td class="text"><code>{escape(level["quantity"])}</code></td><td>{escape(_value(level["value"]))}</td>{cells}</tr>'
        )
    score_cells = []
    for c in controllers:
        s = scores[c]
        if s["agrees"]:
            score_cells.append(f'<td class="text score" data-agrees="true">{_percent(s["recomputed"])} (as recorded)</td>')
        else:
            score_cells.append(
                f'<td class="text score flagged" data-agrees="false" title="recomputed from the levels: {_percent(s["recomputed"])}; '
                f'robustness.json: {_percent(s["recorded"])}">{_percent(s["recomputed"])}; robustness.json records {_percent(s["recorded"])}</td>'
            )
    body.append(f'<tr class="score-row"><th class="text" colspan="2">score from these levels</th>{"".join(score_cells)}</tr>')
    disagree = [c for c in controllers if not scores[c]["agrees"]]
    check = (
        f'<p class="note check" id="check-{ident}">The levels below do not reproduce the recorded {escape(criterion)} score of '
        f"{escape(', '.join(disagree))} (a level's episodes are missing from sweep.json, or sweep.json and robustness.json disagree).</p>"
        if disagree
        else ""
    )
    how = "pass: more than half of its repetitions succeed" if criterion in NOISE_CRITERIA else "pass: its episode succeeds"
    return (
        f'<section class="criterion" id="criterion-{ident}" data-criterion="{escape(criterion)}"><h2>{escape(criterion)}</h2>\n'
        f"<p>Score in robustness.json: {recorded}. Each row is one level ({escape(how)}); ✓ / ✗ mark each episode, "
        f"linked to its page.</p>\n{check}{figure}\n"
        f'<div class="wide"><table class="levels" id="levels-{ident}"><thead><tr><th class="text">Varied</th><th>Value</th>{head}</tr></thead>'
        f"<tbody>\n" + "\n".join(body) + "\n</tbody></table></div></section>"
    )


def _charts_section(details: Mapping) -> str:
    if not details["score_charts"]:
        return ""
    figures = "\n".join(
        f'<figure class="chart"><img class="plot" src="{escape(c["plot"])}" alt="criterion scores of {escape(c["controller"])}">'
        f"<figcaption>{escape(c['plot'])}: the criterion scores of {escape(c['controller'])} (%), drawn by the study.</figcaption></figure>"
        for c in details["score_charts"]
    )
    return f'<section id="score-charts"><h2>Scores per controller</h2>\n<div class="charts">{figures}</div></section>'


def _reproduce_section(details: Mapping) -> str:
    if details["reproduce"]:
        command = (
            f'<pre id="reproduce-command">{escape(details["reproduce"])}</pre>\n'
            "<p>Run it in the folder that holds this page (paths inside it are relative to it): it resumes from the saved episodes, so "
            "nothing runs again; give another <code>--out</code> folder to run every episode again. Then "
            "<code>furuta-bench report .</code> (in that folder) makes this page again.</p>"
        )
    else:
        command = (
            '<p class="note" id="reproduce-command">robustness.json records no command (the study was run from Python, not from '
            "<code>furuta-bench robustness</code>); its plan is in the level-set table above.</p>"
        )
    return f'<section id="reproduce"><h2>Reproduce</h2>\n{command}</section>'


def render_sections(details: Mapping) -> tuple[str, str]:
    """``(before the leaderboard table, after it)``: the contents list; the level set, the score's
    definition, each criterion's plot and per-level table, the score charts and the reproducing command."""
    controllers = details["controllers"]
    links = [("level-set", "level set"), ("score-definition", "what the scores mean")]
    links += [(f"criterion-{_id(c['criterion'])}", c["criterion"]) for c in details["criteria"]]
    if details["score_charts"]:
        links.append(("score-charts", "scores per controller"))
    links.append(("reproduce", "reproduce"))
    contents = '<nav id="contents">Contents: ' + " &middot; ".join(f'<a href="#{i}">{escape(t)}</a>' for i, t in links) + "</nav>"
    after = "\n".join(
        [
            _level_set_section(details),
            _definition_section(),
            *(_criterion_section(c, controllers) for c in details["criteria"]),
            _charts_section(details),
            _reproduce_section(details),
        ]
    )
    return contents, after
