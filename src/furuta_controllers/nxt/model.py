"""The NXT prior model a controller designs with: the document's linear model, discretised.

Built here from the prior parameters (the contestants' side reads only the parameter record,
never the judge's device modules); tests/test_nxt.py checks it equals the judge's
``furuta_bench.devices.nxt.dynamics.document_state_space``. Yamamoto 2009 eq. 3.29-3.35: the pitch/wheel subsystem
``x1 = [theta, psi, dtheta, dpsi]`` driven by ``[v_l, v_r]`` and the yaw subsystem
``x2 = [phi, dphi]``. The two motors act on x1 only through their sum, so the controllers use
the *common* voltage ``v = (v_l + v_r) / 2`` (one column, ``2 B1[:, 0]``) for pitch and wheel,
and the *differential* voltage ``d = (v_r - v_l) / 2`` for yaw: ``v_l = v - d``, ``v_r = v + d``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.signal

from furuta_bench.interfaces import Supports

PWM_FULL_SCALE = 100
"""The NXT's motor command: an int8 PWM duty in whole percent (Yamamoto 2009 Table 2-2)."""

__all__ = ["NXT", "PWM_FULL_SCALE", "NXTPriorModel", "document_matrices", "prior_model", "zoh", "split_voltages", "pwm_applied", "pwm_volts"]

NXT = Supports(devices=("nxt",))
"""``factory.supports`` of every NXT controller (balance and driving: the ``balance`` task)."""


@dataclasses.dataclass(frozen=True)
class NXTPriorModel:
    """Continuous matrices of the two subsystems with the common / differential inputs."""

    A1: np.ndarray  # (4, 4) [theta, psi, dtheta, dpsi]
    B1: np.ndarray  # (4, 2) document inputs [v_l, v_r]
    b1: np.ndarray  # (4, 1) common voltage v: B1 @ [1, 1]
    A2: np.ndarray  # (2, 2) [phi, dphi]
    b2: np.ndarray  # (2, 1) differential voltage d: B2 @ [-1, 1]
    radius: float
    track: float


def document_matrices(p) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A1, B1, A2, B2)`` of Yamamoto 2009 eq. 3.32-3.35 from an ``NXTParams`` record ``p``."""
    n2Jm = p.n**2 * p.Jm
    alpha = p.n * p.Kt / p.Rm  # eq. 3.25
    beta = p.n**2 * p.Kt * p.Kb / p.Rm + p.fm  # eq. 3.25 (n^2: the back-EMF of a geared motor; n = 1 there)
    E = np.array(
        [
            [(2 * p.m + p.M) * p.R**2 + 2 * p.Jw + 2 * n2Jm, p.M * p.L * p.R - 2 * n2Jm],
            [p.M * p.L * p.R - 2 * n2Jm, p.M * p.L**2 + p.J_psi + 2 * n2Jm],
        ]
    )
    F = 2.0 * np.array([[beta + p.fw, -beta], [-beta, beta]])
    G = np.array([[0.0, 0.0], [0.0, -p.M * p.g * p.L]])
    H = np.array([[alpha, alpha], [-alpha, -alpha]])
    A1 = np.zeros((4, 4))
    A1[0, 2] = A1[1, 3] = 1.0
    A1[2:, :2] = -np.linalg.solve(E, G)
    A1[2:, 2:] = -np.linalg.solve(E, F)
    B1 = np.zeros((4, 2))
    B1[2:, :] = np.linalg.solve(E, H)
    I = 0.5 * p.m * p.W**2 + p.J_phi + p.W**2 / (2 * p.R**2) * (p.Jw + n2Jm)
    J = p.W**2 / (2 * p.R**2) * (beta + p.fw)
    K = p.W / (2 * p.R) * alpha
    A2 = np.array([[0.0, 1.0], [0.0, -J / I]])
    B2 = np.array([[0.0, 0.0], [-K / I, K / I]])
    return A1, B1, A2, B2


def prior_model(params) -> NXTPriorModel:
    """The document's linear model of the prior parameters (an ``NXTParams`` record)."""
    A1, B1, A2, B2 = document_matrices(params)
    return NXTPriorModel(
        A1=A1,
        B1=B1,
        b1=(B1 @ np.array([1.0, 1.0]))[:, None],
        A2=A2,
        b2=(B2 @ np.array([-1.0, 1.0]))[:, None],
        radius=float(params.R),
        track=float(params.W),
    )


def zoh(A: np.ndarray, B: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation (scipy's ``cont2discrete``)."""
    n, m = B.shape
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, np.eye(n), np.zeros((n, m))), period, method="zoh")
    return Ad, Bd


def split_voltages(common: float, differential: float) -> np.ndarray:
    """``[v_l, v_r] = [v - d, v + d]``."""
    return np.array([common - differential, common + differential])


def pwm_applied(voltages: np.ndarray, prior) -> np.ndarray:
    """The volts the motors get for commanded ``voltages`` as the prior model knows the firmware:
    an int8 duty ``trunc(100 v / V_max)`` at the prior battery's ``V_max`` (Yamamoto 2009 eq. 6.1).
    The estimators predict with these, not with the command (the 0.08 V steps matter)."""
    v_max = prior.V_max
    duty = np.trunc(np.clip(PWM_FULL_SCALE * np.asarray(voltages, dtype=float) / v_max, -PWM_FULL_SCALE, PWM_FULL_SCALE))
    return duty * (v_max / PWM_FULL_SCALE)


def pwm_volts(voltage: float, v_max: float) -> float:
    """:func:`pwm_applied` for one motor, in plain floats (the controllers' per-tick path)."""
    duty = PWM_FULL_SCALE * voltage / v_max
    duty = -PWM_FULL_SCALE if duty < -PWM_FULL_SCALE else PWM_FULL_SCALE if duty > PWM_FULL_SCALE else duty  # min(max(...)), written out
    return math.trunc(duty) * (v_max / PWM_FULL_SCALE)
