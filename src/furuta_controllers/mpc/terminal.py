"""Terminal ingredients of the constrained MPC (seed 002 sec. VIII-C/D).

The terminal set is the maximal positively invariant (MPI) set of a closed loop
``z+ = A_cl z`` inside the constraints ``G z <= g``, computed by the standard iteration
(Gilbert & Tan 1991): keep adding the constraints ``G A_cl^(k+1) z <= g`` until the new ones
are implied by the old ones (one LP per new row, scipy's HiGHS). Redundant rows are then
removed. For tracking, ``z`` is the LQR loop's deviation from the steady state augmented with
the (constant) reference, so ``A_cl`` has one eigenvalue at 1; the set is still finitely
determined when ``G`` bounds the reference strictly inside the steady-state constraints
(Gilbert & Tan 1991, Thm. 4.1 with the tightened steady state).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.optimize

from furuta_bench.core.errors import ConfigError

__all__ = ["InvariantSet", "maximal_invariant_set"]


@dataclasses.dataclass(frozen=True)
class InvariantSet:
    """``{x : H x <= h}`` and how it was found."""

    H: np.ndarray
    h: np.ndarray
    iterations: int
    rows_before_pruning: int

    @property
    def facets(self) -> int:
        return len(self.h)

    def contains(self, x, tolerance: float = 1e-9) -> bool:
        return bool(np.all(self.H @ np.asarray(x) <= self.h + tolerance))


def _max_over(c: np.ndarray, H: np.ndarray, h: np.ndarray) -> float:
    """max c'x subject to H x <= h (inf if unbounded)."""
    result = scipy.optimize.linprog(-c, A_ub=H, b_ub=h, bounds=[(None, None)] * len(c), method="highs")
    if result.status == 3:  # unbounded
        return np.inf
    if result.status != 0:
        raise ConfigError(f"terminal set LP failed: {result.message}")
    return float(-result.fun)


def maximal_invariant_set(A_cl: np.ndarray, G: np.ndarray, g: np.ndarray, *, max_iterations: int = 200, tolerance: float = 1e-9) -> InvariantSet:
    """MPI set of ``z+ = A_cl z`` within ``G z <= g`` (g > 0). ``A_cl`` may not have eigenvalues
    outside the unit circle; modes on it (a constant reference) must be bounded by ``G``."""
    if np.abs(np.linalg.eigvals(A_cl)).max() > 1.0 + 1e-9:
        raise ConfigError("terminal set: the closed loop A - B K is not stable")
    H, h = G.copy(), g.copy()
    power = np.eye(A_cl.shape[0])
    for iteration in range(1, max_iterations + 1):
        power = A_cl @ power
        candidates = G @ power
        needed = [i for i in range(len(g)) if _max_over(candidates[i], H, h) > g[i] + tolerance]
        if not needed:
            break
        H = np.vstack([H, candidates[needed]])
        h = np.concatenate([h, g[needed]])
    else:
        raise ConfigError(f"terminal set did not converge in {max_iterations} iterations")
    rows_before = len(h)
    keep = list(range(len(h)))
    for i in range(len(h) - 1, -1, -1):  # drop rows implied by the others
        others = [j for j in keep if j != i]
        if others and _max_over(H[i], H[others], h[others]) <= h[i] + tolerance:
            keep = others
    return InvariantSet(H=H[keep], h=h[keep], iterations=iteration, rows_before_pruning=rows_before)
