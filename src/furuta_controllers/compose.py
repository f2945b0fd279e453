"""Composition instead of inheritance: controllers built from controllers.

``Switch`` runs a swing-up controller until the pendulum enters the catch region, then a
balance controller (seed 002 sec. VII: 5 deg), and falls back to swing-up if the pendulum
leaves the release region. ``WithObserver`` feeds a controller the state estimate of an
observer instead of the raw measurement.
"""

from __future__ import annotations

import math

from furuta_bench.core.errors import ConfigError
from furuta_controllers._model import wrap

__all__ = ["Switch", "WithObserver"]


class Switch:
    """Hybrid controller: ``swing_up`` away from upright, ``balance`` near it.

    Args:
        catch_angle: switch to ``balance`` when ``|alpha| < catch_angle`` (rad, alpha wrapped).
        release_angle: switch back to ``swing_up`` when ``|alpha| > release_angle``.
    """

    def __init__(self, swing_up, balance, *, catch_angle: float = math.radians(5.0), release_angle: float = math.radians(30.0)) -> None:
        if not 0.0 < catch_angle <= release_angle:
            raise ConfigError(
                f"Switch needs 0 < catch angle <= release angle, got {math.degrees(catch_angle):g} deg and {math.degrees(release_angle):g} deg"
            )
        self.swing_up, self.balance = swing_up, balance
        self.catch_angle, self.release_angle = catch_angle, release_angle
        self.reset()

    def reset(self) -> None:
        self.swing_up.reset()
        self.balance.reset()
        self._balancing = False

    def step(self, y, t: float) -> float:
        alpha = abs(wrap(float(y[1])))
        if self._balancing and alpha > self.release_angle:
            self._balancing = False
            self.swing_up.reset()
        elif not self._balancing and alpha < self.catch_angle:
            self._balancing = True
            self.balance.reset()
        if self._balancing:
            observe = getattr(self.swing_up, "observe", None)
            if observe is not None:  # keep the swing-up's logged quantities (energy) defined while balancing
                observe(y)
            return self.balance.step(y, t)
        return self.swing_up.step(y, t)

    def internals(self) -> dict[str, float]:
        """``mode`` (0 swing-up, 1 balance) and both parts' internals (the swing-up's stay current
        through its ``observe`` while the balance controller acts)."""
        values = {"mode": 1.0 if self._balancing else 0.0}
        for part in (self.swing_up, self.balance):
            method = getattr(part, "internals", None)
            if method is not None:
                values.update(method())
        return values


class WithObserver:
    """``controller.step(observer.estimate(y), t)``, then ``observer.predict(u)``.

    The observer must provide ``reset()``, ``update(y) -> x_hat`` and ``predict(u)``.
    """

    def __init__(self, observer, controller) -> None:
        self.observer, self.controller = observer, controller

    def reset(self) -> None:
        self.observer.reset()
        self.controller.reset()

    def step(self, y, t: float) -> float:
        x_hat = self.observer.update(y)
        u = float(self.controller.step(x_hat, t))
        self.observer.predict(u)
        return u

    def internals(self) -> dict[str, float]:
        values = dict(self.observer.internals())
        method = getattr(self.controller, "internals", None)
        if method is not None:
            values.update(method())
        return values
