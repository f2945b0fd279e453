"""Seed 000 TV-MPC: decomposition, Laguerre functions, the cost matrices of eq. (22), the two cases."""

import decimal
import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from furuta_bench.devices.furuta.dynamics import FurutaDynamics
from furuta_bench.devices.furuta.params import params_for
from furuta_bench.execution.registry import load_controller
from furuta_bench.sim.metrics import episode_metrics
from furuta_bench.sim.runner import controller_context, run
from furuta_bench.sim.scenarios import get_scenario
from furuta_controllers.tvmpc.laguerre import laguerre_functions, laguerre_generator
from furuta_controllers.tvmpc.prediction import LaguerreCost, laguerre_cost_matrices
from furuta_controllers.tvmpc.sdc import decompose, input_matrix, upright_closed_form


@pytest.mark.parametrize("plant", ["qube", "srv02"])
def test_decomposition_reproduces_f_exactly_including_zero_components(plant):
    dynamics = FurutaDynamics(params_for(plant))
    f = lambda x: dynamics.f(x, 0.0)  # noqa: E731
    rng = np.random.default_rng(0)
    states = [rng.uniform(-2, 2, 4) * [1, 1.5, 5, 10] for _ in range(30)]
    states += [np.array([0.0, 0.4, 1.0, -2.0]), np.array([0.3, 0.0, 0.0, 1.0]), np.array([0.0, 0.0, 0.0, 0.0]), np.array([0.2, 1.0, 3.0, 0.0])]
    for x in states:
        A = decompose(f, x)
        assert np.all(np.isfinite(A))
        np.testing.assert_allclose(A @ x, f(x) - f(np.zeros(4)), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(input_matrix(dynamics, x)[:, 0], dynamics.f(x, 1.0) - f(x), rtol=1e-12, atol=1e-15)


def test_decomposition_matches_the_closed_form_at_upright():
    dynamics = FurutaDynamics(params_for("srv02"))
    f = lambda x: dynamics.f(x, 0.0)  # noqa: E731
    for dtheta, dalpha in [(0.5, -1.0), (0.0, 2.0), (3.0, 0.0)]:
        A = decompose(f, np.array([0.0, 0.0, dtheta, dalpha]))
        closed = upright_closed_form(dynamics, dtheta, dalpha)
        np.testing.assert_allclose(A[:, [0, 2, 3]], closed[:, [0, 2, 3]], rtol=1e-6, atol=1e-9)
    # and the zero-alpha column is the limit (the linearisation's alpha column)
    A0 = decompose(f, np.zeros(4))
    np.testing.assert_allclose(A0, dynamics.linearize()[0], rtol=1e-5, atol=1e-6)


def test_laguerre_functions_are_orthonormal_on_zero_to_infinity():
    times = np.linspace(0.0, 60.0, 60001)
    L = laguerre_functions(0.8, 8, times)
    gram = scipy.integrate.simpson(L[:, :, None] * L[:, None, :], x=times, axis=0)
    np.testing.assert_allclose(gram, np.eye(8), atol=1e-6)


@pytest.mark.parametrize("shift", [0.0, 3.0], ids=["with integrator", "shifted"])
def test_omega_and_psi_equal_fine_quadrature(shift):
    rng = np.random.default_rng(2)
    A = rng.normal(size=(6, 6))
    A[4:] = 0.0
    A[4, 0] = A[5, 2] = 1.0  # the embedded integrator: two zero eigenvalues
    A -= shift * np.eye(6)
    B = rng.normal(size=(6, 1))
    Q = np.diag([0, 0, 0, 0, 1.0, 2.0]) + 0.05 * np.eye(6)
    A_p, L0 = laguerre_generator(1.1, 5)
    T = 1.5
    Omega, psi = laguerre_cost_matrices(A, B, Q, 0.1, A_p, L0, T)
    Omega_fast, psi_fast = LaguerreCost(A_p, L0, T).matrices(A, B, Q, 0.1)

    # phi(t)' = int_0^t e^{A (t - s)} B L(s)' ds solves d phi/dt = A phi + B L(t)', phi(0) = 0, with
    # dL/dt = A_p L, L(0) = L0: integrated by DOP853 at tight tolerances (an oracle independent of the
    # block exponential, Romberg rule and doubling under test, and far cheaper than a quadrature per sample).
    def rhs(_t, z):
        phi, lag = z[:30].reshape(6, 5), z[30:]
        return np.concatenate([(A @ phi + B @ lag[None, :]).ravel(), A_p @ lag])

    taus = np.linspace(0.0, T, 301)
    solution = scipy.integrate.solve_ivp(rhs, (0.0, T), np.concatenate([np.zeros(30), L0]), method="DOP853", t_eval=taus, rtol=1e-12, atol=1e-14)
    assert solution.success
    P = solution.y[:30].T.reshape(len(taus), 6, 5)
    E = np.array([scipy.linalg.expm(A * t) for t in taus])
    Omega_q = 0.1 * np.eye(5) + scipy.integrate.simpson(np.einsum("tin,ij,tjm->tnm", P, Q, P), x=taus, axis=0)
    psi_q = scipy.integrate.simpson(np.einsum("tin,ij,tjk->tnk", P, Q, E), x=taus, axis=0)
    for O, p in ((Omega, psi), (Omega_fast, psi_fast)):
        np.testing.assert_allclose(O, Omega_q, rtol=2e-5, atol=1e-8 * np.abs(Omega_q).max())
        np.testing.assert_allclose(p, psi_q, rtol=2e-5, atol=1e-8 * np.abs(psi_q).max())


def _ode_quadrature(A, B, Q, r, A_p, L0, T, panels=16, nodes=8):
    """``(Omega, psi)`` of eq. (22) with ``e^{A tau}``, ``phi(tau)'`` and ``L(tau)`` integrated as one ODE
    by DOP853 (``d phi'/dtau = A phi' + B L(tau)'``, ``dL/dtau = A_p L``) and composite Gauss-Legendre
    quadrature: no matrix exponential, no Sylvester equation, nothing that cancels (each term of the
    sum is ``w phi Q phi'`` with ``w > 0``). Accurate to ~5e-13 relative at Case A (against the closed
    form in 70 digits)."""
    m, n = A.shape[0], len(L0)
    x, w = np.polynomial.legendre.leggauss(nodes)
    h = T / panels
    taus = (np.arange(panels)[:, None] * h + (x[None, :] + 1.0) * h / 2.0).ravel()
    weights = np.tile(w * h / 2.0, panels)

    def rhs(_t, z):
        Phi, phi, lag = z[: m * m].reshape(m, m), z[m * m : m * m + m * n].reshape(m, n), z[m * m + m * n :]
        return np.concatenate([(A @ Phi).ravel(), (A @ phi + np.outer(B[:, 0], lag)).ravel(), A_p @ lag])

    z0 = np.concatenate([np.eye(m).ravel(), np.zeros(m * n), L0])
    solution = scipy.integrate.solve_ivp(rhs, (0.0, T), z0, method="DOP853", t_eval=taus, rtol=1e-12, atol=1e-14)
    assert solution.success
    Phi = solution.y[: m * m].T.reshape(-1, m, m)
    phi = solution.y[m * m : m * m + m * n].T.reshape(-1, m, n)
    weighted = phi * weights[:, None, None]
    Omega = r * np.eye(n) + np.einsum("kin,kij->nj", weighted, np.matmul(Q, phi))
    psi = np.einsum("kin,kij->nj", weighted, np.matmul(Q, Phi))
    return 0.5 * (Omega + Omega.T), psi


def _closed_form_in_decimal(A, B, Q, r, A_p, L0, T, digits=70):
    """``(Omega, psi)`` of eq. (22) by the closed form the Sylvester algebra used (``phi' = X e^{A_p' tau} -
    e^{A tau} X``, ``Omega = R_L + I1 - I2 X - (I2 X)' + X' I3 X``), in ``digits``-digit decimal arithmetic:
    its cancellation (Case A: terms ~1e22 for a smallest eigenvalue of 0.01, 24 digits) leaves ~45. ``e^{A_p T}`` in closed form (Laguerre
    polynomials), the other exponentials by a Taylor series after scaling and squaring, the Sylvester
    equations by substitution (``A_p`` is triangular). scipy works in double precision only, hence the
    hand-written arithmetic; it agreed with mpmath at 60 digits to the last double bit. ~0.7 s."""
    D = decimal.Decimal
    with decimal.localcontext() as ctx:
        ctx.prec = digits
        m, n = A.shape[0], len(L0)
        p = -D(float(A_p[0, 0]))
        assert np.array_equal(A_p, -float(p) * np.eye(n) - 2.0 * float(p) * np.tril(np.ones((n, n)), -1)) and np.all(L0 == L0[0])
        zero = D(0)

        def mat(M):
            return [[D(float(v)) for v in row] for row in np.atleast_2d(M)]

        def mul(X, Y):
            Yt = list(zip(*Y))
            return [[sum((a * b for a, b in zip(row, col)), zero) for col in Yt] for row in X]

        def add(X, Y, s=1):
            return [[a + s * b for a, b in zip(rx, ry)] for rx, ry in zip(X, Y)]

        def tr(X):
            return [list(col) for col in zip(*X)]

        def eye(k):
            return [[D(int(i == j)) for j in range(k)] for i in range(k)]

        def expm(M):  # Taylor series after scaling to norm < 1/2, then squaring: exact enough at this precision
            norm = max(sum(abs(v) for v in row) for row in M)
            s = 0
            while norm > D("0.5"):
                norm /= 2
                s += 1
            scale = D(2) ** -s
            Ms = [[v * scale for v in row] for row in M]
            term, total = eye(len(M)), eye(len(M))
            for k in range(1, 200):
                term = [[v / k for v in row] for row in mul(term, Ms)]
                total = add(total, term)
                if max(abs(v) for row in term for v in row) < D(10) ** (-digits - 5):
                    break
            for _ in range(s):
                total = mul(total, total)
            return total

        def solve(M, b):  # Gaussian elimination with partial pivoting
            k = len(M)
            aug = [list(M[i]) + [b[i]] for i in range(k)]
            for c in range(k):
                piv = max(range(c, k), key=lambda i: abs(aug[i][c]))
                aug[c], aug[piv] = aug[piv], aug[c]
                for i in range(c + 1, k):
                    f = aug[i][c] / aug[c][c]
                    aug[i] = [a - f * b for a, b in zip(aug[i], aug[c])]
            x = [zero] * k
            for i in reversed(range(k)):
                x[i] = (aug[i][k] - sum((aug[i][j] * x[j] for j in range(i + 1, k)), zero)) / aug[i][i]
            return x

        Ad, Bd, Qd, l0, Td = mat(A), [D(float(v)) for v in B[:, 0]], mat(Q), D(float(L0[0])), D(float(T))
        # e^{A_p T}: lower triangular Toeplitz, e^{-pT} (L_k(2pT) - L_{k-1}(2pT)) on the k-th subdiagonal (Laguerre polynomials)
        x = 2 * p * Td
        lag = [D(1), 1 - x]
        for k in range(1, n):
            lag.append(((2 * k + 1 - x) * lag[k] - k * lag[k - 1]) / (k + 1))
        diag = [lag[0]] + [lag[k] - lag[k - 1] for k in range(1, n)]
        f = (-p * Td).exp()
        eAp = [[f * diag[i - j] if i >= j else zero for j in range(n)] for i in range(n)]
        eA = expm([[v * Td for v in row] for row in Ad])
        # X: A X - X A_p' = -B L0', column by column (A_p' is upper triangular)
        cols = []
        for j in range(n):
            rhs = [-b * l0 + sum((-2 * p * cols[k][i] for k in range(j)), zero) for i, b in enumerate(Bd)]
            cols.append(solve([[Ad[i][c] + (p if i == c else zero) for c in range(m)] for i in range(m)], rhs))
        X = tr(cols)

        def left_solve(C, G):  # A_p Y + Y G = C, row by row (A_p is lower triangular)
            Y = []
            GpT = tr([[G[i][c] - (p if i == c else zero) for c in range(len(G))] for i in range(len(G))])
            for i in range(len(C)):
                rhs = [C[i][c] + sum((2 * p * Y[k][c] for k in range(i)), zero) for c in range(len(C[0]))]
                Y.append(solve(GpT, rhs))
            return Y

        XtQ = mul(tr(X), Qd)
        M1 = mul(XtQ, X)
        ApT = [[-p if i == j else (-2 * p if j > i else zero) for j in range(n)] for i in range(n)]  # A_p'
        I1 = left_solve(add(mul(mul(eAp, M1), tr(eAp)), M1, -1), ApT)
        I2 = left_solve(add(mul(mul(eAp, XtQ), eA), XtQ, -1), Ad)
        # I3 by Van Loan: expm([[-A', Q], [0, A]] T) has top-right block e^{-A'T} I3
        blk = [[(-Ad[c][i] if c < m else Qd[i][c - m]) * Td for c in range(2 * m)] for i in range(m)]
        blk += [[(zero if c < m else Ad[i][c - m]) * Td for c in range(2 * m)] for i in range(m)]
        E = expm(blk)
        I3 = mul(tr(eA), [row[m:] for row in E[:m]])
        I2X = mul(I2, X)
        Omega = add(add(add(I1, I2X, -1), tr(I2X), -1), mul(mul(tr(X), I3), X))
        Omega = [[v + (D(float(r)) if i == j else zero) for j, v in enumerate(row)] for i, row in enumerate(Omega)]
        psi = add(I2, mul(tr(X), I3), -1)
        return np.array([[float(v) for v in row] for row in Omega]), np.array([[float(v) for v in row] for row in psi])


@pytest.mark.parametrize("case", ["a", "b"])
def test_omega_at_the_full_basis_is_bounded_below_by_r_and_equals_a_70_digit_reference(case):
    """At the registered settings (N = 50, T_p = 2 s) and the scenario's first state: every eigenvalue
    of Omega is >= r (eq. (22): R_L plus a positive semidefinite integral) up to the symmetric
    eigensolver's round-off, its condition number is within 1 % of the 70-digit reference's, and Omega
    and psi equal that reference; the ODE quadrature (independent of the closed form) agrees too. The
    Sylvester algebra this replaces gave eigenvalues down to -2e22 in Case A and 0.0996 < r = 0.1 in Case B."""
    scenario = get_scenario(f"srv02/tvmpc-case-{case}-v1")
    controller = load_controller(f"tvmpc_case_{case}")(controller_context(scenario, {}))
    s = controller.settings
    assert s.n_laguerre == 50 and s.prediction_horizon == 2.0
    A, B, _ = controller.augmented_model(np.asarray(scenario.initial_state, dtype=float))
    Omega, psi, A_pred = controller.cost_matrices(A, B)
    Q = controller.Q if s.gamma == 0.0 else controller.Q + 2.0 * (s.gamma + s.beta) * controller._P  # Q_gamma, as cost_matrices
    Omega_ref, psi_ref = _closed_form_in_decimal(A_pred, B, Q, s.r, controller.A_p, controller.L0, s.prediction_horizon)

    eigenvalues, eigenvalues_ref = np.linalg.eigvalsh(Omega), np.linalg.eigvalsh(Omega_ref)
    round_off = len(Omega) * np.finfo(float).eps * eigenvalues_ref[-1]  # eigvalsh's backward error, n eps ||Omega||_2
    assert eigenvalues_ref[0] >= s.r - round_off  # the reference is sane
    assert eigenvalues[0] >= s.r - round_off
    cond, cond_ref = eigenvalues[-1] / eigenvalues[0], eigenvalues_ref[-1] / eigenvalues_ref[0]
    assert cond == pytest.approx(cond_ref, rel=0.01)
    np.testing.assert_allclose(Omega, Omega_ref, rtol=0.0, atol=1e-11 * np.abs(Omega_ref).max())
    np.testing.assert_allclose(psi, psi_ref, rtol=0.0, atol=1e-11 * np.abs(psi_ref).max())
    Omega_ode, psi_ode = _ode_quadrature(A_pred, B, Q, s.r, controller.A_p, controller.L0, s.prediction_horizon)
    np.testing.assert_allclose(Omega_ode, Omega_ref, rtol=0.0, atol=1e-9 * np.abs(Omega_ref).max())
    np.testing.assert_allclose(psi_ode, psi_ref, rtol=0.0, atol=1e-9 * np.abs(psi_ref).max())
    if case == "a":  # seed 000 sec. V-A: 2.82e13 (the Sylvester algebra in double precision: ~1e19 and indefinite)
        assert abs(math.log10(cond / 2.82e13)) <= 1.0


@pytest.fixture(scope="module")
def case_runs():
    runs = {}
    for case in ("a", "b"):
        scenario = get_scenario(f"srv02/tvmpc-case-{case}-v1")
        runs[case] = (scenario, run(scenario, load_controller(f"tvmpc_case_{case}"), 0))
    return runs


def test_case_b_tracks_the_cubic_reference_on_the_mujoco_plant(case_runs):
    scenario, trajectory = case_runs["b"]
    metrics = episode_metrics(trajectory, scenario)
    assert metrics["success"], metrics["failure_reasons"]
    rate_reference = np.gradient(trajectory.reference, trajectory.t)
    assert np.abs(trajectory.x[:, 2] - rate_reference).max() < 0.10  # paper: within 0.10 rad/s
    assert np.abs(trajectory.x[:, 0] - trajectory.reference).max() < 0.15  # paper 0.10 rad; see docs
    assert np.nanmax(trajectory.internals["max_real_eigenvalue"]) < 0.0  # A_gamma stays Hurwitz
    assert np.nanmax(trajectory.internals["fitness"]) < 0.05


def test_case_a_completes_the_stated_horizon_with_a_positive_definite_hessian(case_runs):
    """Case A (Table 3, T_p = 2 s) on the MuJoCo plant: the cubic is tracked to t_f (paper: 0.046 rad
    max error; the bound is Case B's test's), Omega is positive definite every period, and its
    conditioning is still many orders worse than Case B's (paper: 2.82e13 vs 12.45)."""
    scenario, trajectory = case_runs["a"]
    metrics = episode_metrics(trajectory, scenario)
    assert metrics["status"] == "completed" and metrics["success"], metrics["failure_reasons"]
    assert np.abs(trajectory.x[:, 0] - trajectory.reference).max() < 0.15
    assert np.nansum(trajectory.internals["omega_indefinite"]) == 0.0 and metrics["solver_failures"] == 0
    cond_a = np.nanmedian(trajectory.internals["omega_condition"])
    cond_b = np.nanmedian(case_runs["b"][1].internals["omega_condition"])
    assert cond_b < 100.0 and cond_a > 1e6 * cond_b
    assert abs(math.log10(cond_a / 2.82e13)) <= 1.0
    assert np.nanmax(trajectory.internals["max_real_eigenvalue"]) > 0.0  # unstable prediction model (Fig. 9)


def test_tvmpc_voltage_law_integrates_udot():
    from furuta_bench.testing import default_context
    from furuta_controllers.tvmpc.controller import CASE_B, TVMPC

    controller = TVMPC(default_context("srv02"), CASE_B)
    previous, rates = 0.0, []
    for k in range(20):  # a state that moves, inside the limit: each voltage is the last plus T times the law's rate
        u = controller.step(np.array([0.05 - 0.002 * k, 0.02 * math.cos(0.3 * k), 0.01 * k, -0.05]), 0.01 * k)
        udot = controller.internals()["dV_dt"]
        assert abs(u) < 10.0 and u == pytest.approx(previous + 0.01 * udot, rel=1e-12, abs=1e-15)
        previous = u
        rates.append(udot)
    assert np.ptp(rates) > 0.0 and all(math.isfinite(r) and r != 0.0 for r in rates)  # the rate really varies


def test_reference_rate_is_the_slope_where_smooth_and_zero_at_a_step():
    import dataclasses

    from furuta_bench.sim.references import Sinusoids, Step
    from furuta_bench.testing import default_context
    from furuta_controllers.tvmpc.controller import CASE_B, TVMPC

    context = default_context("srv02")
    stepped = TVMPC(dataclasses.replace(context, reference=Step(0.2, 0.05)), CASE_B)
    assert [stepped._reference_rate(t) for t in (0.04, 0.05, 0.06)] == [0.0, 0.0, 0.0]
    wave = Sinusoids(a1=0.6, w1=1.0, a2=0.4, w2=4.0)
    smooth = TVMPC(dataclasses.replace(context, reference=wave), CASE_B)
    slope = 0.6 * math.cos(0.3) + 1.6 * math.cos(1.2)
    assert smooth._reference_rate(0.3) == pytest.approx(slope, rel=1e-4)


def test_integrated_voltage_stays_inside_the_limit():
    """Far from upright the law asks for more than 10 V; u (and the model's input) is held at it."""
    from furuta_bench.testing import default_context
    from furuta_controllers.tvmpc.controller import CASE_B, TVMPC

    controller = TVMPC(default_context("srv02"), CASE_B)
    voltages = [controller.step(np.array([0.0, 0.6, 0.0, 4.0]), 0.01 * k) for k in range(50)]
    assert max(abs(v) for v in voltages) == pytest.approx(10.0)
    assert all(abs(v) <= 10.0 for v in voltages)
    assert controller.internals()["dV_dt"] != 0.0  # the law still asks for more: the limit, not the law, holds u


# --- solver failures: counted, and the controller falls back instead of raising ----------------------


def _failing_osqp(monkeypatch, fail):
    """Replace the TV-MPC's OSQP call by one that reports ``maximum_iterations_reached`` on the
    calls for which ``fail(call_number)`` is true; returns the list of injected call numbers."""
    import furuta_controllers.tvmpc.controller as module

    real, calls, injected = module._solve_osqp, [0], []

    def solve(*args):
        calls[0] += 1
        if fail(calls[0]):
            injected.append(calls[0])
            return "maximum_iterations_reached", None
        return real(*args)

    monkeypatch.setattr(module, "_solve_osqp", solve)
    return injected


def _recording_osqp(monkeypatch):
    """Wrap the TV-MPC's OSQP call; returns a list that gets, per call, ``(status, violation)``: how far (V)
    the returned plan's voltages ``u_prev + S(tau_i)' eta`` lie outside the limits (0 inside, None without a plan)."""
    import furuta_controllers.tvmpc.controller as module

    real, log = module._solve_osqp, []

    def solve(P, q, rows, lower, upper):
        status, z = real(P, q, rows, lower, upper)
        planned = None if z is None else rows @ z
        log.append((status, None if z is None else max(planned.max() - upper, lower - planned.min(), 0.0)))
        return status, z

    monkeypatch.setattr(module, "_solve_osqp", solve)
    return log


LOW_LIMIT_B = 0.001
"""V: a limit that Case B's plan at the shift test's state exceeds every period, so every period calls OSQP."""


def test_a_failed_qp_applies_the_previous_plan_shifted_then_the_unconstrained_law(monkeypatch):
    import dataclasses

    from furuta_bench.testing import default_context
    from furuta_controllers.tvmpc.controller import CASE_B, TVMPC

    settings = dataclasses.replace(CASE_B, constraints=True, max_shift_steps=2)
    controller = TVMPC(dataclasses.replace(default_context("srv02"), voltage_limit=LOW_LIMIT_B), settings)
    log = _recording_osqp(monkeypatch)
    y = np.array([0.05, 0.02, 0.0, 0.0])
    for k in range(3):
        controller.step(y, 0.01 * k)
        assert controller.internals()["qp_calls"] == 1.0  # the limit is active: the QP really goes to OSQP
    assert controller.internals()["solver_failures"] == 0.0 and controller.last_status == "solved"
    assert [status for status, _ in log] == ["solved"] * 3
    plan = controller._plan.copy()
    injected = _failing_osqp(monkeypatch, lambda call: True)
    u_before = controller._u
    u = controller.step(y, 0.03)
    # the plan one period on: udot(h) = L(h)' eta with L(h) = e^{A_p h} L(0), computed independently
    L_h = laguerre_functions(settings.p, settings.n_laguerre, [0.01])[0]
    assert controller.internals()["dV_dt"] == pytest.approx(float(L_h @ plan), rel=1e-9)
    assert u == pytest.approx(max(min(u_before + 0.01 * float(L_h @ plan), LOW_LIMIT_B), -LOW_LIMIT_B), rel=1e-9)
    assert controller.internals()["solver_failures"] == 1.0 and controller.internals()["fallback_steps"] == 1.0
    assert controller.last_status == "maximum_iterations_reached"
    controller.step(y, 0.04)  # second shifted period
    assert controller._plan is not None
    voltages = [controller.step(y, 0.05 + 0.01 * k) for k in range(5)]  # the shift is used up: the unconstrained law
    assert controller._plan is None and len(injected) == 7
    assert all(math.isfinite(v) and abs(v) <= LOW_LIMIT_B for v in voltages)
    assert controller.internals()["fallback_steps"] == 1.0


def test_injected_osqp_failures_are_counted_and_the_episode_completes(monkeypatch):
    """With the amplifier limited to 0.023 V Case B's plans exceed the limit on some periods (its own
    voltages stay below 0.032 V in the first 3 s), which go to OSQP; every third of those calls fails."""
    scenario = get_scenario("srv02/tvmpc-case-b-v1").with_settings({"duration": 3.0, "actuator.voltage_limit": 0.023})
    injected = _failing_osqp(monkeypatch, lambda call: call % 3 == 0)
    trajectory = run(scenario, load_controller("tvmpc_case_b"), 0, controller_options={"constraints": True})
    metrics = episode_metrics(trajectory, scenario)
    qp_calls = int(np.nansum(trajectory.internals["qp_calls"]))
    assert qp_calls >= 30 and len(injected) == qp_calls // 3 >= 10
    assert metrics["solver_failures"] == len(injected) and metrics["fallback_steps"] == len(injected)
    assert metrics["status"] == "completed" and metrics["success"], metrics["failure_reasons"]
    assert np.all(np.isfinite(trajectory.u_cmd)) and np.abs(trajectory.x[:, 0] - trajectory.reference).max() < 0.1


def test_case_a_with_constraints_applies_the_unconstrained_law_while_the_limit_is_inactive(monkeypatch, case_runs):
    """Case A's unconstrained plans stay far inside +-10 V, so the unconstrained minimiser (eq. (23)) is the
    convex QP's minimiser every period: the constrained run never calls OSQP (whose ADMM at cond(Omega) ~1e13
    returned 'solved' plans far from the minimiser and tripped the arm at ~1.3 s) and applies the same voltages."""
    calls = _recording_osqp(monkeypatch)
    scenario, plain = case_runs["a"]
    assert np.abs(plain.u_cmd).max() < 0.5 * scenario.voltage_limit()  # the limit is inactive
    constrained = run(scenario, load_controller("tvmpc_case_a"), 0, controller_options={"constraints": True})
    metrics = episode_metrics(constrained, scenario)
    assert metrics["status"] == "completed" and metrics["success"], metrics["failure_reasons"]
    assert calls == [] and np.nansum(constrained.internals["qp_calls"]) == 0.0 and metrics["solver_failures"] == 0
    assert np.nansum(constrained.internals["omega_indefinite"]) == 0.0
    np.testing.assert_array_equal(constrained.u_cmd, plain.u_cmd)


def test_case_a_with_an_active_limit_calls_osqp_and_its_plans_respect_the_limit(monkeypatch, case_runs):
    """With the amplifier limited to 0.08 V (Case A's own voltages reach ~0.1 V) some periods' unconstrained
    plans exceed the limit: those go to OSQP, in the whitened variables ``w = U eta`` (Hessian 2 I), and the
    plans it returns keep ``|u_prev + S(tau_i)' eta| <= V_max`` to OSQP's tolerance; the cubic is still tracked."""
    log = _recording_osqp(monkeypatch)
    scenario, plain = case_runs["a"]
    limited = scenario.with_settings({"actuator.voltage_limit": 0.08})
    assert np.abs(plain.u_cmd).max() > 0.08
    constrained = run(limited, load_controller("tvmpc_case_a"), 0, controller_options={"constraints": True})
    metrics = episode_metrics(constrained, limited)
    qp_calls = int(np.nansum(constrained.internals["qp_calls"]))
    assert qp_calls == len(log) >= 10 and qp_calls < 0.1 * len(constrained.u_cmd)
    solved = [violation for status, violation in log if status == "solved"]
    assert len(solved) >= 0.8 * len(log) and max(solved) <= 1e-6  # V
    assert metrics["solver_failures"] == len(log) - len(solved)
    assert np.abs(constrained.u_cmd).max() <= 0.08
    assert metrics["status"] == "completed" and metrics["success"], metrics["failure_reasons"]
    assert np.abs(constrained.x[:, 0] - constrained.reference).max() < 0.15


def test_the_unconstrained_law_counts_non_finite_coefficients_as_failures(monkeypatch):
    import furuta_controllers.tvmpc.controller as module
    from furuta_bench.testing import default_context

    controller = module.TVMPC(default_context("srv02"), module.CASE_B)
    y = np.array([0.05, 0.02, 0.0, 0.0])
    controller.step(y, 0.0)
    monkeypatch.setattr(module, "_solve_spd", lambda Omega, b: (np.full(len(b), np.nan), 0.0))
    u = controller.step(y, 0.01)
    assert math.isfinite(u) and controller.internals()["solver_failures"] == 1.0
    assert controller.last_status == "non_finite"
