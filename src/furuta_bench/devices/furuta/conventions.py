"""State layout and sign conventions shared by the plants, models and controllers.

State ``x = [theta, alpha, dtheta, dalpha]`` (float64, shape (4,)):

- ``theta``: arm angle about the vertical motor axis, counter-clockwise seen from above
  (MJCF joint ``arm``, axis +z).
- ``alpha``: pendulum angle, 0 upright, +-pi hanging (MJCF joint ``pendulum``, axis along
  the arm, pointing outward). Positive alpha tilts the pendulum's top backwards with respect
  to positive arm motion, so a positive arm acceleration makes a near-upright pendulum fall
  towards positive alpha: the sign of seed 001 eq. (2) and seed 000 eq. (1).
- Positive voltage accelerates the arm towards positive theta.

Seed 002 names the angles the other way round (its alpha is the arm, its theta the
pendulum, with theta = pi upright); :func:`from_seed002_state` converts at the edge.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "THETA",
    "ALPHA",
    "DTHETA",
    "DALPHA",
    "STATE_NAMES",
    "wrap_to_pi",
    "from_seed002_state",
    "to_seed002_state",
]

THETA, ALPHA, DTHETA, DALPHA = 0, 1, 2, 3
STATE_NAMES = ("theta", "alpha", "dtheta", "dalpha")


_TWO_PI = 2.0 * math.pi


def wrap_to_pi(angle):
    """Wrap an angle (or array of angles) to [-pi, pi). The project's only wrapping helper.

    A Python float stays a float (plain arithmetic: the controllers call this every tick).
    """
    if type(angle) is float:
        return (angle + math.pi) % _TWO_PI - math.pi
    return (np.asarray(angle) + math.pi) % _TWO_PI - math.pi


def from_seed002_state(x_seed002) -> np.ndarray:
    """Seed 002 state ``[alpha_arm, theta_pend, dalpha_arm, dtheta_pend]`` (theta = pi upright)
    to ours ``[theta, alpha, dtheta, dalpha]`` (alpha = 0 upright).

    Seed 002 measures its pendulum angle from hanging; ours is measured from upright, so
    ``alpha = theta_seed002 - pi``. Its arm angle is ours.
    """
    arm, pend, darm, dpend = np.asarray(x_seed002, dtype=float)
    return np.array([arm, pend - math.pi, darm, dpend])


def to_seed002_state(x) -> np.ndarray:
    """Inverse of :func:`from_seed002_state`."""
    theta, alpha, dtheta, dalpha = np.asarray(x, dtype=float)
    return np.array([theta, alpha + math.pi, dtheta, dalpha])
