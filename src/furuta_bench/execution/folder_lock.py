"""One writer per results folder: a lock file naming its holder, taken before anything is cleaned or written.

A suite, sweep, robustness study or ``run`` writing into ``--out`` holds ``--out/.furuta-bench.lock``
(created with ``O_CREAT | O_EXCL``, which local filesystems and NFS v3+ make atomic) for as long
as it writes. The file records the host, the process id, the start time and the command. A second
writer is refused with one line naming the holder. A lock is taken over only on the same host
when its process is dead (a killed run: the folder's staging leftovers are then cleaned as
usual); a lock held on another host, or one that cannot be read, is taken over only with
``--break-lock`` (the caller's word that its holder is gone).

Without the lock, a second suite started in a folder a first one is writing removed the first's
live staging folder (its episode then died with a ``FileNotFoundError``), and two sweeps mixed
their episodes under tables that listed only their own.
"""

from __future__ import annotations

import contextlib
import datetime
import json
import os
import pathlib
import socket
from collections.abc import Iterator

from furuta_bench.core.errors import ConfigError

__all__ = ["LOCK_NAME", "folder_lock", "lock_holder"]

LOCK_NAME = ".furuta-bench.lock"


def _alive(pid: int) -> bool:
    """Whether process ``pid`` exists on this host (a zombie counts as gone)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def lock_holder(directory: pathlib.Path) -> dict | None:
    """The record of the lock in ``directory`` (host, pid, started, command), {} when unreadable, None when unlocked."""
    try:
        text = (pathlib.Path(directory) / LOCK_NAME).read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except OSError:
        return {}
    try:
        record = json.loads(text)
    except ValueError:
        return {}
    return record if isinstance(record, dict) else {}


def _describe(record: dict) -> str:
    if not record:
        return "an unreadable lock"
    started = record.get("started")
    when = (
        datetime.datetime.fromtimestamp(started, datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")
        if isinstance(started, (int, float))
        else "?"
    )
    return f"{record.get('command', '?')!s} (pid {record.get('pid', '?')} on {record.get('host', '?')}, since {when})"


def _take(path: pathlib.Path, record: dict) -> bool:
    try:
        fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except FileExistsError:
        return False
    with os.fdopen(fd, "w", encoding="utf-8") as handle:
        json.dump(record, handle)
    return True


@contextlib.contextmanager
def folder_lock(directory: pathlib.Path, *, command: str, break_lock: bool = False) -> Iterator[None]:
    """Hold the folder's lock while the block writes; ConfigError (one line) when another writer holds it.

    ``directory`` must exist (validate the command, then create the folder, then lock it).
    """
    directory = pathlib.Path(directory)
    path = directory / LOCK_NAME
    host = socket.gethostname()
    record = {"host": host, "pid": os.getpid(), "started": datetime.datetime.now(datetime.timezone.utc).timestamp(), "command": command}
    for _attempt in range(3):
        if _take(path, record):
            break
        holder = lock_holder(directory)
        if holder is None:
            continue  # released between our two looks: try again
        dead_here = holder.get("host") == host and isinstance(holder.get("pid"), int) and not _alive(holder["pid"])
        if not (dead_here or break_lock):
            advice = "" if holder.get("host") in (None, host) else " (held on another host: its process cannot be checked from here)"
            raise ConfigError(
                f"{directory}: another furuta-bench is writing here: {_describe(holder)}{advice}; wait for it, use another --out, "
                "or give --break-lock if it is gone"
            )
        with contextlib.suppress(FileNotFoundError):
            path.unlink()  # a dead holder's lock (or one the caller breaks): take it over
    else:
        raise ConfigError(f"{directory}: the lock {path.name} keeps changing hands; another furuta-bench is starting here")
    try:
        yield
    finally:
        if lock_holder(directory) == record:  # ours still (not broken by another writer): release it
            with contextlib.suppress(FileNotFoundError):
                path.unlink()
