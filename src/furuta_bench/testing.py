"""Public conformance check for controllers, like scikit-learn's ``check_estimator``.

``check_controller(factory)`` raises AssertionError with a specific message when a controller
breaks the contract of :mod:`furuta_bench.interfaces`:

- ``step`` returns a finite real number (float or numpy scalar, not a bool or a string) for
  plausible measurements, or for a multi-input device a finite real array of shape
  ``(n_inputs,)`` (the runner's guard, :func:`furuta_bench.sim.runner.command_error`, applies the
  same rule);
- ``reset`` restores determinism: the same measurements after ``reset`` give the same outputs;
- two instances from the same context are independent (stepping one never changes the other);
- building the controller does not change the context it was given (compared with a deep
  copy, so writing into ``context.options`` is caught).
"""

from __future__ import annotations

import copy
import math

import numpy as np

from furuta_bench.device_check import check_device  # noqa: E402  (the devices' check, beside the controllers')
from furuta_bench.devices import get_device
from furuta_bench.interfaces import ControllerContext, ControllerFactory
from furuta_bench.sim.references import Step

__all__ = ["default_context", "measurement_sequence", "check_controller", "check_device"]


def default_context(plant: str = "qube", control_period: float = 0.01) -> ControllerContext:
    """A context like a tracking scenario's: preset prior, its voltage limit, a step reference at 0.05 s."""
    device = get_device(plant)
    params = device.params
    return ControllerContext(
        device=plant,
        prior=params,
        control_period=control_period,
        voltage_limit=device.voltage_limit(params),
        reference=Step(value=0.2, time=0.05),
        tracked_limit=math.pi / 2,
        n_inputs=device.n_inputs,
    )


_FURUTA_STEPS = (0.004, 0.003, 0.05, 0.08)  # rad and rad/s per sample of the random walk


def measurement_sequence(n: int = 60, seed: int = 0, near_upright: bool = True, plant: str = "qube") -> np.ndarray:
    """Plausible measurements ``(n, n_y)`` of a device: random walks of small angles and rates
    about upright (or with the balanced channel hanging, ``near_upright=False``)."""
    device = get_device(plant)
    labels = device.measurement_labels
    if labels == ("theta", "alpha", "dtheta", "dalpha"):
        steps = np.array(_FURUTA_STEPS)
    else:
        rates = set(device.state_names[device.n_state // 2 :])
        steps = np.array([0.05 if name in rates else 0.004 for name in labels])
    rng = np.random.default_rng(seed)
    y = np.cumsum(rng.normal(0.0, steps, size=(n, len(labels))), axis=0)
    if not near_upright and device.balanced is not None and device.balanced in labels:
        y[:, labels.index(device.balanced)] += math.pi
    return y


def _outputs(controller, ys: np.ndarray, period: float, n_inputs: int = 1) -> list:
    from furuta_bench.sim.runner import command_error

    out = []
    for k, y in enumerate(ys):
        u = controller.step(y.copy(), k * period)
        problem = command_error(u, n_inputs)
        assert problem is None, f"tick {k}: {problem}"
        out.append(float(u) if n_inputs == 1 else tuple(float(v) for v in u))
    return out


def check_controller(factory: ControllerFactory, context: ControllerContext | None = None) -> None:
    """Run every conformance check on the controllers ``factory`` builds (AssertionError on failure)."""
    context = context if context is not None else default_context()
    before = copy.deepcopy(context)
    period = context.control_period
    n_inputs = context.n_inputs
    for near_upright in (True, False):
        ys = measurement_sequence(near_upright=near_upright, plant=context.device)
        a = factory(context)
        a.reset()
        first = _outputs(a, ys, period, n_inputs)
        a.reset()
        again = _outputs(a, ys, period, n_inputs)
        assert first == again, "reset() did not restore the controller: the same measurements gave other outputs"

        b = factory(context)
        b.reset()
        a.reset()
        other = measurement_sequence(seed=1, near_upright=near_upright, plant=context.device)
        interleaved = []
        for k, (ya, yb) in enumerate(zip(ys, other)):
            u = a.step(ya.copy(), k * period)
            interleaved.append(float(u) if n_inputs == 1 else tuple(float(v) for v in u))
            b.step(yb.copy(), k * period)
        assert interleaved == first, "two controller instances share state: stepping one changed the other's outputs"
    assert context == before and dict(context.options) == dict(before.options), "building the controller modified its ControllerContext"
