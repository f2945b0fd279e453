"""Sweeps: many episodes (a grid x scenarios x controllers x seeds) on a process pool, Dask or Ray.

* :mod:`furuta_bench.execution.sweeps.work`: the unit of work (:class:`SweepEpisode`) and the worker function;
* :mod:`furuta_bench.execution.sweeps.executors`: serial, ``processes`` (spawn), ``dask``, ``ray``;
* :mod:`furuta_bench.execution.sweeps.engine`: :func:`run_sweep` into one resumable result folder;
* :mod:`furuta_bench.execution.sweeps.grid`: ``--grid`` values and TOML sweep files -> episodes;
* :mod:`furuta_bench.commands.sweep`: the ``furuta-bench sweep`` command.

The names below load their module on first use, so building the command line (which imports
:mod:`furuta_bench.commands.sweep`) loads no simulator.
"""

import importlib

_EXPORTS = {
    "FAILURE_STATUSES": "engine",
    "SweepResult": "engine",
    "run_sweep": "engine",
    "EXECUTORS": "executors",
    "default_workers": "executors",
    "SweepDefinition": "grid",
    "build_episodes": "grid",
    "load_sweep_file": "grid",
    "parse_grid": "grid",
    "SignalPerturbation": "work",
    "SweepEpisode": "work",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'furuta_bench.execution.sweeps' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
