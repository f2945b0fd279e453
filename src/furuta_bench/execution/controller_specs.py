"""Which controller a command line names: a registered one, ``my_file.py:factory`` or ``module:factory``.

Your own controller needs no package and no entry point: ``--controller my_lqr.py:make`` loads
the file and calls ``make(context)`` as it would a registered factory. The source file's sha256
is part of the run's identity, so editing the file never resumes stale results.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import importlib.util
import pathlib
import sys

from furuta_bench.core.errors import ConfigError
from furuta_bench.execution.registry import controller_names, load_controller
from furuta_bench.interfaces import ControllerFactory, supports_of

__all__ = ["ControllerSpec", "resolve_controller", "check_supports"]


@dataclasses.dataclass(frozen=True)
class ControllerSpec:
    """A resolved controller: the name results are filed under, its factory, and its source's hash."""

    name: str
    factory: ControllerFactory
    source_sha256: str | None = None
    """sha256 of the file the factory came from (own files and modules), None for registered controllers."""


def _sha256(path: pathlib.Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _from_file(path_text: str, attribute: str, spec: str):
    path = pathlib.Path(path_text).expanduser().resolve()
    if not path.is_file():
        raise ConfigError(f"--controller {spec}: no such file {path_text!r}")
    module_name = f"furuta_user_controller_{hashlib.sha256(str(path).encode()).hexdigest()[:12]}"
    loader_spec = importlib.util.spec_from_file_location(module_name, path)
    if loader_spec is None or loader_spec.loader is None:
        raise ConfigError(f"--controller {spec}: cannot load {path_text!r} as Python")
    module = importlib.util.module_from_spec(loader_spec)
    sys.modules[module_name] = module
    try:
        loader_spec.loader.exec_module(module)
    except Exception as error:  # the user's file: one line, never a traceback
        sys.modules.pop(module_name, None)
        raise ConfigError(f"--controller {spec}: importing {path_text} failed: {type(error).__name__}: {error}") from None
    return module, _sha256(path)


def _from_module(module_name: str, spec: str):
    try:
        module = importlib.import_module(module_name)
    except Exception as error:
        raise ConfigError(f"--controller {spec}: cannot import module {module_name!r}: {type(error).__name__}: {error}") from None
    source = getattr(module, "__file__", None)
    return module, (_sha256(pathlib.Path(source)) if source and pathlib.Path(source).is_file() else None)


def resolve_controller(spec: str) -> ControllerSpec:
    """The controller ``spec`` names: a registered name, ``path/to/file.py:factory`` or ``package.module:factory``."""
    if not isinstance(spec, str) or not spec.strip():
        raise ConfigError("--controller: expected a registered name, FILE.py:FACTORY or MODULE:FACTORY")
    if spec in controller_names() or ":" not in spec:
        return ControllerSpec(spec, load_controller(spec))
    source, _, attribute = spec.rpartition(":")
    if not attribute.isidentifier():
        raise ConfigError(f"--controller {spec}: {attribute!r} is not a Python name (expected FILE.py:FACTORY or MODULE:FACTORY)")
    module, digest = _from_file(source, attribute, spec) if source.endswith(".py") else _from_module(source, spec)
    factory = getattr(module, attribute, None)
    if factory is None:
        raise ConfigError(f"--controller {spec}: {source} has no {attribute!r}")
    if not callable(factory):
        raise ConfigError(f"--controller {spec}: {attribute!r} is not callable (expected a factory(context) -> controller)")
    return ControllerSpec(spec, factory, digest)


def check_supports(spec: ControllerSpec, device: str) -> None:
    """Refuse a controller on a device it does not declare (``factory.supports``, :class:`~furuta_bench.interfaces.Supports`).

    Run anyway, a Furuta controller on the NXT would only crash on its first tick and be scored
    as a ``controller_fault``: a non-result. The task is not checked here (LQR on a swing-up
    scenario is a legitimate, failing, experiment); the robustness study checks it.

    Raises:
        ConfigError: the device is not one the controller supports (the message lists them).
    """
    supports = supports_of(spec.factory)
    if not supports.accepts_device(device):
        raise ConfigError(f"controller {spec.name}: written for device(s) {', '.join(supports.devices)}, not {device}")
