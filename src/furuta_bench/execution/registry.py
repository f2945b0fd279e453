"""Controller discovery through the ``furuta_bench.controllers`` entry-point group.

The judge never imports the contestants by name: it asks the installed packages which
controllers they register, so third-party controllers appear in ``furuta-bench list`` and can
be run and benchmarked like the built-in ones.

A third-party package can be broken (its module fails to import, the name it points at is
missing or not callable, two packages register one name differently). That must never take
the other controllers down: :func:`controller_statuses` loads each one separately and reports
a broken one with its one-line error, and :func:`load_controller` raises a ConfigError naming
the entry point and the error.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata

from furuta_bench.core.errors import ConfigError
from furuta_bench.interfaces import ControllerFactory

__all__ = ["ENTRY_POINT_GROUP", "ControllerStatus", "controller_names", "controller_statuses", "load_controller"]

ENTRY_POINT_GROUP = "furuta_bench.controllers"
_MAX_ERROR_CHARS = 300


@dataclasses.dataclass(frozen=True)
class ControllerStatus:
    """One registered controller: where it points and whether it loads.

    ``target`` is the entry point's ``module:attribute`` (several, joined by `` | ``, when
    packages disagree), ``distribution`` the package that registers it (None if unknown).
    Exactly one of ``factory`` (the loaded factory) and ``error`` (one line: exception type
    and message) is set.
    """

    name: str
    target: str
    distribution: str | None
    factory: ControllerFactory | None
    error: str | None

    @property
    def broken(self) -> bool:
        return self.error is not None

    @property
    def summary(self) -> str:
        """The factory docstring's first line, or ``broken: <error>``, for ``furuta-bench list``."""
        if self.error is not None:
            return f"broken: {self.error}"
        lines = (self.factory.__doc__ or "").strip().splitlines()
        return lines[0] if lines else ""


def _entry_points() -> dict[str, list[importlib.metadata.EntryPoint]]:
    """Entry points by name; a name that several packages register keeps all of them."""
    points: dict[str, list[importlib.metadata.EntryPoint]] = {}
    for point in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        same = points.setdefault(point.name, [])
        if all(other.value != point.value for other in same):
            same.append(point)
    return points


def _distribution(point: importlib.metadata.EntryPoint) -> str | None:
    dist = getattr(point, "dist", None)
    return dist.metadata["Name"] if dist is not None else None


def _one_line(error: BaseException) -> str:
    message = " ".join(str(error).split())
    if len(message) > _MAX_ERROR_CHARS:
        message = message[: _MAX_ERROR_CHARS - 3] + "..."
    return f"{type(error).__name__}: {message}" if message else type(error).__name__


def _load(name: str, points: list[importlib.metadata.EntryPoint]) -> ControllerStatus:
    target = " | ".join(point.value for point in points)
    distribution = _distribution(points[0])
    if len(points) > 1:
        owners = ", ".join(f"{_distribution(p) or 'unknown package'} ({p.value})" for p in points)
        return ControllerStatus(name, target, None, None, f"registered differently by more than one package: {owners}")
    try:
        factory = points[0].load()
    except (Exception, SystemExit) as error:  # noqa: BLE001  (a broken third-party package must not stop the others)
        return ControllerStatus(name, target, distribution, None, _one_line(error))
    if not callable(factory):
        return ControllerStatus(name, target, distribution, None, f"{target} is a {type(factory).__name__}, not a callable factory")
    return ControllerStatus(name, target, distribution, factory, None)


def controller_names() -> list[str]:
    """Names of every registered controller, sorted (broken ones included)."""
    return sorted(_entry_points())


def controller_statuses() -> dict[str, ControllerStatus]:
    """Every registered controller, sorted by name, each loaded on its own (broken ones reported, not raised)."""
    points = _entry_points()
    return {name: _load(name, points[name]) for name in sorted(points)}


def load_controller(name: str) -> ControllerFactory:
    """The factory registered under ``name``.

    Raises:
        ConfigError: no controller has that name (the message lists the registered ones), or
            its entry point does not load (the message names the entry point and the error).
    """
    points = _entry_points()
    if name not in points:
        known = ", ".join(sorted(points)) or "none (is furuta-bench installed with pip?)"
        raise ConfigError(f"unknown controller {name!r}; registered controllers: {known}")
    status = _load(name, points[name])
    if status.error is not None:
        where = f" of {status.distribution}" if status.distribution else ""
        raise ConfigError(f"controller {name!r}: entry point {status.target!r}{where} is broken: {status.error}")
    return status.factory
