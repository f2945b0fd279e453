"""State-dependent-coefficient decomposition ``f(x) = A(x) x`` (seed 000 eq. (8)-(12)).

For ``xdot = f(x) + g(x) u`` the ordered-difference rule of eq. (8)-(9) builds column ``j`` of
``A(x)`` from the difference of ``f`` between two points that differ only in ``x_j``::

    A[:, j] = (f(0, .., 0, x_j, x_{j+1}, .., x_n) - f(0, .., 0, 0, x_{j+1}, .., x_n)) / x_j

so the sum telescopes and ``A(x) x = f(x) - f(0)`` exactly (``f(0) = 0`` at the upright
equilibrium). Where ``x_j`` is zero (``|x_j| < eps``) the quotient is replaced by its limit,
the partial derivative of ``f`` along ``x_j`` at that point (central difference): the column
then multiplies zero, so the identity still holds, and ``A(x)`` stays continuous (the
division-by-zero handling of the paper's Fig. 2). ``B(x) = g(x)`` (eq. (10)) is exact because
the model is affine in the voltage.
"""

from __future__ import annotations

import numpy as np

from furuta_bench.devices.furuta.dynamics import FurutaDynamics

__all__ = ["decompose", "input_matrix", "upright_closed_form"]

EPS = 1e-7


def decompose(f, x, eps: float = EPS) -> np.ndarray:
    """``A(x)`` with ``A(x) @ x == f(x) - f(0)`` by the ordered differences of eq. (8)-(9)."""
    x = np.asarray(x, dtype=float)
    n = len(x)
    A = np.zeros((n, n))
    for j in range(n):
        upper = np.zeros(n)
        upper[j:] = x[j:]  # (0, .., 0, x_j, .., x_n)
        lower = upper.copy()
        lower[j] = 0.0  # (0, .., 0, 0, x_{j+1}, .., x_n)
        if abs(x[j]) >= eps:
            A[:, j] = (f(upper) - f(lower)) / x[j]
        else:
            step = np.zeros(n)
            step[j] = 1e-6
            A[:, j] = (f(lower + step) - f(lower - step)) / 2e-6
    return A


def input_matrix(dynamics: FurutaDynamics, x) -> np.ndarray:
    """``B(x) = g(x)``: the exact voltage column (the model is affine in V)."""
    return (dynamics.f(x, 1.0) - dynamics.f(x, 0.0))[:, None]


def upright_closed_form(dynamics: FurutaDynamics, dtheta: float, dalpha: float) -> np.ndarray:
    """Closed form of the velocity columns of ``A(x)`` at ``theta = alpha = 0`` (seed 000 eq. (10)-(11)).

    With ``sin(alpha) = 0`` the equations are linear in the rates: ``qdd = M(0)^-1 [-(Dr +
    motor damping) dtheta, -Dp dalpha]``, so the theta-dot and alpha-dot columns are
    ``[1, 0, -(Dr + b_emf) M^-1 e1]`` and ``[0, 1, -Dp M^-1 e2]`` whatever the rates; the
    theta column is zero without cable stiffness.
    """
    p = dynamics.params
    M_inv = np.linalg.inv(dynamics.mass_matrix(0.0))
    A = np.zeros((4, 4))
    A[:, 2] = [1.0, 0.0, *(-(p.Dr + p.motor_damping) * M_inv[:, 0])]
    A[:, 3] = [0.0, 1.0, *(-p.Dp * M_inv[:, 1])]
    A[2:, 0] = -p.K_cable * M_inv[:, 0]
    del dtheta, dalpha  # the columns do not depend on them at alpha = 0
    return A
