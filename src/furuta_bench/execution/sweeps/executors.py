"""Where sweep episodes run: in this process, on a local process pool, on Dask or on Ray.

Every executor maps :func:`furuta_bench.execution.sweeps.work.execute` over tasks and yields
``(task, outcome)`` pairs in completion order (the engine puts them back in definition order), where
``outcome`` is an :class:`~furuta_bench.execution.sweeps.work.Outcome` or a :class:`WorkerCrash`: the worker
process died while running the task (``os._exit``, a segfault, the OOM killer) on its first try
and on its one retry. A crash is never blamed on a task that was merely queued:

* ``processes``: tasks travel in chunks of up to :data:`MAX_CHUNK` episodes per message
  (:func:`chunk_size`: smaller near the end, so no worker idles while another finishes a long
  chunk; one episode per message once a worker has crashed), at most two chunks per worker in
  flight (one running, one queued, so a worker never waits for the client). When the pool
  breaks, every task of the chunks that were in flight is retried in a new pool one at a time,
  the only task in the pool while it runs, so a repeat crash is unambiguous (a task that was
  only queued, or that shared a chunk with the crashing one, passes its retry); a retry that
  breaks the pool again is ``worker_crash`` and the next one gets a new pool. Then the other
  tasks go on in that pool.
* ``dask``: the same chunks (:func:`chunks_of`), at most two per worker thread in flight. The
  scheduler (``allowed-failures`` set to 1 for a local cluster) retries a chunk whose worker died
  once; a second death is ``KilledWorker``, which the scheduler gives every task that was on the
  dead worker, queued ones too. So each task of such a chunk is run again alone, when nothing else
  is in flight; a task alone that dies twice is ``worker_crash``.
* ``ray``: the same chunks, all submitted at once (Ray's queued tasks wait in the raylet, not in
  a worker, so a death is blamed on the running task only). ``max_retries=1`` retries a chunk whose
  worker died; a second death (``WorkerCrashedError``) sends each of its tasks again alone, and a
  task alone that dies twice is ``worker_crash``.
  Chunks divide the executors' per-task cost (scheduling, the worker's bookkeeping) by their
  size. Dask's local cluster runs without the workers' profiler and with slow monitors
  (:data:`DASK_LOCAL_CONFIG`: a default worker spends ~7 % more CPU on an episode).

Every episode runs under its wall-time limit (:mod:`furuta_bench.core.time_limit`; the task's
``limit_s``). Past it the worker stops the episode itself (an ``Outcome`` marked ``timed_out``);
one still running ``GRACE_S`` later is ended with its process, after reporting its task (on a
queue to the process pool's client; in a temporary folder the client reads, for a local Dask or
Ray cluster): that episode is a :class:`WorkerTimeout` and is not retried again (the scheduler of
Dask or Ray may already have retried it once), while the other tasks it took down go again as
after a crash. A remote cluster's worker has no such channel: its death is handled as a crash.

Workers are started in the pinned numeric environment (:mod:`furuta_bench.core.numeric_env`: one
OpenBLAS kernel family and thread, numpy's baseline loops, libm's FMA variant), so a pool gives the
bits of one process; the process pool uses the ``spawn`` start method (no forked MuJoCo or BLAS state).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import pathlib
import socket
import sys
import tempfile
import time
from collections import deque
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING
from urllib.parse import urlparse

from furuta_bench.core.errors import ConfigError

if TYPE_CHECKING:
    from furuta_bench.execution.sweeps.work import Outcome, Task

# furuta_bench.execution.sweeps.work (the runner, MuJoCo) is imported where episodes run, so that building
# the command line (execution.arguments.add_executor_arguments reads EXECUTORS) loads no simulator.

__all__ = [
    "EXECUTORS",
    "DASK_LOCAL_CONFIG",
    "MAX_CHUNK",
    "START_UP_FAILURE",
    "local_dask_cluster",
    "start_local_ray",
    "stop_local_ray",
    "WorkerCrash",
    "WorkerTimeout",
    "default_workers",
    "check_address",
    "check_executor",
    "chunk_size",
    "chunks_of",
    "run_tasks",
]

EXECUTORS = ("serial", "processes", "dask", "ray")
MAX_CHUNK = 4
"""Most episodes in one message to a worker (process pool, Dask, Ray): a 10 s episode returns ~110 kB, whose pickling and
pipe transfer cost the pool's client ~0.3 ms one at a time and ~0.07 ms in chunks of 4; on Dask, 4
episodes as 4 tasks cost a median 1.05x the CPU (client, scheduler, worker) of one task of 4
(``benchmarks/test_dask_worker_cost.py``; both measured on the 2-core machine); more would only
unbalance the end of a sweep."""


DASK_LOCAL_CONFIG = {
    "distributed.scheduler.allowed-failures": 1,
    "distributed.worker.daemon": False,
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}
"""Dask settings of the local cluster: one retry of a task whose worker died; and no statistical
profiler (it samples each task thread's stack every 10 ms, for the dashboard a sweep does not
use), event-loop tick, system and memory monitors at 1-5 s instead of 20-500 ms. Measured
(``benchmarks/test_dask_worker_cost.py``, 40 back-to-back pairs on the 2-core machine): a default
worker spends a median 1.07x the CPU of a worker with these settings on a 10 s LQR episode (min
0.83x, p99 1.62x: this VM's noise). A cluster given by ``--address`` keeps its own settings (its
workers can be started with ``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False``)."""


@dataclasses.dataclass(frozen=True)
class WorkerCrash:
    """The worker died running this task, on its try and its retry."""

    index: int
    detail: str


@dataclasses.dataclass(frozen=True)
class WorkerTimeout:
    """The task ran past its wall-time limit and did not stop: its pool worker was ended
    (:func:`furuta_bench.execution.sweeps.work.execute`'s hard stop). Not retried."""

    index: int
    detail: str


def default_workers() -> int:
    """All the cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def check_address(address: str, executor: str, timeout_s: float = 3.0) -> None:
    """A cluster address must answer within ``timeout_s`` (a clear ConfigError, never a hang)."""
    parsed = urlparse(address if "://" in address else f"tcp://{address}")
    if not parsed.hostname or not parsed.port:
        raise ConfigError(f"--address {address!r}: expected HOST:PORT (e.g. tcp://127.0.0.1:8786 for dask, 127.0.0.1:6379 for ray)")
    try:
        with socket.create_connection((parsed.hostname, parsed.port), timeout=timeout_s):
            pass
    except OSError as error:
        raise ConfigError(f"--address {address}: no {executor} cluster answers there ({error.strerror or error})") from None


@contextlib.contextmanager
def _pinned_environment():
    """Workers started meanwhile inherit the pinned numeric environment (this process's environment is
    put back afterwards). One BLAS thread also matters for speed: on the 2-core machine two BLAS threads
    made small solves 6-15x slower (next-wave anchors, section D)."""
    from furuta_bench.core import numeric_env

    saved = dict(os.environ)
    pinned = numeric_env.pinned_environ(saved)
    for name in [n for n in saved if n not in pinned]:
        del os.environ[name]
    os.environ.update(pinned)
    try:
        yield
    finally:
        for name in [n for n in os.environ if n not in saved]:
            del os.environ[name]
        os.environ.update(saved)


def _serial(tasks: Sequence[Task]) -> Iterator[tuple[Task, Outcome | WorkerCrash]]:
    from furuta_bench.execution.sweeps.work import execute

    for task in tasks:
        yield task, execute(task)


def _die_with_parent() -> None:
    """Linux: the kernel kills this worker when its client dies, even by SIGKILL (``PR_SET_PDEATHSIG``),
    so no worker is left running, or blocked on a pipe, after its client is gone."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes
    import signal

    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        return
    if os.getppid() == 1:  # the client died before the call: the signal would never come
        os._exit(1)


def _count_started(started, timeouts) -> None:
    """Pool initializer: count a worker that got through its start-up (spawn's re-import of the main
    module), and give it the queue where a hard time limit reports its task."""
    _die_with_parent()
    from furuta_bench.execution.sweeps.work import report_timeouts_to

    report_timeouts_to(timeouts)
    with started.get_lock():
        started.value += 1


def _pool(workers: int, started, timeouts):
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    context = multiprocessing.get_context("spawn")
    return ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_count_started, initargs=(started, timeouts))


def _timed_out(timeouts, seen: set[int]) -> set[int]:
    """``seen`` plus the task indices the pool's workers reported as stopped by their hard time limit."""
    while not timeouts.empty():
        seen.add(timeouts.get())
    return seen


START_UP_FAILURE = (
    "the process pool's workers died while starting, before any episode ran: a script that starts a sweep "
    "needs `if __name__ == '__main__':` around it (spawn re-imports the main module in every worker)"
)


def _check_started(started) -> None:
    """A pool that broke before any worker finished starting cannot run anything: stop with the reason
    (retrying would only start the same failing workers again)."""
    if started.value == 0:
        raise ConfigError(START_UP_FAILURE)


def chunk_size(remaining: int, workers: int, *, crashed: bool = False) -> int:
    """Episodes in the next message: up to :data:`MAX_CHUNK` while at least four chunks per worker
    remain, fewer towards the end, one after a crash (each crash re-runs its chunk's tasks)."""
    if crashed:
        return 1
    return max(1, min(MAX_CHUNK, remaining // (4 * workers)))


def _processes(tasks: Sequence[Task], workers: int) -> Iterator[tuple[Task, Outcome | WorkerCrash]]:
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, wait
    from concurrent.futures.process import BrokenProcessPool

    from furuta_bench.execution.sweeps.work import execute, execute_chunk

    context = multiprocessing.get_context("spawn")
    started, timeouts = context.Value("i", 0), context.SimpleQueue()
    stopped: set[int] = set()  # indices of tasks whose worker was ended by their hard time limit
    queue = deque(tasks)
    retries: deque = deque()  # tasks whose pool broke: run one at a time, each alone in the pool
    crashed = False
    with _pinned_environment():
        pool = _pool(workers, started, timeouts)
        in_flight: dict = {}
        try:
            while queue or retries or in_flight:
                if retries:
                    task = retries.popleft()
                    try:
                        outcome = pool.submit(execute, task, True).result()
                    except BrokenProcessPool:
                        outcome = _lost(task, _timed_out(timeouts, stopped), "the worker process died running this episode, and again on its retry")
                        pool.shutdown(wait=True, cancel_futures=True)
                        pool = _pool(workers, started, timeouts)
                    yield task, outcome
                    continue
                while queue and len(in_flight) < 2 * workers:
                    chunk = tuple(queue.popleft() for _ in range(min(len(queue), chunk_size(len(queue), workers, crashed=crashed))))
                    in_flight[pool.submit(execute_chunk, chunk, True)] = chunk
                done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
                suspects: list[Task] = []
                finished: list[tuple[Task, Outcome]] = []
                for future in done:
                    chunk = in_flight.pop(future)
                    try:
                        finished += zip(chunk, future.result())
                    except BrokenProcessPool:
                        suspects += chunk
                if suspects:
                    _check_started(started)
                    # The pool is broken: every chunk still in flight was running or queued when it broke.
                    for future, chunk in in_flight.items():
                        try:
                            finished += zip(chunk, future.result())
                        except BrokenProcessPool:
                            suspects += chunk
                    in_flight.clear()
                    crashed = True
                    pool.shutdown(wait=True, cancel_futures=True)
                    # A task whose worker its own time limit ended is a worker_timeout, never retried (it
                    # would only wait as long again); the others of the broken pool go again, one at a time.
                    _timed_out(timeouts, stopped)
                    for task in suspects:
                        if task.index in stopped:
                            finished.append((task, _lost(task, stopped, "")))
                    retries.extend(sorted((t for t in suspects if t.index not in stopped), key=lambda t: t.index))
                    pool = _pool(workers, started, timeouts)
                yield from finished
        finally:
            for future in in_flight:
                future.cancel()
            pool.shutdown(wait=True, cancel_futures=True)


def _lost(task: Task, stopped: set[int], crash_detail: str) -> WorkerCrash | WorkerTimeout:
    """The outcome of a task whose worker process died: a timeout when its own time limit ended it, else a crash."""
    if task.index in stopped:
        return WorkerTimeout(
            task.index,
            f"the episode ran past its wall-time limit of {task.limit_s:g} s and did not stop; its worker process was ended "
            "(machine-dependent: a later run tries it again)",
        )
    return WorkerCrash(task.index, crash_detail)


def chunks_of(tasks: Sequence[Task], workers: int) -> list[tuple[Task, ...]]:
    """The tasks cut into messages of :func:`chunk_size` episodes, in order (the cluster executors
    submit them all at once)."""
    queue, chunks = deque(tasks), []
    while queue:
        chunks.append(tuple(queue.popleft() for _ in range(min(len(queue), chunk_size(len(queue), workers)))))
    return chunks


@contextlib.contextmanager
def _local_timeout_reports(tasks: Sequence[Task], local: bool) -> Iterator[tuple[Sequence[Task], pathlib.Path | None]]:
    """The tasks and, for a local cluster, a temporary folder where a worker's hard time limit leaves
    its task's index (``Task.timeout_reports``), removed afterwards; a remote cluster gets none."""
    if not local:
        yield tasks, None
        return
    with tempfile.TemporaryDirectory(prefix="furuta-timeouts-") as folder:
        yield [dataclasses.replace(task, timeout_reports=folder) for task in tasks], pathlib.Path(folder)


def _reported(folder: pathlib.Path | None, task: Task) -> bool:
    """Whether the task's worker was ended by the task's own hard time limit (a local cluster's report)."""
    return folder is not None and (folder / str(task.index)).exists()


def _chunk_key(chunk: tuple[Task, ...], attempt: str) -> str:
    return f"furuta-episodes-{attempt}-{chunk[0].index}-{len(chunk)}-{chunk[0].episode.key[:16]}"


DASK_STALL_S = 60.0
"""How long a Dask wait may go on with no worker in the cluster before the sweep stops with the reason
(a local cluster that lost its workers under load hung forever on a result before)."""
_POLL_S = 2.0
"""How often a bounded wait looks at the cluster (s)."""


def _wait_while_workers(poll, has_workers, stall_s: float, stalled: str):
    """``poll()`` (waits up to :data:`_POLL_S`, returns a result or None) until it returns one; when
    ``has_workers()`` stays false for ``stall_s`` seconds, a ConfigError with ``stalled`` (never a hang)."""
    stalled_since = None
    while True:
        result = poll()
        if result is not None:
            return result
        if has_workers():
            stalled_since = None
            continue
        now = time.monotonic()
        stalled_since = stalled_since if stalled_since is not None else now
        if now - stalled_since >= stall_s:
            raise ConfigError(stalled)


def _bounded_wait(client, futures: list, what: str) -> set:
    """The futures of ``futures`` done so far, waiting until at least one is; a cluster with no worker
    for :data:`DASK_STALL_S` ends the wait with a ConfigError naming what it waited for."""
    from distributed import wait as wait_for

    def poll():
        try:
            return wait_for(futures, timeout=_POLL_S, return_when="FIRST_COMPLETED")[0]
        except TimeoutError:
            return None

    def has_workers() -> bool:
        return client.status == "running" and bool(client.scheduler_info(n_workers=-1).get("workers"))

    stalled = f"--executor dask: no worker left in the cluster for {DASK_STALL_S:.0f} s while waiting for {what}"
    return _wait_while_workers(poll, has_workers, DASK_STALL_S, stalled)


def _dask(tasks: Sequence[Task], workers: int, address: str | None) -> Iterator[tuple[Task, Outcome | WorkerCrash]]:
    try:
        from distributed import Client, KilledWorker
    except ImportError:
        raise ConfigError("--executor dask: needs the optional extra: pip install 'furuta-bench[sweeps]' (dask[distributed])") from None
    from furuta_bench.execution.sweeps.work import execute_chunk

    with contextlib.ExitStack() as stack:
        tasks, reports = stack.enter_context(_local_timeout_reports(tasks, address is None))
        if address is None:
            client = stack.enter_context(Client(stack.enter_context(local_dask_cluster(workers))))
        else:
            client = stack.enter_context(Client(address, timeout="5s"))
        threads = workers if address is None else max(1, sum(client.nthreads().values()))
        queue = deque(chunks_of(tasks, workers if address is None else threads))
        suspects: deque = deque()  # tasks of chunks whose worker died: each goes again alone in an idle cluster
        in_flight: dict = {}
        try:
            while queue or suspects or in_flight:
                if suspects and not in_flight:
                    task = suspects.popleft()
                    alone = client.submit(execute_chunk, (task,), True, pure=False, key=_chunk_key((task,), "alone"))
                    try:
                        _bounded_wait(client, [alone], f"episode {task.index} ({task.episode.directory_name}) alone")
                        yield task, alone.result()[0]
                    except KilledWorker as error:
                        crash = f"the dask worker died running this episode alone, and again on its retry ({error})"
                        yield task, _lost(task, {task.index} if _reported(reports, task) else set(), crash)
                    continue
                while queue and not suspects and len(in_flight) < 2 * threads:
                    chunk = queue.popleft()
                    in_flight[client.submit(execute_chunk, chunk, True, pure=False, key=_chunk_key(chunk, "first"))] = chunk
                done = _bounded_wait(client, list(in_flight), f"{len(in_flight)} chunk(s) of episodes")
                for future in done:
                    chunk = in_flight.pop(future)
                    try:
                        outcomes = future.result()
                    except KilledWorker:
                        # The scheduler blames every task on a dead worker, queued ones too: which one
                        # killed it is settled by running each of them alone (no other task in flight),
                        # unless its own time limit reported ending it (a worker_timeout, not retried).
                        stopped = {t.index for t in chunk if _reported(reports, t)}
                        yield from ((t, _lost(t, stopped, "")) for t in chunk if t.index in stopped)
                        suspects.extend(t for t in chunk if t.index not in stopped)
                        continue
                    yield from zip(chunk, outcomes)
        finally:
            client.cancel(list(in_flight))


@contextlib.contextmanager
def local_dask_cluster(workers: int):
    """The Dask ``LocalCluster`` a sweep without ``--address`` starts: ``workers`` single-threaded worker
    processes on loopback, one BLAS thread each, :data:`DASK_LOCAL_CONFIG` for its whole life."""
    import dask
    from distributed import LocalCluster

    from furuta_bench.core import numeric_env

    with dask.config.set(DASK_LOCAL_CONFIG):
        with _pinned_environment():  # the nannies and their workers start pinned
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                env=numeric_env.pinned_variables(),
                silence_logs=40,
            )
        with cluster:
            yield cluster


def start_local_ray(workers: int) -> None:
    """The local Ray a sweep without ``--address`` starts (``ray.init`` with ``workers`` CPUs on loopback),
    with a reaper that ends Ray's processes when this one dies (:func:`_reap_with_this_process`)."""
    import ray

    # No runtime_env here: it starts Ray's runtime-environment agent (seconds); the local raylet and its
    # workers inherit the pinned environment from this process instead.
    with _pinned_environment():
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False, _node_ip_address="127.0.0.1", configure_logging=False)
    _reap_with_this_process(_descendants(os.getpid()))


@contextlib.contextmanager
def _keeping_sigterm():
    """Put back this process's SIGTERM handler after the block: ``ray.init`` installs one that exits at
    once (exit 1, no tables), where the command's own handler stops it cleanly like Ctrl-C (exit 130)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGTERM)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)


_REAPER = """
import os, signal, sys
sys.stdin.buffer.read()
for item in sys.argv[1:]:
    pid, start = map(int, item.split(":"))
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as stat:
            if int(stat.read().rsplit(")", 1)[1].split()[19]) == start:
                os.kill(pid, signal.SIGKILL)
    except (OSError, ValueError, IndexError):
        pass
"""
_REAPERS: list = []


def _start_time(pid: int) -> int | None:
    """The process's start time in clock ticks since boot (``/proc/PID/stat`` field 22), None when it is gone."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as stat:
            return int(stat.read().rsplit(")", 1)[1].split()[19])
    except (OSError, ValueError, IndexError):
        return None


def _descendants(pid: int) -> list[int]:
    """Every living descendant of ``pid`` (Linux ``/proc``; [] elsewhere)."""
    if not os.path.isdir("/proc"):
        return []
    parents: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat", encoding="ascii") as stat:
                    fields = stat.read().rsplit(")", 1)[1].split()
            except (OSError, IndexError):
                continue
            if fields[0] != "Z":
                parents.setdefault(int(fields[1]), []).append(int(entry))
    found, frontier = [], [pid]
    while frontier:
        for child in parents.get(frontier.pop(), []):
            found.append(child)
            frontier.append(child)
    return found


def _reap_with_this_process(pids: Sequence[int]) -> None:
    """Start a small process that waits for this one to end (the end of its stdin pipe, which only this
    process holds) and then kills ``pids``, each only if it is still the same process (same start time).

    The local Ray's raylet and GCS die with their driver, but its dashboard and runtime-environment agents
    outlived a SIGKILLed client by 40 s to 2 min (measured here); the reaper ends them at once."""
    records = [f"{pid}:{start}" for pid in pids if (start := _start_time(pid)) is not None]
    if not records:
        return
    import subprocess

    reaper = subprocess.Popen(
        [sys.executable, "-I", "-c", _REAPER, *records],
        stdin=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    _REAPERS.append(reaper)  # its stdin stays open until this process ends or stop_local_ray closes it


def stop_local_ray() -> None:
    """``ray.shutdown()`` and the end of the reapers :func:`start_local_ray` started (they kill what is left)."""
    import ray

    ray.shutdown()
    while _REAPERS:
        reaper = _REAPERS.pop()
        reaper.stdin.close()
        reaper.wait(timeout=30)


RAY_STALL_S = 60.0
"""How long a Ray wait may go on with no CPU left in the cluster before the sweep stops with the reason."""


def _ray_bounded_wait(refs: list, what: str) -> list:
    """At least one finished ref of ``refs``; a cluster with no live node with a CPU for :data:`RAY_STALL_S`
    ends the wait with a ConfigError naming what it waited for."""
    import ray

    def poll():
        return ray.wait(refs, num_returns=1, timeout=_POLL_S)[0] or None

    def has_workers() -> bool:
        return any(node.get("Alive") and node.get("Resources", {}).get("CPU", 0) > 0 for node in ray.nodes())

    stalled = f"--executor ray: no node with a CPU left in the cluster for {RAY_STALL_S:.0f} s while waiting for {what}"
    return _wait_while_workers(poll, has_workers, RAY_STALL_S, stalled)


def _ray(tasks: Sequence[Task], workers: int, address: str | None) -> Iterator[tuple[Task, Outcome | WorkerCrash]]:
    try:
        import ray
        from ray.exceptions import WorkerCrashedError
    except ImportError:
        raise ConfigError("--executor ray: needs the optional extra: pip install 'furuta-bench[sweeps]' (ray)") from None
    from furuta_bench.execution.sweeps.work import execute_chunk

    started = not ray.is_initialized()
    if started:
        with _keeping_sigterm():
            if address is not None:
                from furuta_bench.core import numeric_env

                # Ray starts its workers with these variables: a remote worker runs pinned where the pin applies.
                ray.init(address=address, runtime_env={"env_vars": numeric_env.pinned_variables()}, log_to_driver=False)
            else:
                start_local_ray(workers)
    pending: dict = {}
    reports_context = _local_timeout_reports(tasks, address is None)
    tasks, reports = reports_context.__enter__()
    try:
        remote = ray.remote(num_cpus=1, max_retries=1)(execute_chunk)
        slots = workers if address is None else max(1, int(ray.cluster_resources().get("CPU", 1)))
        pending = {remote.remote(chunk, True): chunk for chunk in chunks_of(tasks, slots)}
        while pending:
            ready = _ray_bounded_wait(list(pending), f"{len(pending)} chunk(s) of episodes")
            chunk = pending.pop(ready[0])
            try:
                outcomes = ray.get(ready[0])
            except WorkerCrashedError as error:
                stopped = {t.index for t in chunk if _reported(reports, t)}
                yield from ((t, _lost(t, stopped, "")) for t in chunk if t.index in stopped)
                chunk = tuple(t for t in chunk if t.index not in stopped)
                if not chunk:
                    continue
                if len(chunk) == 1:
                    yield (
                        chunk[0],
                        WorkerCrash(chunk[0].index, f"the ray worker died running this episode, and again on its retry ({type(error).__name__})"),
                    )
                else:  # each of the chunk's tasks goes again alone
                    pending.update({remote.remote((task,), True): (task,) for task in chunk})
                continue
            yield from zip(chunk, outcomes)
    finally:
        for ref in list(pending):
            ray.cancel(ref, force=True)
        if started and address is None:
            stop_local_ray()
        elif started:
            ray.shutdown()
        reports_context.__exit__(None, None, None)


def _require(executor: str) -> None:
    import importlib.util

    module = "distributed" if executor == "dask" else "ray"
    if importlib.util.find_spec(module) is None:
        raise ConfigError(f"--executor {executor}: {module} is not installed; pip install 'furuta-bench[sweeps]'")


def check_executor(executor: str, workers: int | None, address: str | None) -> int:
    """The worker count to use (all cores for None), or a ConfigError naming what is wrong: the
    executor, the worker count, an address for a local executor, a missing extra, or an address
    that does not answer. Run before anything is written (a rejected command changes nothing)."""
    if executor not in EXECUTORS:
        raise ConfigError(f"--executor: expected one of {', '.join(EXECUTORS)}, got {executor!r}")
    workers = default_workers() if workers is None else workers
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"--workers: expected a whole number >= 1, got {workers!r}")
    if address is not None and executor not in ("dask", "ray"):
        raise ConfigError(f"--address: only for --executor dask or ray, not {executor}")
    if executor in ("dask", "ray"):
        _require(executor)
        if address is not None:
            check_address(address, executor)
    return workers


def run_tasks(
    tasks: Sequence[Task], executor: str = "processes", workers: int | None = None, address: str | None = None
) -> Iterator[tuple[Task, Outcome | WorkerCrash]]:
    """Yield ``(task, outcome)`` for every task, in completion order, on the named executor."""
    workers = check_executor(executor, workers, address)
    if executor == "serial":
        return _serial(tasks)
    if executor == "processes":
        return _processes(tasks, workers)
    if executor == "dask":
        return _dask(tasks, workers, address)
    return _ray(tasks, workers, address)
