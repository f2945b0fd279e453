"""Controller discovery through the ``furuta_bench.controllers`` entry-point group.

The judge never imports the contestants by name: it asks the installed packages which
controllers they register, so third-party controllers appear in ``furuta-bench list`` and can
be run and benchmarked like the built-in ones.
"""

from __future__ import annotations

import importlib.metadata

from furuta_bench.errors import ConfigError
from furuta_bench.interfaces import ControllerFactory

__all__ = ["ENTRY_POINT_GROUP", "controller_names", "load_controller"]

ENTRY_POINT_GROUP = "furuta_bench.controllers"


def _entry_points() -> dict[str, importlib.metadata.EntryPoint]:
    return {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}


def controller_names() -> list[str]:
    """Names of every registered controller, sorted."""
    return sorted(_entry_points())


def load_controller(name: str) -> ControllerFactory:
    """The factory registered under ``name``; ConfigError if there is none."""
    points = _entry_points()
    if name not in points:
        known = ", ".join(sorted(points)) or "none (is furuta-bench installed with pip?)"
        raise ConfigError(f"unknown controller {name!r}; registered controllers: {known}")
    return points[name].load()
