"""Continuous-time Laguerre functions (seed 000 eq. (15)-(16)).

``L(t) = [l_1(t) ... l_N(t)]`` solves ``Ldot = A_p L`` with ``A_p`` lower triangular (``-p`` on
the diagonal, ``-2p`` below) and ``L(0) = sqrt(2p) [1 ... 1]``: an orthonormal basis of
``L2[0, inf)``, ``int_0^inf L L' dt = I``.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from furuta_bench.core.errors import ConfigError

__all__ = ["laguerre_generator", "laguerre_functions"]


def laguerre_generator(p: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(A_p, L(0))`` for scaling factor ``p > 0`` and ``n`` terms."""
    if not p > 0.0 or n < 1:
        raise ConfigError(f"Laguerre functions need p > 0 and at least one term, got p = {p!r}, N = {n!r}")
    A_p = -p * np.eye(n) - 2.0 * p * np.tril(np.ones((n, n)), k=-1)
    return A_p, np.sqrt(2.0 * p) * np.ones(n)


def laguerre_functions(p: float, n: int, times) -> np.ndarray:
    """``L(t)`` at each time, shape (len(times), n): ``L(t) = expm(A_p t) L(0)``."""
    A_p, L0 = laguerre_generator(p, n)
    times = np.atleast_1d(np.asarray(times, dtype=float))
    steps = np.diff(times)
    if len(times) > 2 and np.allclose(steps, steps[0], rtol=1e-9, atol=0.0):  # uniform grid: one expm
        step = scipy.linalg.expm(A_p * steps[0])
        out = np.empty((len(times), n))
        out[0] = scipy.linalg.expm(A_p * times[0]) @ L0
        for k in range(1, len(times)):
            out[k] = step @ out[k - 1]
        return out
    return np.array([scipy.linalg.expm(A_p * t) @ L0 for t in times])
