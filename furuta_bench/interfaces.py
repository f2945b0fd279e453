"""The contract between the judge (furuta_bench) and the contestants (furuta_controllers).

A controller is built by a *factory* from a :class:`ControllerContext`: the prior model the
scenario allows it to know (parameters, not the MuJoCo plant), its control period, the voltage
limit and the reference it must track. The runner then calls ``step(y, t)`` once per control
period with the measurement ``y`` and expects a voltage back.

Controllers are found through the ``furuta_bench.controllers`` entry-point group, so a package
of your own can register controllers without touching this one::

    [project.entry-points."furuta_bench.controllers"]
    my_lqr = "my_package.control:make_my_lqr"
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Protocol, runtime_checkable

import numpy as np

from furuta_bench.params import FurutaParams

__all__ = ["Reference", "ControllerContext", "Controller", "ControllerFactory"]


@runtime_checkable
class Reference(Protocol):
    """Arm-angle reference ``theta_ref(t)`` in rad; accepts a float or an array of times (preview)."""

    def __call__(self, t): ...


@dataclasses.dataclass(frozen=True)
class ControllerContext:
    """What a controller may know when it is built.

    Attributes:
        plant: ``qube`` or ``srv02``.
        prior: the controller's model of the plant (the scenario decides how wrong it is).
        control_period: seconds between ``step`` calls.
        voltage_limit: the amplifier clamps commands to ``+-voltage_limit`` volts.
        reference: arm-angle reference ``theta_ref(t)``; callable on arrays for preview.
        measured_velocities: whether ``y[2:]`` carries velocity estimates from the sensor
            (filtered differentiation of the encoder angles). If False only ``y[:2]`` is
            meaningful and the controller must estimate velocities itself.
        theta_limit: arm-angle constraint ``|theta| <= theta_limit`` (rad) the controller
            should respect, or None.
        options: controller-specific settings (``--set ctrl.NAME=VALUE``); a factory must
            reject names it does not know.
    """

    plant: str
    prior: FurutaParams
    control_period: float
    voltage_limit: float
    reference: Reference
    measured_velocities: bool = True
    theta_limit: float | None = None
    options: Mapping[str, float] = dataclasses.field(default_factory=dict)


class Controller(Protocol):
    """A discrete-time controller; ``reset`` must restore the state it had when built."""

    def reset(self) -> None: ...

    def step(self, y: np.ndarray, t: float) -> float:
        """Measurement ``y = [theta, alpha, dtheta, dalpha]`` (float64, shape (4,)) at time ``t`` -> volts."""
        ...

    # Optional: ``internals() -> Mapping[str, float]`` — scalars to log after every step
    # (state estimate, estimated disturbance, active mode...). The runner records them.


ControllerFactory = Callable[[ControllerContext], Controller]
"""``factory(context) -> controller``; registered under the ``furuta_bench.controllers`` entry points."""

