"""Physical parameters of the Lego Mindstorms NXT two-wheeled balancing robot (NXTway-GS).

One frozen dataclass, one preset. Every number is in SI units (volts, not the document's
millivolts) with its source; ``docs/nxt.md`` has the table. The MJCF ``src/furuta_bench/models/nxtway_gs.xml``
encodes the same numbers and :func:`furuta_bench.devices.nxt.mjcf.apply_params` writes them
into it through ``MjSpec``, so the simulation and the analytic model of
:mod:`furuta_bench.devices.nxt.dynamics` read one source of truth.

Symbols follow Y. Yamamoto, *NXTway-GS Model-Based Design*, Cybernet Systems, rev. 1.4 (2009),
section 3.1 ("[NXT]" below). As in :class:`furuta_bench.devices.furuta.params.FurutaParams`, quantities the
document derives from others (``Jw = m R^2 / 2``, ``L = H / 2``...) are stored fields filled in
by the preset, so each can be overridden on its own; change the ones they come from together.
"""

from __future__ import annotations

import dataclasses

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import quantity
from furuta_bench.core.param_record import ParamsRecord

__all__ = ["NXTParams", "NXTWAY_GS", "PWM_FULL_SCALE"]

PWM_FULL_SCALE = 100
"""Motor command resolution: an int8 PWM duty in whole percent, -100..100 ([NXT] Table 2-2 and
the generated code's ``(int8_T)`` cast of a duty saturated to +-100)."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class NXTParams(ParamsRecord):
    """Parameters of a two-wheeled inverted pendulum driven by two DC motors ([NXT] sec. 3.1).

    Frames: x forward, y to the left along the wheel axle, z up. ``theta`` is the mean wheel
    angle (positive rolls forward, +x), ``psi`` the body pitch from vertical (positive leans
    forward), ``phi`` the yaw (counter-clockwise seen from above). These are the document's
    signs (its eq. 3.1-3.5).
    """

    device: str
    """Human-readable name of the robot these numbers describe."""

    g: float = quantity(default=9.81, low=0.1, high=100.0)
    """Gravitational acceleration, m / s^2."""

    # --- wheels -------------------------------------------------------------------------------
    m: float = quantity(low=1e-4, high=100.0)
    """Mass of one wheel, kg."""
    R: float = quantity(low=1e-3, high=10.0)
    """Wheel radius, m."""
    Jw: float = quantity(low=1e-9, high=100.0)
    """Wheel inertia about its axle, kg m^2 ([NXT]: m R^2 / 2)."""
    Jw_diameter: float = quantity(low=1e-9, high=100.0)
    """Wheel inertia about a diameter, kg m^2 (MJCF only: the document's yaw model leaves it out)."""
    wheel_width: float = quantity(low=1e-4, high=10.0)
    """Tyre width, m (MJCF geometry only)."""

    # --- body ---------------------------------------------------------------------------------
    M: float = quantity(low=1e-4, high=1000.0)
    """Body mass (everything but the wheels), kg."""
    W: float = quantity(low=1e-3, high=10.0)
    """Body width = distance between the wheels' mid-planes, m."""
    D: float = quantity(low=1e-3, high=10.0)
    """Body depth, m."""
    H: float = quantity(low=1e-3, high=10.0)
    """Body height, m."""
    L: float = quantity(low=1e-3, high=10.0)
    """Distance from the wheel axle to the body's centre of mass, m ([NXT]: H / 2)."""
    J_psi: float = quantity(low=1e-9, high=1000.0)
    """Body pitch inertia about its centre of mass, kg m^2 ([NXT]: M L^2 / 3)."""
    J_phi: float = quantity(low=1e-9, high=1000.0)
    """Body yaw inertia about its centre of mass, kg m^2 ([NXT]: M (W^2 + D^2) / 12)."""
    J_roll: float = quantity(low=1e-9, high=1000.0)
    """Body roll inertia about its centre of mass, kg m^2 (MJCF only; not in the document)."""

    # --- motors -------------------------------------------------------------------------------
    Jm: float = quantity(low=0.0, high=1e-2)
    """Rotor inertia of one DC motor, kg m^2 (reflected to the wheel as n^2 Jm)."""
    Rm: float = quantity(low=0.01, high=1000.0)
    """Armature resistance, ohm."""
    Kb: float = quantity(low=1e-4, high=10.0)
    """Back-EMF constant, V s / rad."""
    Kt: float = quantity(low=1e-4, high=10.0)
    """Torque constant, N m / A."""
    n: float = quantity(low=0.01, high=1000.0)
    """Gear ratio, motor turns per wheel turn relative to the body."""
    fm: float = quantity(low=0.0, high=100.0)
    """Viscous friction between body and motor (each wheel), N m s / rad."""
    fw: float = quantity(low=0.0, high=100.0)
    """Viscous friction between wheel and floor (each wheel), N m s / rad."""

    # --- power and floor ----------------------------------------------------------------------
    V_B: float = quantity(low=1.0, high=100.0)
    """Battery voltage, V. The largest motor voltage is ``V_max = 1.089 V_B - 0.625`` ([NXT]
    eq. 6.1, written there with V_B in mV: 0.001089 V_B - 0.625)."""
    floor_friction: float = quantity(low=1e-3, high=10.0)
    """Sliding friction coefficient between tyre and floor (MuJoCo contact ``friction[0]``)."""

    def __post_init__(self) -> None:
        self.check_ranges()
        if self.wheel_width >= self.W:
            raise ConfigError(f"NXTParams.wheel_width: the tyres ({self.wheel_width} m) must be narrower than the track W = {self.W} m")

    # --- derived quantities (never stored) ---------------------------------------------------
    @property
    def V_max(self) -> float:
        """Motor voltage at 100 % PWM, V ([NXT] eq. 6.1 in volts)."""
        return 1.089 * self.V_B - 0.625

    @property
    def alpha(self) -> float:
        """Motor torque per volt on one wheel, n Kt / Rm, N m / V ([NXT] eq. 3.25)."""
        return self.n * self.Kt / self.Rm

    @property
    def beta(self) -> float:
        """Damping between body and one wheel, n^2 Kt Kb / Rm + fm, N m s / rad.

        [NXT] eq. 3.25 writes ``n Kt Kb / Rm + fm``; the back-EMF of a motor turning ``n`` times
        the wheel gives ``n^2``. The two agree for the document's ``n = 1``.
        """
        return self.n**2 * self.Kt * self.Kb / self.Rm + self.fm


# Sources (full references and the table in docs/nxt.md):
#   [NXT]  Y. Yamamoto, NXTway-GS Model-Based Design, Cybernet Systems, rev. 1.4 (2009), sec. 3.1
#          (stored as roslovets/GMP COURSE/4_Modeling/NXTway-GS Model-Based Design.pdf). It takes
#          Rm, Kb, Kt from its ref. [2] and calls Jm, n, fm, fw values "that seem to be appropriate".
#   [GMP]  roslovets/GMP params/gb_params.m: K_PWM = 8.087 1/V, which is [NXT] eq. 6.1 at 8000 mV.
#   [GEO]  our geometric estimate where the document gives no number (MJCF-only quantities).
#   [MJ]   our choice for the MuJoCo contact, measured in docs/nxt.md (slip <= 1 %).
_m, _R, _M, _W, _D, _H = 0.03, 0.04, 0.6, 0.14, 0.04, 0.144  # [NXT]
NXTWAY_GS = NXTParams(
    device="Lego Mindstorms NXT two-wheeled balancing robot (NXTway-GS)",
    g=9.81,  # [NXT]
    m=_m,  # [NXT]
    R=_R,  # [NXT]
    Jw=_m * _R**2 / 2,  # [NXT] m R^2 / 2 = 2.4e-5
    Jw_diameter=_m * _R**2 / 4,  # [GEO] thin disk
    wheel_width=0.02,  # [GEO] NXT tyre width (Wolfram LEGOSegway uses R = 0.035 m; no width in [NXT])
    M=_M,  # [NXT]
    W=_W,  # [NXT]
    D=_D,  # [NXT]
    H=_H,  # [NXT]
    L=_H / 2,  # [NXT] H / 2 = 0.072
    J_psi=_M * (_H / 2) ** 2 / 3,  # [NXT] M L^2 / 3 = 1.0368e-3
    J_phi=_M * (_W**2 + _D**2) / 12,  # [NXT] M (W^2 + D^2) / 12 = 1.06e-3
    J_roll=_M * (_W**2 + _H**2) / 12,  # [GEO] box W x H about the forward axis
    Jm=1e-5,  # [NXT]
    Rm=6.69,  # [NXT] from its ref. [2]
    Kb=0.468,  # [NXT] from its ref. [2]
    Kt=0.317,  # [NXT] from its ref. [2]
    n=1.0,  # [NXT]
    fm=0.0022,  # [NXT]
    fw=0.0,  # [NXT]
    V_B=8.0,  # [GMP] 8000 mV -> V_max = 8.087 V
    floor_friction=1.0,  # [MJ] rubber tyre on a hard floor; slip measured in docs/nxt.md
)
