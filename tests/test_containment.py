"""Contestants that hang, fork, exit or kill their process never hang, orphan or silence a run (issue 25 items 4 and 5).

Every case runs the real command line in a child process (``python -m furuta_bench``) with real
controller files that misbehave, and reads back what it wrote.
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys
import threading
import time

import pytest

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.time_limit import EpisodeTimeLimit, check_time_limit, default_time_limit, wall_time_limit

CONTROLLER = """\
import os, time
class C:
    def __init__(self, context): self.n = 0
    def reset(self): pass
    def step(self, y, t):
        self.n += 1
        {step}
        return 0.0
def make(context):
    {factory}
    return C(context)
"""

FILES = {
    "sleeps.py": CONTROLLER.format(step="time.sleep(1e6)", factory="pass"),
    "spins.py": CONTROLLER.format(step="while True: pass", factory="pass"),
    "stubborn.py": CONTROLLER.format(step="while True:\n            try: time.sleep(1e6)\n            except BaseException: pass", factory="pass"),
    "forks.py": CONTROLLER.format(step="if self.n == 2: os.fork()", factory="pass"),
    "exits_in_factory.py": CONTROLLER.format(step="pass", factory="os._exit(7)"),
    "sleeps_in_factory.py": CONTROLLER.format(step="pass", factory="time.sleep(1e6)"),
}


def _cli(*args: str, cwd: pathlib.Path, timeout: float = 240) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "furuta_bench", *args], cwd=cwd, capture_output=True, text=True, timeout=timeout)


@pytest.fixture()
def files(tmp_path):
    for name, text in FILES.items():
        (tmp_path / name).write_text(text)
    return tmp_path


def _statuses(path: pathlib.Path) -> dict[str, dict]:
    return {e["controller"]: e for e in json.loads(path.read_text())["episodes"]}


# --- the limit itself ---------------------------------------------------------------------------


def test_the_limit_interrupts_a_sleep_on_the_main_thread_and_puts_the_alarm_back():
    import signal

    before = signal.getsignal(signal.SIGALRM)
    started = time.monotonic()
    with pytest.raises(EpisodeTimeLimit):
        with wall_time_limit(0.3):
            time.sleep(30)
    assert time.monotonic() - started < 5
    assert signal.getsignal(signal.SIGALRM) is before and signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)
    with wall_time_limit(5.0):  # ends in time: nothing raised, nothing left armed
        time.sleep(0.01)
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


def test_the_limit_stops_python_code_on_another_thread_and_calls_the_hard_stop_for_a_stubborn_one():
    outcome: dict[str, object] = {}
    hard = threading.Event()

    def spin():
        try:
            with wall_time_limit(0.3):
                while True:
                    pass
        except EpisodeTimeLimit:
            outcome["spin"] = "stopped"

    def stubborn():
        try:
            with wall_time_limit(0.3, hard.set, grace_s=0.3):
                deadline = time.monotonic() + 3
                while time.monotonic() < deadline:
                    try:
                        while time.monotonic() < deadline:
                            pass
                    except EpisodeTimeLimit:
                        pass  # swallowed: only the hard stop can end it
        except EpisodeTimeLimit:
            outcome["stubborn"] = "raised at the end"

    threads = [threading.Thread(target=spin), threading.Thread(target=stubborn)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(20)
    assert outcome == {"spin": "stopped", "stubborn": "raised at the end"}
    assert hard.is_set()


def test_nothing_of_a_finished_block_fires_later():
    """The hard stage and the alarm are disarmed when the block ends, in time or (swallowing the
    exception) after the limit: a later episode of the same worker is never ended by them."""
    hard = threading.Event()
    with wall_time_limit(0.3, hard.set, grace_s=0.2):
        time.sleep(0.01)
    with pytest.raises(EpisodeTimeLimit):
        with wall_time_limit(0.1, hard.set, grace_s=0.3):
            try:
                time.sleep(5)
            except EpisodeTimeLimit:
                pass  # swallowed: the block still ends as timed out
    time.sleep(0.8)
    assert not hard.is_set()


@pytest.mark.parametrize("bad", [0, -1.0, float("inf"), float("nan"), True, "10", 1e9])
def test_a_bad_limit_is_refused_naming_the_option(bad):
    with pytest.raises(ConfigError, match="--episode-time-limit"):
        check_time_limit(bad)
    assert check_time_limit(None) is None and check_time_limit(3) == 3.0
    assert default_time_limit(10.0) == 620.0


# --- run: the contestant runs in a worker process that the client waits for under the limit --------


@pytest.mark.parametrize(
    ("controller", "status"),
    [("sleeps.py:make", "worker_timeout"), ("stubborn.py:make", "worker_timeout"), ("exits_in_factory.py:make", "worker_crash")],
)
def test_run_reports_a_hanging_or_dying_contestant_and_exits_1(files, controller, status):
    started = time.monotonic()
    done = _cli(
        "run", "--plant", "qube", "--scenario", "balance-v1", "--controller", controller, "--set", "duration=0.2",
        "--episode-time-limit", "2", "--out", "o", cwd=files,
    )  # fmt: skip
    assert done.returncode == 1, done.stderr
    assert f"no result: {status}" in done.stdout
    assert time.monotonic() - started < 60
    assert not [p for p in (files / "o").iterdir() if p.name.startswith("qube__")]  # no result folder: a later run tries again
    assert not (files / "__pycache__").exists()


def test_run_ends_a_contestants_fork_child_so_one_process_writes_one_folder(files):
    done = _cli(
        "run", "--plant", "qube", "--scenario", "balance-v1", "--controller", "forks.py:make", "--set", "duration=0.2", "--out", "o", cwd=files
    )
    assert done.returncode == 1, done.stderr  # it balances nothing, but it completes
    assert done.stdout.count("| qube/balance-v1 |") == 1
    folders = [p for p in (files / "o").iterdir() if p.name.startswith("qube__")]
    assert len(folders) == 1 and json.loads((folders[0] / "metrics.json").read_text())["status"] == "completed"


@pytest.mark.parametrize(
    ("top_level", "message"),
    [("import os\nos._exit(0)\n", "exited with code 0 and no reply"), ("raise SystemExit(0)\n", "its top level exited")],
)
def test_a_file_whose_top_level_exits_is_one_line_and_exit_2_with_nothing_written(tmp_path, top_level, message):
    """(A top level that hangs is refused after the import timeout: tests/test_declarations.py, with a short one.)"""
    (tmp_path / "top.py").write_text(top_level + "def make(context):\n    return None\n")
    done = _cli("run", "--plant", "qube", "--scenario", "balance-v1", "--controller", "top.py:make", "--out", "o", cwd=tmp_path)
    assert done.returncode == 2
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr
    assert not (tmp_path / "o").exists() and not (tmp_path / "__pycache__").exists()


def test_the_client_never_imports_a_controller_file(tmp_path):
    """The file records every process that imports it: the command's own process is not one of them."""
    (tmp_path / "marks.py").write_text(
        "import os, pathlib\n"
        "pathlib.Path(os.environ['MARKS'], str(os.getpid())).touch()\n"
        "from furuta_bench.interfaces import controller\n"
        "@controller('marks_zero')\n"
        "class Zero:\n"
        "    def __init__(self, context): pass\n"
        "    def reset(self): pass\n"
        "    def step(self, y, t): return 0.0\n"
    )
    marks = tmp_path / "marks"
    marks.mkdir()
    for command in (
        ["run", "--plant", "qube", "--scenario", "balance-v1", "--controller", "marks.py", "--set", "duration=0.1", "--out", "o"],
        [
            "suite",
            "--controller",
            "marks.py",
            "--scenario",
            "qube/balance-v1",
            "--set",
            "duration=0.1",
            "--no-rerun",
            "--videos",
            "none",
            "--out",
            "s",
        ],
    ):
        process = subprocess.Popen(
            [sys.executable, "-m", "furuta_bench", *command],
            cwd=tmp_path,
            env={**os.environ, "MARKS": str(marks)},
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        out, err = process.communicate(timeout=240)
        assert process.returncode in (0, 1), err
        importers = {int(p.name) for p in marks.iterdir()}
        assert importers and process.pid not in importers  # learned in a child, run in a worker
        for mark in marks.iterdir():
            mark.unlink()


# --- sweep: the other episodes go on -------------------------------------------------------------------


def test_a_sweep_on_the_pool_contains_every_misbehaving_contestant_and_resume_retries_the_timeouts(files):
    controllers = ["sleeps_in_factory.py:make", "forks.py:make", "exits_in_factory.py:make", "sleeps.py:make", "lqr"]
    args = [
        "sweep",
        "--plant",
        "qube",
        "--scenario",
        "balance-v1",
        "--set",
        "duration=0.2",
        "--workers",
        "2",
        "--episode-time-limit",
        "2",
        "--out",
        "h",
    ]
    for name in controllers:
        args += ["--controller", name]
    done = _cli(*args, cwd=files)
    assert done.returncode == 0, done.stderr
    found = _statuses(files / "h" / "sweep.json")
    assert {name: found[name]["status"] for name in controllers} == {
        "sleeps_in_factory.py:make": "worker_timeout",
        "forks.py:make": "completed",
        "exits_in_factory.py:make": "worker_crash",
        "sleeps.py:make": "worker_timeout",
        "lqr": "completed",
    }
    assert all(found[n].get("machine_dependent") is True for n in controllers if found[n]["status"] == "worker_timeout")
    assert "machine_dependent" not in found["lqr"]
    again = _cli(*args, cwd=files)
    assert again.returncode == 0 and "(3 run, 2 resumed)" in again.stdout  # the failures have no folder: they run again


def test_a_dask_worker_ended_by_its_time_limit_is_a_worker_timeout(files):
    args = ["sweep", "--plant", "qube", "--scenario", "balance-v1", "--set", "duration=0.2", "--executor", "dask", "--workers", "2"]
    args += ["--episode-time-limit", "2", "--controller", "sleeps.py:make", "--controller", "spins.py:make", "--controller", "lqr", "--out", "d"]
    done = _cli(*args, cwd=files)
    assert done.returncode == 0, done.stderr
    found = _statuses(files / "d" / "sweep.json")
    # spins: stopped by the exception on the task's thread; sleeps (blocked in C): its worker was ended, and reported
    assert [found[n]["status"] for n in ("sleeps.py:make", "spins.py:make", "lqr")] == ["worker_timeout", "worker_timeout", "completed"]
