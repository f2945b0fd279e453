"""``furuta-bench report`` marks every table row whose episode folder does not verify (issue 25 item 2).

The folders are real: a tiny suite (lqr and pid, 0.3 s) and a tiny robustness study, copied before
each tampering. The tampering is what a person might do by accident or by hand: flip ``success`` in
a ``metrics.json``, swap two ``trajectory.npz``, delete a ``manifest.json``, write a
``schema_version`` this version cannot read. The marks are read from the pages themselves (the
table data the page's script renders, and the page's text), so a page that stops marking fails.
"""

from __future__ import annotations

import json
import pathlib
import re
import shutil

import pytest

from furuta_bench.commands import cli
from furuta_bench.execution.results import MANIFEST, write_manifest
from furuta_bench.execution.suite import run_suite
from furuta_bench.reporting.compare import write_comparison
from furuta_bench.reporting.leaderboard import write_leaderboard
from furuta_bench.sim.scenarios import get_scenario
from furuta_bench.studies.robustness import StudyPlan, run_robustness

SHORT = {"duration": 0.3, "success.final_window": 0.1}
TABLE_DATA = re.compile(r'<script id="table-data" type="application/json">(.*?)</script>', re.S)


@pytest.fixture(scope="module")
def pristine_suite(tmp_path_factory):
    """A real suite folder of two episodes (lqr, pid on qube/balance-v1); tests tamper with copies."""
    out = tmp_path_factory.mktemp("pristine") / "suite"
    run_suite([("qube/balance-v1", "lqr"), ("qube/balance-v1", "pid")], out, settings=SHORT, rerun=False, videos="none", progress=None)
    return out


@pytest.fixture(scope="module")
def pristine_robustness(tmp_path_factory):
    """A real robustness folder (lqr, the delay criterion at 2 levels, 0.5 s episodes)."""
    out = tmp_path_factory.mktemp("pristine-robustness") / "robustness"
    plan = StudyPlan(levels=2, repetitions=1, criteria=("delay",), duration=0.5)
    run_robustness(get_scenario("qube/balance-v1"), ["lqr"], plan, out, executor="serial", plot=False, progress=None)
    return out


def copy_of(folder: pathlib.Path, tmp_path: pathlib.Path, name: str = "copy") -> pathlib.Path:
    return pathlib.Path(shutil.copytree(folder, tmp_path / name))


def episode_folder(results: pathlib.Path, controller: str) -> pathlib.Path:
    (folder,) = [p for p in results.iterdir() if p.is_dir() and f"__{controller}__" in p.name]
    return folder


def edit_metrics(folder: pathlib.Path, **changes) -> None:
    metrics = json.loads((folder / "metrics.json").read_text())
    (folder / "metrics.json").write_text(json.dumps({**metrics, **changes}))


def table_of(page: pathlib.Path) -> dict:
    """The table data the page embeds (what its script draws)."""
    (embedded,) = TABLE_DATA.findall(page.read_text())
    return json.loads(embedded)


def summary_of(page: pathlib.Path) -> str:
    (line,) = re.findall(r'<p id="integrity-summary"[^>]*>(.*?)</p>', page.read_text(), re.S)
    return re.sub(r"<[^>]+>", "", line)


def rows_by_controller(page: pathlib.Path) -> dict[str, dict]:
    return {row["controller"]: row for row in table_of(page)["rows"]}


def test_an_untouched_folder_has_no_mark(pristine_suite, tmp_path):
    results = copy_of(pristine_suite, tmp_path)
    index = write_leaderboard(results, draw=False)
    rows = rows_by_controller(index)
    assert {c: r["integrity"] for c, r in rows.items()} == {"lqr": "verifies", "pid": "verifies"}
    assert not any(r.get("unverified") or r.get("titles") for r in rows.values())
    assert summary_of(index).startswith("All 2 episodes verify") and "not deliberate forgery" in summary_of(index)
    assert json.loads((results / "leaderboard.json").read_text())["integrity"] == {"checked": 2, "unverified": 0}
    assert not any('id="integrity"' in page.read_text() for page in (results / "episodes").glob("*.html"))


def test_a_flipped_success_marks_its_row_and_the_count_says_1(pristine_suite, tmp_path):
    results = copy_of(pristine_suite, tmp_path)
    lqr = episode_folder(results, "lqr")
    edit_metrics(lqr, success=not json.loads((lqr / "metrics.json").read_text())["success"])
    index = write_leaderboard(results, draw=False)
    rows = rows_by_controller(index)
    assert rows["lqr"]["integrity"] == "does not verify" and rows["lqr"]["unverified"] is True
    assert "metrics.json does not match its record in manifest.json" in rows["lqr"]["titles"]["integrity"]
    assert rows["pid"]["integrity"] == "verifies" and not rows["pid"].get("unverified")
    assert summary_of(index).startswith("1 of 2 episodes do not verify")
    page = (results / "episodes" / f"{lqr.name}.html").read_text()
    assert 'id="integrity"' in page and "metrics.json does not match" in page


def test_swapped_trajectories_mark_both_rows(pristine_suite, tmp_path):
    results = copy_of(pristine_suite, tmp_path)
    lqr, pid = episode_folder(results, "lqr"), episode_folder(results, "pid")
    (lqr / "trajectory.npz").rename(tmp_path / "held.npz")
    (pid / "trajectory.npz").rename(lqr / "trajectory.npz")
    (tmp_path / "held.npz").rename(pid / "trajectory.npz")
    index = write_leaderboard(results, draw=False)
    rows = rows_by_controller(index)
    assert all(r["integrity"] == "does not verify" and "trajectory.npz does not match" in r["titles"]["integrity"] for r in rows.values())
    assert summary_of(index).startswith("2 of 2 episodes do not verify")


def test_a_missing_manifest_marks_its_row(pristine_suite, tmp_path):
    results = copy_of(pristine_suite, tmp_path)
    (episode_folder(results, "pid") / MANIFEST).unlink()
    rows = rows_by_controller(write_leaderboard(results, draw=False))
    assert rows["pid"]["integrity"] == "does not verify" and rows["pid"]["titles"]["integrity"].startswith("no manifest.json")
    assert rows["lqr"]["integrity"] == "verifies"


def test_a_deleted_episode_folder_marks_its_row(pristine_suite, tmp_path):
    results = copy_of(pristine_suite, tmp_path)
    shutil.rmtree(episode_folder(results, "pid"))
    index = write_leaderboard(results, draw=False)
    rows = rows_by_controller(index)
    assert rows["pid"]["integrity"] == "does not verify" and "missing or incomplete" in rows["pid"]["titles"]["integrity"]
    assert "link" not in rows["pid"] and summary_of(index).startswith("1 of 2 episodes do not verify")


def test_an_unknown_metrics_schema_is_marked_and_not_published(pristine_suite, tmp_path):
    """The manifest is rewritten after the edit, so only the schema check can catch it."""
    results = copy_of(pristine_suite, tmp_path)
    pid = episode_folder(results, "pid")
    edit_metrics(pid, schema_version=99, rms_tracked_error=123.0)
    write_manifest(pid)
    index = write_leaderboard(results, draw=False)
    row = rows_by_controller(index)["pid"]
    assert row["integrity"] == "unknown schema_version 99" and row["unverified"] is True
    assert "schema_version 99" in row["titles"]["integrity"]
    assert {k: row[k] for k in ("status", "success", "rms_tracked_error", "control_effort_V2s")} == dict.fromkeys(
        ("status", "success", "rms_tracked_error", "control_effort_V2s")
    )
    assert row["scenario"] == "qube/balance-v1" and row["seed"] == 0  # the row can still be found
    page = (results / "episodes" / f"{pid.name}.html").read_text()
    assert "schema_version 99" in page and 'id="metrics"' not in page and "123" not in page


def test_an_unknown_schema_in_a_table_entry_marks_its_row(pristine_suite, tmp_path):
    results = copy_of(pristine_suite, tmp_path)
    table = json.loads((results / "suite.json").read_text())
    (entry,) = [e for e in table["episodes"] if e["controller"] == "lqr"]
    entry["schema_version"] = 1
    (results / "suite.json").write_text(json.dumps(table))
    row = rows_by_controller(write_leaderboard(results, draw=False))["lqr"]
    assert row["integrity"] == "unknown schema_version 1" and row["rms_tracked_error"] is None and row["success"] is None


@pytest.mark.parametrize("version", [1, 99, None])
def test_a_table_of_an_unknown_schema_is_refused_in_one_line(pristine_suite, tmp_path, capsys, version):
    results = copy_of(pristine_suite, tmp_path)
    table = json.loads((results / "suite.json").read_text())
    (results / "suite.json").write_text(json.dumps({**table, "schema_version": version}))
    assert cli.main(["report", str(results)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"{results / 'suite.json'}: schema_version is {version!r}, expected one of 2, 3" in err
    assert not (results / "index.html").exists() and not (results / "episodes").exists()  # nothing published


def test_the_robustness_pages_mark_the_controller_and_the_episode(pristine_robustness, tmp_path):
    results = copy_of(pristine_robustness, tmp_path)
    table = json.loads((results / "sweep.json").read_text())
    count = len(table["episodes"])
    tampered = results / pathlib.Path(table["episodes"][0]["output_dir"]).name
    edit_metrics(tampered, success=not table["episodes"][0]["success"])
    index = write_leaderboard(results, draw=False)
    (row,) = table_of(index)["rows"]
    assert row["controller"] == "lqr" and row["integrity"] == f"1 of {count} episodes do not verify" and row["unverified"] is True
    assert "metrics.json does not match" in row["titles"]["integrity"]
    assert summary_of(index).startswith(f"1 of {count} episodes do not verify")
    listing = results / "episodes" / "index.html"
    marked = [r for r in table_of(listing)["rows"] if r.get("unverified")]
    assert len(marked) == 1 and marked[0]["link"] == f"{tampered.name}.html" and summary_of(listing).startswith(f"1 of {count}")


def test_a_robustness_table_of_an_unknown_schema_is_refused(pristine_robustness, tmp_path, capsys):
    results = copy_of(pristine_robustness, tmp_path)
    board = json.loads((results / "robustness.json").read_text())
    (results / "robustness.json").write_text(json.dumps({**board, "schema_version": 99}))
    assert cli.main(["report", str(results)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{results / 'robustness.json'}: schema_version is 99, expected one of 2, 3" in err
    assert not (results / "index.html").exists()


def test_the_comparison_marks_the_side_that_does_not_verify(pristine_suite, tmp_path):
    a, b = copy_of(pristine_suite, tmp_path, "a"), copy_of(pristine_suite, tmp_path, "b")
    lqr = episode_folder(b, "lqr")
    edit_metrics(lqr, success=not json.loads((lqr / "metrics.json").read_text())["success"])
    page = write_comparison(a, b, tmp_path / "cmp", overlays=0)
    rows = rows_by_controller(page)
    assert (rows["lqr"]["integrity_a"], rows["lqr"]["integrity_b"], rows["lqr"]["unverified"]) == ("verifies", "does not verify", True)
    assert "metrics.json does not match" in rows["lqr"]["titles"]["integrity_b"] and "integrity_a" not in rows["lqr"]["titles"]
    assert (rows["pid"]["integrity_a"], rows["pid"]["integrity_b"], rows["pid"].get("unverified")) == ("verifies", "verifies", None)
    assert summary_of(page).startswith("1 of 4 episodes do not verify")
    saved = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert saved["integrity"] == {"checked": 4, "unverified": 1, "unverified_episodes": [lqr.name]}


def test_the_comparison_does_not_compare_a_side_of_an_unknown_schema(pristine_suite, tmp_path):
    a, b = copy_of(pristine_suite, tmp_path, "a"), copy_of(pristine_suite, tmp_path, "b")
    pid = episode_folder(b, "pid")
    edit_metrics(pid, schema_version=99)
    write_manifest(pid)
    page = write_comparison(a, b, tmp_path / "cmp", overlays=0)
    row = rows_by_controller(page)["pid"]
    assert row["integrity_b"] == "unknown schema_version 99" and row["differs"] is True
    assert row["differences"] == "schema_version 3 -> 99 (a schema this version cannot read: not compared)"
    assert (row["status_b"], row["success_b"], row["rms_tracked_error_b"]) == (None, None, None) and row["status_a"] == "completed"
    assert summary_of(page).startswith("1 of 4 episodes do not verify")


def test_the_only_in_one_folder_list_is_marked(pristine_suite, tmp_path):
    a, b = copy_of(pristine_suite, tmp_path, "a"), copy_of(pristine_suite, tmp_path, "b")
    table = json.loads((b / "suite.json").read_text())
    table["episodes"] = [e for e in table["episodes"] if e["controller"] == "lqr"]
    (b / "suite.json").write_text(json.dumps(table))  # B lists lqr only: pid is only in A
    (episode_folder(a, "pid") / MANIFEST).unlink()
    text = write_comparison(a, b, tmp_path / "cmp", overlays=0).read_text()
    (only_a,) = re.findall(r'<ul id="only-a">(.*?)</ul>', text, re.S)
    assert 'class="flagged" title="no manifest.json' in only_a and "does not verify" in only_a
    assert summary_of(tmp_path / "cmp" / "index.html").startswith("1 of 3 episodes do not verify")
