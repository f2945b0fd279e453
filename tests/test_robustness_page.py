"""The robustness study's page (``furuta-bench report DIR`` on a robustness folder), checked on a real study in headless chromium.

The folder is a real ``furuta-bench robustness --quick`` study of lqr and pid on the QUBE (all six
criteria, 3 s episodes, serial), made once per module through the CLI, so ``robustness.json``
records its command. The per-level results the page shows are checked against an independent
match: the study's own plan rebuilt (``study_episodes``, built, not run) and looked up in
``sweep.json`` by episode key, which the page itself cannot do (the judge does not import the studies).
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import re
import shutil
import urllib.parse

import pytest

from furuta_bench.commands import cli
from furuta_bench.reporting.leaderboard import leaderboard_data, render_html, write_leaderboard
from furuta_bench.reporting.robustness import FULL_PLAN, QUICK_PLAN, SCORE_DEFINITION, level_set
from furuta_bench.sim.scenarios import get_scenario
from furuta_bench.studies.robustness import CRITERIA, NOISE_CRITERIA, StudyPlan, run_robustness, study_episodes

ROOT = pathlib.Path(__file__).resolve().parents[1]
CONTROLLERS = ("lqr", "pid")


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """A real quick robustness folder (made by the CLI with an absolute ``--out``) and its page."""
    out = (tmp_path_factory.mktemp("robustness-page") / "study").resolve()
    argv = ["robustness", "--plant", "qube", "--quick", "--executor", "serial"]
    for controller in CONTROLLERS:
        argv += ["--controller", controller]
    argv += ["--out", str(out)]
    assert cli.main(argv) == 0
    index = write_leaderboard(out, draw=False)  # the episode pages without drawn plots (not what is checked here)
    return out, index


def index_text(folder: pathlib.Path) -> str:
    """The index page ``write_leaderboard`` writes, without writing the episode pages (for edited copies)."""
    return render_html(leaderboard_data(folder), folder)


def saved(folder: pathlib.Path, name: str) -> dict:
    return json.loads((folder / name).read_text())


def expected_levels(folder: pathlib.Path) -> dict[tuple[str, str, float, str], list[tuple[str, bool]]]:
    """(criterion, quantity, value, controller) -> [(episode folder, success)] from the study's own
    plan, rebuilt and matched to sweep.json by episode key."""
    board = saved(folder, "robustness.json")
    plan = board["plan"]
    parameters = tuple(plan["parameters"]) if plan["parameters"] is not None else None
    plan = StudyPlan(**{**plan, "parameters": parameters, "criteria": tuple(plan["criteria"])})
    _, rows, _ = study_episodes(get_scenario(board["scenario"]), list(board["controllers"]), plan)
    by_key = {e["key"]: e for e in saved(folder, "sweep.json")["episodes"]}
    out: dict[tuple, list] = {}
    for controller, criterion, variation, episode in rows:
        entry = by_key[episode.key]
        out.setdefault((criterion, variation.quantity, variation.value, controller), []).append(
            (pathlib.Path(entry["output_dir"]).name, bool(entry["success"]))
        )
    return out


def level_tables(page) -> dict[str, list[dict]]:
    """criterion -> the rows of its per-level table as the browser shows them."""
    return page.evaluate(
        """() => Object.fromEntries([...document.querySelectorAll("section.criterion")].map(section => [
            section.dataset.criterion,
            [...section.querySelectorAll("table.levels tbody tr.level")].map(tr => ({
                quantity: tr.dataset.quantity,
                value: tr.dataset.value,
                cells: [...tr.querySelectorAll("td.level-result, td.missing")].map(td => ({
                    passed: td.dataset.passed,
                    successes: td.dataset.successes,
                    count: td.dataset.count,
                    text: td.innerText,
                    links: [...td.querySelectorAll("a")].map(a => a.getAttribute("href")),
                })),
            })),
        ]))"""
    )


def test_every_criterion_plot_is_shown_with_a_relative_src_and_a_caption(study, browse):
    folder, index = study
    pngs = sorted(p.name for p in folder.glob("criterion_*.png"))
    assert pngs == sorted(f"criterion_{c}.png" for c in CRITERIA)  # the study wrote one per criterion

    def actions(page):
        return page.evaluate(
            """() => [...document.querySelectorAll("section.criterion")].map(section => {
                const img = section.querySelector("figure img");
                return {criterion: section.dataset.criterion, src: img && img.getAttribute("src"),
                        width: img ? (img.complete ? img.naturalWidth : 0) : 0,
                        caption: section.querySelector("figcaption") ? section.querySelector("figcaption").innerText : ""};
            })"""
        )

    shown, problems = browse(index, actions)
    assert problems == []
    assert [s["criterion"] for s in shown] == list(CRITERIA)
    assert sorted(s["src"] for s in shown) == pngs
    for item in shown:
        assert not re.match(r"^([a-z]+:|/)", item["src"]) and (folder / item["src"]).is_file()
        assert item["width"] > 0  # the browser loaded the image
        assert item["src"] in item["caption"] and "one line per controller" in item["caption"]


def test_the_per_level_table_has_one_row_per_level_and_the_saved_results(study, browse):
    folder, index = study
    board = saved(folder, "robustness.json")
    expected = expected_levels(folder)
    tables, problems = browse(index, level_tables)
    assert problems == []
    assert list(tables) == board["plan"]["criteria"]
    for criterion, rows in tables.items():
        assert [(r["quantity"], float(r["value"])) for r in rows] == [tuple(level) for level in board["levels"][criterion]]
        for row in rows:
            assert len(row["cells"]) == len(board["leaderboard"])
            for controller, cell in zip(board["leaderboard"], row["cells"], strict=True):
                episodes = expected[(criterion, row["quantity"], float(row["value"]), controller)]
                successes = sum(ok for _, ok in episodes)
                passed = successes > len(episodes) / 2 if criterion in NOISE_CRITERIA else successes == len(episodes)
                assert (int(cell["successes"]), int(cell["count"])) == (successes, len(episodes)), (criterion, row, controller)
                assert cell["passed"] == str(passed).lower() and cell["text"].startswith("pass" if passed else "fail")
                assert cell["links"] == [f"episodes/{name}.html" for name, _ in episodes]
    counts = {c: len(rows) for c, rows in tables.items()}
    assert counts == {"model": 18, "velocity_noise": 3, "voltage_noise": 3, "actuator_response": 3, "delay": 3, "perturbations": 3}


def test_levels_match_in_any_criterion_order(tmp_path):
    """Another order of the criteria: the delay criterion's level 0 comes before noise level 0, so the
    nominal episode is recorded with ``actuator.delay_periods=0`` and serves both; perturbations first."""
    plan = StudyPlan(
        levels=2, repetitions=2, perturbation_episodes=2, duration=3.0, criteria=("perturbations", "delay", "voltage_noise", "actuator_response")
    )
    run_robustness(get_scenario("qube/balance-v1"), ["lqr"], plan, tmp_path, executor="serial", plot=False, progress=None)
    assert any(e["settings"] == {"actuator.delay_periods": 0} for e in saved(tmp_path, "sweep.json")["episodes"])
    expected = expected_levels(tmp_path)
    details = leaderboard_data(tmp_path)["robustness"]
    assert [c["criterion"] for c in details["criteria"]] == list(plan.criteria)
    for item in details["criteria"]:
        for level in item["levels"]:
            cell = level["results"]["lqr"]
            episodes = expected[(item["criterion"], level["quantity"], level["value"], "lqr")]
            assert [e["link"] for e in cell["episodes"]] == [f"episodes/{name}.html" for name, _ in episodes] and cell["missing"] == 0
            assert [e["success"] for e in cell["episodes"]] == [ok for _, ok in episodes]
        assert item["scores"]["lqr"]["agrees"] and item["plot"] is None  # plot=False: no PNG, the page says so
    text = render_html(leaderboard_data(tmp_path), tmp_path)
    assert "No plot: criterion_delay.png is not in the folder" in text and "robustness.json records no command" in text


def test_the_recorded_level_keys_and_the_match_of_an_older_study_give_the_same_levels(study, tmp_path):
    """``level_episodes`` (recorded by the study) is what the page reads; a study written before it was
    recorded (no such field) is matched by what the study varies, to the same cells."""
    folder, _ = study
    board = saved(folder, "robustness.json")
    assert set(board["level_episodes"]) == set(board["leaderboard"])
    recorded = leaderboard_data(folder)["robustness"]["criteria"]
    older = tmp_path / "older"
    shutil.copytree(folder, older)
    del board["level_episodes"]
    (older / "robustness.json").write_text(json.dumps(board))
    matched = leaderboard_data(older)["robustness"]["criteria"]

    def cells(criteria):
        return [
            (c["criterion"], r["quantity"], r["value"], k, [e["key"] for e in v["episodes"]], v["missing"])
            for c in criteria
            for r in c["levels"]
            for k, v in r["results"].items()
        ]

    assert cells(recorded) == cells(matched) and all(missing == 0 for *_, missing in cells(recorded))


def test_the_scores_recomputed_from_the_levels_are_the_recorded_ones(study, browse):
    folder, index = study
    board = saved(folder, "robustness.json")

    def actions(page):
        return {c: page.locator(f"#criterion-{c} tr.score-row td").all_inner_texts() for c in CRITERIA}, page.locator(".check").count()

    (rows, checks), problems = browse(index, actions)
    assert problems == [] and checks == 0
    for criterion, cells in rows.items():
        assert cells == [f"{100 * board['controllers'][c][criterion]:.1f} % (as recorded)" for c in board["leaderboard"]]


def test_a_level_that_disagrees_with_the_recorded_score_is_flagged(study, tmp_path):
    """sweep.json changed after the study (one delay episode's success flipped): the level shows the
    flipped outcome and the criterion's score row and check line say it no longer matches robustness.json."""
    folder, _ = study
    copy = pathlib.Path(shutil.copytree(folder, tmp_path / "copy"))
    table = saved(copy, "sweep.json")
    (entry,) = [e for e in table["episodes"] if e["controller"] == "lqr" and e["settings"].get("actuator.delay_periods") == 4]
    entry["success"] = not entry["success"]
    (copy / "sweep.json").write_text(json.dumps(table))
    text = index_text(copy)
    section = re.search(r'<section class="criterion" id="criterion-delay".*?</section>', text, re.S).group(0)
    assert 'id="check-delay"' in section and "do not reproduce the recorded delay score of lqr" in section
    assert section.count('data-agrees="false"') == 1  # lqr only; pid's delay levels are untouched
    other = re.search(r'<section class="criterion" id="criterion-model".*?</section>', text, re.S).group(0)
    assert 'data-agrees="false"' not in other


def test_the_page_says_which_level_set_ran(study, tmp_path, browse):
    folder, index = study

    def actions(page):
        return page.get_attribute("#level-set-name", "data-level-set"), page.inner_text("#level-set"), page.inner_text("#level-summary")

    (name, text, summary), problems = browse(index, actions)
    assert problems == [] and name == "quick"
    assert text.startswith("Level set: quick") and "--quick" in text and "it does not rank controllers" in text
    assert "sigma_rad_s: 0, 0.25, 0.5" in summary and "delay_s: 0, 0.02, 0.04" in summary and "3 x 2 repetitions" in summary
    copy = pathlib.Path(shutil.copytree(folder, tmp_path / "copy"))
    board = saved(copy, "robustness.json")
    for plan, wanted in ((FULL_PLAN, "full"), ({**QUICK_PLAN, "levels": 5}, "custom")):
        (copy / "robustness.json").write_text(json.dumps({**board, "plan": {**board["plan"], **plan}}))
        page = index_text(copy)
        assert f'data-level-set="{wanted}"' in page and f"<h2>Level set: {wanted}</h2>" in page
    assert "differs from the quick one in <code>levels</code> 5 (quick: 3)" in page


def test_the_level_sets_are_the_study_s_own():
    def fields(plan):
        return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(plan).items() if k != "criteria"}

    assert fields(StudyPlan.quick()) == QUICK_PLAN and fields(StudyPlan()) == FULL_PLAN
    assert level_set(dataclasses.asdict(StudyPlan.quick(("delay",))))["name"] == "quick"  # --criterion keeps the level set
    assert level_set(dataclasses.asdict(StudyPlan()))["name"] == "full"
    changed = level_set(dataclasses.asdict(dataclasses.replace(StudyPlan(), repetitions=3)))
    assert changed == {"name": "custom", "differences": [("repetitions", 3, 10)], "nearer": "full"}


def test_the_score_definition_is_the_documented_one(study, browse):
    def plain(text):
        return " ".join(re.sub(r"[`*]", "", text).split())

    docs = plain((ROOT / "docs" / "robustness.md").read_text())
    for item in SCORE_DEFINITION:
        assert plain(item).removesuffix(";").removesuffix(".") in docs, item
    _, index = study
    shown, problems = browse(index, lambda page: page.inner_text("#score-definition"))
    assert problems == []
    for item in SCORE_DEFINITION:
        assert plain(item) in plain(shown)


def test_every_link_is_relative_and_resolves_and_every_episode_is_reached(study, browse):
    folder, index = study

    def actions(page):
        refs = page.eval_on_selector_all("a[href], img[src]", "nodes => nodes.map(n => n.getAttribute('href') || n.getAttribute('src'))")
        ids = page.eval_on_selector_all("[id]", "nodes => nodes.map(n => n.id)")
        return refs, set(ids)

    (refs, ids), problems = browse(index, actions)
    assert problems == [] and len(refs) > 100
    for ref in refs:
        assert not re.match(r"^([a-z][a-z0-9+.-]*:|/)", ref, re.I), ref  # no scheme, no absolute path
        path, _, fragment = ref.partition("#")
        if path:
            assert (folder / urllib.parse.unquote(path)).is_file(), ref
        if fragment:
            target = (folder / path).read_text() if path else None
            assert (fragment in ids) if target is None else (f'id="{fragment}"' in target), ref
    pages = {p.name for p in (folder / "episodes").glob("*.html")} - {"index.html"}
    linked = {pathlib.PurePosixPath(r).name for r in refs if r.startswith("episodes/") and r != "episodes/index.html"}
    assert len(pages) == saved(folder, "robustness.json")["distinct_episodes"] == 72 and linked == pages  # every episode, from its level


def test_the_reproducing_command_is_shown_with_relative_paths(study):
    folder, index = study
    text = index.read_text()
    recorded = saved(folder, "robustness.json")["command"]
    assert recorded.endswith(f"--out {folder}")  # the CLI recorded the absolute folder
    (command,) = re.findall(r'<pre id="reproduce-command">(.*?)</pre>', text)
    assert command == recorded.replace(str(folder), ".") and command.startswith("furuta-bench robustness --plant qube --quick")
    assert str(folder) not in text and str(folder.parent) not in text


def test_it_fits_a_1280_px_window_without_console_errors(study, browse, tmp_path):
    _, index = study

    def actions(page):
        page.set_viewport_size({"width": 1280, "height": 900})
        page.wait_for_timeout(100)
        widths = page.evaluate("() => [document.documentElement.scrollWidth, document.documentElement.clientWidth, document.body.scrollWidth]")
        overflowing = page.evaluate(
            """() => [...document.querySelectorAll("body *")].filter(n => n.getBoundingClientRect().right > 1280 + 0.5)
                .map(n => n.tagName + (n.id ? "#" + n.id : "")).slice(0, 5)"""
        )
        page.screenshot(path=str(tmp_path / "robustness-page.png"), full_page=True)
        return widths, overflowing

    (widths, overflowing), problems = browse(index, actions)
    assert problems == []
    assert widths[0] <= 1280 and widths[1] == 1280 and overflowing == [], (widths, overflowing)
    from matplotlib.image import imread

    pixels = imread(tmp_path / "robustness-page.png")
    assert pixels.shape[1] == 1280 and pixels.shape[0] > 2000 and pixels[..., :3].std() > 0.05


def test_a_study_with_timed_out_episodes_says_its_scores_are_machine_dependent(study, tmp_path):
    folder, _ = study
    assert 'id="machine-dependent"' not in render_html(leaderboard_data(folder), folder)
    copy = tmp_path / "timed_out"
    shutil.copytree(folder, copy)
    board = saved(copy, "robustness.json")
    name = board["leaderboard"][0]
    board["controllers"][name].update(worker_timeouts=2, machine_dependent=True)
    (copy / "robustness.json").write_text(json.dumps(board))
    text = render_html(leaderboard_data(copy), copy)
    note = re.search(r'<p id="machine-dependent"[^>]*>(.*?)</p>', text, re.S)
    assert note is not None and f"{name} (2)" in note.group(1) and "worker_timeout" in note.group(1)
