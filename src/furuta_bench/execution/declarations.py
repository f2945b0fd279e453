"""What a controller file or module declares, learned in a child process: the client never runs it.

``furuta-bench list --controller my_file.py`` needs only the declarations (names, summaries,
supported devices and tasks, typed options), not the controller. :func:`file_declarations` and
:func:`controller_declarations` learn them from a child Python (``python -P -m
furuta_bench.execution.declarations``, the parent's environment and ``sys.path``) that imports
the file, writes no ``__pycache__`` beside it, and replies with JSON on its own channel (the
file's prints go to stderr). A file whose top level raises, exits (``sys.exit``, ``os._exit``),
hangs past the timeout or leaves no readable reply is a one-line ConfigError naming it.

Running an episode still imports the contestant in the judge's process
(:func:`~furuta_bench.execution.controller_specs.resolve_controller`); moving that out of
process is a separate issue.
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
from collections.abc import Mapping
from typing import Any

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import OptionInfo, describe_settings
from furuta_bench.execution.controller_specs import controller_in, import_controller_source, module_declarations, resolve_controller
from furuta_bench.execution.registry import controller_names
from furuta_bench.interfaces import RegisteredController, Supports, supports_of

__all__ = ["DEFAULT_TIMEOUT", "Declaration", "declaration_of", "file_declarations", "controller_declarations", "main"]

DEFAULT_TIMEOUT = 30.0
"""Seconds the child may take to import the file (numpy, scipy, CasADi cold on a slow machine: a few)."""
_MAX_TEXT = 300


@dataclasses.dataclass(frozen=True)
class Declaration:
    """One controller as ``furuta-bench list --controller`` describes it.

    Attributes:
        name: its registered name (or, for a plain factory, the attribute it was named by).
        summary: the first line of its description.
        supports: the devices and tasks it declares.
        options: its typed options (:func:`furuta_bench.core.options.describe_settings`), or
            None when it declares no settings (the factory checks ``--set ctrl.X`` itself).
    """

    name: str
    summary: str
    supports: Supports
    options: tuple[OptionInfo, ...] | None

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (an option without a default has ``"required": true``)."""
        options = None
        if self.options is not None:
            options = [
                {
                    "name": o.name,
                    "type_text": o.type_text,
                    "default": None if o.default is dataclasses.MISSING else o.default,
                    "required": o.default is dataclasses.MISSING,
                    "doc": o.doc,
                }
                for o in self.options
            ]
        devices = None if self.supports.devices is None else list(self.supports.devices)
        return {"name": self.name, "summary": self.summary, "supports": {"devices": devices, "tasks": list(self.supports.tasks)}, "options": options}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Declaration:
        """The inverse of :meth:`to_json` (KeyError, TypeError or ValueError on a malformed record)."""
        supports = data["supports"]
        devices = supports["devices"]
        options = data["options"]
        infos = None
        if options is not None:
            infos = tuple(OptionInfo(str(o["name"]), str(o["type_text"]), _default(o), str(o["doc"])) for o in options)
        return cls(
            str(data["name"]),
            str(data["summary"]),
            Supports(devices=None if devices is None else tuple(devices), tasks=tuple(supports["tasks"])),
            infos,
        )


def _default(option: Mapping[str, Any]) -> Any:
    return dataclasses.MISSING if option["required"] else option["default"]


def declaration_of(name: str, factory: object) -> Declaration:
    """The declaration of a factory loaded in this process (a registered controller or a plain factory)."""
    if isinstance(factory, RegisteredController):
        name, summary = factory.name, factory.summary
    else:
        lines = (getattr(factory, "__doc__", None) or "").strip().splitlines()
        summary = lines[0].strip() if lines else ""
    settings_type = getattr(factory, "settings_type", None)
    options = None if settings_type is None else tuple(describe_settings(settings_type))
    return Declaration(name, summary, supports_of(factory), options)


def _one_line(text: str) -> str:
    text = " ".join(text.split())
    return text if len(text) <= _MAX_TEXT else text[: _MAX_TEXT - 3] + "..."


def _last_line(text: str) -> str:
    lines = [line for line in text.splitlines() if line.strip()]
    return f"; its last words: {_one_line(lines[-1])!r}" if lines else ""


def _kill(process: subprocess.Popen) -> None:
    """End the child and anything it started (its own session), then reap it."""
    try:
        if hasattr(os, "killpg"):
            os.killpg(process.pid, signal.SIGKILL)
        else:  # pragma: no cover (Windows)
            process.kill()
    except ProcessLookupError:
        pass
    process.communicate()


def _ask_child(source: str, name: str | None, what: str, timeout: float) -> list[Declaration]:
    request = json.dumps({"source": source, "name": name, "sys_path": list(sys.path)})
    environment = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    command = [sys.executable, "-P", "-m", "furuta_bench.execution.declarations"]
    process = subprocess.Popen(
        command,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        encoding="utf-8",
        errors="replace",
        env=environment,
        start_new_session=True,
    )
    try:
        reply, errors = process.communicate(request, timeout=timeout)
    except subprocess.TimeoutExpired:
        _kill(process)
        raise ConfigError(f"{what}: reading its declarations took longer than {timeout:g} s (does its top level wait or loop?)") from None
    if not reply.strip():
        raise ConfigError(
            f"{what}: the process reading its declarations exited with code {process.returncode} and no reply "
            f"(does its top level call os._exit or kill itself?){_last_line(errors)}"
        )
    try:
        answer = json.loads(reply)
        if "error" in answer:
            raise ConfigError(f"{what}: {_one_line(str(answer['error']))}")
        return [Declaration.from_json(record) for record in answer["declarations"]]
    except ConfigError:
        raise
    except (ValueError, KeyError, TypeError, AttributeError):
        raise ConfigError(f"{what}: unreadable reply from the process reading its declarations: {_one_line(reply)[:80]!r}") from None


def file_declarations(path: str | os.PathLike, *, timeout: float = DEFAULT_TIMEOUT) -> list[Declaration]:
    """Every controller the file at ``path`` declares with ``@controller``, sorted by name, learned in a child process.

    Raises:
        ConfigError: one line naming the file: it does not exist or does not import (its top
            level raises or exits), the child took longer than ``timeout`` seconds, or it left no
            readable reply.
    """
    text = os.fspath(path)
    return _ask_child(text, None, text, timeout)


def controller_declarations(spec: str, *, timeout: float = DEFAULT_TIMEOUT) -> list[Declaration]:
    """What ``furuta-bench list --controller SPEC`` describes.

    A registered name is described from this process (the registry loads it, as a run would);
    ``FILE.py`` gives every controller the file declares (at least one), ``FILE.py:NAME`` and ``MODULE:NAME``
    the one named (a declared name, or a plain factory attribute), each learned in a child
    process (:func:`file_declarations`).

    Raises:
        ConfigError: as :func:`file_declarations`, or the registry's error for an unknown name.
    """
    if not isinstance(spec, str) or not spec.strip():
        raise ConfigError("--controller: expected a registered name, FILE.py[:NAME] or MODULE:NAME")
    source, colon, name = spec.rpartition(":")
    if spec in controller_names() or (not colon and not spec.endswith(".py")):
        return [declaration_of(spec, resolve_controller(spec).factory)]
    if not colon:
        found = file_declarations(spec, timeout=timeout)
        if not found:
            raise ConfigError(f"{spec}: the file declares no controller (@controller); name its factory: {spec}:FACTORY")
        return found
    if not name.isidentifier():
        raise ConfigError(f"--controller {spec}: {name!r} is not a Python name (expected FILE.py:NAME or MODULE:NAME)")
    return _ask_child(source, name, spec, timeout)


# --- the child ---------------------------------------------------------------------------------


def _declare(source: str, name: str | None, spec: str) -> str:
    module, _ = import_controller_source(source, spec)
    if name is None:
        declarations = [declaration_of(n, entry) for n, entry in module_declarations(module.__name__).items()]
    else:
        declarations = [declaration_of(name, controller_in(module, name, spec))]
    return json.dumps({"declarations": [d.to_json() for d in declarations]})


def _error_text(error: BaseException, spec: str) -> str:
    if isinstance(error, ConfigError):
        return str(error).removeprefix(f"--controller {spec}: ")
    if isinstance(error, SystemExit):
        return f"its top level exited (SystemExit: {error.code!r}); a controller file must only declare"
    message = _one_line(str(error))
    return f"importing it failed: {type(error).__name__}: {message}" if message else f"importing it failed: {type(error).__name__}"


def main() -> None:
    """The child: read the request on stdin, import the source, reply with JSON on the original stdout, exit.

    The file's own output (``print``, C extensions writing to fd 1) goes to stderr, so it cannot
    corrupt the reply; the child leaves with ``os._exit`` so the file's threads and ``atexit``
    handlers cannot hold it.
    """
    sys.dont_write_bytecode = True  # no __pycache__ beside the user's file
    reply = os.fdopen(os.dup(1), "w", encoding="utf-8")
    os.dup2(2, 1)
    spec = "?"
    try:
        request = json.loads(sys.stdin.read())
        source, name = request["source"], request["name"]
        spec = source if name is None else f"{source}:{name}"
        sys.path[:] = request["sys_path"]
        answer = _declare(source, name, spec)
    except BaseException as error:  # noqa: BLE001  (the user's file: SystemExit and KeyboardInterrupt too, reported in one line)
        answer = json.dumps({"error": _error_text(error, spec)})
    reply.write(answer)
    reply.flush()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()  # the file's own prints, now on stderr
        except (OSError, ValueError):
            pass
    os._exit(0)


if __name__ == "__main__":
    main()
