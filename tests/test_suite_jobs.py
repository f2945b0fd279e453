"""``furuta-bench suite --jobs N``: the suite's episodes on a process pool give the results of one process (issue 13)."""

import csv
import io
import json
import os
import pathlib

import numpy as np
import pytest

from furuta_bench.core.errors import ConfigError
from furuta_bench.execution.suite import TABLE_COLUMNS, run_suite

SHORT = {"duration": 1.0, "success.final_window": 0.5}
PAIRS = (("qube/balance-v1", "lqr"), ("qube/balance-v1", "pid"), ("qube/step-v1", "lqr"))


def arrays(folder: pathlib.Path) -> dict[str, bytes]:
    with np.load(folder / "trajectory.npz") as data:
        return {k: data[k].tobytes() for k in data.files if k != "compute_time"}  # compute_time: wall time of step


def deterministic_csv(folder: pathlib.Path) -> list[list[str]]:
    rows = list(csv.reader((folder / "suite.csv").open(encoding="utf-8")))
    keep = [i for i, name in enumerate(rows[0]) if not name.endswith("*") and name != "output_dir"]
    return [[row[i] for i in keep] for row in rows]


def test_the_suite_on_two_workers_gives_the_results_of_one_and_resumes(tmp_path):
    one = run_suite(PAIRS, tmp_path / "one", settings=SHORT, rerun=False, videos="none", progress=io.StringIO(), jobs=1)
    two = run_suite(PAIRS, tmp_path / "two", settings=SHORT, rerun=False, videos="none", progress=io.StringIO(), jobs=2)
    assert [r["key"] for r in one] == [r["key"] for r in two] and len(two) == len(PAIRS)
    for a, b in zip(one, two):
        assert {k: a.get(k) for k, _, _ in TABLE_COLUMNS} == {k: b.get(k) for k, _, _ in TABLE_COLUMNS}
        assert arrays(pathlib.Path(a["output_dir"])) == arrays(pathlib.Path(b["output_dir"]))
        assert pathlib.Path(b["outputs"]["plot"]).is_file()
    assert os.getpid() not in {r["worker"]["pid"] for r in two}
    assert deterministic_csv(tmp_path / "one") == deterministic_csv(tmp_path / "two")
    progress = io.StringIO()
    again = run_suite(PAIRS, tmp_path / "two", settings=SHORT, rerun=False, videos="none", progress=progress, jobs=2)
    assert [r["key"] for r in again] == [r["key"] for r in two]
    assert progress.getvalue().count("already done") == len(PAIRS) and "workers" not in progress.getvalue()


def test_a_worker_that_dies_is_recorded_and_the_suite_goes_on(tmp_path, crasher_file):
    path = crasher_file(0.025)
    pairs = (("qube/balance-v1", f"{path}:make"), ("qube/balance-v1", "lqr"))
    results = run_suite(pairs, tmp_path / "out", settings={**SHORT, "prior.mp": 0.026}, rerun=False, videos="none", progress=io.StringIO(), jobs=2)
    assert [r["status"] for r in results] == ["worker_crash", "completed"]
    assert results[0]["success"] is False
    table = (tmp_path / "out" / "suite.md").read_text(encoding="utf-8")
    assert "lqr" in table


@pytest.mark.parametrize("jobs", [0, -1, True, 1.5])
def test_a_bad_job_count_writes_nothing(tmp_path, jobs):
    with pytest.raises(ConfigError, match="--jobs"):
        run_suite(PAIRS, tmp_path / "out", settings=SHORT, rerun=False, videos="none", progress=io.StringIO(), jobs=jobs)
    assert not (tmp_path / "out").exists()


def test_the_suite_command_reports_a_crashed_worker_and_exits_normally(tmp_path, crasher_file, capsys):
    """A worker_crash row has no folder and no outputs: the command prints its reason, not a KeyError."""
    from furuta_bench.commands.cli import main

    path = crasher_file(0.025)
    argv = ["suite", "--scenario", "qube/balance-v1", "--controller", f"{path}:make", "--controller", "lqr", "--jobs", "2"]
    code = main([*argv, "--set", "duration=0.3", "--set", "prior.mp=0.026", "--no-rerun", "--videos", "none", "--out", str(tmp_path / "out")])
    captured = capsys.readouterr()
    assert code in (0, 1) and "KeyError" not in captured.err
    assert "worker_crash" in captured.err and "lqr" in captured.out


def test_the_command_prints_what_was_asked_and_the_tables_mark_superseded_rows(tmp_path, capsys):
    """Issue 25 item 15: the printed table holds this run's episodes only; after the controller file
    changed, the folder's tables mark the old row 'superseded' and the new one 'this run'."""
    from furuta_bench.commands.cli import main

    path = tmp_path / "mine.py"
    path.write_text(
        "class C:\n    def reset(self):\n        pass\n    def step(self, y, t):\n        return 0.0\ndef make(context):\n    return C()\n"
    )
    out = tmp_path / "out"
    argv = ["suite", "--scenario", "qube/balance-v1", "--controller", f"{path}:make", "--set", "duration=0.2", "--no-rerun", "--videos", "none"]
    assert main([*argv, "--out", str(out)]) in (0, 1)
    capsys.readouterr()
    path.write_text(path.read_text().replace("return 0.0", "return 0.5"))
    assert main([*argv, "--out", str(out)]) in (0, 1)
    printed = capsys.readouterr().out
    rows = [line for line in printed.splitlines() if line.startswith("| qube/balance-v1")]
    assert len(rows) == 1 and "1 superseded by this run" in printed
    table = json.loads((out / "suite.json").read_text())["episodes"]
    assert sorted(r["current"] for r in table) == ["superseded", "this run"]
    assert "| current |" in (out / "suite.md").read_text() and "superseded" in (out / "suite.md").read_text()
