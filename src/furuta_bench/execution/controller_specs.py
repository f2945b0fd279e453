"""Which controller a command line names: a registered one, ``my_file.py[:NAME]`` or ``module:NAME``.

Your own controller needs no package and no entry point: a file that declares it with
``@controller("my_lqr", ...)`` (:func:`furuta_bench.interfaces.controller`) runs as
``--controller my_file.py:my_lqr``, or ``--controller my_file.py`` when the file declares only
that one; ``--controller my_package.module:my_lqr`` does the same for an importable module.
``NAME`` may also be a plain factory in the file or module (``make(context)``, as before the
decorator), or a decorated function or class registered under one name. The source file's sha256
is part of the run's identity, so editing the file never resumes stale results.

:func:`resolve_controller` imports the file or module in this process: what a worker does
before it runs an episode. The commands' client never does: it learns what a file or module
declares, and checks the options it is given, in a child process
(:func:`furuta_bench.execution.declarations.learn_controller`), and its episodes run in worker
processes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import importlib.util
import pathlib
import sys
import types
from collections.abc import Mapping

from furuta_bench.core.errors import ConfigError
from furuta_bench.execution.registry import controller_names, factory_of, load_controller
from furuta_bench.interfaces import ControllerFactory, RegisteredController, Supports, declared_controllers, supports_of

__all__ = [
    "ControllerFacts",
    "ControllerSpec",
    "resolve_controller",
    "check_supports",
    "import_controller_source",
    "module_declarations",
    "controller_in",
]


@dataclasses.dataclass(frozen=True)
class ControllerFacts:
    """What the client knows of a controller it has not imported (learned in a child process,
    :func:`furuta_bench.execution.declarations.learn_controller`)."""

    supports: Supports
    option_names: frozenset[str] | None
    """The options its settings declare, None when it declares no settings (its factory checks them)."""
    input_files: Mapping[str, str | None]
    """Its ``InputFile`` options and their defaults (the files whose bytes enter the run key)."""


@dataclasses.dataclass(frozen=True)
class ControllerSpec:
    """A resolved controller: the name results are filed under, its factory, and its source's hash.

    ``factory`` is None for a contestant the client has not imported (a file or module, whose
    declarations were learned in a child process: ``facts``); it is built only where it runs.
    """

    name: str
    factory: ControllerFactory | None
    source_sha256: str | None = None
    """sha256 of the file the factory came from (own files and modules), None for registered controllers."""
    facts: ControllerFacts | None = None

    @property
    def supports(self) -> Supports:
        """The devices and tasks it declares."""
        return self.facts.supports if self.facts is not None else supports_of(self.factory)

    @property
    def option_names(self) -> frozenset[str] | None:
        """The option names its settings declare, or None when it declares no settings."""
        if self.facts is not None:
            return self.facts.option_names
        settings_type = getattr(self.factory, "settings_type", None)
        if settings_type is None or not dataclasses.is_dataclass(settings_type):
            return None
        return frozenset(f.name for f in dataclasses.fields(settings_type))


def _sha256(path: pathlib.Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _from_file(path_text: str, spec: str) -> tuple[types.ModuleType, str]:
    path = pathlib.Path(path_text).expanduser().resolve()
    if not path.is_file():
        raise ConfigError(f"--controller {spec}: no such file {path_text!r}")
    module_name = f"furuta_user_controller_{hashlib.sha256(str(path).encode()).hexdigest()[:12]}"
    loader_spec = importlib.util.spec_from_file_location(module_name, path)
    if loader_spec is None or loader_spec.loader is None:
        raise ConfigError(f"--controller {spec}: cannot load {path_text!r} as Python")
    module = importlib.util.module_from_spec(loader_spec)
    sys.modules[module_name] = module
    writes_bytecode, sys.dont_write_bytecode = sys.dont_write_bytecode, True  # no __pycache__ beside the user's file
    try:
        loader_spec.loader.exec_module(module)
    except Exception as error:  # the user's file: one line, never a traceback
        sys.modules.pop(module_name, None)
        message = " ".join(str(error).split())
        raise ConfigError(f"--controller {spec}: importing {path_text} failed: {type(error).__name__}: {message}") from None
    finally:
        sys.dont_write_bytecode = writes_bytecode
    return module, _sha256(path)


def _from_module(module_name: str, spec: str) -> tuple[types.ModuleType, str | None]:
    try:
        module = importlib.import_module(module_name)
    except Exception as error:
        message = " ".join(str(error).split())
        raise ConfigError(f"--controller {spec}: cannot import module {module_name!r}: {type(error).__name__}: {message}") from None
    source = getattr(module, "__file__", None)
    return module, (_sha256(pathlib.Path(source)) if source and pathlib.Path(source).is_file() else None)


def import_controller_source(source: str, spec: str) -> tuple[types.ModuleType, str | None]:
    """Import ``source`` in this process: a file (``*.py``) or an importable module -> (module, its file's sha256).

    This runs the file's top level here; use :mod:`furuta_bench.execution.declarations` to learn
    only what it declares.

    Raises:
        ConfigError: one line naming ``spec``: no such file, or the import raised.
    """
    return _from_file(source, spec) if source.endswith(".py") else _from_module(source, spec)


def module_declarations(module_name: str) -> dict[str, RegisteredController]:
    """The controllers declared (``@controller``) in an imported module or its submodules, by name."""
    return {
        name: entry for name, entry in declared_controllers().items() if entry.module == module_name or entry.module.startswith(module_name + ".")
    }


def controller_in(module: types.ModuleType, name: str, spec: str) -> ControllerFactory:
    """The controller ``name`` of an imported file or module: one it declares under that name, else
    its attribute ``name`` (a plain factory, or a function or class decorated under one name).

    Raises:
        ConfigError: it has neither, or the attribute is not callable or is declared under several names.
    """
    declared = module_declarations(module.__name__)
    if name in declared:
        return declared[name]
    target = getattr(module, name, None)
    source = spec.rpartition(":")[0]
    if target is None:
        listed = f" (it declares {', '.join(declared)})" if declared else ""
        raise ConfigError(f"--controller {spec}: {source} has no {name!r}{listed}")
    factory = factory_of(target, f"--controller {spec}: {name!r}")
    if not callable(factory):
        raise ConfigError(f"--controller {spec}: {name!r} is not callable (expected a factory(context) -> controller)")
    return factory


def _only_declaration(module: types.ModuleType, spec: str) -> RegisteredController:
    declared = module_declarations(module.__name__)
    if len(declared) == 1:
        return next(iter(declared.values()))
    if not declared:
        raise ConfigError(f"--controller {spec}: the file declares no controller (@controller); name its factory: {spec}:FACTORY")
    raise ConfigError(f"--controller {spec}: the file declares {', '.join(declared)}; name one: {spec}:{next(iter(declared))}")


def resolve_controller(spec: str) -> ControllerSpec:
    """The controller ``spec`` names: a registered name, ``path/to/file.py[:NAME]`` or ``package.module:NAME``.

    A file or module is imported in this process (see the module docstring).
    """
    if not isinstance(spec, str) or not spec.strip():
        raise ConfigError("--controller: expected a registered name, FILE.py[:NAME] or MODULE:NAME")
    if spec in controller_names():
        return ControllerSpec(spec, load_controller(spec))
    source, colon, attribute = spec.rpartition(":")
    if not colon:
        if not spec.endswith(".py"):
            return ControllerSpec(spec, load_controller(spec))  # unknown: the message lists the registered names
        module, digest = import_controller_source(spec, spec)
        return ControllerSpec(spec, _only_declaration(module, spec), digest)
    if not attribute.isidentifier():
        raise ConfigError(f"--controller {spec}: {attribute!r} is not a Python name (expected FILE.py:NAME or MODULE:NAME)")
    module, digest = import_controller_source(source, spec)
    return ControllerSpec(spec, controller_in(module, attribute, spec), digest)


def check_supports(spec: ControllerSpec, device: str) -> None:
    """Refuse a controller on a device it does not declare (its :class:`~furuta_bench.interfaces.Supports`).

    Run anyway, a Furuta controller on the NXT would only crash on its first tick and be scored
    as a ``controller_fault``: a non-result. The task is not checked here (LQR on a swing-up
    scenario is a legitimate, failing, experiment); the robustness study checks it.

    Raises:
        ConfigError: the device is not one the controller supports (the message lists them).
    """
    supports = spec.supports
    if not supports.accepts_device(device):
        raise ConfigError(f"controller {spec.name}: written for device(s) {', '.join(supports.devices)}, not {device}")
