"""What a controller file or module declares, learned in a child process: the client never runs it.

``furuta-bench list --controller my_file.py`` needs only the declarations (names, summaries,
supported devices and tasks, typed options), not the controller. :func:`file_declarations` and
:func:`controller_declarations` learn them from a child Python (``python -P -m
furuta_bench.execution.declarations``, the parent's environment and ``sys.path``) that imports
the file, writes no ``__pycache__`` beside it, and replies with JSON on its own channel (the
file's prints go to stderr). A file whose top level raises, exits (``sys.exit``, ``os._exit``),
hangs past the timeout or leaves no readable reply is a one-line ConfigError naming it.

A run's client learns a contestant the same way (:func:`learn_controller`): the child imports
the file or module, reports what it declares (supports, options, ``InputFile`` options) and its
source's sha256, then builds the factory once per check the client sends (a scenario and the
options of the command) and reports any ``ConfigError`` (a bad option is refused before anything
is written). A factory that raises something else, exits, kills the child or hangs is not the
client's business: the episode is run in a worker process, where it is that episode's result
(a ``controller_fault``, ``worker_crash`` or ``worker_timeout``), and the other episodes go on.
"""

from __future__ import annotations

import base64
import dataclasses
import json
import os
import pickle
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from typing import Any

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import OptionInfo, describe_settings, input_file_defaults
from furuta_bench.execution.controller_specs import controller_in, import_controller_source, module_declarations, resolve_controller
from furuta_bench.execution.registry import controller_names
from furuta_bench.interfaces import RegisteredController, Supports, supports_of

__all__ = [
    "DEFAULT_TIMEOUT",
    "CHECK_TIMEOUT",
    "Declaration",
    "declaration_of",
    "file_declarations",
    "controller_declarations",
    "is_contestant_source",
    "learn_controller",
    "main",
]

DEFAULT_TIMEOUT = 30.0
"""Seconds the child may take to import the file (numpy, scipy, CasADi cold on a slow machine: a few)."""
CHECK_TIMEOUT = 10.0
"""Seconds :func:`learn_controller`'s child may take for its checks once the file is imported;
checks not done by then are left to the worker that runs the episode (never a refusal)."""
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


def _kill(process: subprocess.Popen) -> tuple[str, str]:
    """End the child and anything it started (its own session), reap it, and return what it wrote."""
    try:
        if hasattr(os, "killpg"):
            os.killpg(process.pid, signal.SIGKILL)
        else:  # pragma: no cover (Windows)
            process.kill()
    except ProcessLookupError:
        pass
    return process.communicate()


def _start_child():
    environment = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    command = [sys.executable, "-P", "-m", "furuta_bench.execution.declarations"]
    return subprocess.Popen(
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


def _ask_child(source: str, name: str | None, what: str, timeout: float) -> list[Declaration]:
    request = json.dumps({"source": source, "name": name, "sys_path": list(sys.path)})
    process = _start_child()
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


def is_contestant_source(spec: str) -> bool:
    """Whether ``spec`` names a file or module (``FILE.py[:NAME]``, ``MODULE:NAME``) rather than a
    registered controller: code the client learns in a child process and runs only in workers."""
    return isinstance(spec, str) and spec not in controller_names() and (spec.endswith(".py") or ":" in spec)


def _learning_replies(request: str, timeout: float) -> tuple[list[Any], str, bool, int | None]:
    """Send ``request`` to a new child and read its reply lines: the first within ``timeout``
    seconds (the import), the others within :data:`CHECK_TIMEOUT` more (the checks); then the
    child is ended. Returns ``(decoded lines, its stderr's last lines, whether the first line never
    came in time, its exit code)``."""
    import queue
    import threading

    process = _start_child()
    received: queue.Queue = queue.Queue()
    errors: list[str] = []

    def read() -> None:
        for line in process.stdout:
            received.put(line)
        received.put(None)

    def read_errors() -> None:  # the file's own prints: read, so a full pipe never blocks the child
        for line in process.stderr:
            errors.append(line)
            del errors[:-20]

    readers = [threading.Thread(target=read, daemon=True), threading.Thread(target=read_errors, daemon=True)]
    for reader in readers:
        reader.start()
    try:
        process.stdin.write(request)
        process.stdin.close()
    except OSError:  # the child is already gone: what it wrote is still read
        pass
    lines: list[Any] = []
    hung = False
    deadline = time.monotonic() + timeout
    while True:
        try:
            line = received.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            hung = not lines
            break
        if line is None:
            break
        try:
            lines.append(json.loads(line))
        except ValueError:
            break
        if len(lines) == 1:
            deadline = time.monotonic() + CHECK_TIMEOUT
    try:
        os.killpg(process.pid, signal.SIGKILL)  # done or out of time: the child and anything it started
    except (ProcessLookupError, PermissionError):
        pass
    process.wait()
    for reader in readers:
        reader.join(5)
    return lines, "".join(errors), hung, process.returncode


def learn_controller(spec: str, checks: Sequence[tuple[object, Mapping[str, object]]] = (), *, timeout: float = DEFAULT_TIMEOUT):
    """The :class:`~furuta_bench.execution.controller_specs.ControllerSpec` a command's client uses.

    A registered controller is resolved in this process (the judge's own code, or an installed
    package's entry point); its options are checked by its caller
    (:func:`~furuta_bench.execution.suite.prepare_episode`). A file or module is learned in a
    child process (see the module docstring): the spec has no factory, and each
    ``(scenario, options)`` of ``checks`` is built there once, its options first narrowed to the
    ones the controller declares.

    Raises:
        ConfigError: one line: the file does not import or exits or hangs on import
            (:func:`file_declarations`), it has no such controller, or a check's factory raised
            ConfigError (the first one).
    """
    from furuta_bench.execution.controller_specs import ControllerFacts, ControllerSpec, resolve_controller

    if not is_contestant_source(spec):
        return resolve_controller(spec)
    source, colon, name = spec.rpartition(":")
    if not colon:
        source, name = spec, None
    elif not name.isidentifier():
        raise ConfigError(f"--controller {spec}: {name!r} is not a Python name (expected FILE.py:NAME or MODULE:NAME)")
    payload = base64.b64encode(pickle.dumps([(scenario, dict(options)) for scenario, options in checks])).decode("ascii")
    request = json.dumps({"kind": "learn", "source": source, "name": name, "sys_path": list(sys.path), "checks": payload})
    lines, errors, hung, exit_code = _learning_replies(request, timeout)
    first = lines[0] if lines and isinstance(lines[0], dict) else None
    reply = json.dumps(lines)
    if first is None and hung:
        raise ConfigError(f"--controller {spec}: importing it took longer than {timeout:g} s (does its top level wait or loop?)")
    if first is None:
        raise ConfigError(
            f"--controller {spec}: the process importing it exited with code {exit_code} and no reply "
            f"(does its top level call os._exit or kill itself?){_last_line(errors)}"
        )
    if "error" in first:
        raise ConfigError(f"--controller {spec}: {_one_line(str(first['error']))}")
    try:
        learned = first["spec"]
        devices = learned["supports"]["devices"]
        facts = ControllerFacts(
            supports=Supports(devices=None if devices is None else tuple(devices), tasks=tuple(learned["supports"]["tasks"])),
            option_names=None if learned["option_names"] is None else frozenset(learned["option_names"]),
            input_files=dict(learned["input_files"]),
        )
        digest = learned["source_sha256"]
    except (KeyError, TypeError, ValueError):
        raise ConfigError(f"--controller {spec}: unreadable reply from the process reading it: {_one_line(reply)[:80]!r}") from None
    for answer in lines[1:]:
        if isinstance(answer, dict) and answer.get("error"):
            raise ConfigError(_one_line(str(answer["error"])))
    return ControllerSpec(spec, None, digest, facts)


# --- the child ---------------------------------------------------------------------------------


def _declare(source: str, name: str | None, spec: str) -> str:
    module, _ = import_controller_source(source, spec)
    if name is None:
        declarations = [declaration_of(n, entry) for n, entry in module_declarations(module.__name__).items()]
    else:
        declarations = [declaration_of(name, controller_in(module, name, spec))]
    return json.dumps({"declarations": [d.to_json() for d in declarations]})


def _learn(request: Mapping[str, Any], spec: str, reply) -> None:
    """The child's side of :func:`learn_controller`: one line of facts, then one line per check
    (each flushed at once: a check that kills the child leaves the lines before it)."""
    from furuta_bench.sim.runner import controller_context

    resolved = resolve_controller(spec)
    factory = resolved.factory
    settings_type = getattr(factory, "settings_type", None)
    option_names = None if resolved.option_names is None else sorted(resolved.option_names)
    input_files = input_file_defaults(settings_type) if settings_type is not None and dataclasses.is_dataclass(settings_type) else {}
    supports = resolved.supports
    devices = None if supports.devices is None else list(supports.devices)
    facts = {"supports": {"devices": devices, "tasks": list(supports.tasks)}, "option_names": option_names, "input_files": input_files}
    _send(reply, {"spec": {**facts, "source_sha256": resolved.source_sha256}})
    for index, (scenario, options) in enumerate(pickle.loads(base64.b64decode(request["checks"]))):
        mine = dict(options) if option_names is None else {k: v for k, v in options.items() if k in option_names}
        error = None
        try:
            factory(controller_context(scenario, mine, spec))
        except ConfigError as refused:
            error = str(refused)
        except BaseException:  # noqa: BLE001  (found again, as the episode's own result, where it runs)
            pass
        _send(reply, {"check": index, "error": error})


def _send(reply, answer: Mapping[str, Any]) -> None:
    reply.write(json.dumps(answer) + "\n")
    reply.flush()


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
    answer = None
    try:
        request = json.loads(sys.stdin.read())
        source, name = request["source"], request["name"]
        spec = source if name is None else f"{source}:{name}"
        sys.path[:] = request["sys_path"]
        if request.get("kind") == "learn":
            _learn(request, spec, reply)
        else:
            answer = _declare(source, name, spec)
    except BaseException as error:  # noqa: BLE001  (the user's file: SystemExit and KeyboardInterrupt too, reported in one line)
        answer = json.dumps({"error": _error_text(error, spec)})
    if answer is not None:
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
