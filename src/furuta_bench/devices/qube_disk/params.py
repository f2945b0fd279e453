"""Parameters of the QUBE-Servo 2 with its inertia-disk module: one frozen dataclass, one preset.

The disk module replaces the pendulum module on the same motor and the same attachment hub,
so the motor numbers (``Rm, kt, km, Lm, Jm, V_max``) and the hub inertia ``J_hub`` are *read
from* :data:`furuta_bench.devices.furuta.params.QUBE_SERVO2` rather than written again: one source of truth.
The disk itself is seed 003 Fig. 7 (``m_d = 0.053 kg``, ``r_d = 0.0248 m``), a uniform disk
``J_d = m_d r_d^2 / 2`` (seed 003 eq. (7)).

Model (seed 003 eqs. (1)-(6) with ``L_m`` neglected, eq. (3))::

    J_total theta'' = (kt / Rm) V - (kt km / Rm + D_disk) theta'
    J_total = Jm + J_hub + J_disk

which is seed 003's eq. (8) ``theta / V = K / (s (tau s + 1))`` with ``K = (kt / Rm) / b`` and
``tau = J_total / b``, ``b = kt km / Rm + D_disk`` (see :attr:`DiskParams.K`, :attr:`DiskParams.tau`).
"""

from __future__ import annotations

import dataclasses

from furuta_bench.core.options import quantity
from furuta_bench.core.param_record import DC_MOTOR_RANGES, ParamsRecord
from furuta_bench.devices.furuta.params import QUBE_SERVO2

__all__ = ["DiskParams", "QUBE_DISK"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class DiskParams(ParamsRecord):
    """A direct-drive DC motor turning an inertia disk about a vertical axis (SI units)."""

    device: str
    """Human-readable name of the device these numbers describe."""

    # --- motor (direct drive: no gearbox) --------------------------------------------------------
    Rm: float = quantity(**DC_MOTOR_RANGES["Rm"])
    """Armature resistance, ohm."""
    kt: float = quantity(**DC_MOTOR_RANGES["kt"])
    """Motor torque constant, N m / A."""
    km: float = quantity(**DC_MOTOR_RANGES["km"])
    """Motor back-EMF constant, V s / rad."""
    Lm: float = quantity(**DC_MOTOR_RANGES["Lm"])
    """Armature inductance, H (used only when the motor's electrical dynamics are enabled)."""
    Jm: float = quantity(**DC_MOTOR_RANGES["Jm"])
    """Rotor inertia, kg m^2."""
    V_max: float = quantity(default=10.0, **DC_MOTOR_RANGES["V_max"])
    """Amplifier voltage limit, V: commands are clipped to [-V_max, V_max]."""

    # --- load ------------------------------------------------------------------------------------
    J_hub: float = quantity(low=0.0, high=100.0)
    """Module attachment hub on the motor shaft, kg m^2."""
    md: float = quantity(low=1e-4, high=100.0)
    """Disk mass, kg."""
    rd: float = quantity(low=1e-3, high=10.0)
    """Disk radius, m."""
    D_disk: float = quantity(default=0.0, low=0.0, high=100.0)
    """Viscous friction of the shaft, N m s / rad (no source gives one: 0, back-EMF damping only)."""

    def __post_init__(self) -> None:
        self.check_ranges()

    # --- derived quantities (never stored) -------------------------------------------------------
    @property
    def J_disk(self) -> float:
        """Uniform disk about its axis, md rd^2 / 2, kg m^2 (seed 003 eq. (7))."""
        return 0.5 * self.md * self.rd**2

    @property
    def J_total(self) -> float:
        """Everything on the motor shaft: Jm + J_hub + J_disk, kg m^2 (seed 003 eq. (5)'s J_eq)."""
        return self.Jm + self.J_hub + self.J_disk

    @property
    def motor_gain(self) -> float:
        """Stall torque per volt, kt / Rm, N m / V."""
        return self.kt / self.Rm

    @property
    def motor_damping(self) -> float:
        """Back-EMF damping, kt km / Rm, N m s / rad."""
        return self.kt * self.km / self.Rm

    @property
    def damping(self) -> float:
        """Total viscous damping b = kt km / Rm + D_disk, N m s / rad."""
        return self.motor_damping + self.D_disk

    @property
    def K(self) -> float:
        """Steady-state speed per volt of ``K / (s (tau s + 1))``, rad / (V s) (seed 003 eq. (8))."""
        return self.motor_gain / self.damping

    @property
    def tau(self) -> float:
        """Mechanical time constant of ``K / (s (tau s + 1))``, s (seed 003 eq. (8))."""
        return self.J_total / self.damping

    @property
    def electrical_time_constant(self) -> float:
        """Lm / Rm, s."""
        return self.Lm / self.Rm


# Sources (full references in src/furuta_bench/models/README.md, section "QUBE-Servo 2 inertia disk"):
#   [Q2]   Quanser QUBE-Servo 2 user manual / workbook parameter file, via QUBE_SERVO2
#          (src/furuta_bench/devices/furuta/params.py): the same motor and hub; seed 003 Fig. 9 prints the motor data.
#   [S003] seed 003 Fig. 7 (QUBE module parameters): the inertia disk.
QUBE_DISK = DiskParams(
    device="Quanser QUBE-Servo 2 with inertia disk module",
    Rm=QUBE_SERVO2.Rm,  # [Q2] 8.4 ohm
    kt=QUBE_SERVO2.kt,  # [Q2] 0.042 N m/A
    km=QUBE_SERVO2.km,  # [Q2] 0.042 V s/rad
    Lm=QUBE_SERVO2.Lm,  # [Q2] 1.16 mH
    Jm=QUBE_SERVO2.Jm,  # [Q2] 4.0e-6 kg m^2
    V_max=QUBE_SERVO2.V_max,  # seeds 001/003: +-10 V
    J_hub=QUBE_SERVO2.J_hub,  # [Q2] 0.6e-6 kg m^2, the same attachment hub
    md=0.053,  # [S003] Fig. 7
    rd=0.0248,  # [S003] Fig. 7
    D_disk=0.0,  # no source: back-EMF damping only (Quanser's disk model has no friction term)
)
