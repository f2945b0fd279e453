"""Where sweep episodes run: in this process, on a local process pool, on Dask or on Ray.

Every executor maps :func:`furuta_bench.sweeps.work.execute` over tasks and yields
``(task, outcome)`` pairs in completion order (the engine puts them back in definition order), where
``outcome`` is an :class:`~furuta_bench.sweeps.work.Outcome` or a :class:`WorkerCrash`: the worker
process died while running the task (``os._exit``, a segfault, the OOM killer) on its first try
and on its one retry. A crash is never blamed on a task that was merely queued:

* ``processes``: at most two tasks per worker are in flight (one running, one queued, so a
  worker never waits for the client); when the pool breaks, the tasks that were in flight are
  retried one at a time, each in a fresh single-worker pool, so a repeat crash is unambiguous
  (a task that was only queued passes its retry); the other tasks go on in a new pool.
* ``dask``: the scheduler's own ``allowed-failures`` (set to 1 for a local cluster) retries a task
  whose worker died once; a second death is ``KilledWorker``.
* ``ray``: ``max_retries=1`` on the remote function; a second death is ``WorkerCrashedError``.

Workers are started with one BLAS thread each (:data:`BLAS_ENV`); the
process pool uses the ``spawn`` start method (no forked MuJoCo or BLAS state).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import socket
from collections import deque
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING
from urllib.parse import urlparse

from furuta_bench.errors import ConfigError

if TYPE_CHECKING:
    from furuta_bench.sweeps.work import Outcome, Task

# furuta_bench.sweeps.work (the runner, MuJoCo) is imported where episodes run, so that building
# the command line (add_executor_arguments reads EXECUTORS) loads no simulator.

__all__ = ["EXECUTORS", "BLAS_ENV", "WorkerCrash", "default_workers", "check_address", "run_tasks"]

EXECUTORS = ("serial", "processes", "dask", "ray")
BLAS_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
"""One BLAS thread per worker: on the 2-core machine two BLAS threads made small solves 6-15x slower
(next-wave anchors, section D)."""


@dataclasses.dataclass(frozen=True)
class WorkerCrash:
    """The worker died running this task, on its try and its retry."""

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
def _blas_environment():
    """Workers inherit one-BLAS-thread variables (set for the pool's life, then restored)."""
    saved = {name: os.environ.get(name) for name in BLAS_ENV}
    os.environ.update(BLAS_ENV)
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _serial(tasks: Sequence[Task]) -> Iterator[tuple[Task, Outcome | WorkerCrash]]:
    from furuta_bench.sweeps.work import execute

    for task in tasks:
        yield task, execute(task)


def _pool(workers: int):
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))


def _isolated(task: Task) -> Outcome | WorkerCrash:
    """The retry of a task whose pool broke: alone in a fresh worker, so a crash is its own."""
    from concurrent.futures.process import BrokenProcessPool

    from furuta_bench.sweeps.work import execute

    with _pool(1) as pool:
        try:
            return pool.submit(execute, task).result()
        except BrokenProcessPool:
            return WorkerCrash(task.index, "the worker process died running this episode, and again on its retry")


def _processes(tasks: Sequence[Task], workers: int) -> Iterator[tuple[Task, Outcome | WorkerCrash]]:
    from concurrent.futures import FIRST_COMPLETED, wait
    from concurrent.futures.process import BrokenProcessPool

    from furuta_bench.sweeps.work import execute

    queue = deque(tasks)
    with _blas_environment():
        pool = _pool(workers)
        in_flight: dict = {}
        try:
            while queue or in_flight:
                while queue and len(in_flight) < 2 * workers:
                    task = queue.popleft()
                    in_flight[pool.submit(execute, task)] = task
                done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
                suspects = []
                for future in done:
                    task = in_flight.pop(future)
                    try:
                        yield task, future.result()
                    except BrokenProcessPool:
                        suspects.append(task)
                if not suspects:
                    continue
                # The pool is broken: every task still in flight was running or queued when it broke.
                for future, task in in_flight.items():
                    try:
                        yield task, future.result()
                    except BrokenProcessPool:
                        suspects.append(task)
                in_flight.clear()
                pool.shutdown(wait=True, cancel_futures=True)
                for task in sorted(suspects, key=lambda t: t.index):
                    yield task, _isolated(task)
                pool = _pool(workers)
        finally:
            for future in in_flight:
                future.cancel()
            pool.shutdown(wait=True, cancel_futures=True)


def _dask(tasks: Sequence[Task], workers: int, address: str | None) -> Iterator[tuple[Task, Outcome | WorkerCrash]]:
    try:
        import dask
        from distributed import Client, KilledWorker, LocalCluster, as_completed
    except ImportError:
        raise ConfigError("--executor dask: needs the optional extra: pip install 'furuta-bench[sweeps]' (dask[distributed])") from None
    from furuta_bench.sweeps.work import execute

    with contextlib.ExitStack() as stack:
        if address is None:
            stack.enter_context(dask.config.set({"distributed.scheduler.allowed-failures": 1, "distributed.worker.daemon": False}))
            cluster = stack.enter_context(
                LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=None,
                    env=dict(BLAS_ENV),
                    silence_logs=40,
                )
            )
            client = stack.enter_context(Client(cluster))
        else:
            client = stack.enter_context(Client(address, timeout="5s"))
        futures = {client.submit(execute, task, pure=False, key=f"furuta-episode-{task.index}-{task.episode.key[:16]}"): task for task in tasks}
        try:
            for future in as_completed(futures):
                task = futures[future]
                try:
                    yield task, future.result()
                except KilledWorker as error:
                    yield task, WorkerCrash(task.index, f"the dask worker died running this episode, and again on its retry ({error})")
        finally:
            client.cancel(list(futures))


def _ray(tasks: Sequence[Task], workers: int, address: str | None) -> Iterator[tuple[Task, Outcome | WorkerCrash]]:
    try:
        import ray
        from ray.exceptions import WorkerCrashedError
    except ImportError:
        raise ConfigError("--executor ray: needs the optional extra: pip install 'furuta-bench[sweeps]' (ray)") from None
    from furuta_bench.sweeps.work import execute

    started = not ray.is_initialized()
    if started:
        if address is not None:
            ray.init(address=address, runtime_env={"env_vars": dict(BLAS_ENV)}, log_to_driver=False)
        else:
            # No runtime_env here: it starts Ray's runtime-environment agent (seconds); the workers
            # pin BLAS to one thread themselves (work._pin_blas).
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False, _node_ip_address="127.0.0.1", configure_logging=False)
    try:
        remote = ray.remote(num_cpus=1, max_retries=1)(execute)
        pending = {remote.remote(task): task for task in tasks}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            task = pending.pop(ready[0])
            try:
                yield task, ray.get(ready[0])
            except WorkerCrashedError as error:
                yield task, WorkerCrash(task.index, f"the ray worker died running this episode, and again on its retry ({type(error).__name__})")
    finally:
        for ref in list(locals().get("pending", {})):
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def _require(executor: str) -> None:
    import importlib.util

    module = "distributed" if executor == "dask" else "ray"
    if importlib.util.find_spec(module) is None:
        raise ConfigError(f"--executor {executor}: {module} is not installed; pip install 'furuta-bench[sweeps]'")


def run_tasks(
    tasks: Sequence[Task], executor: str = "processes", workers: int | None = None, address: str | None = None
) -> Iterator[tuple[Task, Outcome | WorkerCrash]]:
    """Yield ``(task, outcome)`` for every task, in completion order, on the named executor."""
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
    if executor == "serial":
        return _serial(tasks)
    if executor == "processes":
        return _processes(tasks, workers)
    if executor == "dask":
        return _dask(tasks, workers, address)
    return _ray(tasks, workers, address)
