"""SIGTERM stops a command cleanly; a SIGKILLed client leaves no worker or cluster process, on the pool, Dask and Ray (issue 25 item 3)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

SWEEP = [
    sys.executable,
    "-m",
    "furuta_bench",
    "sweep",
    "--plant",
    "qube",
    "--scenario",
    "balance-v1",
    "--controller",
    "lqr",
    "--grid",
    "mp=0.020:0.028:40",
    "--set",
    "duration=20",
    "--workers",
    "2",
]


def _children(pid: int) -> list[int]:
    """Every descendant of ``pid`` (from /proc)."""
    found, frontier = [], [pid]
    while frontier:
        parent = frontier.pop()
        for entry in os.listdir("/proc"):
            if entry.isdigit():
                try:
                    with open(f"/proc/{entry}/stat", encoding="ascii") as stat:
                        fields = stat.read().rsplit(")", 1)[1].split()
                except OSError:
                    continue
                if int(fields[1]) == parent and fields[0] != "Z":
                    found.append(int(entry))
                    frontier.append(int(entry))
    return found


def _alive(pids: list[int]) -> list[int]:
    alive = []
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat", encoding="ascii") as stat:
                if stat.read().rsplit(")", 1)[1].split()[0] != "Z":
                    alive.append(pid)
        except OSError:
            continue
    return alive


def _start(tmp_path, executor: str = "processes"):
    command = [*SWEEP, "--executor", executor, "--out", str(tmp_path / "out")]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    for line in process.stderr:  # the first finished episode: every worker (and, for Ray, its agents) is up
        if line.startswith("[1/"):
            break
    workers = _children(process.pid)
    if len(workers) < 2:
        process.kill()
        pytest.fail(f"the sweep's {executor} workers did not start: {process.communicate()[1][-500:]}")
    return process, workers


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("executor", ["processes", "ray"])
def test_sigterm_stops_a_sweep_like_ctrl_c(tmp_path, executor):
    """(On Ray too: ``ray.init`` installs a SIGTERM handler that exits 1 at once; the command puts its own back.)"""
    process, workers = _start(tmp_path, executor)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err[-800:]
    assert "Traceback" not in err
    deadline = time.monotonic() + 20
    while _alive(workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _alive(workers)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("executor", ["processes", "dask", "ray"])
def test_a_client_killed_outright_takes_its_workers_with_it(tmp_path, executor):
    """Every process the client started, the cluster's own included (Ray's dashboard and runtime-environment
    agents outlived it by 40 s to 2 min before its reaper), is gone within 20 s."""
    process, workers = _start(tmp_path, executor)
    process.kill()
    process.communicate(timeout=30)
    deadline = time.monotonic() + 20
    while _alive(workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _alive(workers), f"workers {_alive(workers)} outlived their SIGKILLed client"
