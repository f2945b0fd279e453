"""Physical parameters of the two Furuta plants: one frozen dataclass, one preset per device.

Every number of the simulated plants lives here, in SI units, with its source. The MJCF files
in ``src/furuta_bench/models/`` encode the same numbers (a test reads them back from the compiled ``MjModel``),
and the analytic models of :mod:`furuta_bench.devices.furuta.dynamics` read them from this dataclass, so the
simulation and the equations cannot drift apart. ``src/furuta_bench/models/README.md`` has the table of values,
their sources and why each was chosen where the sources disagree.

Geometry convention (see :mod:`furuta_bench.devices.furuta.conventions`): the arm turns about the vertical
motor axis; the pendulum pivot sits on the arm at distance ``Lr`` from that axis; the
pendulum's centre of mass is at distance ``lp`` from its pivot.
"""

from __future__ import annotations

import dataclasses

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import quantity
from furuta_bench.core.param_record import DC_MOTOR_RANGES, ParamsRecord

__all__ = ["FurutaParams", "QUBE_SERVO2", "SRV02_ROTPEN", "params_for"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class FurutaParams(ParamsRecord):
    """Parameters of a rotary (Furuta) pendulum driven by a DC motor through a gearbox.

    Motor torque on the arm (seed 000 eq. (2); for the QUBE ``Kg = eta_g = eta_m = 1``)::

        tau = eta_g * Kg * eta_m * kt * (V - Kg * km * dtheta) / Rm
    """

    device: str
    """Human-readable name of the device these numbers describe."""

    # --- motor and gearbox ------------------------------------------------------------------
    Rm: float = quantity(**DC_MOTOR_RANGES["Rm"])
    """Armature resistance, ohm."""
    kt: float = quantity(**DC_MOTOR_RANGES["kt"])
    """Motor torque constant, N m / A."""
    km: float = quantity(**DC_MOTOR_RANGES["km"])
    """Motor back-EMF constant, V s / rad."""
    Lm: float = quantity(**DC_MOTOR_RANGES["Lm"])
    """Armature inductance, H (only used when the motor's electrical dynamics are enabled)."""
    Jm: float = quantity(**DC_MOTOR_RANGES["Jm"])
    """Rotor inertia on the motor side of the gearbox, kg m^2 (reflected as Kg^2 * Jm)."""
    Kg: float = quantity(default=1.0, low=0.01, high=1000.0)
    """Total gear ratio, motor turns per arm turn (1 for the direct-drive QUBE)."""
    eta_g: float = quantity(default=1.0, low=0.0, high=1.0, low_exclusive=True)
    """Gearbox efficiency (dimensionless, 0 < eta_g <= 1)."""
    eta_m: float = quantity(default=1.0, low=0.0, high=1.0, low_exclusive=True)
    """Motor efficiency (dimensionless, 0 < eta_m <= 1)."""
    V_max: float = quantity(default=10.0, **DC_MOTOR_RANGES["V_max"])
    """Amplifier voltage limit, V: commands are clipped to [-V_max, V_max]."""

    # --- rotary arm ---------------------------------------------------------------------------
    mr: float = quantity(low=1e-4, high=100.0)
    """Arm mass, kg."""
    Lr: float = quantity(low=1e-3, high=10.0)
    """Distance from the motor axis to the pendulum pivot, m."""
    lr: float = quantity(low=0.0, high=10.0)
    """Distance from the motor axis to the arm's centre of mass, m."""
    Jr: float = quantity(low=1e-9, high=100.0)
    """Arm moment of inertia about its centre of mass, vertical axis, kg m^2."""
    J_hub: float = quantity(low=0.0, high=100.0)
    """Inertia fixed to the arm shaft on the load side (QUBE hub, SRV02 external gears), kg m^2."""
    Dr: float = quantity(low=0.0, high=100.0)
    """Viscous damping of the arm joint, N m s / rad."""
    K_cable: float = quantity(low=0.0, high=100.0)
    """Cable stiffness: restoring torque per radian of arm angle, N m / rad (seed 002 sec. II)."""
    arm_friction: float = quantity(default=0.0, low=0.0, high=100.0)
    """Coulomb (dry) friction torque on the arm, N m: MuJoCo's joint ``frictionloss``. It makes the
    motor's dead zone of seed 002 sec. III-B (no motion below ``arm_friction Rm / (eta Kg kt)``
    volts). Off by default; the analytic models ignore it."""

    # --- pendulum -----------------------------------------------------------------------------
    mp: float = quantity(low=1e-4, high=100.0)
    """Pendulum mass, kg."""
    Lp: float = quantity(low=1e-3, high=10.0)
    """Pendulum total length, m (geometry; the dynamics use ``lp``)."""
    lp: float = quantity(low=1e-3, high=10.0)
    """Distance from the pendulum pivot to its centre of mass, m."""
    Jp: float = quantity(low=1e-9, high=100.0)
    """Pendulum moment of inertia about its centre of mass, about an axis normal to the rod, kg m^2."""
    Jp_axial: float = quantity(low=1e-12, high=100.0)
    """Pendulum moment of inertia about its own long axis, kg m^2 (small, nonzero for a real rod)."""
    Dp: float = quantity(low=0.0, high=100.0)
    """Viscous damping of the pendulum joint, N m s / rad."""

    g: float = quantity(default=9.81, low=0.1, high=100.0)
    """Gravitational acceleration, m / s^2."""

    def __post_init__(self) -> None:
        self.check_ranges()
        if self.lp > self.Lp:
            raise ConfigError(f"FurutaParams.lp: the centre of mass ({self.lp} m) must lie on the pendulum (Lp = {self.Lp} m)")

    # --- derived quantities (never stored) -------------------------------------------------------
    @property
    def eta(self) -> float:
        """Combined efficiency eta_g * eta_m."""
        return self.eta_g * self.eta_m

    @property
    def motor_gain(self) -> float:
        """Stall torque per volt on the arm, eta Kg kt / Rm, N m / V."""
        return self.eta * self.Kg * self.kt / self.Rm

    @property
    def motor_damping(self) -> float:
        """Back-EMF damping on the arm, eta Kg^2 kt km / Rm, N m s / rad."""
        return self.eta * self.Kg**2 * self.kt * self.km / self.Rm

    @property
    def dead_zone_voltage(self) -> float:
        """Voltage below which the arm does not start moving from rest, V (``arm_friction / motor_gain``)."""
        return self.arm_friction / self.motor_gain

    @property
    def J_rotor_reflected(self) -> float:
        """Rotor inertia seen at the arm, Kg^2 Jm, kg m^2."""
        return self.Kg**2 * self.Jm

    @property
    def J_arm(self) -> float:
        """Everything that turns rigidly with the arm, about the motor axis, kg m^2.

        Arm (parallel-axis theorem) + load-side hub/gears + reflected rotor.
        """
        return self.Jr + self.mr * self.lr**2 + self.J_hub + self.J_rotor_reflected

    @property
    def Jp_pivot(self) -> float:
        """Pendulum inertia about its pivot (normal axis), Jp + mp lp^2, kg m^2."""
        return self.Jp + self.mp * self.lp**2

    @property
    def electrical_time_constant(self) -> float:
        """Lm / Rm, s."""
        return self.Lm / self.Rm


# Sources, abbreviated (full references in src/furuta_bench/models/README.md):
#   [Q2]   Quanser QUBE-Servo 2 user manual / rotary-pendulum workbook parameter file
#          (qube2_rotpen_param.m); the same motor data are in seed 003 Fig. 9 and seed 001 sec. 4.
#   [D002] seed 002 Table III: final identified QUBE model (hardware), used to choose the
#          damping, the cable stiffness and the arm inertia where the published sources disagree.
#   [S000] seed 000 Table 2 (SRV02 + ROTPEN), torque law eq. (2).
#   [SRV]  Quanser SRV02 user manual / config_srv02.m (motor, gears, efficiencies, Beq).
#   [ROT]  Quanser ROTPEN user manual / config_sp.m (arm inertia about its centre of mass).
#   [GEO]  our geometric estimate (rod radius), where no source gives a number.
QUBE_SERVO2 = FurutaParams(
    device="Quanser QUBE-Servo 2 with rotary pendulum module",
    Rm=8.4,  # [Q2]
    kt=0.042,  # [Q2]
    km=0.042,  # [Q2]
    Lm=1.16e-3,  # [Q2] seed 003 Fig. 9
    Jm=4.0e-6,  # [Q2] seed 003 Fig. 9
    V_max=10.0,  # amplifier range used by seeds 001/003 (the QUBE amplifier itself clamps at 15 V)
    mr=0.095,  # [Q2]
    Lr=0.085,  # [Q2]
    lr=0.0,  # effective: Quanser's Jr (below) is used as the arm's inertia about the motor axis
    Jr=0.095 * 0.085**2 / 12,  # [Q2] mr Lr^2 / 12 = 5.72e-5; matches [D002] A(4,2), see README
    J_hub=0.6e-6,  # [Q2] module attachment hub (mh = 0.0106 kg, rh = 0.0111 m)
    Dr=3.0e-4,  # [D002] A(3,3) = -4.878 1/s minus back-EMF damping
    K_cable=9.3e-4,  # [D002] A(3,1) = -8.824 1/s^2 times the arm's effective inertia
    mp=0.024,  # [Q2]
    Lp=0.129,  # [Q2]
    lp=0.129 / 2,  # [Q2] uniform rod
    Jp=0.024 * 0.129**2 / 12,  # [Q2] mp Lp^2 / 12 = 3.33e-5
    Jp_axial=0.5 * 0.024 * 0.0048**2,  # [GEO] solid rod, radius 4.8 mm
    Dp=6.0e-5,  # [D002] A(4,4) = -0.983 1/s
)

_SRV02_Kge = 5.0  # high-gear external ratio: 24-, 2x72-, 120-tooth gears [SRV]
SRV02_ROTPEN = FurutaParams(
    device="Quanser SRV02 (high gear) with ROTPEN rotary pendulum",
    Rm=2.6,  # [SRV]
    kt=7.68e-3,  # [SRV]
    km=7.68e-3,  # [SRV]
    Lm=0.18e-3,  # [SRV]
    Jm=3.9e-7,  # [SRV] rotor (SRV02-E, no tachometer)
    Kg=14.0 * _SRV02_Kge,  # [SRV] internal 14:1 planetary x external 5:1 = 70
    eta_g=0.90,  # [SRV]
    eta_m=0.69,  # [SRV]
    V_max=10.0,  # [SRV] DAC range (VMAX_DAC = 10 V)
    mr=0.257,  # [S000] Table 2
    Lr=0.216,  # [S000] Table 2
    lr=0.0619,  # [S000] Table 2
    Jr=0.257 * 0.2159**2 / 12,  # [ROT] mr Lr^2 / 12 = 9.98e-4, about the centre of mass
    # [SRV] external gears J24 + 2 J72 + J120 (uniform disks), summed as config_srv02.m does
    J_hub=(0.005 * (0.25 * 0.0254) ** 2 + 2 * 0.030 * (0.75 * 0.0254) ** 2 + 0.083 * (1.25 * 0.0254) ** 2) / 2,
    Dr=0.015,  # [SRV] Beq, high gear, seen at the load
    K_cable=0.0,  # no measurement for the SRV02: off by default, overridable
    mp=0.127,  # [S000] Table 2
    Lp=0.337,  # [S000] Table 2
    lp=0.156,  # [S000] Table 2
    Jp=0.0012,  # [S000] Table 2 (about the centre of mass, = mp Lp^2 / 12)
    Jp_axial=0.5 * 0.127 * 0.0048**2,  # [GEO] solid rod, radius 4.8 mm
    Dp=0.0024,  # [S000] Table 2
)


def params_for(plant: str) -> FurutaParams:
    """The preset parameters of a device by its short name (``qube``, ``srv02``, ...)."""
    from furuta_bench.devices import get_device

    return get_device(plant).params
