"""One writer per results folder (issue 25 item 1): a second writer is refused naming the holder."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from furuta_bench.commands.cli import main
from furuta_bench.core.errors import ConfigError
from furuta_bench.execution.folder_lock import LOCK_NAME, folder_lock, lock_holder

SHORT_RUN = ["run", "--plant", "qube", "--scenario", "balance-v1", "--controller", "lqr", "--set", "duration=0.1"]


def _write_lock(directory, **record):
    (directory / LOCK_NAME).write_text(json.dumps({"host": "here", "pid": 1, "started": 0.0, "command": "suite of 4 episodes", **record}))


def test_a_live_writer_keeps_the_folder_and_a_second_one_changes_nothing(tmp_path, capsys):
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        import socket

        _write_lock(tmp_path, host=socket.gethostname(), pid=holder.pid)
        before = sorted(p.name for p in tmp_path.iterdir())
        assert main([*SHORT_RUN, "--out", str(tmp_path)]) == 2
        err = capsys.readouterr().err
        assert "another furuta-bench is writing here: suite of 4 episodes" in err and f"pid {holder.pid}" in err and err.count("\n") == 1
        assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written, the holder's lock kept
        assert main(["suite", "--scenario", "qube/balance-v1", "--controller", "lqr", "--no-rerun", "--out", str(tmp_path)]) == 2
        assert "another furuta-bench is writing here" in capsys.readouterr().err
    finally:
        holder.kill()
        holder.wait()


def test_a_dead_holder_on_this_host_is_taken_over_and_the_lock_released(tmp_path):
    import socket

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    _write_lock(tmp_path, host=socket.gethostname(), pid=dead.pid)
    assert main([*SHORT_RUN, "--out", str(tmp_path)]) in (0, 1)
    assert lock_holder(tmp_path) is None and any(p.name.startswith("qube__balance-v1") for p in tmp_path.iterdir())


def test_another_host_s_lock_needs_break_lock(tmp_path, capsys):
    _write_lock(tmp_path, host="elsewhere.example", pid=os.getpid())
    assert main([*SHORT_RUN, "--out", str(tmp_path)]) == 2
    assert "held on another host" in capsys.readouterr().err and lock_holder(tmp_path)["host"] == "elsewhere.example"
    assert main([*SHORT_RUN, "--break-lock", "--out", str(tmp_path)]) in (0, 1)
    assert lock_holder(tmp_path) is None


def test_the_lock_is_exclusive_inside_one_process_too(tmp_path):
    with folder_lock(tmp_path, command="first"):
        assert lock_holder(tmp_path)["command"] == "first"
        with pytest.raises(ConfigError, match="another furuta-bench is writing here: first"):
            with folder_lock(tmp_path, command="second"):
                pass
    assert lock_holder(tmp_path) is None
    (tmp_path / LOCK_NAME).write_text("{half")
    with pytest.raises(ConfigError, match="an unreadable lock"):
        with folder_lock(tmp_path, command="third"):
            pass
    with folder_lock(tmp_path, command="third", break_lock=True):
        assert lock_holder(tmp_path)["command"] == "third"
