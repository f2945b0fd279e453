"""One unit of sweep work: an episode (plus optional signal perturbations) and the worker function.

The worker function :func:`execute` is what every executor ships to its workers: it resolves the
controller by name (a file controller's source hash must match the client's), runs the episode
through :func:`furuta_bench.execution.suite.run_episode` into a private temporary folder and returns the
folder's files as bytes. The client alone writes result folders (:mod:`furuta_bench.execution.sweeps.engine`),
so a worker on another machine needs no shared disk and two workers never write the same folder.
:func:`execute_chunk` runs several tasks in one message (the process pool's unit of work). The
temporary folder is on a RAM-backed file system where there is one (``/dev/shm``), so the
worker's scratch copy costs no disk writes or fsyncs (its bytes are the same on any file system).

Signal perturbations (RealAIGym's velocity-noise, torque-noise and torque-response criteria,
issue 13) are applied by :class:`PerturbedController` between the sensor and the controller and
between the controller and the amplifier, because the scenario has no such knobs yet:

* velocity noise: ``y[2:] += N(0, velocity_noise_std^2)`` on the measured velocities;
* voltage noise: ``u += N(0, voltage_noise_std^2)`` on the command (the amplifier then clamps);
* actuator response: ``V_k = V_{k-1} + k_resp (u_k - V_{k-1})`` (first-order law, ``V_{-1} = 0``).

The noise streams are seeded from the episode's seed, so the same episode gives the same
result on any worker. The perturbation is part of the episode's key (and folder name).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
import os
import pathlib
import platform
import socket
import tempfile
import traceback
from collections.abc import Mapping

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.time_limit import EpisodeTimeLimit, default_time_limit, wall_time_limit
from furuta_bench.execution.results import run_key
from furuta_bench.execution.suite import Episode

__all__ = [
    "SignalPerturbation",
    "SweepEpisode",
    "PerturbedController",
    "perturbed_factory",
    "Task",
    "Outcome",
    "execute",
    "execute_chunk",
    "worker_environment",
    "report_timeouts_to",
    "TIMED_OUT_EXIT",
]


@dataclasses.dataclass(frozen=True)
class SignalPerturbation:
    """Measurement and actuation perturbations applied around the controller (see the module docstring)."""

    velocity_noise_std: float = 0.0
    """rad/s, added to every measured velocity (``y[2:]``)."""
    voltage_noise_std: float = 0.0
    """V, added to the command before the amplifier's clamp."""
    actuator_response: float = 1.0
    """k_resp of ``V_k = V_{k-1} + k_resp (u_k - V_{k-1})``; 1 is the ideal amplifier."""

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ConfigError(f"perturbation.{field.name}: expected a finite number >= 0, got {value!r}")
        if not 0.0 < self.actuator_response <= 2.0:
            raise ConfigError(f"perturbation.actuator_response: expected a number in (0, 2], got {self.actuator_response!r}")

    @property
    def nominal(self) -> bool:
        return self == SignalPerturbation()

    def changed(self) -> dict[str, float]:
        """The fields that differ from the nominal (for keys and tables)."""
        nominal = SignalPerturbation()
        return {f.name: float(getattr(self, f.name)) for f in dataclasses.fields(self) if getattr(self, f.name) != getattr(nominal, f.name)}


@dataclasses.dataclass(frozen=True)
class SweepEpisode(Episode):
    """A suite :class:`~furuta_bench.execution.suite.Episode` plus a :class:`SignalPerturbation`.

    With the nominal perturbation the key and folder are the suite's own, so a sweep and a suite
    share results; a perturbed episode's key also holds the perturbation.
    """

    perturbation: SignalPerturbation = SignalPerturbation()

    @functools.cached_property
    def key(self) -> str:
        options = self.key_options()
        if not self.perturbation.nominal:
            options["__perturbation__"] = self.perturbation.changed()
        return run_key(self.scenario.spec_hash(), self.controller, options, self.seed)


class PerturbedController:
    """Wraps a controller: noise on the measured velocities, noise and a first-order lag on its command."""

    def __init__(self, inner, perturbation: SignalPerturbation, seed: int, n_inputs: int) -> None:
        import numpy as np

        self._np = np
        self.inner, self.perturbation, self.seed, self.n_inputs = inner, perturbation, seed, n_inputs
        if hasattr(inner, "internals"):
            self.internals = inner.internals
        self._restart()

    def _restart(self) -> None:
        # Two independent streams, fixed by the episode's seed (never by the worker).
        sensor_seq, command_seq = self._np.random.SeedSequence([self.seed, 0x5E15]).spawn(2)
        self._sensor_rng = self._np.random.default_rng(sensor_seq)
        self._command_rng = self._np.random.default_rng(command_seq)
        self._previous = 0.0 if self.n_inputs == 1 else self._np.zeros(self.n_inputs)

    def reset(self) -> None:
        self.inner.reset()
        self._restart()

    def step(self, y, t: float):
        p = self.perturbation
        if p.velocity_noise_std > 0.0:
            y = self._np.array(y, dtype=float, copy=True)
            y[2:] += self._sensor_rng.normal(0.0, p.velocity_noise_std, size=y[2:].shape)
        u = self.inner.step(y, t)
        if p.voltage_noise_std == 0.0 and p.actuator_response == 1.0:
            return u
        from furuta_bench.sim.runner import command_error

        if command_error(u, self.n_inputs) is not None:
            return u  # the runner records the controller's own fault
        if p.voltage_noise_std > 0.0:
            noise = self._command_rng.normal(0.0, p.voltage_noise_std, size=None if self.n_inputs == 1 else self.n_inputs)
            u = (float(u) if self.n_inputs == 1 else self._np.asarray(u, dtype=float)) + noise
        if p.actuator_response != 1.0:
            u = self._previous + p.actuator_response * (u - self._previous)
            self._previous = u
        return float(u) if self.n_inputs == 1 else self._np.asarray(u, dtype=float)


def perturbed_factory(factory, perturbation: SignalPerturbation, seed: int):
    """``factory`` with every controller it builds wrapped in :class:`PerturbedController` (the identity when nominal)."""
    if perturbation.nominal:
        return factory

    def make(context):
        return PerturbedController(factory(context), perturbation, seed, context.n_inputs)

    make.settings_type = getattr(factory, "settings_type", None)
    return make


@dataclasses.dataclass(frozen=True)
class Task:
    """What a worker receives: the episode (pickled whole: the scenario is plain data) and output flags."""

    index: int
    episode: SweepEpisode
    plot: bool = False
    rerun: bool = False
    """Write ``run.rrd`` (the suite's recordings; sweeps leave them out)."""
    video: bool = False
    """Render ``video.mp4`` (the suite's videos; sweeps leave them out)."""
    time_limit_s: float | None = None
    """The episode's wall-time limit (:mod:`furuta_bench.core.time_limit`); None: the default for its duration."""
    timeout_reports: str | None = None
    """A folder the client reads (a local Dask or Ray cluster): where the hard stop leaves the task's index."""

    @property
    def limit_s(self) -> float:
        """The wall-time limit that applies: :attr:`time_limit_s`, else :func:`~furuta_bench.core.time_limit.default_time_limit`."""
        return self.time_limit_s if self.time_limit_s is not None else default_time_limit(self.episode.scenario.duration)


@dataclasses.dataclass(frozen=True)
class Outcome:
    """What a worker returns: the episode folder's files (name -> bytes) or an error, and its environment."""

    index: int
    files: Mapping[str, bytes] | None
    error: str | None
    worker: Mapping[str, object]
    timed_out: bool = False
    """The episode ran past its wall-time limit (``error`` says so): a ``worker_timeout``."""


TIMED_OUT_EXIT = 75
"""The exit code of a pool worker ended by an episode's hard time limit."""
_TIMEOUT_REPORTS = None
"""The process pool's queue of timed-out task indices (set by the pool's initializer, :func:`report_timeouts_to`)."""


def report_timeouts_to(queue) -> None:
    """In a pool worker: where a hard time limit reports its task's index before ending the process."""
    global _TIMEOUT_REPORTS
    _TIMEOUT_REPORTS = queue


def _hard_stop(task: Task):
    """What a worker does when an episode is still running ``GRACE_S`` after its limit: tell the
    client which task it was (the process pool's queue, or a local cluster's folder), then end the
    process, the only way to stop a call blocked in C code or a contestant that swallows the
    limit's exception. A remote Dask or Ray worker has no such channel: its death is seen as a crash."""

    def stop() -> None:
        if _TIMEOUT_REPORTS is not None:
            _TIMEOUT_REPORTS.put(task.index)
        if task.timeout_reports is not None:
            with contextlib.suppress(OSError):
                pathlib.Path(task.timeout_reports, str(task.index)).write_text(str(os.getpid()), encoding="ascii")
        os._exit(TIMED_OUT_EXIT)

    return stop


_PINNED = False
_CONTROLLERS: dict[str, object] = {}


def _pin_blas() -> None:
    """One BLAS thread in this worker even if it was started without the pin (a remote worker): the
    kernels cannot change once loaded, and the episode's record says which ran."""
    global _PINNED
    if _PINNED:
        return
    from furuta_bench.core import numeric_env

    numeric_env.limit_threads()
    _PINNED = True


def worker_environment() -> dict[str, object]:
    """Who ran an episode: host, process, Python, the versions and the numeric environment that decide its numbers."""
    from furuta_bench.core import numeric_env
    from furuta_bench.sim.trajectory import environment_metadata

    env = environment_metadata()
    env.update(
        host=socket.gethostname(), pid=os.getpid(), python=platform.python_version(), numeric_environment=numeric_env.tag(numeric_env.current())
    )
    return env


def _factory(episode: SweepEpisode):
    """The episode's controller factory, resolved once per worker process; a file controller must
    have the client's source (same sha256) or the episode is refused."""
    from furuta_bench.execution.controller_specs import resolve_controller

    spec = _CONTROLLERS.get(episode.controller)
    if spec is None:
        spec = _CONTROLLERS[episode.controller] = resolve_controller(episode.controller)
    if episode.source_sha256 and spec.source_sha256 != episode.source_sha256:
        raise ConfigError(
            f"--controller {episode.controller}: the worker's source differs from the client's (sha256 "
            f"{spec.source_sha256} != {episode.source_sha256})"
        )
    return spec.factory


_SCRATCH_ROOTS = ("/dev/shm",)
_SCRATCH_MIN_FREE = 256 << 20
"""A RAM-backed scratch folder is used only with this much room (a container's /dev/shm can be 64 MB)."""


def _scratch_root() -> str | None:
    """Where the worker writes an episode before reading its files back: a RAM-backed folder with
    room to spare, else the system's temporary folder (None)."""
    for root in _SCRATCH_ROOTS:
        try:
            stats = os.statvfs(root)
        except (OSError, AttributeError):  # no such folder; not POSIX
            continue
        if os.access(root, os.W_OK | os.X_OK) and stats.f_bavail * stats.f_frsize >= _SCRATCH_MIN_FREE:
            return root
    return None


def execute(task: Task, hard_stop: bool = False) -> Outcome:
    """Run one episode on a worker; an exception becomes the Outcome's ``error`` (a crash of the
    worker process itself is the executor's to detect).

    The whole episode (importing its controller, running it, writing its files) runs under the
    task's wall-time limit (:mod:`furuta_bench.core.time_limit`): past it the Outcome is
    ``timed_out``; ``hard_stop`` (a worker process, never the client's own) also ends the process
    when the episode has not stopped ``GRACE_S`` later.
    """
    _pin_blas()
    from furuta_bench.execution.suite import run_episode

    episode = task.episode
    try:
        with wall_time_limit(task.limit_s, _hard_stop(task) if hard_stop else None):
            with tempfile.TemporaryDirectory(prefix="furuta-sweep-", dir=_scratch_root()) as tmp:
                factory = perturbed_factory(_factory(episode), episode.perturbation, episode.seed)
                run_episode(episode, pathlib.Path(tmp), plot=task.plot, rerun=task.rerun, video=task.video, factory=factory)
                folder = pathlib.Path(tmp) / episode.directory_name
                files = {path.name: path.read_bytes() for path in sorted(folder.iterdir()) if path.is_file()}
        return Outcome(task.index, files, None, worker_environment())
    except EpisodeTimeLimit:
        detail = f"the episode ran past its wall-time limit of {task.limit_s:g} s and was stopped (machine-dependent: a later run tries it again)"
        return Outcome(task.index, None, detail, worker_environment(), timed_out=True)
    except ConfigError as error:
        return Outcome(task.index, None, str(error), worker_environment())
    except SystemExit as error:  # a controller file's top level exiting on import (the runner contains it in factory and step)
        return Outcome(task.index, None, f"importing the controller raised SystemExit({error.code!r})", worker_environment())
    except Exception as error:  # a judge-side failure: recorded, the sweep goes on
        last = traceback.extract_tb(error.__traceback__)[-1:]
        where = f" ({last[0].filename}:{last[0].lineno})" if last else ""
        return Outcome(task.index, None, f"{type(error).__name__}: {error}{where}", worker_environment())


def execute_chunk(tasks: tuple[Task, ...], hard_stop: bool = False) -> list[Outcome]:
    """:func:`execute` for each task, in order (several episodes per message to a pool worker)."""
    return [execute(task, hard_stop) for task in tasks]
