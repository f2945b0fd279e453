"""Analytic models of the NXTway-GS two-wheeled inverted pendulum (Yamamoto 2009, sec. 3).

State ``x = [theta, psi, phi, dtheta, dpsi, dphi]`` (mean wheel angle, body pitch, yaw and their
rates; rad, rad/s), input ``u = [v_l, v_r]`` (motor voltages, V), generalized forces
``[F_theta, F_psi, F_phi]`` (N m, added to the motor forces; a torque on the body about the axle
is ``F_psi``). The document's signs are ours (see :mod:`furuta_bench.devices.nxt.params`):
theta and psi positive forward, phi counter-clockwise from above, left wheel at +y.

Two variants:

``nonlinear``
    Lagrange's equations of [NXT] eq. 3.13-3.15 with the DC-motor forces of eq. 3.22-3.25 (motor
    inductance neglected, eq. 3.21). Exact for planar motion (phi = const) of the MJCF robot
    rolling without slip; in yaw it leaves out the body's and wheels' inertia-tensor terms the
    document drops (docs/nxt.md says by how much).
``linear``
    The document's linear model ``E q'' + F q' + G q = H v`` (eq. 3.26-3.29) and
    ``I phi'' + J phi' = K (v_r - v_l)`` (eq. 3.30).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices.nxt.params import NXTParams

__all__ = [
    "VARIANTS",
    "NXTDynamics",
    "NXTLinearMatrices",
    "linear_matrices",
    "document_state_space",
    "make_analytic",
]

VARIANTS = ("nonlinear", "linear")


@dataclasses.dataclass(frozen=True)
class NXTLinearMatrices:
    """The document's matrices of eq. 3.29-3.30 (pitch/wheel subsystem and yaw)."""

    E: np.ndarray  # (2, 2) inertia of [theta, psi]
    F: np.ndarray  # (2, 2) damping
    G: np.ndarray  # (2, 2) stiffness (gravity)
    H: np.ndarray  # (2, 2) input, columns [v_l, v_r]
    I: float  # yaw inertia
    J: float  # yaw damping
    K: float  # yaw input gain


def linear_matrices(p: NXTParams) -> NXTLinearMatrices:
    """E, F, G, H of [NXT] eq. 3.29 and I, J, K of eq. 3.30."""
    n2Jm = p.n**2 * p.Jm
    E = np.array(
        [
            [(2 * p.m + p.M) * p.R**2 + 2 * p.Jw + 2 * n2Jm, p.M * p.L * p.R - 2 * n2Jm],
            [p.M * p.L * p.R - 2 * n2Jm, p.M * p.L**2 + p.J_psi + 2 * n2Jm],
        ]
    )
    F = 2.0 * np.array([[p.beta + p.fw, -p.beta], [-p.beta, p.beta]])
    G = np.array([[0.0, 0.0], [0.0, -p.M * p.g * p.L]])
    H = np.array([[p.alpha, p.alpha], [-p.alpha, -p.alpha]])
    I = 0.5 * p.m * p.W**2 + p.J_phi + p.W**2 / (2 * p.R**2) * (p.Jw + n2Jm)
    J = p.W**2 / (2 * p.R**2) * (p.beta + p.fw)
    K = p.W / (2 * p.R) * p.alpha
    return NXTLinearMatrices(E=E, F=F, G=G, H=H, I=I, J=J, K=K)


def document_state_space(p: NXTParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A1, B1, A2, B2)`` of [NXT] eq. 3.32-3.35, in the document's state order.

    ``x1 = [theta, psi, dtheta, dpsi]``, ``x2 = [phi, dphi]``, ``u = [v_l, v_r]``.
    """
    mats = linear_matrices(p)
    A1 = np.zeros((4, 4))
    A1[0, 2] = A1[1, 3] = 1.0
    A1[2:, :2] = -np.linalg.solve(mats.E, mats.G)
    A1[2:, 2:] = -np.linalg.solve(mats.E, mats.F)
    B1 = np.zeros((4, 2))
    B1[2:, :] = np.linalg.solve(mats.E, mats.H)
    A2 = np.array([[0.0, 1.0], [0.0, -mats.J / mats.I]])
    B2 = np.array([[0.0, 0.0], [-mats.K / mats.I, mats.K / mats.I]])
    return A1, B1, A2, B2


class NXTDynamics:
    """``xdot = f(x, u, generalized_forces)`` for one variant; ``linearize()`` at upright.

    Satisfies the device API's ``AnalyticModel`` protocol (``f``), so the analytic plant can
    integrate it; controllers use ``linearize`` and ``document_state_space`` for design.
    """

    n_dof = 3

    def __init__(self, params: NXTParams, variant: str = "nonlinear") -> None:
        if variant not in VARIANTS:
            raise ConfigError(f"NXT analytic variant: unknown {variant!r}; expected one of: {', '.join(VARIANTS)}")
        self.params = params
        self.variant = variant
        self._mats = linear_matrices(params)

    def f(self, x: np.ndarray, u: np.ndarray, generalized_forces: np.ndarray | None = None) -> np.ndarray:
        """State derivative, shape (6,); ``u`` shape (2,) volts, forces shape (3,) N m."""
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        tau = np.zeros(3) if generalized_forces is None else np.asarray(generalized_forces, dtype=float)
        if self.variant == "linear":
            return self._f_linear(x, u, tau)
        return self._f_nonlinear(x, u, tau)

    def _f_linear(self, x: np.ndarray, u: np.ndarray, tau: np.ndarray) -> np.ndarray:
        mats = self._mats
        q, dq = x[:2], x[3:5]
        qdd = np.linalg.solve(mats.E, mats.H @ u - mats.F @ dq - mats.G @ q + tau[:2])  # eq. 3.29
        phidd = (mats.K * (u[1] - u[0]) - mats.J * x[5] + tau[2]) / mats.I  # eq. 3.30
        return np.array([x[3], x[4], x[5], qdd[0], qdd[1], phidd])

    def _f_nonlinear(self, x: np.ndarray, u: np.ndarray, tau: np.ndarray) -> np.ndarray:
        p = self.params
        _, psi, _, dtheta, dpsi, dphi = x
        s, c = np.sin(psi), np.cos(psi)
        n2Jm = p.n**2 * p.Jm
        MLR = p.M * p.L * p.R
        ML2 = p.M * p.L**2
        # [NXT] eq. 3.13-3.14: mass matrix of (theta, psi) and the remaining terms moved right.
        m11 = (2 * p.m + p.M) * p.R**2 + 2 * p.Jw + 2 * n2Jm
        m12 = MLR * c - 2 * n2Jm
        m22 = ML2 + p.J_psi + 2 * n2Jm
        v_sum = u[0] + u[1]
        # eq. 3.22-3.23: motor torques with back-EMF and body-motor friction
        F_theta = p.alpha * v_sum - 2 * (p.beta + p.fw) * dtheta + 2 * p.beta * dpsi + tau[0]
        F_psi = -p.alpha * v_sum + 2 * p.beta * dtheta - 2 * p.beta * dpsi + tau[1]
        rhs_theta = F_theta + MLR * dpsi**2 * s
        rhs_psi = F_psi + p.M * p.g * p.L * s + ML2 * dphi**2 * s * c
        det = m11 * m22 - m12 * m12
        theta_dd = (m22 * rhs_theta - m12 * rhs_psi) / det
        psi_dd = (m11 * rhs_psi - m12 * rhs_theta) / det
        # eq. 3.15 with eq. 3.24
        m33 = 0.5 * p.m * p.W**2 + p.J_phi + p.W**2 / (2 * p.R**2) * (p.Jw + n2Jm) + ML2 * s * s
        F_phi = p.W / (2 * p.R) * p.alpha * (u[1] - u[0]) - p.W**2 / (2 * p.R**2) * (p.beta + p.fw) * dphi + tau[2]
        phi_dd = (F_phi - 2 * ML2 * dpsi * dphi * s * c) / m33
        return np.array([dtheta, dpsi, dphi, theta_dd, psi_dd, phi_dd])

    def linearize(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, B)`` at upright rest, shapes (6, 6) and (6, 2), state order of this module.

        Both variants have the same linearisation (the document's eq. 3.32-3.35, reordered).
        """
        A1, B1, A2, B2 = document_state_space(self.params)
        # document order [theta, psi, dtheta, dpsi] + [phi, dphi] -> ours [theta, psi, phi, ...]
        order1 = [0, 1, 3, 4]
        order2 = [2, 5]
        A = np.zeros((6, 6))
        B = np.zeros((6, 2))
        A[np.ix_(order1, order1)] = A1
        A[np.ix_(order2, order2)] = A2
        B[order1, :] = B1
        B[order2, :] = B2
        return A, B


def make_analytic(params: NXTParams, variant: str = "nonlinear") -> NXTDynamics:
    """The device's analytic-model factory: variant name -> model."""
    return NXTDynamics(params, variant)
