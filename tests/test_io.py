"""Result files: atomic writes that fail with one clear line, stale temporaries, safe folder names."""

import errno
import json
import os
import pathlib
import re
import subprocess
import sys
import textwrap

import pytest

from furuta_bench.core import io
from furuta_bench.core.errors import ConfigError
from furuta_bench.core.io import (
    OutputError,
    remove_stale_temporaries,
    safe_name,
    write_atomic,
    write_json_atomic,
)


def hidden_temporaries(directory: pathlib.Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.startswith(".") and p.name.endswith(".tmp"))


def test_write_atomic_writes_the_file_with_the_umask_permissions_and_no_temporary(tmp_path):
    path = write_json_atomic(tmp_path / "metrics.json", {"b": float("nan"), "a": 1})
    assert json.loads(path.read_text()) == {"a": 1, "b": None}
    mask = os.umask(0)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask
    assert hidden_temporaries(tmp_path) == []


def _fail_with(code: int):
    def fail(*args, **kwargs):
        raise OSError(code, os.strerror(code))

    return fail


@pytest.mark.parametrize(
    ("stage", "code", "reason"),
    [
        ("write", errno.ENOSPC, "No space left on device (ENOSPC)"),
        ("fsync", errno.ENOSPC, "No space left on device (ENOSPC)"),
        ("replace", errno.EROFS, "Read-only file system (EROFS)"),
        ("replace", errno.EACCES, "Permission denied (EACCES)"),
    ],
)
def test_a_refused_write_is_one_line_naming_the_file_and_keeps_the_old_result(tmp_path, monkeypatch, stage, code, reason):
    target = tmp_path / "metrics.json"
    target.write_text('{"old": true}\n')

    def write(temp):
        temp.write_text("new")

    if stage == "write":
        write = _fail_with(code)
    else:
        monkeypatch.setattr(io.os, stage, _fail_with(code))
    with pytest.raises(OutputError) as raised:
        write_atomic(target, write)
    message = str(raised.value)
    assert isinstance(raised.value, ConfigError) and raised.value.errno == code
    assert str(target) in message and reason in message and "\n" not in message
    assert target.read_text() == '{"old": true}\n'
    assert hidden_temporaries(tmp_path) == []


def test_a_full_disk_during_a_json_write_is_an_output_error(tmp_path, monkeypatch):
    monkeypatch.setattr(io.os, "fsync", _fail_with(errno.ENOSPC))
    with pytest.raises(OutputError, match=r"cannot write '.*suite\.json': No space left on device \(ENOSPC\)"):
        write_json_atomic(tmp_path / "suite.json", {"episodes": []})
    assert list(tmp_path.iterdir()) == []


def test_no_temporary_file_can_be_created_is_an_output_error(tmp_path, monkeypatch):
    monkeypatch.setattr(io.tempfile, "mkstemp", _fail_with(errno.EACCES))
    with pytest.raises(OutputError, match=r"'.*plot\.png': Permission denied \(EACCES\)"):
        write_atomic(tmp_path / "plot.png", lambda temp: temp.write_bytes(b"png"))


def test_saving_into_a_missing_folder_says_so(tmp_path):
    with pytest.raises(OutputError, match=r"missing.*trajectory\.npz': No such file or directory \(ENOENT\)"):
        write_atomic(tmp_path / "missing" / "trajectory.npz", lambda temp: temp.write_bytes(b""))


def test_other_exceptions_of_the_writer_pass_through_and_leave_no_temporary(tmp_path):
    with pytest.raises(ConfigError, match="videos need PyAV"):
        write_atomic(tmp_path / "video.mp4", lambda temp: (_ for _ in ()).throw(ConfigError("videos need PyAV")))
    assert hidden_temporaries(tmp_path) == []


def test_output_dir_that_cannot_be_created_is_an_output_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(OutputError, match=r"output directory '.*file/out': cannot create it: .*\((ENOTDIR|EEXIST)\)"):
        io.ensure_output_dir(blocker / "out")


def test_a_killed_writer_leaves_a_temporary_that_a_reused_folder_removes(tmp_path):
    # A real SIGKILL between writing the temporary file and renaming it.
    script = textwrap.dedent(
        f"""
        import os, pathlib, signal
        from furuta_bench.core.io import write_atomic
        def write_then_die(temp: pathlib.Path):
            temp.write_text("half")
            os.kill(os.getpid(), signal.SIGKILL)
        write_atomic(pathlib.Path({str(tmp_path)!r}) / "metrics.json", write_then_die)
        """
    )
    result = subprocess.run([sys.executable, "-P", "-c", script], capture_output=True, text=True, check=False, timeout=120)
    assert result.returncode == -9
    left = hidden_temporaries(tmp_path)
    assert len(left) == 1 and left[0].startswith(".metrics.json.")
    assert not (tmp_path / "metrics.json").exists()
    assert remove_stale_temporaries(tmp_path) == [tmp_path / left[0]]
    assert list(tmp_path.iterdir()) == []


def test_remove_stale_temporaries_removes_only_hidden_tmp_files(tmp_path):
    keep = ["metrics.json", "notes.tmp", ".hidden", ".tmp"]
    for name in [*keep, ".metrics.json.a1b2.tmp", ".trajectory.npz.x9.tmp"]:
        (tmp_path / name).write_text("x")
    (tmp_path / ".folder.tmp").mkdir()
    outside = tmp_path.parent / f"{tmp_path.name}-outside.txt"
    outside.write_text("precious")
    (tmp_path / ".link.tmp").symlink_to(outside)
    episode = tmp_path / "episode"
    episode.mkdir()
    (episode / ".plot.png.zz.tmp").write_text("x")

    removed = remove_stale_temporaries(tmp_path)

    assert removed == [tmp_path / ".metrics.json.a1b2.tmp", tmp_path / ".trajectory.npz.x9.tmp"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([*keep, ".folder.tmp", ".link.tmp", "episode"])
    assert outside.read_text() == "precious"
    assert (episode / ".plot.png.zz.tmp").exists()  # not recursive by default
    assert remove_stale_temporaries(tmp_path, recursive=True) == [episode / ".plot.png.zz.tmp"]
    assert remove_stale_temporaries(tmp_path / "absent") == []


SAFE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.+=-]*$")


@pytest.mark.parametrize("name", ["lqr", "swingup_lqr", "balance-v1", "mpc_osqp_sparse", "a.b", "v1.2+x=3"])
def test_safe_names_are_kept(name):
    assert safe_name(name) == name


@pytest.mark.parametrize(
    "name",
    [
        "../../etc",
        "..",
        ".",
        "",
        "a/b",
        "a\\b",
        "/abs",
        "con",
        "CON.txt",
        "nul",
        " spaced ",
        "tab\tname",
        "nul\x00byte",
        "ümlaut",
        "-rf",
        "trailing.",
        ".hidden",
        "x" * 200,
        "a..b/../c",
        "\n",
    ],
)
def test_unsafe_names_become_one_folder_inside_the_parent(tmp_path, name):
    folder_name = safe_name(name)
    assert folder_name != name and SAFE.match(folder_name) and folder_name not in (".", "..")
    assert len(folder_name) <= 64 + 9
    assert safe_name(name) == folder_name  # deterministic
    folder = tmp_path / folder_name
    folder.mkdir()
    assert folder.resolve().parent == tmp_path.resolve()


def test_different_names_never_share_a_folder():
    names = ["a/b", "a\\b", "a_b", "a b", "a//b", "x" * 200, "x" * 201, "../a_b", "..", "."]
    assert len({safe_name(n) for n in names}) == len(names)
    assert safe_name("../../etc").startswith("etc-")  # still readable


def test_safe_name_of_a_non_string_is_a_config_error():
    with pytest.raises(ConfigError, match="expected a string, got int"):
        safe_name(3)
