"""Analytic models of the Furuta pendulum: nonlinear EOM, Jacobians, linearisation, energy.

Two variants, built from the same :class:`~furuta_bench.devices.furuta.params.FurutaParams`:

``exact``
    The rigid-body equations of the MJCF model (Euler-Lagrange with the full pendulum
    inertia, as in seed 002 sec. II). With ``q = [theta, alpha]``::

        M(alpha) qdd + c(q, qd) = tau(V, dtheta) - [Dr dtheta + K_cable theta, Dp dalpha]

        M11 = J_arm + mp Lr^2 + (mp lp^2 + Jp) sin^2(alpha) + Jp_axial cos^2(alpha)
        M12 = -mp Lr lp cos(alpha)
        M22 = Jp + mp lp^2
        c1  = 2 k sin(alpha) cos(alpha) dtheta dalpha + mp Lr lp sin(alpha) dalpha^2
        c2  = -k sin(alpha) cos(alpha) dtheta^2 - mp g lp sin(alpha)
        k   = mp lp^2 + Jp - Jp_axial

    where ``tau = motor_gain V - motor_damping dtheta`` (seed 000 eq. (2)).

``workbook``
    The seeds' simplified model (seed 000 eq. (1), seed 001 eq. (2)): the same, but the
    pendulum's own inertia is dropped from M11 and from the Coriolis terms
    (``k = mp lp^2`` and ``M11 = J_arm + mp Lr^2 + mp lp^2 sin^2(alpha)``). The
    fidelity report shows what this costs.

Both are written with plain floats (``math``): one evaluation costs a few microseconds, which
matters when a controller or an ODE solver calls it thousands of times.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices.furuta.params import FurutaParams

__all__ = ["FurutaDynamics", "FurutaAnalyticModel", "VARIANTS", "UPRIGHT", "HANGING", "discretize_zoh"]

VARIANTS = ("exact", "workbook")
UPRIGHT = np.zeros(4)
UPRIGHT.flags.writeable = False
HANGING = np.array([0.0, math.pi, 0.0, 0.0])
HANGING.flags.writeable = False


class FurutaDynamics:
    """Continuous-time model ``xdot = f(x, V)`` of one plant variant.

    Args:
        params: the physical parameters.
        variant: ``"exact"`` (matches the MJCF) or ``"workbook"`` (seed 000/001 simplification).
    """

    def __init__(self, params: FurutaParams, variant: str = "exact") -> None:
        if variant not in VARIANTS:
            raise ConfigError(f"unknown model variant {variant!r}; expected one of: {', '.join(VARIANTS)}")
        self.params = params
        self.variant = variant
        p = params
        full = variant == "exact"
        self._m11_const = p.J_arm + p.mp * p.Lr**2 + (p.Jp_axial if full else 0.0)
        self._k = p.mp * p.lp**2 + ((p.Jp - p.Jp_axial) if full else 0.0)
        self._c = p.mp * p.Lr * p.lp
        self._m22 = p.Jp_pivot
        self._gravity = p.mp * p.g * p.lp
        self._gain = p.motor_gain
        self._damp_arm = p.Dr + p.motor_damping
        self._damp_pend = p.Dp
        self._cable = p.K_cable

    def __repr__(self) -> str:
        return f"FurutaDynamics({self.params.device!r}, variant={self.variant!r})"

    # --- equations of motion -------------------------------------------------------------------
    def mass_matrix(self, alpha: float) -> np.ndarray:
        """Generalised inertia matrix M(alpha), 2x2, kg m^2."""
        s, co = math.sin(alpha), math.cos(alpha)
        m11 = self._m11_const + self._k * s * s
        m12 = -self._c * co
        return np.array([[m11, m12], [m12, self._m22]])

    def accelerations(self, theta, alpha, dtheta, dalpha, voltage, *, sin=math.sin, cos=math.cos, tau_arm=0.0, tau_pendulum=0.0):
        """``(ddtheta, ddalpha)``. Written with arithmetic and ``sin``/``cos`` only, so symbolic
        scalars work too: pass ``sin=casadi.sin, cos=casadi.cos`` to get CasADi expressions of
        exactly these equations (the nonlinear MPC does). ``tau_arm`` and ``tau_pendulum`` are
        external torques on the two joints (N m), the disturbances of the scenarios."""
        s, co = sin(alpha), cos(alpha)
        k, c = self._k, self._c
        m11 = self._m11_const + k * s * s
        m12 = -c * co
        m22 = self._m22
        r1 = (
            self._gain * voltage
            - self._damp_arm * dtheta
            - self._cable * theta
            - 2.0 * k * s * co * dtheta * dalpha
            - c * s * dalpha * dalpha
            + tau_arm
        )
        r2 = k * s * co * dtheta * dtheta + self._gravity * s - self._damp_pend * dalpha + tau_pendulum
        det = m11 * m22 - m12 * m12
        return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det

    def f(self, x, voltage: float) -> np.ndarray:
        """State derivative ``[dtheta, dalpha, ddtheta, ddalpha]`` for state x and motor voltage V.

        The voltage is used as given (no saturation: that is the actuator's job).
        """
        theta, alpha, dtheta, dalpha = (float(v) for v in x)
        ddtheta, ddalpha = self.accelerations(theta, alpha, dtheta, dalpha, float(voltage))
        return np.array([dtheta, dalpha, ddtheta, ddalpha])

    # --- Jacobians -------------------------------------------------------------------------------
    def jacobians(self, x, voltage: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Analytic ``(A, B) = (df/dx, df/dV)`` at any state and voltage (not only equilibria).

        With ``qdd = M^-1 r``: ``d qdd / d alpha = M^-1 (dr/dalpha - dM/dalpha qdd)``; M depends
        on alpha only.
        """
        theta, alpha, dtheta, dalpha = (float(v) for v in x)
        voltage = float(voltage)
        s, co = math.sin(alpha), math.cos(alpha)
        k, c = self._k, self._c
        s2, c2 = 2.0 * s * co, co * co - s * s  # sin(2 alpha), cos(2 alpha)
        qdd = np.array(self.accelerations(theta, alpha, dtheta, dalpha, voltage))
        # dr/d[theta, alpha, dtheta, dalpha] and dr/dV
        dr = np.array(
            [
                [
                    -self._cable,
                    -2.0 * k * c2 * dtheta * dalpha - c * co * dalpha * dalpha,
                    -self._damp_arm - k * s2 * dalpha,
                    -k * s2 * dtheta - 2.0 * c * s * dalpha,
                ],
                [0.0, k * c2 * dtheta * dtheta + self._gravity * co, k * s2 * dtheta, -self._damp_pend],
            ]
        )
        dm_dalpha = np.array([[k * s2, c * s], [c * s, 0.0]])
        dr[:, 1] -= dm_dalpha @ qdd
        m_inv = np.linalg.inv(self.mass_matrix(alpha))
        A = np.zeros((4, 4))
        A[0, 2] = A[1, 3] = 1.0
        A[2:, :] = m_inv @ dr
        B = np.zeros((4, 1))
        B[2:, 0] = m_inv @ np.array([self._gain, 0.0])
        return A, B

    def linearize(self, x0=UPRIGHT, u0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Continuous-time ``(A, B)`` about ``(x0, u0)``; default: the upright equilibrium."""
        return self.jacobians(x0, u0)

    # --- energy ----------------------------------------------------------------------------------
    def pendulum_energy(self, x) -> float:
        """Pendulum energy about its pivot, zero at rest upright, J (the swing-up's quantity).

        ``E = 1/2 (Jp + mp lp^2) dalpha^2 + mp g lp (cos(alpha) - 1)``
        """
        alpha, dalpha = float(x[1]), float(x[3])
        return 0.5 * self._m22 * dalpha * dalpha + self._gravity * (math.cos(alpha) - 1.0)

    def total_energy(self, x) -> float:
        """Mechanical energy of the whole model (kinetic + gravity + cable spring), J.

        Gravity potential is ``mp g lp cos(alpha)`` (zero with the pendulum horizontal). Other
        codes (MuJoCo's ``data.energy``) use another zero: compare changes of energy, not
        absolute values.
        """
        theta, alpha = float(x[0]), float(x[1])
        qd = np.asarray(x[2:4], dtype=float)
        kinetic = 0.5 * qd @ self.mass_matrix(alpha) @ qd
        return kinetic + self._gravity * math.cos(alpha) + 0.5 * self._cable * theta * theta

    # --- discretisation --------------------------------------------------------------------------
    def discrete_linearization(self, dt: float, x0=UPRIGHT, u0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Zero-order-hold discretisation of :meth:`linearize` with period ``dt`` seconds."""
        A, B = self.linearize(x0, u0)
        return discretize_zoh(A, B, dt)


class FurutaAnalyticModel:
    """:class:`~furuta_bench.devices.furuta.dynamics.FurutaDynamics` behind the analytic-plant protocol.

    ``u = [V]``; ``generalized_forces = [tau_arm, tau_pendulum]`` are added to the joints'
    torques (the same ``qfrc_applied`` MuJoCo receives).
    """

    def __init__(self, params: FurutaParams, variant: str) -> None:
        self.dynamics = FurutaDynamics(params, variant)

    def f(self, x: np.ndarray, u: np.ndarray, generalized_forces: np.ndarray) -> np.ndarray:
        theta, alpha, dtheta, dalpha = (float(v) for v in x)
        ddtheta, ddalpha = self.dynamics.accelerations(
            theta,
            alpha,
            dtheta,
            dalpha,
            float(u[0]),
            tau_arm=float(generalized_forces[0]),
            tau_pendulum=float(generalized_forces[1]),
        )
        return np.array([dtheta, dalpha, ddtheta, ddalpha])


def discretize_zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation ``(Ad, Bd)`` of ``xdot = A x + B u`` (scipy)."""
    if not dt > 0.0:
        raise ConfigError(f"discretisation period must be > 0 s, got {dt!r}")
    n, m = B.shape
    # The matrix exponential of the augmented system [[A, B], [0, 0]] (what scipy.signal.cont2discrete
    # computes for method="zoh", bit for bit), without importing scipy.signal (a second of start-up).
    augmented = np.vstack((np.hstack((A, B)), np.zeros((m, n + m))))
    exponential = scipy.linalg.expm(dt * augmented)[:n, :]
    return np.asarray(exponential[:, :n]), np.asarray(exponential[:, n:])
