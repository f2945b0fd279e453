"""Seed 003 part A (the Lego NXT two-wheeled robot) as rows of ``furuta-bench reproduce`` (issues 12, 15).

Seed 003's part A balances the NXTway-GS robot with "the model given in the Appendix", which the
seed's text does not contain; its numbers come from the model document the course used
(Yamamoto 2009, **[NXT]**, ``docs/nxt.md``). So the rows are:

- the document's servo-LQR gain (its sec. 4.2), the unstable pitch pole and the input column of
  its linear model (eq. 3.32-3.35) against MuJoCo's linearisation (issue 12's numbers);
- the seed's qualitative claims: the open-loop robot falls toward its initial lean (sec. A-B),
  the single pitch PID balances but the wheels run away (sec. C), the cascade PID with a Kalman
  filter balances from 0.1 rad (sec. C, Fig. 3-4), the MPC balances from 0.2 rad (sec. D,
  Fig. 5-6), and the MPC has less steady jitter and a better-held theta than the PID (sec. D).

Columns: ``paper_model`` runs the seed's experiment on the document's linear model
(``simulator = analytic:linear``, the state-space model the seed simulated); the MuJoCo robot
with the document's parameters *is* our cited robot (``NXTWAY_GS`` is the document's parameter
set plus geometry the document has none of), so ``mujoco_paper_params`` repeats ``mujoco_cited``.
Tolerances: ``reproduction_tolerances_seed003.toml``.
"""

from __future__ import annotations

import math

import numpy as np

from furuta_bench.devices.furuta.conventions import wrap_to_pi
from furuta_bench.devices.nxt.dynamics import document_state_space
from furuta_bench.devices.nxt.params import NXTWAY_GS
from furuta_bench.sim.fidelity.nxt import mujoco_linearization, reduced_pitch_wheel, run_analytic, run_mujoco
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import Scenario, get_scenario
from furuta_bench.studies.reproduce import Column, Experiment, Row

__all__ = ["rows_seed003"]

PAPER_MODEL = {"simulator": "analytic:linear"}
"""The seed simulated the state-space model of its (missing) appendix: the document's linear model."""

SAME_ROBOT = "our cited NXT robot (NXTWAY_GS) is the document's parameter set, so the MuJoCo columns are one robot"
FALL_TIME = 0.5  # s of open loop, 0 V, enough for 0.1 rad to pass the 45 deg fall watchdog (pole 7.4 rad/s)


def _relative_error(value: np.ndarray, reference: np.ndarray) -> float:
    """Largest per-entry relative difference."""
    value, reference = np.asarray(value, dtype=float).ravel(), np.asarray(reference, dtype=float).ravel()
    return float(np.max(np.abs(value - reference) / np.abs(reference)))


def _same_robot(column: Column) -> Column:
    """The MuJoCo robot with the document's parameters: the cited robot's run (one robot, run once)."""
    return Column(column.value, "= MuJoCo, cited (NXTWAY_GS is the document's parameter set)", column.failed)


# --- the linear model: gain, pole, input column ---------------------------------------------------


def _gain_rows() -> list[Row]:
    from furuta_controllers.nxt.model import prior_model
    from furuta_controllers.nxt.servo_lqr import DOCUMENT_K_F, DOCUMENT_K_I, servo_lqr_gain

    document = np.array([*DOCUMENT_K_F, DOCUMENT_K_I])
    k_f, k_i = servo_lqr_gain(prior_model(NXTWAY_GS))
    ours = np.array([*k_f, k_i])
    k_f_d, k_i_d = servo_lqr_gain(prior_model(NXTWAY_GS), period=0.004)
    discrete = np.array([*k_f_d, k_i_d])
    k_f_raw, k_i_raw = servo_lqr_gain(prior_model(NXTWAY_GS), velocity_factor=1.0)
    raw = np.array([*k_f_raw, k_i_raw])
    rows = [
        Row(
            paper_id="003",
            key="003.nxt_servo_lqr_gain",
            quantity="NXT servo LQR gain [k_f, k_i] (Q = diag(1, 6e5, 1, 1, 4e2), R = 1e3 I, continuous ARE, k_f(3) x 0.85): largest "
            "relative entry error",
            source="[NXT] Yamamoto 2009 sec. 4.2 (k_f = [-0.8351, -34.1896, -1.0995, -2.8141], k_i = -0.4472); seed 003 part A uses its model",
            paper=Column(0.0, "[-0.8351, -34.1896, -1.0995, -2.8141], -0.4472"),
            paper_model=Column(_relative_error(ours, document), f"{np.round(ours, 4).tolist()} (the document's linear model, eq. 3.32-3.35)"),
            mujoco_cited=Column(_relative_error(ours, document), f"{np.round(ours, 4).tolist()} (the gain nxt_servo_lqr runs on the MuJoCo robot)"),
            differences=(
                "a computed gain on the linear model: no simulation; the controller computes it from the prior, "
                "which is the document's parameter set",
                "signs: our theta, psi are the document's (eq. 3.1-3.5), u = -K x, so the gains compare unchanged",
            ),
            experiments=(
                Experiment(
                    "without the document's 0.85 factor on k_f(3)",
                    "paper_model",
                    _relative_error(raw, document),
                    f"{np.round(raw, 4).tolist()}",
                    changes="the design: no 0.85 factor on k_f(3)",
                    paper_states=True,
                    citation="[NXT] Yamamoto 2009 sec. 4.2: k_f(3) is multiplied by 0.85",
                ),
                Experiment(
                    "DARE of the 4 ms ZOH model (Q T, R T) instead of the continuous ARE",
                    "paper_model",
                    _relative_error(discrete, document),
                    f"{np.round(discrete, 4).tolist()}",
                    changes="the design: a discrete ARE instead of the continuous one",
                    paper_states=True,
                    citation="[NXT] Yamamoto 2009 sec. 4.2: the gain of the continuous model (lqr)",
                ),
            ),
        )
    ]
    A1, B1, _, _ = document_state_space(NXTWAY_GS)
    document_pole = float(np.max(np.linalg.eigvals(A1).real))
    document_column = np.array([B1[2, 0], B1[3, 0]])
    A_d, B_d, h = mujoco_linearization(NXTWAY_GS)
    pole, columns = reduced_pitch_wheel(A_d, B_d, h)
    mujoco_column = columns[:, 0]
    pole_cell = Column(pole, f"{pole:.5g} rad/s (mjd_transitionFD, Euler at {h * 1e3:g} ms, largest real eigenvalue)")
    rows.append(
        Row(
            paper_id="003",
            key="003.nxt_unstable_pole",
            quantity="NXT unstable pitch pole at upright",
            source="[NXT] eq. 3.32-3.35 (printed as formulas only: the eigenvalue is computed from them); seed 003 sec. B ('falls in either "
            "direction')",
            paper=Column(document_pole, f"{document_pole:.5g} rad/s (eig of the document's A1)"),
            paper_model=Column(document_pole, f"{document_pole:.5g} rad/s"),
            mujoco_paper_params=_same_robot(pole_cell),
            mujoco_cited=pole_cell,
            differences=(
                "MuJoCo's free-body robot has more states (slides, yaw, contact): the pole is the largest real eigenvalue of its transition Jacobian",
                SAME_ROBOT,
            ),
        )
    )
    column_cell = Column(
        _relative_error(mujoco_column, document_column), f"theta'' {mujoco_column[0]:.5g}, psi'' {mujoco_column[1]:.5g} per volt of one motor"
    )
    rows.append(
        Row(
            paper_id="003",
            key="003.nxt_input_column",
            quantity="NXT input column [theta'', psi''] per volt (each motor): largest relative entry error against the document's",
            source="[NXT] eq. 3.32-3.35 (B1, computed from its formulas)",
            paper=Column(0.0, f"theta'' {document_column[0]:.5g}, psi'' {document_column[1]:.5g}"),
            paper_model=Column(0.0, "the document's model itself"),
            mujoco_paper_params=_same_robot(column_cell),
            mujoco_cited=column_cell,
            differences=(
                "MuJoCo's dcmotor is the document's eq. 3.21 exactly; the wheel contact is soft (0.5 um penetration), the document's rolls rigidly",
                SAME_ROBOT,
            ),
        )
    )
    return rows


# --- open loop: the robot falls toward its initial lean -------------------------------------------


def _falls(runner) -> tuple[bool, str]:
    parts, ok = [], True
    for lean in (0.1, -0.1):
        psi = runner(np.array([0.0, lean, 0.0, 0.0, 0.0, 0.0])).x[:, 1]
        end = float(psi[-1])
        ok &= bool(math.copysign(1.0, end) == math.copysign(1.0, lean) and abs(end) > math.pi / 4)
        parts.append(f"psi0 = {lean:+g}: psi({FALL_TIME:g} s) = {end:+.2f} rad")
    return ok, "; ".join(parts)


def _fall_row() -> Row:
    zero = np.zeros(2)
    linear, linear_text = _falls(lambda x0: run_analytic(NXTWAY_GS, x0, zero, FALL_TIME, variant="linear"))
    mujoco_ok, mujoco_text = _falls(lambda x0: run_mujoco(NXTWAY_GS, x0, zero, FALL_TIME))
    cited = Column(mujoco_ok, mujoco_text)
    return Row(
        paper_id="003",
        key="003.nxt_falls_toward_initial_lean",
        quantity=f"open loop at 0 V from [0 +-0.1 0 0]: the robot falls toward its lean (|psi| > 45 deg, same sign, within {FALL_TIME:g} s)",
        source="part A sec. B ('for [0 0.1 0 0] the response approaches positive infinity'; Fig. 2)",
        paper=Column(True, "yes (+0.1 -> +infinity, -0.1 -> -infinity)"),
        paper_model=Column(linear, f"{linear_text} (linear model)"),
        mujoco_paper_params=_same_robot(cited),
        mujoco_cited=cited,
        differences=(
            "the seed's impulse response is of its linear model, unbounded; the MuJoCo body stops on the floor (here still in the air at 45 deg)",
            SAME_ROBOT,
        ),
    )


# --- closed loop: the seed's PID, cascade PID and MPC ---------------------------------------------


def _window(trajectory, scenario: Scenario) -> np.ndarray:
    return trajectory.t >= trajectory.t[-1] - scenario.success.final_window - 1e-12


def _summary(trajectory, scenario: Scenario) -> dict:
    """Balance and wheel numbers of one NXT run, with the scenario's own success bands."""
    late = _window(trajectory, scenario)
    psi = wrap_to_pi(trajectory.x[:, 1])
    theta_error = trajectory.x[:, 0] - trajectory.reference
    completed = str(trajectory.status.value) == "completed"
    return {
        "completed": completed,
        "status": str(trajectory.status.value),
        "balanced": completed and float(np.abs(psi[late]).max()) <= scenario.success.balanced_band,
        "theta_held": completed and float(np.abs(theta_error[late]).max()) <= scenario.success.tracked_error_band,
        "psi_std": float(np.std(psi[late])),
        "psi_max": float(np.abs(psi[late]).max()),
        "theta_max": float(np.abs(theta_error[late]).max()),
        "theta_end": float(trajectory.x[-1, 0]),
        "max_u": float(np.abs(trajectory.u_applied).max()),
    }


def _describe(s: dict) -> str:
    if not s["completed"]:
        return s["status"]
    return (
        f"max|psi| {s['psi_max']:.3f} rad, max|theta err| {s['theta_max']:.2f} rad in the last 2 s; theta(end) {s['theta_end']:+.1f} rad; "
        f"max|u| {s['max_u']:.2f} V"
    )


def _runs(scenario: Scenario, factory, seed: int) -> dict[str, dict]:
    """The experiment on the document's linear model and on the MuJoCo robot."""
    return {
        "paper_model": _summary(run(scenario.with_settings(PAPER_MODEL), factory, seed), scenario),
        "mujoco_cited": _summary(run(scenario, factory, seed), scenario),
    }


def _claim_columns(runs: dict[str, dict], claim) -> dict[str, Column]:
    cells = {name: Column(bool(claim(s)), _describe(s), failed=not s["completed"]) for name, s in runs.items()}
    cells["mujoco_paper_params"] = _same_robot(cells["mujoco_cited"])
    return cells


def _closed_loop_rows(seed: int) -> list[Row]:
    from furuta_bench.execution.registry import load_controller

    make_nxt_cascade_pid, make_nxt_single_pid, make_nxt_mpc = (load_controller(n) for n in ("nxt_cascade_pid", "nxt_single_pid", "nxt_mpc"))
    balance, balance_02, noisy = get_scenario("nxt/balance-v1"), get_scenario("nxt/balance-0.2-v1"), get_scenario("nxt/noise-v1")
    single = _runs(balance, make_nxt_single_pid, seed)
    cascade = _runs(balance, make_nxt_cascade_pid, seed)
    mpc_02 = _runs(balance_02, make_nxt_mpc, seed)
    mpc = _runs(balance, make_nxt_mpc, seed)
    pid_tuning = (
        "ZN tuning from the ultimate-gain experiment in code on the prior model, ZOH at 4 ms (Ku = 939 V/rad, Tu = 19.3 ms: a sampling limit; "
        "in continuous time P control on psi never oscillates)"
    )
    sensors = "NXT sensors: whole-degree encoders, whole-deg/s gyro, 8-bit PWM at 8 V; the seed's Simulink model had additive noise of unstated size"
    rows = []

    def drives_away(s):
        return s["balanced"] and not s["theta_held"]

    rows.append(
        Row(
            paper_id="003",
            key="003.nxt_single_pid_drives_away",
            quantity="single-loop pitch PID from psi0 = 0.1 rad: balances (|psi| in the scenario's 0.2 rad band) but theta leaves its 1 rad band",
            source="part A sec. C ('the robot may be balanced but since theta is very unstable ... the wheels keep spinning')",
            paper=Column(True, "yes (balanced, theta uncontrolled)"),
            **_claim_columns(single, drives_away),
            differences=(pid_tuning, sensors, "nxt/balance-v1: 10 s; bands are the scenario's success bands (last 2 s)"),
        )
    )

    def holds(s):
        return s["balanced"] and s["theta_held"]

    rows.append(
        Row(
            paper_id="003",
            key="003.nxt_cascade_pid_balances",
            quantity="cascade PID (pitch PID inside, wheel-angle PD outside) + Kalman filter from psi0 = 0.1 rad: balances with theta in "
            "its 1 rad band",
            source="part A sec. C, Fig. 3-4",
            paper=Column(True, "yes (psi jitter negligible, gentle rolling of theta)"),
            **_claim_columns(cascade, holds),
            differences=(
                pid_tuning,
                "outer loop: a PD placed at 1.5 rad/s, zeta = 1 (ours; the seed states ZN for the inner loop only), psi_ref low-passed 0.1 s",
                sensors,
            ),
        )
    )
    rows.append(
        Row(
            paper_id="003",
            key="003.nxt_mpc_balances_from_0.2",
            quantity="constrained MPC (|v| <= V_max, N = 40, 4 ms) + Kalman filter from psi0 = 0.2 rad: balances with theta in its 1 rad band",
            source="part A sec. D, Fig. 5-6 (initial state [0 0.2 0 0])",
            paper=Column(True, "yes (theta and psi reach zero)"),
            **_claim_columns(mpc_02, holds),
            differences=(
                "the seed's MPC block settings (horizon, weights, sample time) are not stated: ours are the servo "
                "LQR's weights sampled at 4 ms, N = 40, DAQP",
                sensors,
                "nxt/balance-0.2-v1: 10 s, bands 0.3 rad (psi) and 1 rad (theta) in the last 2 s",
            ),
        )
    )

    def compare(key, quantity, source, paper_text, metric, unit, explanation):
        cells = {}
        for column in ("paper_model", "mujoco_cited"):
            a, b = mpc[column], cascade[column]
            ok = a["completed"] and b["completed"]
            cells[column] = Column(
                bool(ok and a[metric] < b[metric]),
                f"MPC {a[metric]:.3g} vs cascade PID {b[metric]:.3g} {unit}" if ok else "a run did not complete",
                failed=not ok,
            )
        cells["mujoco_paper_params"] = _same_robot(cells["mujoco_cited"])
        noisy_mpc, noisy_pid = _summary(run(noisy, make_nxt_mpc, seed), noisy), _summary(run(noisy, make_nxt_cascade_pid, seed), noisy)
        experiment = Experiment(
            "nxt/noise-v1 (gyro noise 1 deg/s, bias walk 0.2 deg/s/sqrt(s)) instead of the noise-free sensors",
            "mujoco_cited",
            bool(noisy_mpc[metric] < noisy_pid[metric]),
            f"MPC {noisy_mpc[metric]:.3g} vs cascade PID {noisy_pid[metric]:.3g} {unit}",
            changes="the sensor noise (gyro noise and bias walk instead of none)",
            paper_states=False,
            citation="part A sec. C: 'the noise that we put in the system dynamics to mimic real world environment' (its size is not stated)",
        )
        rows.append(
            Row(
                paper_id="003",
                key=key,
                quantity=quantity,
                source=source,
                paper=Column(True, paper_text),
                **cells,
                differences=(
                    "both from psi0 = 0.1 rad (nxt/balance-v1), last 2 s; the seed compares its PID run from 0.1 rad with its MPC run from 0.2 rad",
                    explanation,
                    sensors,
                ),
                experiments=(experiment,),
            )
        )

    compare(
        "003.nxt_mpc_less_jitter_than_pid",
        "steady pitch jitter: std of psi over the last 2 s, MPC below the cascade PID",
        "part A sec. D ('there is no jitter in the steady state value' with MPC)",
        "yes (MPC: no jitter)",
        "psi_std",
        "rad",
        "with quantised sensors and PWM both keep a small limit cycle; the seed's jitter came from noise it added, of unstated size",
    )
    compare(
        "003.nxt_mpc_better_theta_than_pid",
        "steady wheel-angle excursion: max |theta| over the last 2 s, MPC below the cascade PID",
        "part A sec. D ('we can control the angle [theta] in a better manner using MPC')",
        "yes",
        "theta_max",
        "rad",
        "our outer PID loop is a PD placed by hand (the seed's is not stated); the MPC weights the wheel angle through the document's Q",
    )
    return rows


def rows_seed003(seed: int = 0) -> list[Row]:
    """Seed 003 part A rows (the NXT); part B's rows come from :func:`~furuta_bench.studies.reproduce.rows_seed003_part_b`."""
    return [*_gain_rows(), _fall_row(), *_closed_loop_rows(seed)]
