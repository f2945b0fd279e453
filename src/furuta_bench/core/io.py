"""Result files on disk: atomic writers, safe folder names, and clean-up after a killed run.

A result file is either absent or complete, never half-written: it is written to a hidden
temporary file beside the target, fsynced, then renamed onto the target (atomic within one
directory). A write the operating system refuses (disk full, no permission, read-only file
system) becomes one :class:`OutputError` line naming the file and the reason, and never leaves
the temporary file behind. A run killed between the two steps (SIGKILL) leaves its hidden
``.NAME.XXXX.tmp`` file; :func:`remove_stale_temporaries` removes them when a folder is reused.
"""

from __future__ import annotations

import errno
import hashlib
import json
import math
import os
import pathlib
import re
import tempfile
from collections.abc import Callable

import numpy as np

from furuta_bench.core.errors import ConfigError

SCHEMA_VERSION = 3
"""Version of the layout of metrics.json, trajectory.json, suite.json (1: the first wave's, unversioned; 2: metric
keys named after the Furuta angles; 3: named by the channel's role, ``max_abs_balanced``: see
:data:`furuta_bench.sim.metrics.METRIC_RENAMES`, which the readers apply to version 2 files)."""

__all__ = [
    "OutputError",
    "ensure_output_dir",
    "write_atomic",
    "json_safe",
    "write_json_atomic",
    "remove_stale_temporaries",
    "safe_name",
]

_TEMP_PREFIX, _TEMP_SUFFIX = ".", ".tmp"


class OutputError(ConfigError):
    """A result file could not be written (disk full, no permission, read-only file system).

    ``errno`` is the operating system's error number (``errno.ENOSPC`` ...), or None.
    """

    def __init__(self, message: str, errno_value: int | None = None):
        super().__init__(message)
        self.errno = errno_value


def _os_reason(error: OSError) -> str:
    """``No space left on device (ENOSPC)``: the OS message and the errno name."""
    reason = error.strerror or str(error)
    name = errno.errorcode.get(error.errno) if error.errno is not None else None
    return f"{reason} ({name})" if name else reason


def ensure_output_dir(path: str | os.PathLike) -> pathlib.Path:
    """Create ``path`` if needed and check it is a writable directory (ConfigError otherwise)."""
    directory = pathlib.Path(path)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputError(f"output directory {str(directory)!r}: cannot create it: {_os_reason(error)}", error.errno) from None
    if not os.access(directory, os.W_OK | os.X_OK):
        raise OutputError(f"output directory {str(directory)!r}: not writable", errno.EACCES)
    return directory


def write_atomic(path: str | os.PathLike, write: Callable[[pathlib.Path], object]) -> pathlib.Path:
    """Call ``write(temp_path)``, fsync, then rename onto ``path`` (same directory, so atomic).

    Raises:
        OutputError: the operating system refused a step (the message names ``path`` and the
            reason, e.g. ``No space left on device (ENOSPC)``); ``path`` is left as it was and
            no temporary file remains.
    """
    target = pathlib.Path(path)
    try:
        fd, temp_name = tempfile.mkstemp(prefix=f"{_TEMP_PREFIX}{target.name}.", suffix=_TEMP_SUFFIX, dir=target.parent)
    except OSError as error:
        raise OutputError(f"cannot write {str(target)!r}: {_os_reason(error)}", error.errno) from None
    os.close(fd)
    temp = pathlib.Path(temp_name)
    try:
        write(temp)
        with open(temp, "rb+") as handle:
            os.fsync(handle.fileno())
        os.chmod(temp, 0o666 & ~_current_umask())  # mkstemp creates 0600
        os.replace(temp, target)
    except OSError as error:
        raise OutputError(f"cannot write {str(target)!r}: {_os_reason(error)}", error.errno) from error
    finally:
        try:
            temp.unlink(missing_ok=True)
        except OSError:
            pass  # nothing more can be done; remove_stale_temporaries will find it later
    return target


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _is_temporary(path: pathlib.Path) -> bool:
    name = path.name
    return name.startswith(_TEMP_PREFIX) and name.endswith(_TEMP_SUFFIX) and len(name) > len(_TEMP_PREFIX + _TEMP_SUFFIX)


def remove_stale_temporaries(directory: str | os.PathLike, *, recursive: bool = False) -> list[pathlib.Path]:
    """Delete the hidden ``.NAME.XXXX.tmp`` files that :func:`write_atomic` leaves when killed.

    Call it when a run takes over a folder (one writer per folder): a temporary file there can
    only come from a run that died before its rename. ``recursive`` also cleans sub-folders
    (a suite folder and its episode folders). Only regular files are removed, never a folder or
    a link's target. Returns the removed paths, sorted; a missing directory removes nothing.
    """
    root = pathlib.Path(directory)
    if not root.is_dir():
        return []
    candidates = root.rglob(f"{_TEMP_PREFIX}*{_TEMP_SUFFIX}") if recursive else root.glob(f"{_TEMP_PREFIX}*{_TEMP_SUFFIX}")
    removed = []
    for path in candidates:
        if _is_temporary(path) and path.is_file() and not path.is_symlink():
            try:
                path.unlink()
            except FileNotFoundError:
                continue
            except OSError as error:
                raise OutputError(f"cannot remove the stale temporary file {str(path)!r}: {_os_reason(error)}", error.errno) from None
            removed.append(path)
    return sorted(removed)


_SAFE_CHARACTERS = re.compile(r"[^A-Za-z0-9_.+=-]+")
_WINDOWS_RESERVED = {"con", "prn", "aux", "nul", *(f"com{i}" for i in range(10)), *(f"lpt{i}" for i in range(10))}
_MAX_READABLE = 64


def safe_name(text: str) -> str:
    """``text`` as one folder-name component that cannot escape or hide: letters, digits, ``_.+=-``.

    A name that is already safe is returned unchanged (``lqr``, ``swingup_lqr``,
    ``balance-v1``). Anything else (``/``, ``\\``, ``..``, spaces, control or non-ASCII
    characters, a leading dot or dash, Windows device names such as ``con``, more than 64
    characters, the empty string) is replaced by a readable part, runs of unsafe characters
    turned into one ``_``, followed by ``-`` and 8 hex digits of the sha256 of the original
    text, so two different names never share a folder: ``../../etc`` -> ``etc-1b4e28ba``.
    """
    if not isinstance(text, str):
        raise ConfigError(f"folder name: expected a string, got {type(text).__name__}")
    if _is_safe(text):
        return text
    readable = _SAFE_CHARACTERS.sub("_", text).strip("._-")[:_MAX_READABLE].rstrip("._-") or "_"
    digest = hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()[:8]
    return f"{readable}-{digest}"


def _is_safe(text: str) -> bool:
    return (
        0 < len(text) <= _MAX_READABLE
        and _SAFE_CHARACTERS.search(text) is None
        and text[0] not in ".-"
        and not text.endswith(".")
        and text.split(".")[0].lower() not in _WINDOWS_RESERVED
    )


def json_safe(obj: object) -> object:
    """``obj`` with NaN and infinities replaced by None (JSON has no NaN) and numpy scalars as floats."""
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


def write_json_atomic(path: str | os.PathLike, obj: object) -> pathlib.Path:
    """Write ``obj`` as indented JSON (sorted keys, so reruns give identical files; NaN -> null)."""
    text = json.dumps(json_safe(obj), indent=2, sort_keys=True, allow_nan=False) + "\n"
    return write_atomic(path, lambda temp: temp.write_text(text, encoding="utf-8"))
