"""Telling a real Ctrl-C from a controller that raises KeyboardInterrupt itself.

A suite contains every controller failure in its episode, including a controller that raises
``KeyboardInterrupt`` or ``SystemExit``; but a person's Ctrl-C must still stop the suite
(cleanly, resumable). Inside :func:`watch_sigint` a SIGINT handler records that the signal
really arrived before raising ``KeyboardInterrupt``; the runner asks :func:`is_real_interrupt`.
SIGTERM (what ``kill``, a batch scheduler or a container stop sends) is taken the same way: the
command stops cleanly, as on Ctrl-C, instead of dying with its workers left running.
"""

from __future__ import annotations

import contextlib
import signal
import threading

__all__ = ["watch_sigint", "is_real_interrupt"]

_watching = threading.Event()
_received = threading.Event()


def is_real_interrupt() -> bool:
    """True when a KeyboardInterrupt must be taken as a person's Ctrl-C: a SIGINT arrived, or
    nobody is watching (outside :func:`watch_sigint` the two cannot be told apart)."""
    return _received.is_set() or not _watching.is_set()


@contextlib.contextmanager
def watch_sigint():
    """Record SIGINTs and SIGTERMs (then raise KeyboardInterrupt, as Python does for SIGINT) while the block runs.

    Outside the main thread signal handlers cannot be installed: there the block runs unwatched.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        _received.set()
        raise KeyboardInterrupt

    previous = {signum: signal.signal(signum, handler) for signum in (signal.SIGINT, signal.SIGTERM)}
    nested = _watching.is_set()
    if not nested:
        _received.clear()
    _watching.set()
    try:
        yield
    finally:
        if not nested:
            _watching.clear()
            _received.clear()
        for signum, old in previous.items():
            signal.signal(signum, old)
