"""Energy-based swing-up (seed 002 sec. VII), and its hybrid with LQR.

The pendulum's energy about its pivot, zero at rest upright (``FurutaDynamics.pendulum_energy``
of the prior), changes with the pivot's acceleration ``a`` as
``dE/dt = mp lp cos(alpha) dalpha a`` (less damping), so

    a = sat_{a_max}( mu (E_ref - E) sign(dalpha cos alpha) ),   E_ref = 0

pumps energy in until the pendulum reaches upright (seed 002 eq. (2) of sec. VII, with
``sign(0) = +1`` so that it starts from rest). Seed 002 turns ``a`` into a voltage with a
static motor gain; on the QUBE the pendulum's reaction on the arm is as large as the arm's
own inertia, so we use the prior model's exact collocated inverse: the voltage for which the
arm's acceleration is ``a / Lr``. Seed 002's ``k_e = 0.15`` is in its own normalised input units, which it
does not state; ``mu`` here is in (m/s^2)/J. An arm-centring term keeps the arm inside its
travel (the QUBE trips at +-2 rad).

The hybrid (``swingup_lqr``) switches to LQR inside 5 deg of upright (seed 002's threshold)
and back to swing-up beyond 30 deg.
"""

from __future__ import annotations

import dataclasses
import math

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import option
from furuta_bench.devices.furuta.dynamics import FurutaDynamics
from furuta_bench.interfaces import ControllerContext, Supports, controller
from furuta_controllers._model import FURUTA_DEVICES
from furuta_controllers.compose import Switch
from furuta_controllers.lqr import LQR, LQRSettings

__all__ = ["SwingUpSettings", "EnergySwingUp", "energy_swingup", "swingup_lqr"]


@dataclasses.dataclass(frozen=True)
class SwingUpSettings:
    """Energy pump and arm centring (module docstring); ``catch_deg``/``release_deg`` are read
    by the hybrid ``swingup_lqr`` only. The class defaults are the QUBE's;
    other plants' defaults are their device's tuning (``src/furuta_bench/devices/furuta/srv02.py``: ``arm_damping = 10``,
    ``energy_margin = 0.1``), which the runner passes as options.

    The arm centring is added to the requested pivot acceleration as
    ``-Lr (arm_stiffness theta + arm_damping dtheta)``: without it the arm runs into the
    QUBE's +-2 rad limit before the pendulum is up.
    """

    mu: float = option(400.0, "energy gain, (m/s^2)/J", low=0.0)
    accel_limit: float = option(16.0, "largest pivot acceleration requested, m/s^2", low=0.0, low_exclusive=True)
    energy_margin: float = option(0.0, "target energy above rest upright, fraction of 2 mp g lp (covers friction losses)", low=0.0)
    arm_stiffness: float = option(200.0, "arm centring stiffness added to the pivot acceleration, 1/s^2", low=0.0)
    arm_damping: float = option(5.0, "arm centring damping added to the pivot acceleration, 1/s", low=0.0)
    catch_deg: float = option(
        5.0, "hybrid only: switch to LQR inside this angle of upright, deg (seed 002: 5)", low=0.0, high=180.0, low_exclusive=True
    )
    release_deg: float = option(30.0, "hybrid only: back to swing-up beyond this angle of upright, deg", low=0.0, high=180.0, low_exclusive=True)


class EnergySwingUp:
    """Pumps the pendulum's energy towards that of rest upright."""

    def __init__(self, context: ControllerContext, settings: SwingUpSettings = SwingUpSettings()) -> None:
        self.settings = settings
        self._dynamics = FurutaDynamics(context.prior)
        p = context.prior
        self._lr = p.Lr
        self._target = settings.energy_margin * 2.0 * p.mp * p.g * p.lp
        self._energy = 0.0

    def _theta_dd_per_volt(self, alpha: float) -> float:
        m11, m12 = self._dynamics.mass_matrix(alpha)[0]
        m22 = self._dynamics.params.Jp_pivot
        return self._dynamics.params.motor_gain * m22 / (m11 * m22 - m12 * m12)

    def reset(self) -> None:
        self._energy = 0.0

    def observe(self, y) -> float:
        """Update (and return) the pendulum energy of measurement ``y`` without computing a command:
        a hybrid controller calls it while another controller is active, so the logged energy has
        no gaps."""
        self._energy = self._dynamics.pendulum_energy((0.0, float(y[1]), 0.0, float(y[3])))
        return self._energy

    def step(self, y, t: float) -> float:
        s = self.settings
        alpha, dtheta, dalpha = float(y[1]), float(y[2]), float(y[3])
        energy = self.observe(y)
        direction = 1.0 if dalpha * math.cos(alpha) >= 0.0 else -1.0
        accel = s.mu * (self._target - energy) * direction - self._lr * (s.arm_stiffness * float(y[0]) + s.arm_damping * dtheta)
        accel = min(max(accel, -s.accel_limit), s.accel_limit)
        # Collocated inverse dynamics of the prior: theta_dd is affine in V, so the voltage
        # that gives theta_dd = accel / Lr (pendulum reaction and back-EMF included) is exact.
        x = (float(y[0]), alpha, dtheta, dalpha)
        free = self._dynamics.f(x, 0.0)[2]
        return (accel / self._lr - free) / self._theta_dd_per_volt(alpha)

    def internals(self) -> dict[str, float]:
        return {"energy": self._energy}


@controller("energy_swingup", settings=SwingUpSettings, supports=Supports(devices=FURUTA_DEVICES, tasks=("swingup",)))
def energy_swingup(context: ControllerContext, settings: SwingUpSettings) -> EnergySwingUp:
    """Energy-based swing-up alone (seed 002 sec. VII), with arm centring; it does not balance."""
    return EnergySwingUp(context, settings)


@controller("swingup_lqr", settings=SwingUpSettings, supports=Supports(devices=FURUTA_DEVICES, tasks=("swingup", "balance")))
def swingup_lqr(context: ControllerContext, settings: SwingUpSettings) -> Switch:
    """Energy swing-up, then LQR inside ``catch_deg`` of upright (options: the swing-up's)."""
    if settings.catch_deg > settings.release_deg:
        raise ConfigError(
            f"controller swingup_lqr: ctrl.catch_deg ({settings.catch_deg:g}) must not exceed ctrl.release_deg ({settings.release_deg:g})"
        )
    balance = LQR(dataclasses.replace(context, options={}), LQRSettings())
    return Switch(
        EnergySwingUp(context, settings),
        balance,
        catch_angle=math.radians(settings.catch_deg),
        release_angle=math.radians(settings.release_deg),
    )
