"""The contract between the judge (furuta_bench) and the contestants (furuta_controllers).

A controller is built by a *factory* from a :class:`ControllerContext`: which device it
controls, the prior model the scenario allows it to know (the device's parameters, not the
MuJoCo plant), its control period, the voltage limit and the reference it must track. The
runner then calls ``step(y, t)`` once per control period with the measurement ``y`` and expects
the command back: a real number of volts for a one-input device, a finite real
``numpy.ndarray`` of shape ``(n_inputs,)`` for a device with several motors (the NXT robot).
Anything else (a string, a bool, a list, a wrong shape, NaN) is a controller fault.

A factory may carry ``settings_type`` (its settings dataclass, see :mod:`furuta_bench.core.options`)
so ``furuta-bench list --controller NAME`` can describe its options, and ``supports`` (a
:class:`Supports`: the devices it is written for and the tasks it attempts). The judge refuses
to run a controller on a device it does not declare (one line, exit 2) instead of scoring the
crash, and the robustness leaderboard picks each controller's scenarios by its tasks. A factory
without ``supports`` is taken to accept every device and the ``balance`` task.

Controllers are found through the ``furuta_bench.controllers`` entry-point group, so a package
of your own can register controllers without touching this one::

    [project.entry-points."furuta_bench.controllers"]
    my_lqr = "my_package.control:make_my_lqr"
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from furuta_bench.core.errors import ConfigError

__all__ = ["Reference", "ControllerContext", "Controller", "ControllerFactory", "DIAGNOSTICS", "TASKS", "Supports", "supports_of"]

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
    """What a controller is written for: ``factory.supports = Supports(devices=("qube", "srv02"))``.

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
        theta_limit: arm-angle constraint ``|theta| <= theta_limit`` (rad) the controller
            should respect, or None.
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
    theta_limit: float | None = None
    options: Mapping[str, object] = dataclasses.field(default_factory=dict)
    n_inputs: int = 1

    @property
    def plant(self) -> str:
        """The device's name (the first wave's name for :attr:`device`)."""
        return self.device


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
"""``factory(context) -> controller``; registered under the ``furuta_bench.controllers`` entry points."""
