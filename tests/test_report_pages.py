"""Episode pages and folder comparisons of ``furuta-bench report``, checked in a real headless browser.

Debian's chromium driven by Playwright (``executable_path`` the system browser, never a download).
The folders are real, tiny sweeps and suites (2 s or shorter episodes). The planted difference is
a real one: version 2 of a contestant's controller file gives up (a NaN command) after 1 s, so
its episode ends with ``controller_fault`` while version 1's completes.
"""

import json
import os
import pathlib
import re
import shlex
import shutil

import pytest

from furuta_bench.commands import cli
from furuta_bench.core.errors import ConfigError
from furuta_bench.execution.perturb_option import parse_perturbation, with_perturbation
from furuta_bench.execution.suite import prepare_episode, run_episode, run_suite
from furuta_bench.execution.sweeps import SweepDefinition, build_episodes, parse_grid, run_sweep
from furuta_bench.execution.sweeps.work import perturbed_factory
from furuta_bench.reporting.compare import compare_folders, default_out, metric_differences, write_comparison
from furuta_bench.reporting.episodes import deterministic_metrics, reproduction, saved_episodes
from furuta_bench.reporting.leaderboard import build_parser, command, write_leaderboard
from furuta_bench.sim.scenarios import get_scenario
from furuta_bench.studies.robustness import StudyPlan, run_robustness

VERSION_1 = '''"""Version 1: the registered LQR."""
from furuta_bench.execution.controller_specs import resolve_controller


def make(context):
    return resolve_controller("lqr").factory(context)
'''
VERSION_2 = '''"""Version 2: the LQR, but it gives up (a NaN command) after 1 s."""
from furuta_bench.execution.controller_specs import resolve_controller


class GivesUp:
    def __init__(self, inner):
        self.inner = inner

    def reset(self):
        self.inner.reset()

    def step(self, y, t):
        return float("nan") if t >= 1.0 else self.inner.step(y, t)


def make(context):
    return GivesUp(resolve_controller("lqr").factory(context))
'''
SHORT = {"duration": 2.0, "success.final_window": 0.5}
TINY = {"duration": 0.3, "success.final_window": 0.1}


def image_widths(page, selector):
    return page.eval_on_selector_all(selector, "images => images.map(i => i.complete ? i.naturalWidth : 0)")


def sweep(out, controller_file, values):
    definition = SweepDefinition(("qube/balance-v1",), ("lqr", f"{controller_file}:make"), parse_grid([f"mp={values}"]), settings=SHORT)
    run_sweep(build_episodes(definition), out, executor="serial", plot=False, progress=None)
    return out


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    """Two sweeps: lqr and a controller file on mp in {0.024, 0.026} (A, version 1) and {0.024, 0.028} (B, version 2)."""
    root = tmp_path_factory.mktemp("compare")
    for version, text in (("v1", VERSION_1), ("v2", VERSION_2)):
        (root / version).mkdir()
        (root / version / "mine.py").write_text(text)
    a = sweep(root / "sweep_a", root / "v1" / "mine.py", "0.024,0.026")
    b = sweep(root / "sweep_b", root / "v2" / "mine.py", "0.024,0.028")
    return a, b


@pytest.fixture(scope="module")
def robustness_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("robustness")
    plan = StudyPlan(levels=2, repetitions=1, criteria=("delay", "actuator_response"), duration=2.0)
    run_robustness(get_scenario("qube/balance-v1"), ["lqr"], plan, out, executor="serial", plot=False, progress=None)
    return out


def test_episode_page_shows_metrics_plot_and_the_checked_command(folders, browse):
    a, _ = folders
    write_leaderboard(a)
    episode = next(e for e in saved_episodes(a) if e.metrics["controller"] == "lqr")
    assert not (episode.folder / "plot.png").exists()  # the sweep saved no plot: the page draws one from trajectory.npz
    page_path = a / "episodes" / f"{episode.name}.html"

    def actions(page):
        return {
            "title": page.inner_text("h1"),
            "command": page.inner_text("#command"),
            "check": page.get_attribute("#command-check", "class"),
            "plot": image_widths(page, "#plot"),
            "metrics": dict(zip(page.locator("#metrics th").all_inner_texts(), page.locator("#metrics td").all_inner_texts(), strict=True)),
            "videos": page.locator("video").count(),
        }

    seen, problems = browse(page_path, actions)
    assert problems == []
    assert seen["title"] == "qube/balance-v1 x lqr, seed 0"
    assert seen["command"] == reproduction(episode).text
    assert seen["command"].startswith(
        "furuta-bench run --plant qube --scenario balance-v1 --controller lqr --seed 0 --set duration=2.0 --set mp=0.024"
    )
    assert seen["check"] == "ok"
    assert seen["plot"][0] > 0 and (a / "episodes" / f"{episode.name}.png").is_file()
    assert float(seen["metrics"]["rms_tracked_error"]) == pytest.approx(episode.metrics["rms_tracked_error"], rel=1e-5)
    assert "compute_p99_us" not in seen["metrics"]  # machine-dependent: in its own table
    assert seen["videos"] == 0  # no video.mp4 was saved


def test_the_summary_table_links_reach_every_episode_page(folders, browse):
    a, _ = folders
    index = write_leaderboard(a)
    expected = {e.name for e in saved_episodes(a)}

    def actions(page):
        hrefs = page.eval_on_selector_all("#board tbody a", "links => links.map(a => a.href)")
        titles = []
        for href in hrefs:
            page.goto(href)
            titles.append((page.inner_text("h1"), image_widths(page, "#plot")[0]))
            page.click("text=all results")  # and back to the table
            assert page.url == index.as_uri()
        return hrefs, titles

    (hrefs, titles), problems = browse(index, actions)
    assert problems == []
    assert {pathlib.Path(h.removeprefix("file://")).stem for h in hrefs} == expected and len(hrefs) == 4
    assert all(width > 0 for _, width in titles)
    assert sorted(t for t, _ in titles) == sorted(f"qube/balance-v1 x {e.metrics['controller']}, seed 0" for e in saved_episodes(a))


@pytest.mark.parametrize("source", ["sweep", "robustness"])
def test_the_printed_command_reproduces_the_episode(source, folders, robustness_dir, tmp_path):
    if source == "sweep":
        episode = next(e for e in saved_episodes(folders[0]) if e.metrics["controller"] == "lqr" and e.metrics["settings"]["mp"] == 0.026)
    else:  # a delay episode: the study set its duration (2 s) without a --set entry; the command must carry it
        episode = next(e for e in saved_episodes(robustness_dir) if e.metrics["settings"].get("actuator.delay_periods"))
    made = reproduction(episode)
    assert made.verified and made.notes == ()
    argv = shlex.split(made.text)
    assert argv[0] == "furuta-bench" and "--set" in argv and ("duration=2.0" in argv)
    code = cli.main([*argv[1:], "--out", str(tmp_path)])
    assert code == (0 if episode.metrics["success"] else 1)
    (again,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    rerun = json.loads((again / "metrics.json").read_text())
    assert again.name == episode.name and rerun["key"] == episode.metrics["key"]
    assert deterministic_metrics(rerun) == deterministic_metrics(episode.metrics)


def test_a_suite_command_passes_each_controller_only_its_own_options(tmp_path):
    settings = {"duration": 0.5, "success.final_window": 0.25, "ctrl.r": 2.0}  # the suite hands ctrl.r to both; only lqr declares it
    run_suite(
        [("qube/balance-v1", "lqr"), ("qube/balance-v1", "pid")], tmp_path / "suite", settings=settings, rerun=False, videos="none", progress=None
    )
    made = {e.metrics["controller"]: (e, reproduction(e)) for e in saved_episodes(tmp_path / "suite")}
    assert all(r.verified for _, r in made.values())
    assert "ctrl.r=2.0" in made["lqr"][1].argv and not any(a.startswith("ctrl.") for a in made["pid"][1].argv)
    episode, command_line = made["pid"]
    assert cli.main([*shlex.split(command_line.text)[1:], "--out", str(tmp_path / "again")]) in (0, 1)
    rerun = json.loads((tmp_path / "again" / episode.name / "metrics.json").read_text())
    assert deterministic_metrics(rerun) == deterministic_metrics(episode.metrics)


def test_a_whole_number_grid_value_is_reproduced_by_the_command_s_float(tmp_path):
    """The settings model coerces each value to its declared type, so a grid's whole number 1 and the
    command's --set Kg=1 (a float) make the same scenario data and the same key."""
    definition = SweepDefinition(("qube/balance-v1",), ("lqr",), parse_grid(["Kg=1"]), settings={"duration": 0.3, "success.final_window": 0.1})
    run_sweep(build_episodes(definition), tmp_path, executor="serial", plot=False, progress=None)
    (episode,) = saved_episodes(tmp_path)
    made = reproduction(episode)
    assert episode.metrics["settings"]["Kg"] == 1 and "Kg=1" in made.argv
    assert made.verified and made.notes == ()


def test_a_perturbed_robustness_episode_command(robustness_dir, tmp_path, browse):
    write_leaderboard(robustness_dir)
    episode = next(e for e in saved_episodes(robustness_dir) if e.metrics["perturbation"])
    made = reproduction(episode)
    assert made.verified and "--perturb" in made.argv  # the command is checked and reproduces the episode
    assert cli.main([*made.argv, "--out", str(tmp_path / "again")]) in (0, 1)
    rerun = json.loads((tmp_path / "again" / episode.name / "metrics.json").read_text())
    assert deterministic_metrics(rerun) == deterministic_metrics(episode.metrics)
    parsed = cli.build_parser().parse_args(list(made.argv))  # the argv the page shows is what the real parser reads
    given = {flag: [made.argv[i + 1] for i, a in enumerate(made.argv) if a == flag] for flag in ("--set", "--perturb")}
    assert parsed.set == given["--set"] and parsed.perturb == given["--perturb"] and given["--perturb"]
    assert parsed.controller == [episode.metrics["controller"]] and parsed.seed == episode.metrics["seed"]

    def actions(page):
        return page.get_attribute("#command-check", "class"), page.inner_text("#command-check"), image_widths(page, "#plot")

    (kind, text, widths), problems = browse(robustness_dir / "episodes" / f"{episode.name}.html", actions)
    assert problems == [] and widths[0] > 0
    if made.verified:
        assert kind == "ok" and text.startswith("Checked")
    else:
        assert kind == "note" and "actuator_response" in text


def test_run_perturb_builds_the_robustness_episode_exactly(robustness_dir, tmp_path):
    """What ``furuta-bench run ... --perturb K=V`` does (furuta_bench.execution.perturb_option, wired in commands/run.py):
    the study's own episode key and folder, and the same deterministic metrics."""
    episode = next(e for e in saved_episodes(robustness_dir) if e.metrics["perturbation"])
    made = reproduction(episode)
    scenario = get_scenario(episode.metrics["scenario"]).with_settings(made.settings)
    base, spec = prepare_episode(scenario, "lqr", episode.metrics["seed"], options={}, settings=made.settings)
    items = [f"{k}={v!r}" for k, v in episode.metrics["perturbation"].items()]
    again = with_perturbation(base, items)
    assert again.key == episode.metrics["key"] and again.directory_name == episode.name
    metrics = run_episode(again, tmp_path, plot=False, factory=perturbed_factory(spec.factory, again.perturbation, again.seed))
    assert deterministic_metrics(metrics) == deterministic_metrics(episode.metrics)
    nominal = with_perturbation(base, [])
    assert nominal.perturbation.nominal and (nominal.key, nominal.directory_name) == (base.key, base.directory_name)
    for bad, message in (("k_resp=1", "KEY one of"), ("actuator_response=fast", "not a number"), ("actuator_response=3", r"\(0, 2\]")):
        with pytest.raises(ConfigError, match=message):
            parse_perturbation([bad])


def test_the_robustness_page_links_to_a_table_of_its_episodes(robustness_dir, browse):
    index = write_leaderboard(robustness_dir)
    count = len(saved_episodes(robustness_dir))

    def actions(page):
        page.click("#episodes-link")
        rows = page.locator("#board tbody tr").count()
        page.locator("#board tbody a").first.click()
        return rows, page.inner_text("h1")

    (rows, title), problems = browse(index, actions)
    assert problems == [] and rows == count == 4 and title == "qube/balance-v1 x lqr, seed 0"


def test_a_suite_episode_page_links_its_rerun_recording(tmp_path, browse):
    run_suite(
        [("qube/balance-v1", "lqr")], tmp_path, settings={"duration": 0.5, "success.final_window": 0.25}, rerun=True, videos="none", progress=None
    )
    write_leaderboard(tmp_path)
    (episode,) = saved_episodes(tmp_path)
    recording = episode.folder / "run.rrd"
    assert recording.is_file()

    def actions(page):
        href = page.get_attribute("#rerun-file", "href")
        return page.inner_text("#rerun-command"), href, image_widths(page, "#plot")

    (text, href, widths), problems = browse(tmp_path / "episodes" / f"{episode.name}.html", actions)
    assert problems == [] and widths[0] > 0  # the suite saved plot.png; the page shows it
    # the command names the recording relative to the results folder (no local path on the page)
    assert shlex.split(text)[1:] == [f"{episode.name}/run.rrd"] and shlex.split(text)[0].endswith("rerun")
    assert (tmp_path / shlex.split(text)[1]).resolve() == recording.resolve()
    assert (tmp_path / "episodes" / href).resolve() == recording.resolve()


@pytest.mark.slow
def test_a_suite_episode_page_plays_its_video(tmp_path, browse):
    run_suite(
        [("qube/balance-v1", "lqr")], tmp_path, settings={"duration": 0.5, "success.final_window": 0.25}, rerun=False, videos="all", progress=None
    )
    write_leaderboard(tmp_path)
    (episode,) = saved_episodes(tmp_path)
    assert (episode.folder / "video.mp4").is_file()

    def actions(page):
        page.wait_for_function("document.getElementById('video').readyState >= 1 || document.getElementById('video').error !== null")
        return page.evaluate("(() => { const v = document.getElementById('video'); return [v.error && v.error.code, v.duration, v.videoWidth]; })()")

    (error, duration, width), problems = browse(tmp_path / "episodes" / f"{episode.name}.html", actions)
    assert problems == [] and error is None and width > 0 and duration == pytest.approx(0.5, abs=0.1)


def test_the_comparison_matches_episodes_and_highlights_the_planted_difference(folders, tmp_path, browse):
    a, b = folders
    comparison = compare_folders(a, b)
    assert [(p.a.metrics["controller"].rpartition("/")[2], p.differs) for p in comparison.pairs] == [("lqr", False), ("mine.py:make", True)]
    planted = comparison.pairs[1]
    assert planted.differences["status"] == ("completed", "controller_fault")
    assert [e.metrics["settings"]["mp"] for e in comparison.only_a] == [0.026, 0.026]
    assert [e.metrics["settings"]["mp"] for e in comparison.only_b] == [0.028, 0.028]
    write_leaderboard(b, draw=False)  # so the status links reach B's episode pages
    page_path = write_comparison(a, b, tmp_path / "cmp")

    def actions(page):
        seen = {
            "rows": page.locator("#board tbody tr").count(),
            "differs": page.locator("#board tbody tr.differs td[data-key=controller]").all_inner_texts(),
            "changed": page.locator("#board tbody tr.differs td.changed").evaluate_all("cells => cells.map(c => c.dataset.key)"),
            "status_b": page.locator("#board tbody tr.differs td[data-key=status_b]").inner_text(),
            "only_a": page.locator("#only-a li").count(),
            "only_b": page.locator("#only-b li").count(),
            "overlays": image_widths(page, "img.overlay"),
            "summary": page.inner_text("#summary"),
        }
        page.check("#differs-only")
        seen["differs_only"] = page.locator("#board tbody tr").count()
        page.locator("#board tbody tr.differs td[data-key=status_b] a").click()
        seen["b_page"] = page.inner_text("#verdict")
        return seen

    seen, problems = browse(page_path, actions)
    assert problems == []
    assert seen["rows"] == 2 and seen["differs"] == [str(b.parent / "v1" / "mine.py") + ":make"]
    assert {"status_a", "status_b", "rms_tracked_error_a", "rms_tracked_error_b", "differences"} <= set(seen["changed"])
    assert seen["status_b"] == "controller_fault" and seen["only_a"] == 2 and seen["only_b"] == 2
    assert len(seen["overlays"]) == 2 and all(w > 0 for w in seen["overlays"])
    assert seen["summary"].startswith("2 episodes in both, 1 differ; 2 only in A, 2 only in B")
    assert seen["differs_only"] == 1
    assert "controller_fault" in seen["b_page"]  # the link opened B's episode page


def test_an_episode_whose_worker_crashed_is_matched_by_its_key(folders, tmp_path, browse):
    """B is A again, except that one episode's worker died twice: the engine then keeps no folder and
    writes the entry below into sweep.json (src/furuta_bench/execution/sweeps/engine.py, ``_failure``)."""
    a, _ = folders
    b = tmp_path / "crashed"
    shutil.copytree(a, b, ignore=shutil.ignore_patterns("episodes", "index.html", "leaderboard.json"))
    table = json.loads((b / "sweep.json").read_text())
    lost = next(e for e in table["episodes"] if e["controller"] == "lqr" and e["settings"]["mp"] == 0.024)
    shutil.rmtree(b / pathlib.Path(lost["output_dir"]).name)
    keep = ("scenario", "controller", "seed", "settings", "perturbation", "key", "schema_version")
    crash = {**{k: lost[k] for k in keep}, "status": "worker_crash", "success": False, "failure_reasons": ["the worker died twice"]}
    table["episodes"] = [crash if e is lost else e for e in table["episodes"]]
    (b / "sweep.json").write_text(json.dumps(table))
    comparison = compare_folders(a, b)
    assert [p.differs for p in comparison.pairs] == [True, False, False, False] and not comparison.only_a and not comparison.only_b
    crashed = comparison.pairs[0]
    assert crashed.b.folder is None and crashed.differences["status"] == ("completed", "worker_crash") and crashed.same_key
    page_path = write_comparison(a, b, tmp_path / "cmp")

    def actions(page):
        row = page.locator("#board tbody tr.differs")
        return (
            row.count(),
            row.locator("td[data-key=status_b]").inner_text(),
            row.locator("td[data-key=status_b] a").count(),
            image_widths(page, "img.overlay"),
        )

    (rows, status, links, overlays), problems = browse(page_path, actions)
    assert problems == [] and (rows, status, links) == (1, "worker_crash", 0)
    assert len(overlays) == 3 and all(w > 0 for w in overlays)  # no overlay for the episode without a trajectory


def test_the_comparison_never_changes_either_folder(folders):
    a, b = folders

    def snapshot(folder):
        return {p: (p.stat().st_size, p.stat().st_mtime_ns) for p in folder.rglob("*")}

    before = snapshot(a), snapshot(b)
    args = build_parser().parse_args([str(a), str(b)])
    assert command(args) == 0
    assert (snapshot(a), snapshot(b)) == before
    out = default_out(a, b)
    assert out.parent == a.parent and out.name == "compare-sweep_a-vs-sweep_b" and (out / "index.html").is_file()
    saved = json.loads((out / "compare.json").read_text())
    assert [p["differs"] for p in saved["pairs"]] == [False, True] and len(saved["only_a"]) == len(saved["only_b"]) == 2


def test_metric_tolerances():
    a = {"rms_tracked_error": 1.0, "status": "completed", "max_abs_voltage": 2.0, "overshoot_percent": None, "compute_p99_us": 10.0}
    b = {"rms_tracked_error": 1.0 + 1e-9, "status": "completed", "max_abs_voltage": 2.1, "overshoot_percent": 3.0, "compute_p99_us": 99.0}
    assert metric_differences(a, b, rtol=1e-6, atol=0.0) == {"max_abs_voltage": (2.0, 2.1), "overshoot_percent": (None, 3.0)}
    assert metric_differences(a, b, rtol=0.1, atol=0.0) == {"overshoot_percent": (None, 3.0)}  # timing metrics are never compared
    assert "rms_tracked_error" in metric_differences(a, b, rtol=0.0, atol=0.0)


def test_bad_folders_are_one_line_and_exit_2(folders, tmp_path, capsys):
    a, b = folders
    empty = tmp_path / "empty"
    empty.mkdir()
    cases = [
        ([str(a), str(tmp_path / "missing")], "DIR_B"),
        ([str(a), str(empty)], "no sweep.json or suite.json"),
        ([str(a), str(a)], "the same folder"),
        ([str(a), str(b), "--out", str(b)], "that is DIR_B"),
        ([str(a), str(b), "--out", str(next(p for p in a.iterdir() if (p / "metrics.json").is_file()))], "inside the episode folder"),
        ([str(a), str(b), "--out", str(a.parent / "sweep_a")], "that is DIR_A"),
        ([str(a), str(b), str(a)], "one results folder"),
        ([str(a), "--out", str(tmp_path / "x")], "only for a comparison"),
        ([str(empty)], "no robustness.json, sweep.json or suite.json"),
    ]
    for argv, message in cases:
        with pytest.raises(ConfigError, match=message):
            command(build_parser().parse_args(argv))
        assert cli.main(["report", *argv]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, argv
    assert sorted(os.listdir(tmp_path)) == ["empty"] and os.listdir(empty) == []  # nothing was written


TABLE_DATA = re.compile(r'<script id="table-data" type="application/json">(.*?)</script>', re.S)


def test_a_row_that_does_not_verify_is_marked_visibly_in_the_browser(tmp_path, browse):
    """A flipped ``success`` in one metrics.json (tests/test_report_integrity.py has every tampering):
    the rendered table highlights that row, its Integrity cell says so with the reason as tooltip,
    and the line above the table counts it."""
    run_suite([("qube/balance-v1", "lqr"), ("qube/balance-v1", "pid")], tmp_path, settings=TINY, rerun=False, videos="none", progress=None)
    (lqr,) = [e for e in saved_episodes(tmp_path) if e.metrics["controller"] == "lqr"]
    (lqr.folder / "metrics.json").write_text(json.dumps({**lqr.metrics, "success": not lqr.metrics["success"]}))
    index = write_leaderboard(tmp_path, draw=False)

    def actions(page):
        marked = page.locator("#board tbody tr.unverified")
        cell = marked.locator("td[data-key=integrity]")
        return {
            "rows": page.locator("#board tbody tr").count(),
            "marked": marked.count(),
            "controller": marked.locator("td[data-key=controller]").inner_text(),
            "text": cell.inner_text(),
            "title": cell.get_attribute("title"),
            "visible": cell.is_visible(),
            "colour": cell.evaluate("c => getComputedStyle(c).color"),
            "background": cell.evaluate("c => getComputedStyle(c).backgroundColor"),
            "others": page.locator("#board tbody tr:not(.unverified) td[data-key=integrity]").all_inner_texts(),
            "summary": page.inner_text("#integrity-summary"),
        }

    seen, problems = browse(index, actions)
    assert problems == [] and seen["rows"] == 2 and seen["marked"] == 1 and seen["controller"] == "lqr"
    assert seen["text"] == "does not verify" and seen["visible"] and "metrics.json does not match" in seen["title"]
    assert seen["colour"] == "rgb(160, 0, 0)" and seen["background"] == "rgb(253, 226, 226)"
    assert seen["others"] == ["verifies"]
    assert seen["summary"].startswith("1 of 2 episodes do not verify") and "not deliberate forgery" in seen["summary"]


def test_script_like_strings_in_the_data_do_not_blank_the_table(tmp_path, browse):
    """A controller file whose path holds ``<!--<script>`` and ``</script>`` (the folders ``<!--<script>``,
    ``<`` and ``script>``), run by the real CLI into an ``--out`` below it: the embedded JSON is escaped,
    so the browser draws every row and shows the strings as they are."""
    weird = tmp_path / "<!--<script>" / "<" / "script>"
    weird.mkdir(parents=True)
    (weird / "mine.py").write_text(VERSION_1)
    spec = f"{weird / 'mine.py'}:make"
    assert "<!--<script>/</script>/mine.py" in spec
    out = weird / "out"
    argv = ["sweep", "--plant", "qube", "--scenario", "balance-v1", "--controller", "lqr", "--controller", spec]
    assert cli.main([*argv, "--grid", "mp=0.024,0.026", "--set", "duration=0.3", "--executor", "serial", "--out", str(out)]) == 0
    index = write_leaderboard(out, draw=False)
    (embedded,) = TABLE_DATA.findall(index.read_text())
    assert "<!--<script" not in embedded and "</script" not in embedded and "<" not in embedded and ">" not in embedded
    assert sorted(r["controller"] for r in json.loads(embedded)["rows"]) == sorted(["lqr", "lqr", spec, spec])  # parses back

    def actions(page):
        return page.locator("#board tbody tr").count(), page.locator("#board tbody td[data-key=controller]").all_inner_texts()

    (rows, controllers), problems = browse(index, actions)
    assert problems == [] and rows == 4 and sorted(controllers) == sorted(["lqr", "lqr", spec, spec])
    copy = pathlib.Path(shutil.copytree(out, tmp_path / "again", ignore=shutil.ignore_patterns("episodes", "index.html", "leaderboard.json")))
    compared = write_comparison(out, copy, tmp_path / "cmp", overlays=0)
    (embedded,) = TABLE_DATA.findall(compared.read_text())
    assert "<" not in embedded and sorted(r["controller"] for r in json.loads(embedded)["rows"]) == sorted(["lqr", "lqr", spec, spec])
    (rows, controllers), problems = browse(compared, actions)
    assert problems == [] and rows == 4 and sorted(controllers) == sorted(["lqr", "lqr", spec, spec])


def test_pages_name_no_local_path_inside_the_results_folder(tmp_path, browse):
    """A sweep run by the CLI with an absolute ``--out`` and rerun recordings: the index's "Made by" command,
    every episode page's rerun command and every link name paths inside the folder relative to it, so no
    page holds the folder's absolute path; the comparison page links both folders relatively."""
    out = (tmp_path / "results").resolve()
    argv = ["sweep", "--plant", "qube", "--scenario", "balance-v1", "--controller", "lqr", "--grid", "mp=0.024,0.026"]
    assert cli.main([*argv, "--set", "duration=0.3", "--executor", "serial", "--rerun", "--out", str(out)]) == 0
    index = write_leaderboard(out, draw=False)
    pages = [index, *sorted((out / "episodes").glob("*.html"))]
    assert len(pages) == 3
    for page_path in pages:
        assert str(tmp_path) not in page_path.read_text(), page_path
    made_by = re.search(r"Made by <code>(.*?)</code>", index.read_text()).group(1)
    assert made_by.endswith("--rerun --out .")
    for episode in saved_episodes(out):
        text = (out / "episodes" / f"{episode.name}.html").read_text()
        (rerun,) = re.findall(r'<pre id="rerun-command">(.*?)</pre>', text)
        assert shlex.split(rerun)[1] == f"{episode.name}/run.rrd" and (out / shlex.split(rerun)[1]).is_file()
    copy = pathlib.Path(shutil.copytree(out, tmp_path / "copy"))
    compared = write_comparison(out, copy, tmp_path / "cmp", overlays=0)
    assert str(tmp_path) not in compared.read_text()

    def actions(page):
        hrefs = page.eval_on_selector_all("a", "links => links.map(a => a.getAttribute('href'))")
        page.locator("a", has_text="../results").click()
        return hrefs, page.url

    (hrefs, landed), problems = browse(compared, actions)
    assert problems == [] and hrefs and not any(h.startswith(("/", "file:")) for h in hrefs)
    assert landed == index.as_uri()


def test_embedded_json_escapes_every_character_the_html_parser_could_act_on():
    from furuta_bench.reporting.html import embedded_json

    data = {"name": "a <!--<script> & </script> \u2028\u2029 b", "<key>": ["-->"]}
    text = embedded_json(data)
    assert not any(c in text for c in "<>&\u2028\u2029") and "\\u003c!--\\u003cscript\\u003e" in text
    assert json.loads(text) == data
