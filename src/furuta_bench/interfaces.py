"""The contract between the judge (furuta_bench) and the contestants (furuta_controllers).

A controller is built by a *factory* from a :class:`ControllerContext`: which device it
controls, the prior model the scenario allows it to know (the device's parameters, not the
MuJoCo plant), its control period, the voltage limit and the reference it must track. The
runner then calls ``step(y, t)`` once per control period with the measurement ``y`` and expects
the command back: a real number of volts for a one-input device, a finite real
``numpy.ndarray`` of shape ``(n_inputs,)`` for a device with several motors (the NXT robot).
Anything else (a string, a bool, a list, a wrong shape, NaN) is a controller fault.

A contestant registers where it is written, with :func:`controller`::

    @dataclasses.dataclass(frozen=True)
    class MySettings:
        horizon: int = option(20, "prediction horizon N, steps", low=1, high=400)

    @controller("my_mpc", settings=MySettings, supports=Supports(devices=("qube", "srv02")))
    def my_mpc(context: ControllerContext, settings: MySettings) -> MyMPC:
        # the docstring (its first line is what furuta-bench list shows) goes here
        return MyMPC(context, settings)

The decorator returns the decorated function or class unchanged and files a
:class:`RegisteredController` under the name: the factory the judge calls as ``factory(context)``.
It coerces ``--set ctrl.NAME=VALUE`` against the settings dataclass
(:func:`furuta_bench.core.options.settings_from_options`, one-line errors) and passes the
settings on, so ``furuta-bench list --controller NAME`` describes the options, and it carries the
:class:`Supports` (the devices it is written for and the tasks it attempts): the judge refuses to
run a controller on a device it does not declare (one line, exit 2) instead of scoring the crash,
and the robustness leaderboard picks each controller's scenarios by its tasks. Stack several
decorators to register one class or function under several names (``lqr`` and ``lqr_integral``).

How the judge finds the registrations (:mod:`furuta_bench.execution.registry`):

- ``--controller my_file.py:my_mpc`` (or ``my_file.py`` alone, when the file registers one
  controller) and ``--controller my_package.module:my_mpc``: no package, no entry point;
- a package of your own lists its controllers for ``furuta-bench list`` with one entry point
  naming a module whose ``CONTROLLERS`` table maps each name to the module that declares it
  (``furuta_controllers.catalog`` is the built-in one; a test checks the table against the
  decorators)::

    [project.entry-points."furuta_bench.controller_modules"]
    my_package = "my_package.catalog"

- the older per-name group still works, for a registered controller or a plain factory (any
  callable ``factory(context)``, optionally with ``settings_type`` and ``supports`` attributes)::

    [project.entry-points."furuta_bench.controllers"]
    my_lqr = "my_package.control:my_lqr"

A factory without ``supports`` is taken to accept every device and the ``balance`` task.
"""

from __future__ import annotations

import dataclasses
import re
import sys
from collections.abc import Callable, Mapping
from typing import Any, Protocol, TypeVar, runtime_checkable

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import describe_settings, settings_from_options

__all__ = [
    "Reference",
    "ControllerContext",
    "Controller",
    "ControllerFactory",
    "DIAGNOSTICS",
    "TASKS",
    "Supports",
    "supports_of",
    "controller",
    "RegisteredController",
    "declared_controllers",
]

DIAGNOSTICS = {
    "solver_failures": "count: solves that did not return a usable solution this tick (0 or 1, summed in the metrics)",
    "fallback_steps": "count: ticks on which the controller used a fallback (shifted plan, LQR) instead of a fresh solve",
    "x_hat.<channel>": "the controller's state estimate of a state channel (e.g. x_hat.theta), in the channel's unit",
    "mode": "an integer naming the active mode of a switching controller (e.g. 0 swing-up, 1 balance)",
}
"""The ``internals()`` keys the judge reads and what they mean. Any other key is only recorded.

The metrics sum ``solver_failures`` and ``fallback_steps`` over the episode; every MPC reports both."""


TASKS = {
    "balance": "start near the balanced point and stay there: balance, track a reference, reject disturbances",
    "swingup": "start far from the balanced point (the pendulum hanging) and bring it there first",
}
"""A scenario's ``task`` and what a controller declaring it attempts (see :class:`Supports`)."""


@dataclasses.dataclass(frozen=True)
class Supports:
    """What a controller is written for: ``@controller("mine", supports=Supports(devices=("qube", "srv02")))``.

    Attributes:
        devices: device names (``qube``, ``srv02``, ``qube_disk``, ``nxt``); None: any device
            (a controller that reads nothing device-specific, like ``zero``).
        tasks: the scenario tasks it attempts (keys of :data:`TASKS`).
    """

    devices: tuple[str, ...] | None = None
    tasks: tuple[str, ...] = ("balance",)

    def __post_init__(self) -> None:
        if self.devices is not None and (not self.devices or not all(isinstance(d, str) and d for d in self.devices)):
            raise ValueError(f"Supports.devices: expected None or a non-empty tuple of device names, got {self.devices!r}")
        unknown = [t for t in self.tasks if t not in TASKS]
        if not self.tasks or unknown:
            raise ValueError(f"Supports.tasks: expected a non-empty tuple of {', '.join(TASKS)}, got {self.tasks!r}")

    def accepts_device(self, device: str) -> bool:
        return self.devices is None or device in self.devices

    def describe(self) -> str:
        """One line for ``furuta-bench list``: ``devices qube, srv02; tasks balance, swingup``."""
        devices = "any" if self.devices is None else ", ".join(self.devices)
        return f"devices {devices}; tasks {', '.join(self.tasks)}"


def supports_of(factory: object) -> Supports:
    """The factory's declaration, or the default (any device, balance) when it has none.

    Raises:
        ConfigError: ``supports`` is set to something that is not a :class:`Supports`.
    """
    declared = getattr(factory, "supports", None)
    if declared is None:
        return Supports()
    if not isinstance(declared, Supports):
        name = getattr(factory, "__qualname__", repr(factory))
        raise ConfigError(f"controller factory {name}: supports must be a furuta_bench.interfaces.Supports, got {type(declared).__name__}")
    return declared


@runtime_checkable
class Reference(Protocol):
    """Arm-angle reference ``theta_ref(t)`` in rad; accepts a float or an array of times (preview)."""

    def __call__(self, t): ...


@dataclasses.dataclass(frozen=True)
class ControllerContext:
    """What a controller may know when it is built.

    Attributes:
        device: the device's name (``qube``, ``srv02``, ``qube_disk``, ``nxt``...).
        prior: the controller's model of the plant: the device's parameter record
            (:class:`~furuta_bench.devices.furuta.params.FurutaParams` for the Furuta plants); the scenario
            decides how wrong it is.
        control_period: seconds between ``step`` calls.
        voltage_limit: the amplifier clamps commands to ``+-voltage_limit`` volts.
        reference: arm-angle reference ``theta_ref(t)``; callable on arrays for preview.
        measured_velocities: whether ``y[2:]`` carries velocity estimates from the sensor
            (filtered differentiation of the encoder angles). If False only ``y[:2]`` is
            meaningful and the controller must estimate velocities itself.
        tracked_limit: constraint ``|tracked channel| <= tracked_limit`` (the Furuta arm
            angle theta, rad) the controller should respect, or None (the scenario's
            ``tracked_limit``).
        options: controller-specific settings (``--set ctrl.NAME=VALUE``, over the device's
            default tuning for this controller); a factory must reject names it does not know.
        n_inputs: how many motors the device has: ``step`` returns a float when 1, else an
            array of this length.
    """

    device: str
    prior: Any
    control_period: float
    voltage_limit: float
    reference: Reference
    measured_velocities: bool = True
    tracked_limit: float | None = None
    options: Mapping[str, object] = dataclasses.field(default_factory=dict)
    n_inputs: int = 1

    @property
    def plant(self) -> str:
        """The device's name (the first wave's name for :attr:`device`)."""
        return self.device

    @property
    def theta_limit(self) -> float | None:
        """:attr:`tracked_limit` under its Furuta name (the first wave's), for contestants written before."""
        return self.tracked_limit


class Controller(Protocol):
    """A discrete-time controller; ``reset`` must restore the state it had when built."""

    def reset(self) -> None: ...

    def step(self, y: np.ndarray, t: float) -> float | np.ndarray:
        """Measurement ``y`` in the device's sensor layout (Furuta: ``[theta, alpha, dtheta, dalpha]``,
        float64) at time ``t`` -> volts (float), or an array of shape ``(n_inputs,)``."""
        ...

    # Optional: ``internals() -> Mapping[str, float]`` — scalars to log after every step
    # (state estimate, estimated disturbance, active mode...). The runner records them;
    # DIAGNOSTICS lists the keys the judge reads.


ControllerFactory = Callable[[ControllerContext], Controller]
"""``factory(context) -> controller``: a :class:`RegisteredController` (see :func:`controller`) or any plain callable."""


# --- registration ---------------------------------------------------------------------------------

_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
_DECLARED: dict[str, RegisteredController] = {}
_Built = TypeVar("_Built")


def _origin(build: object) -> str:
    return f"{getattr(build, '__module__', '?')}.{getattr(build, '__qualname__', type(build).__name__)}"


@dataclasses.dataclass(frozen=True)
class RegisteredController:
    """A contestant as the judge sees it: ``factory(context) -> controller``, with its declarations.

    :func:`controller` makes one and files it under :attr:`name`; constructing one directly gives
    the same factory without registering it (``furuta_controllers.learned:make_learned``, which
    needs ``ctrl.policy`` and so is no built-in).

    Attributes:
        name: the name results are filed under and ``--controller`` takes (letters, digits, ``_``).
        build: ``build(context, settings)`` (a function, or a class whose ``__init__`` takes them),
            or ``build(context)`` when ``settings_type`` is None.
        settings_type: the frozen settings dataclass (fields made with
            :func:`furuta_bench.core.options.option`, each with a default), or None: ``build``
            gets the raw ``context.options`` and must reject names it does not know.
        supports: the devices and tasks it declares.
        doc: its description; the first line is ``furuta-bench list``'s summary (default: the
            docstring of ``build``). It is also the object's ``__doc__``.
        module: the module the declaration is written in (default: ``build``'s module).
    """

    name: str
    build: Callable[..., Controller]
    settings_type: type | None = None
    supports: Supports = Supports()
    doc: str | None = None
    module: str | None = None

    def __post_init__(self) -> None:
        _check_declaration(self.name, self.settings_type, self.supports)
        if isinstance(self.build, RegisteredController) or not callable(self.build):
            raise TypeError(f"controller {self.name}: decorate the build function or class, not a {type(self.build).__name__}")
        if self.doc is None:
            object.__setattr__(self, "doc", getattr(self.build, "__doc__", None) or "")
        if self.module is None:
            object.__setattr__(self, "module", getattr(self.build, "__module__", None) or "__main__")
        object.__setattr__(self, "__doc__", self.doc)  # what furuta-bench list and the docs read

    def __call__(self, context: ControllerContext) -> Controller:
        """Build the controller: coerce ``context.options`` against :attr:`settings_type` (one-line ConfigError), then call :attr:`build`."""
        if self.settings_type is None:
            return self.build(context)
        return self.build(context, settings_from_options(self.settings_type(), context.options, self.name))

    @property
    def summary(self) -> str:
        """The first line of :attr:`doc` (empty if it has none)."""
        lines = self.doc.strip().splitlines()
        return lines[0].strip() if lines else ""


def controller(name: str, *, settings: type | None = None, supports: Supports = Supports(), doc: str | None = None) -> Callable[[_Built], _Built]:
    """Register the decorated function or class as the controller ``name``, where it is written.

    ``@controller("mpc", settings=MPCSettings, supports=Supports(devices=("qube",)))`` over
    ``def build(context, settings)`` (or ``def build(context)`` without ``settings``), or over a
    class whose ``__init__(self, context, settings)`` builds the controller. The decorator
    returns the object itself, unchanged (a class stays a class); the process-wide registry holds
    the :class:`RegisteredController` (:func:`declared_controllers`). Stacked decorators register
    several names; ``doc`` gives each its own description (default: the object's docstring).

    Importing the same module again (a reload, a file loaded twice) replaces its registrations;
    two different objects under one name is a ConfigError naming both.

    Raises:
        ValueError: ``name`` is not letters, digits and ``_`` starting with a letter.
        TypeError: ``settings`` is not a settings dataclass with a default for every option,
            ``supports`` not a :class:`Supports`, or the decorated object is not callable.
        ConfigError: another object is already registered under ``name``.
    """
    module = sys._getframe(1).f_globals.get("__name__") or "__main__"  # where the declaration is written
    _check_declaration(name, settings, supports)  # a bad argument fails on the decorator's own line

    def register(build: _Built) -> _Built:
        entry = RegisteredController(name, build, settings, supports, doc, module)
        _register(entry)
        return build

    return register


def _check_declaration(name: object, settings: object, supports: object) -> None:
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ValueError(f"controller name {name!r}: expected letters, digits and _, starting with a letter (e.g. 'my_mpc')")
    if settings is not None:
        if not (isinstance(settings, type) and dataclasses.is_dataclass(settings)):
            raise TypeError(f"controller {name}: settings must be a settings dataclass (the class itself), got {settings!r}")
        required = [info.name for info in describe_settings(settings) if info.default is dataclasses.MISSING]
        if required:
            raise TypeError(f"controller {name}: settings {settings.__name__}: every option needs a default; {', '.join(required)} has none")
    if not isinstance(supports, Supports):
        raise TypeError(f"controller {name}: supports must be a furuta_bench.interfaces.Supports, got {type(supports).__name__}")


def _register(entry: RegisteredController) -> None:
    existing = _DECLARED.get(entry.name)
    if existing is not None and (existing.module, _origin(existing.build)) != (entry.module, _origin(entry.build)):
        first, second = f"{_origin(existing.build)} (in {existing.module})", f"{_origin(entry.build)} (in {entry.module})"
        raise ConfigError(f"controller {entry.name!r} is declared twice: by {first} and by {second}")
    _DECLARED[entry.name] = entry


def declared_controllers() -> dict[str, RegisteredController]:
    """Every controller :func:`controller` has registered in this process so far, by name (sorted).

    Only imported modules have registered theirs: the judge's registry
    (:mod:`furuta_bench.execution.registry`) imports the module it needs first.
    """
    return dict(sorted(_DECLARED.items()))
