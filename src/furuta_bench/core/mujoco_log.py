"""MuJoCo's warnings go to Python ``logging``, not to ``MUJOCO_LOG.TXT`` in the working directory.

MuJoCo's default warning handler prints each warning and appends it to ``MUJOCO_LOG.TXT`` in
the current directory, so every simulation that blows up ("Nan, Inf or huge value in QACC")
leaves that file wherever the user ran the command. The runner already detects and records a
blow-up (an event in the trajectory), so the file only litters. The Python bindings expose
MuJoCo's legacy warning hook, ``mujoco.set_mju_user_warning(callable)``: with a handler
installed MuJoCo calls it instead of printing and writing the file (measured with
mujoco 4.0.1; the newer ``mju_setLogHandler`` has no Python binding). MuJoCo's errors need
nothing here: the bindings turn them into Python exceptions (``mujoco.FatalError``) and write
no file.
"""

from __future__ import annotations

import logging

__all__ = ["LOGGER_NAME", "route_mujoco_log_to_logging"]

LOGGER_NAME = "furuta_bench.mujoco"
_logger = logging.getLogger(LOGGER_NAME)


def _warning_to_logging(message: str) -> None:
    _logger.warning("MuJoCo: %s", message.strip())


def route_mujoco_log_to_logging() -> bool:
    """Send MuJoCo's warnings to the ``furuta_bench.mujoco`` logger (idempotent).

    A warning handler that someone else installed (an application embedding the bench) is
    kept: it already stops the file. Returns True when this module's handler is active.
    """
    import mujoco

    current = mujoco.get_mju_user_warning()
    if current is _warning_to_logging:
        return True
    if current is not None:
        return False
    mujoco.set_mju_user_warning(_warning_to_logging)
    return True
