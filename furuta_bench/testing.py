"""Public conformance check for controllers, like scikit-learn's ``check_estimator``.

``check_controller(factory)`` raises AssertionError with a specific message when a controller
breaks the contract of :mod:`furuta_bench.interfaces`:

- ``step`` returns a finite real number (float or numpy scalar) for plausible measurements;
- ``reset`` restores determinism: the same measurements after ``reset`` give the same outputs;
- two instances from the same context are independent (stepping one never changes the other);
- building the controller does not change the context it was given.
"""

from __future__ import annotations

import dataclasses
import math
import numbers

import numpy as np

from furuta_bench.interfaces import ControllerContext, ControllerFactory
from furuta_bench.params import params_for
from furuta_bench.references import Step

__all__ = ["default_context", "measurement_sequence", "check_controller"]


def default_context(plant: str = "qube", control_period: float = 0.01) -> ControllerContext:
    """A context like a tracking scenario's: preset prior, 10 V, a step reference at 0.05 s."""
    params = params_for(plant)
    return ControllerContext(
        plant=plant,
        prior=params,
        control_period=control_period,
        voltage_limit=params.V_max,
        reference=Step(value=0.2, time=0.05),
        theta_limit=math.pi / 2,
    )


def measurement_sequence(n: int = 60, seed: int = 0, near_upright: bool = True) -> np.ndarray:
    """Plausible measurements ``(n, 4)``: small angles and rates near upright (or hanging)."""
    rng = np.random.default_rng(seed)
    y = np.cumsum(rng.normal(0.0, [0.004, 0.003, 0.05, 0.08], size=(n, 4)), axis=0)
    if not near_upright:
        y[:, 1] += math.pi
    return y


def _outputs(controller, ys: np.ndarray, period: float) -> list[float]:
    out = []
    for k, y in enumerate(ys):
        u = controller.step(y.copy(), k * period)
        assert isinstance(u, numbers.Real) and not isinstance(u, bool), (
            f"step() must return a real number of volts, got {type(u).__name__}: {u!r}"
        )
        u = float(u)
        assert math.isfinite(u), f"step() returned a non-finite voltage {u!r} at tick {k}"
        out.append(u)
    return out


def check_controller(factory: ControllerFactory, context: ControllerContext | None = None) -> None:
    """Run every conformance check on the controllers ``factory`` builds (AssertionError on failure)."""
    context = context if context is not None else default_context()
    before = dataclasses.replace(context)
    period = context.control_period
    for near_upright in (True, False):
        ys = measurement_sequence(near_upright=near_upright)
        a = factory(context)
        a.reset()
        first = _outputs(a, ys, period)
        a.reset()
        again = _outputs(a, ys, period)
        assert first == again, "reset() did not restore the controller: the same measurements gave other outputs"

        b = factory(context)
        b.reset()
        a.reset()
        other = measurement_sequence(seed=1, near_upright=near_upright)
        interleaved = []
        for k, (ya, yb) in enumerate(zip(ys, other)):
            interleaved.append(float(a.step(ya.copy(), k * period)))
            b.step(yb.copy(), k * period)
        assert interleaved == first, "two controller instances share state: stepping one changed the other's outputs"
    assert context == before, "building the controller modified its ControllerContext"
