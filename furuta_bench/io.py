"""Atomic file output: a result file is either absent or complete, never half-written."""

from __future__ import annotations

import json
import math
import os
import pathlib
import tempfile
from collections.abc import Callable

import numpy as np

from furuta_bench.errors import ConfigError

__all__ = ["ensure_output_dir", "write_atomic", "json_safe", "write_json_atomic"]


def ensure_output_dir(path: str | os.PathLike) -> pathlib.Path:
    """Create ``path`` if needed and check it is a writable directory (ConfigError otherwise)."""
    directory = pathlib.Path(path)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ConfigError(f"output directory {str(directory)!r}: cannot create it ({error.strerror})") from None
    if not os.access(directory, os.W_OK | os.X_OK):
        raise ConfigError(f"output directory {str(directory)!r}: not writable")
    return directory


def write_atomic(path: str | os.PathLike, write: Callable[[pathlib.Path], None]) -> pathlib.Path:
    """Call ``write(temp_path)``, fsync, then rename onto ``path`` (same directory, so atomic)."""
    target = pathlib.Path(path)
    fd, temp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    temp = pathlib.Path(temp_name)
    try:
        write(temp)
        with open(temp, "rb+") as handle:
            os.fsync(handle.fileno())
        os.chmod(temp, 0o666 & ~_current_umask())  # mkstemp creates 0600
        os.replace(temp, target)
    finally:
        temp.unlink(missing_ok=True)
    return target


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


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
