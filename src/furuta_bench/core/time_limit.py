"""A wall-time limit around an episode: a contestant that never returns cannot hang a run.

:func:`wall_time_limit` stops the code it wraps after ``seconds`` of wall time, in two stages:

1. **Soft**: :class:`EpisodeTimeLimit` is raised in the thread running the episode. On the
   main thread this is a ``SIGALRM`` handler, which also interrupts a blocking call
   (``time.sleep``, a ``select``, a pipe read); on any other thread (a Dask worker's task
   thread) it is an asynchronous exception (``PyThreadState_SetAsyncExc``), which takes effect
   at the thread's next Python instruction, so a call blocked inside C code is not interrupted.
   ``EpisodeTimeLimit`` is a ``BaseException``: a contestant's ``except Exception`` does not
   swallow it, and the runner lets it through (it is no controller fault).
2. **Hard**: when the block has not ended ``grace_s`` seconds later (a contestant that catches
   ``BaseException`` and carries on, or one blocked in C code), ``on_hard_expiry`` runs on a
   watchdog thread. A pool worker passes a function that reports the episode and ends the
   process (:mod:`furuta_bench.execution.sweeps.work`); in the client's own process nothing is
   killed (there is no one left to report to), so only the soft stage applies.

A timeout depends on the machine and its load, so an episode stopped this way is a
``worker_timeout`` failure marked machine-dependent, with no result folder (a later run tries it
again) and no place in a golden record or a board.

This module imports only the standard library.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import signal
import threading
from collections.abc import Callable, Iterator

__all__ = ["EpisodeTimeLimit", "GRACE_S", "MAX_TIME_LIMIT_S", "default_time_limit", "check_time_limit", "wall_time_limit"]

GRACE_S = 10.0
"""Seconds between the soft stage (the exception) and the hard one (``on_hard_expiry``)."""
MAX_TIME_LIMIT_S = 7 * 24 * 3600.0
"""The largest limit accepted (a week): beyond it, a limit is no protection."""
_BASE_S = 120.0
_PER_SIMULATED_SECOND = 50.0


class EpisodeTimeLimit(BaseException):
    """The episode ran past its wall-time limit (see the module docstring)."""


def default_time_limit(simulated_s: float) -> float:
    """The default limit of an episode of ``simulated_s`` simulated seconds: 2 minutes plus 50 times
    the simulated time (a 10 s episode: 620 s). The slowest built-in controller here (``nmpc_ipopt``,
    about 5 ms a step at the QUBE's 2 ms period: 0.4x real time, ``docs/speed.md``) takes about 25 s
    for 10 s, so the default leaves a 25x margin for a slower or loaded machine."""
    return _BASE_S + _PER_SIMULATED_SECOND * float(simulated_s)


def check_time_limit(value: object, name: str = "--episode-time-limit") -> float | None:
    """``value`` as a limit in seconds (None: the default), or a ConfigError naming ``name``."""
    from furuta_bench.core.errors import ConfigError

    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or not 0 < value <= MAX_TIME_LIMIT_S:
        raise ConfigError(f"{name}: expected seconds, a number > 0 and <= {MAX_TIME_LIMIT_S:.0f} (a week), got {value!r}")
    return float(value)


def _raise_in_thread(thread_id: int, exception: type[BaseException] | None) -> None:
    """Schedule ``exception`` in thread ``thread_id`` (None: clear a scheduled one)."""
    target = ctypes.py_object(exception) if exception is not None else None
    ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(thread_id), target)


@contextlib.contextmanager
def wall_time_limit(seconds: float | None, on_hard_expiry: Callable[[], None] | None = None, *, grace_s: float = GRACE_S) -> Iterator[None]:
    """Run the block with a wall-time limit of ``seconds`` (None: no limit); see the module docstring.

    Raises:
        EpisodeTimeLimit: the block ran past ``seconds``.
    """
    if seconds is None:
        yield
        return
    lock = threading.RLock()  # re-entrant: the SIGALRM handler may run on the main thread while it holds the lock
    state = {"active": True, "fired": False}
    on_main = threading.current_thread() is threading.main_thread()
    thread_id = threading.get_ident()

    def soft() -> None:
        with lock:
            if state["active"] and not state["fired"]:
                state["fired"] = True
                _raise_in_thread(thread_id, EpisodeTimeLimit)

    def alarm(_signum, _frame) -> None:
        with lock:
            if not state["active"]:
                return
            state["fired"] = True
        raise EpisodeTimeLimit(f"ran past its wall-time limit of {seconds:g} s")

    def hard() -> None:
        with lock:
            if not state["active"]:
                return
        if on_hard_expiry is not None:
            on_hard_expiry()

    watchdog = threading.Timer(seconds + grace_s, hard)
    watchdog.daemon = True
    previous = None
    timer = None
    if on_main:
        previous = signal.signal(signal.SIGALRM, alarm)
        signal.setitimer(signal.ITIMER_REAL, seconds)
    else:
        timer = threading.Timer(seconds, soft)
        timer.daemon = True
        timer.start()
    watchdog.start()
    try:
        yield
    finally:
        # The hard stage and the alarm are disarmed first, so nothing of this episode can fire later,
        # even if a pending alarm raises inside this block (the episode then counts as timed out).
        watchdog.cancel()
        if on_main:
            signal.setitimer(signal.ITIMER_REAL, 0)
        with lock:
            state["active"] = False
            fired = state["fired"]
        if on_main:
            signal.signal(signal.SIGALRM, previous if previous is not None else signal.SIG_DFL)
        else:
            timer.cancel()
            if fired:
                _raise_in_thread(thread_id, None)  # not raised yet: it is raised here instead, once
    if fired:
        # Reached when the block ended on its own (or swallowed the exception) after the limit passed.
        raise EpisodeTimeLimit(f"ran past its wall-time limit of {seconds:g} s")
