"""Controller discovery: the catalogs of installed packages, and the older per-name entry points.

The judge never imports the contestants by name: it asks the installed packages which
controllers they register, so third-party controllers appear in ``furuta-bench list`` and can
be run and benchmarked like the built-in ones. Two entry-point groups:

- ``furuta_bench.controller_modules`` (:data:`MODULES_GROUP`): one entry point per package,
  naming a *catalog* module. A catalog with a ``CONTROLLERS`` table (registered name -> the
  module whose ``@controller`` declares it, like ``furuta_controllers.catalog``) is read without
  importing any controller; :func:`load_controller` then imports only the module of the one it
  needs. A catalog without a table is imported, and lists what the modules of its top-level
  package register (:func:`furuta_bench.interfaces.declared_controllers`) while it imports them.
- ``furuta_bench.controllers`` (:data:`ENTRY_POINT_GROUP`): one entry point per controller,
  ``name = "module:object"``, where the object is a registered controller, a function or class
  decorated with ``@controller`` (one name), or a plain factory.

A third-party package can be broken (its module fails to import, the name it points at is
missing or not callable, two packages register one name differently). That must never take
the other controllers down: :func:`controller_statuses` loads each one separately and reports
a broken one with its one-line error (a module that fails breaks the names its catalog gives
it; a catalog that fails is one broken entry under the entry point's name), and
:func:`load_controller` raises a ConfigError naming the source and the error.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.metadata
from collections.abc import Callable, Mapping

from furuta_bench.core.errors import ConfigError
from furuta_bench.interfaces import ControllerFactory, RegisteredController, declared_controllers

__all__ = [
    "ENTRY_POINT_GROUP",
    "MODULES_GROUP",
    "CATALOG_TABLE",
    "ControllerStatus",
    "controller_names",
    "controller_statuses",
    "load_controller",
    "factory_of",
]

ENTRY_POINT_GROUP = "furuta_bench.controllers"
"""One entry point per controller: ``name = "module:object"`` (third-party packages)."""
MODULES_GROUP = "furuta_bench.controller_modules"
"""One entry point per package: ``package = "package.catalog"``, a module with a :data:`CATALOG_TABLE`."""
CATALOG_TABLE = "CONTROLLERS"
"""The catalog module's table: registered name -> the module that declares it with ``@controller``."""
_MAX_ERROR_CHARS = 300


@dataclasses.dataclass(frozen=True)
class ControllerStatus:
    """One registered controller: where it points and whether it loads.

    ``target`` is ``module:name`` for a catalog's controller, the entry point's
    ``module:attribute`` for a per-name one (several, joined by `` | ``, when packages disagree);
    ``distribution`` the package that registers it (None if unknown). Exactly one of ``factory``
    (the loaded factory) and ``error`` (one line: exception type and message) is set.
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


@dataclasses.dataclass(frozen=True)
class _Source:
    """Where one name comes from: ``load()`` returns its factory (or raises), or ``error`` says why it cannot."""

    target: str
    distribution: str | None
    what: str
    """How a broken one is named in :func:`load_controller`'s message: ``entry point 'm:f'``, ``'m:name' (catalog c)``."""
    load: Callable[[], object] | None = None
    error: str | None = None


def _distribution(point: importlib.metadata.EntryPoint) -> str | None:
    dist = getattr(point, "dist", None)
    return dist.metadata["Name"] if dist is not None else None


def _one_line(error: BaseException) -> str:
    message = " ".join(str(error).split())
    if len(message) > _MAX_ERROR_CHARS:
        message = message[: _MAX_ERROR_CHARS - 3] + "..."
    return f"{type(error).__name__}: {message}" if message else type(error).__name__


def factory_of(target: object, where: str) -> object:
    """``target`` as the judge calls it: a function or class decorated with ``@controller`` becomes
    its :class:`~furuta_bench.interfaces.RegisteredController`; anything else is returned as it is
    (a registered controller, a plain factory, or something the caller refuses as not callable).

    Raises:
        ConfigError: ``target`` is registered under several names (``where`` names it; pick one by name).
    """
    if isinstance(target, RegisteredController):
        return target
    names = [name for name, entry in declared_controllers().items() if entry.build is target]
    if len(names) > 1:
        raise ConfigError(f"{where} is declared as several controllers ({', '.join(names)}): name one of them")
    return declared_controllers()[names[0]] if names else target


def _import_declaring_module(module: str) -> None:
    """Import a module a catalog names (a name the installed packages give, like an entry point's)."""
    importlib.import_module(module)


def _declared(module: str, name: str) -> RegisteredController:
    _import_declaring_module(module)
    entry = declared_controllers().get(name)
    if entry is None or entry.module != module:
        elsewhere = f" (it is declared in {entry.module})" if entry is not None else ""
        raise LookupError(f"{module} declares no controller {name!r}{elsewhere}, though its catalog says it does")
    return entry


def _catalog_sources(point: importlib.metadata.EntryPoint) -> list[tuple[str, _Source]]:
    """The names one catalog entry point gives, each with its source; a catalog that fails is one broken name."""
    distribution = _distribution(point)
    try:
        catalog = point.load()
        table = getattr(catalog, CATALOG_TABLE, None)
        if table is None:  # no table: the catalog imports its controllers, which register as it does
            package = catalog.__name__.split(".")[0]
            found = {name: entry for name, entry in declared_controllers().items() if entry.module.split(".")[0] == package}
            return [
                (name, _Source(f"{entry.module}:{name}", distribution, f"{entry.module}:{name}", load=lambda e=entry: e))
                for name, entry in found.items()
            ]
        if not isinstance(table, Mapping) or not all(isinstance(k, str) and isinstance(v, str) for k, v in table.items()):
            raise TypeError(f"{point.value}.{CATALOG_TABLE} must map controller names to module names")
    except (Exception, SystemExit) as error:  # noqa: BLE001  (a broken third-party catalog must not stop the others)
        return [(point.name, _Source(point.value, distribution, f"controller catalog {point.value!r}", error=_one_line(error)))]
    return [
        (name, _Source(f"{module}:{name}", distribution, f"{module}:{name} (catalog {point.value})", load=lambda m=module, n=name: _declared(m, n)))
        for name, module in table.items()
    ]


def _sources() -> dict[str, list[_Source]]:
    """Every name the installed packages register, with its sources; a name registered twice the same way keeps one."""
    sources: dict[str, list[_Source]] = {}

    def add(name: str, source: _Source) -> None:
        same = sources.setdefault(name, [])
        if all(other.target != source.target for other in same):
            same.append(source)

    for point in importlib.metadata.entry_points(group=MODULES_GROUP):
        for name, source in _catalog_sources(point):
            add(name, source)
    for point in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        add(
            point.name, _Source(point.value, _distribution(point), f"entry point {point.value!r}", load=lambda p=point: factory_of(p.load(), p.value))
        )
    return sources


def _load(name: str, sources: list[_Source]) -> ControllerStatus:
    target = " | ".join(source.target for source in sources)
    distribution = sources[0].distribution
    if len(sources) > 1:
        owners = ", ".join(f"{s.distribution or 'unknown package'} ({s.target})" for s in sources)
        return ControllerStatus(name, target, None, None, f"registered differently by more than one package: {owners}")
    source = sources[0]
    if source.error is not None:
        return ControllerStatus(name, target, distribution, None, source.error)
    try:
        factory = source.load()
    except (Exception, SystemExit) as error:  # noqa: BLE001  (a broken third-party package must not stop the others)
        return ControllerStatus(name, target, distribution, None, _one_line(error))
    if not callable(factory):
        return ControllerStatus(name, target, distribution, None, f"{target} is a {type(factory).__name__}, not a callable factory")
    return ControllerStatus(name, target, distribution, factory, None)


def controller_names() -> list[str]:
    """Names of every registered controller, sorted (broken ones included); imports no controller module."""
    return sorted(_sources())


def controller_statuses() -> dict[str, ControllerStatus]:
    """Every registered controller, sorted by name, each loaded on its own (broken ones reported, not raised)."""
    sources = _sources()
    return {name: _load(name, sources[name]) for name in sorted(sources)}


def load_controller(name: str) -> ControllerFactory:
    """The factory registered under ``name`` (importing only the module that declares it).

    Raises:
        ConfigError: no controller has that name (the message lists the registered ones), or
            it does not load (the message names its entry point or catalog entry and the error).
    """
    sources = _sources()
    if name not in sources:
        known = ", ".join(sorted(sources)) or "none (is furuta-bench installed with pip?)"
        raise ConfigError(f"unknown controller {name!r}; registered controllers: {known}")
    status = _load(name, sources[name])
    if status.error is not None:
        what = sources[name][0].what if len(sources[name]) == 1 else f"entry point {status.target!r}"
        where = f" of {status.distribution}" if status.distribution else ""
        raise ConfigError(f"controller {name!r}: {what}{where} is broken: {status.error}")
    return status.factory
