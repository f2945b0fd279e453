"""Quadratic programs behind one interface: DAQP (dense active set) and OSQP (ADMM).

Problem (set up once, then only the linear term and the bounds change)::

    minimise 1/2 z' H z + f' z   subject to   lb <= z <= ub,   bl <= A z <= bu

``solve`` returns a :class:`QPResult` whose ``status`` is a *name* (``optimal``, or why not);
``ok`` is True only for a solution that may be applied. Neither solver raises on failure:
DAQP reports a negative exit flag, OSQP a status string and possibly NaN iterates, so the
callers check ``ok`` and fall back.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.sparse

from furuta_bench.core.errors import ConfigError

__all__ = ["QPResult", "DaqpQP", "OsqpQP", "QP_BACKENDS", "make_qp"]


@dataclasses.dataclass(frozen=True)
class QPResult:
    status: str
    ok: bool
    z: np.ndarray | None
    iterations: int


_DAQP_STATUS = {
    1: "optimal",
    2: "soft_optimal",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration_limit",
    -5: "nonconvex",
    -6: "initial_point_infeasible",
}


class DaqpQP:
    """DAQP's reusable workspace (``daqp.Model``): ``update(f, bounds)`` keeps the working set (warm start)."""

    name = "daqp"

    def __init__(self, H: np.ndarray, A: np.ndarray, lb, ub, bl, bu, *, warm: bool = True) -> None:
        import daqp

        self._daqp = daqp
        self.n, self.m = H.shape[0], A.shape[0]
        self._H = np.ascontiguousarray(H, dtype=float)
        self._A = np.ascontiguousarray(A, dtype=float) if self.m else np.zeros((0, self.n))
        self._upper = np.concatenate([ub, bu]).astype(float)
        self._lower = np.concatenate([lb, bl]).astype(float)
        self._warm = warm
        self._model = None
        self._f = np.zeros(self.n)

    def reset(self) -> None:
        """Forget the working set (so a reset controller repeats itself exactly)."""
        self._model = None

    def _setup(self, f) -> None:
        self._model = self._daqp.Model()
        flag, _ = self._model.setup(self._H, f, self._A, self._upper, self._lower)
        if flag < 0:
            raise ConfigError(f"DAQP setup failed with exit flag {flag} ({_DAQP_STATUS.get(flag, 'unknown')})")

    def solve(self, f: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> QPResult:
        """``lower``/``upper``: the concatenated [box; general] bounds."""
        if self._model is None or not self._warm:
            self._upper[:], self._lower[:] = upper, lower
            self._setup(np.asarray(f, dtype=float))
        else:
            self._upper[:], self._lower[:] = upper, lower
            self._model.update(f=np.asarray(f, dtype=float), bupper=self._upper, blower=self._lower)
        z, _, flag, info = self._model.solve()
        status = _DAQP_STATUS.get(int(flag), f"exit_flag_{int(flag)}")
        ok = flag > 0 and bool(np.all(np.isfinite(z)))
        if not ok:
            self._model = None  # a failed working set is no warm start
        return QPResult(status, ok, np.asarray(z) if ok else None, int(info.get("iterations", 0)))


class OsqpQP:
    """OSQP 1.x on the same condensed problem (warm started unless ``warm=False``, no polishing,
    eps 1e-4; ``solve(raise_error=False)``: OSQP 1.x renamed ``warm_start``/``polish`` to
    ``warm_starting``/``polishing``)."""

    name = "osqp"

    def __init__(self, H, A, lb, ub, bl, bu, *, warm: bool = True, eps: float = 1e-4, max_iter: int = 4000, time_limit: float = 1e10) -> None:
        import osqp

        n = H.shape[0]
        self.n = n
        self._osqp = osqp
        constraint = scipy.sparse.vstack([scipy.sparse.identity(n, format="csc"), scipy.sparse.csc_matrix(A)], format="csc")
        self._setup_args = (
            scipy.sparse.triu(scipy.sparse.csc_matrix(H), format="csc"),
            np.zeros(n),
            constraint,
            np.concatenate([lb, bl]),
            np.concatenate([ub, bu]),
        )
        self._settings = dict(warm_starting=warm, polishing=False, eps_abs=eps, eps_rel=eps, max_iter=max_iter, time_limit=time_limit, verbose=False)
        self.reset()

    def reset(self) -> None:
        """A fresh workspace (OSQP adapts rho across solves, so a warm-start reset is not enough)."""
        self._solver = self._osqp.OSQP()
        self._solver.setup(*self._setup_args, **self._settings)

    def solve(self, f: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> QPResult:
        self._solver.update(q=np.asarray(f, dtype=float), l=lower, u=upper)
        result = self._solver.solve(raise_error=False)
        status = str(result.info.status).lower().replace(" ", "_")
        z = result.x
        ok = status == "solved" and z is not None and bool(np.all(np.isfinite(z)))
        return QPResult("optimal" if ok else status, ok, np.asarray(z) if ok else None, int(result.info.iter))


QP_BACKENDS = ("daqp", "osqp")


def make_qp(backend: str, H, A, lb, ub, bl, bu, *, warm: bool = True):
    """A QP of the named backend; ``warm=False`` re-solves from scratch every time (benchmarks)."""
    if backend == "daqp":
        return DaqpQP(H, A, lb, ub, bl, bu, warm=warm)
    if backend == "osqp":
        return OsqpQP(H, A, lb, ub, bl, bu, warm=warm)
    raise ConfigError(f"unknown QP backend {backend!r}; expected one of: {', '.join(QP_BACKENDS)}")
