"""The QUBE-Servo 2 inertia disk (issue 11): parameters, MJCF, analytic models, controllers, ILC.

Physics oracles: the MJCF reads back the parameters; MuJoCo and the analytic models agree open
loop; the ultimate gain of the sampled P loop is where the MuJoCo plant turns from decaying to
growing oscillations; LQR and MPC settle in every level of the square wave; the ILC error on
the MuJoCo plant follows the lifted model's prediction and falls monotonically.
"""

from __future__ import annotations

import dataclasses
import json
import math

import mujoco
import numpy as np
import pytest
import scipy.linalg

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices import get_device
from furuta_bench.devices.furuta.dynamics import FurutaDynamics, discretize_zoh
from furuta_bench.devices.furuta.params import QUBE_SERVO2
from furuta_bench.devices.mjcf import ModelOptions, load_model
from furuta_bench.devices.qube_disk.device import DiskSensorSpec, make_disk_sensor
from furuta_bench.devices.qube_disk.dynamics import analytic_model
from furuta_bench.devices.qube_disk.params import QUBE_DISK, DiskParams
from furuta_bench.execution.registry import load_controller
from furuta_bench.sim.fidelity.qube_disk import mujoco_open_loop, random_steps, rk4_open_loop, zoh_open_loop
from furuta_bench.sim.metrics import level_settling
from furuta_bench.sim.runner import controller_context, run
from furuta_bench.sim.scenarios import get_scenario
from furuta_bench.studies.ilc_trials import ILCSettings, ilc_trials, main, raised_cosine, trial_samples
from furuta_controllers.disk.ilc import GradientILC, NormOptimalILC, disk_lifted_model, lifted_matrix, make_learner
from furuta_controllers.disk.pid import ultimate_gain, ziegler_nichols

SQUARE = "qube_disk/disk-square-v1"


# --- parameters ---------------------------------------------------------------------------------


def test_motor_and_hub_are_the_pendulum_qubes_numbers():
    for name in ("Rm", "kt", "km", "Lm", "Jm", "V_max", "J_hub"):
        assert getattr(QUBE_DISK, name) == getattr(QUBE_SERVO2, name), name
    assert (QUBE_DISK.md, QUBE_DISK.rd) == (0.053, 0.0248)  # seed 003 Fig. 7


def test_derived_quantities_follow_the_first_order_model():
    p = QUBE_DISK
    assert p.J_disk == pytest.approx(0.5 * 0.053 * 0.0248**2, rel=1e-15)  # 1.63e-5 (seed 003 eq. (7))
    assert p.J_total == pytest.approx(4.0e-6 + 0.6e-6 + 1.629856e-5, rel=1e-12)
    assert p.K == pytest.approx(1.0 / p.km, rel=1e-12)  # no friction: K = 1 / km = 23.8 rad/(V s)
    assert p.tau == pytest.approx(p.J_total * p.Rm / (p.kt * p.km), rel=1e-12)  # 0.0995 s
    heavier = p.replace({"D_disk": 1e-4})
    assert heavier.K < p.K and heavier.tau < p.tau


def test_bad_parameters_name_the_field():
    with pytest.raises(ConfigError, match="DiskParams.md"):
        QUBE_DISK.replace({"md": -1.0})
    with pytest.raises(ConfigError, match="DiskParams.rd: expected a real number"):
        QUBE_DISK.replace({"rd": True})
    with pytest.raises(ConfigError, match="derived quantity"):
        QUBE_DISK.replace({"tau": 0.1})
    with pytest.raises(ConfigError, match="unknown parameter 'mp'"):
        QUBE_DISK.replace({"mp": 0.02})
    assert DiskParams(**QUBE_DISK.as_dict()) == QUBE_DISK


# --- MJCF ------------------------------------------------------------------------------------------


def _body(model, name):
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)


def test_mjcf_reads_back_the_parameters():
    params = QUBE_DISK.replace({"md": 0.06, "rd": 0.03, "D_disk": 2e-5, "Jm": 5e-6, "V_max": 8.0})
    model, used = load_model("qube_disk", params)
    assert used == params
    disk = _body(model, "disk")
    assert model.body_mass[disk] == pytest.approx(0.06)
    assert model.body_inertia[disk][2] == pytest.approx(params.J_disk, rel=1e-12)
    assert model.body_inertia[_body(model, "hub")][2] == pytest.approx(params.J_hub, rel=1e-12)
    joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "disk")
    assert model.dof_damping[model.jnt_dofadr[joint]] == pytest.approx(2e-5)
    motor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "motor")
    assert list(model.actuator_ctrlrange[motor]) == [-8.0, 8.0]
    mark = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "disk_mark")
    assert model.geom_bodyid[mark] == disk and model.geom_pos[mark][0] > 0.0  # off-centre: shows the rotation
    # the total inertia a torque sees: disk + hub + rotor (armature)
    data = mujoco.MjData(model)
    data.qfrc_applied[0] = 1e-3
    mujoco.mj_forward(model, data)
    assert data.qacc[0] == pytest.approx(1e-3 / params.J_total, rel=1e-12)


@pytest.mark.parametrize("voltage, rate", [(0.0, 0.0), (5.0, 0.0), (-3.0, 40.0), (10.0, -100.0), (15.0, 0.0)])
def test_motor_torque_is_the_dc_motor_law(voltage, rate):
    model, p = load_model("qube_disk")
    data = mujoco.MjData(model)
    data.qvel[0] = rate
    data.ctrl[0] = voltage
    mujoco.mj_forward(model, data)
    applied = min(max(voltage, -p.V_max), p.V_max)
    assert data.qfrc_actuator[0] == pytest.approx(p.kt * (applied - p.km * rate) / p.Rm, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("variant", ["exact", "first_order"])
def test_mujoco_and_analytic_models_agree_open_loop(variant):
    """3 s of random +-10 V steps: RK4 at 1 ms on both sides; measured max error 9e-15 rad, 3e-14 rad/s."""
    voltages = random_steps()
    simulated = mujoco_open_loop(voltages)
    analytic = rk4_open_loop(variant, voltages)
    assert np.max(np.abs(simulated[:, 0])) > 10.0  # it really turned (36 rad)
    assert np.max(np.abs(analytic[:, 0] - simulated[:, 0])) < 1e-10
    assert np.max(np.abs(analytic[:, 1] - simulated[:, 1])) < 1e-9


def test_mujoco_matches_the_exact_zero_order_hold_solution():
    """RK4's own error against the exact ZOH solution of the linear model: measured 8e-10 rad."""
    voltages = random_steps(seed=1)
    simulated = mujoco_open_loop(voltages)
    assert np.max(np.abs(zoh_open_loop(voltages)[:, 0] - simulated[:, 0])) < 1e-8


def test_armature_current_is_a_small_lag():
    """With the optional electrical state (Lm / Rm = 0.14 ms, 25 us steps) the angle moves by about
    0.01 rad over 1 s of random steps (measured over 3 s: 0.012 rad of 36): a small, nonzero effect."""
    voltages = random_steps(samples=1000)
    plain = mujoco_open_loop(voltages)
    electrical = mujoco_open_loop(voltages, ModelOptions(motor_inductance=True))
    difference = np.max(np.abs(electrical[:, 0] - plain[:, 0]))
    assert 1e-3 < difference < 0.05


def test_analytic_variants_are_the_same_linear_model_and_reject_unknown_names():
    exact, first = analytic_model(QUBE_DISK, "exact"), analytic_model(QUBE_DISK, "first_order")
    for A_B in zip(exact.linear(), first.linear()):
        np.testing.assert_allclose(*A_B, rtol=1e-12)
    x, u, tau = np.array([0.3, -4.0]), np.array([2.5]), np.array([1e-3])
    np.testing.assert_allclose(exact.f(x, u, tau), first.f(x, u, tau), rtol=1e-12)
    A, B = exact.linear()
    assert exact.f(x, u, tau)[1] == pytest.approx(A[1] @ x + B[1, 0] * u[0] + tau[0] / QUBE_DISK.J_total, rel=1e-12)
    with pytest.raises(ConfigError, match="unknown variant 'workbook'"):
        analytic_model(QUBE_DISK, "workbook")


# --- device, sensor, scenarios ------------------------------------------------------------------------


def test_device_record_and_scenarios():
    device = get_device("qube_disk")
    assert device.state_names == ("disk", "ddisk") and device.inputs == ("motor",)
    assert device.tracked == "disk" and device.balanced is None and device.watchdogs == ()
    for name in ("disk-square-v1", "disk-step-v1", "ilc-v1", "ilc-encoder-v1", "ilc-noise-v1"):
        assert get_scenario(f"qube_disk/{name}").plant == "qube_disk"
    assert get_scenario(SQUARE).initial_state == pytest.approx((math.radians(-60.0), 0.0))
    assert get_scenario("qube_disk/ilc-v1").sensor.counts == 0
    with pytest.raises(ConfigError, match="sensor.counts"):
        get_scenario(SQUARE).with_settings({"sensor.counts": -1})


def test_encoder_quantises_to_2048_counts():
    sensor = make_disk_sensor(DiskSensorSpec(), 0.01, np.random.default_rng(0))
    sensor.reset(np.zeros(2))
    y = sensor.measure(np.array([0.0100, 0.0]))
    step = 2.0 * math.pi / 2048
    assert y[0] == pytest.approx(round(0.0100 / step) * step) and y[0] != 0.0100
    ideal = make_disk_sensor(DiskSensorSpec(counts=0, velocity="ideal"), 0.01, np.random.default_rng(0))
    ideal.reset(np.zeros(2))
    assert list(ideal.measure(np.array([0.0100, 3.0]))) == [0.0100, 3.0]


def test_analytic_simulator_runs_the_same_episode():
    scenario = get_scenario("qube_disk/disk-step-v1")
    mujoco_run = run(scenario, load_controller("disk_lqr"), 0)
    analytic_run = run(scenario.with_settings({"simulator": "analytic"}), load_controller("disk_lqr"), 0)
    assert np.max(np.abs(mujoco_run.x[:, 0] - analytic_run.x[:, 0])) < 1e-8


# --- controllers ------------------------------------------------------------------------------------


def test_ultimate_gain_depends_on_the_sampling_period():
    """Issue 11's measured values: 84 / 8.5 / 1.0 V/rad at 1 / 10 / 100 ms."""
    gains = {T: ultimate_gain(QUBE_DISK, T) for T in (1e-3, 1e-2, 1e-1)}
    assert gains[1e-3].Ku == pytest.approx(84.14, rel=1e-3)
    assert gains[1e-2].Ku == pytest.approx(8.543, rel=1e-3)
    assert gains[1e-1].Ku == pytest.approx(1.006, rel=1e-3)
    assert gains[1e-2].Tu == pytest.approx(0.1413, rel=1e-3)
    kp, ki, kd = ziegler_nichols(gains[1e-2])
    assert (kp, ki, kd) == pytest.approx((0.6 * 8.543, 1.2 * 8.543 / 0.1413, 3 * 8.543 * 0.1413 / 40), rel=2e-3)


@pytest.mark.parametrize("factor, grows", [(0.9, False), (1.1, True)])
def test_ultimate_gain_is_the_mujoco_plants_stability_edge(factor, grows):
    """A P loop at 0.9 Ku on the MuJoCo plant decays, at 1.1 Ku it grows (ideal sensor, 10 ms)."""
    base = get_scenario("qube_disk/disk-step-v1").with_settings({"sensor.counts": 0, "sensor.velocity": "ideal", "duration": 3.0})
    scenario = dataclasses.replace(base, initial_state=(0.0, 0.0))
    Ku = ultimate_gain(scenario.prior_params(), scenario.control_period).Ku
    trajectory = run(scenario, load_controller("disk_pid"), 0, controller_options={"kp": factor * Ku, "ki": 0.0, "kd": 0.0})
    error = np.abs(trajectory.x[:, 0] - trajectory.reference)
    t = trajectory.t
    early, late = error[(t > 1.1) & (t < 1.6)].max(), error[t > 2.5].max()
    assert (late > early) == grows


@pytest.mark.parametrize("factory", [load_controller("disk_lqr"), load_controller("disk_mpc")])
def test_lqr_and_mpc_settle_in_every_level_of_the_square_wave(factory):
    scenario = get_scenario(SQUARE)
    trajectory = run(scenario, factory, 0)
    assert trajectory.status == "completed"
    levels = level_settling(trajectory.t, trajectory.x[:, 0], trajectory.reference, scenario.initial_state[0])
    assert len(levels) == 4 and all(abs(level.change) == pytest.approx(math.radians(120.0)) for level in levels)
    assert all(level.settled for level in levels), levels


def test_mpc_respects_the_voltage_limit_and_never_fails_on_the_square_wave():
    trajectory = run(get_scenario(SQUARE), load_controller("disk_mpc"), 0)
    assert np.max(np.abs(trajectory.u_cmd)) <= 10.0
    assert np.max(np.abs(trajectory.u_cmd)) == pytest.approx(10.0)  # the limit is active on each change
    assert trajectory.internals["solver_failures"].sum() == 0.0


def test_seed003_mpc_holds_its_command_for_a_tenth_of_a_second_and_settles():
    """Seed 003's MPC (N = 5 at 0.1 s): no 4 s delay here; every level settles in under 1 s (0.39 s measured)."""
    scenario = get_scenario(SQUARE)
    trajectory = run(scenario, load_controller("disk_mpc_seed003"), 0)
    commands = trajectory.u_cmd.reshape(-1, 10)
    assert np.all(commands == commands[:, :1])  # one new command per 0.1 s sample
    assert trajectory.internals["solver_failures"].sum() == 0.0 and np.max(np.abs(trajectory.u_cmd)) <= 10.0
    levels = level_settling(trajectory.t, trajectory.x[:, 0], trajectory.reference, scenario.initial_state[0])
    assert all(level.settled and level.settling_time < 1.0 for level in levels)


def test_mpc_runs_are_bit_identical():
    scenario = get_scenario("qube_disk/disk-step-v1")
    first, second = run(scenario, load_controller("disk_mpc"), 3), run(scenario, load_controller("disk_mpc"), 3)
    assert np.array_equal(first.x, second.x) and np.array_equal(first.u_cmd, second.u_cmd)


def test_controller_options_are_checked():
    context = controller_context(get_scenario(SQUARE), {"horizon": 0})
    with pytest.raises(ConfigError, match="ctrl.horizon"):
        load_controller("disk_mpc")(context)
    with pytest.raises(ConfigError, match="sample_period"):
        load_controller("disk_mpc")(controller_context(get_scenario(SQUARE), {"sample_period": 0.015}))
    with pytest.raises(ConfigError, match="unknown option"):
        load_controller("disk_lqr")(controller_context(get_scenario(SQUARE), {"q_theta": 1.0}))
    with pytest.raises(ConfigError, match="measured disk rate"):
        load_controller("disk_pid")(controller_context(get_scenario(SQUARE).with_settings({"sensor.velocity": "none"})))


# --- seed 003's pendulum LQR gain ------------------------------------------------------------------------

SEED_003_LQR = np.array([-1.0, 34.2418, -1.2254, 3.0770])


def _continuous_lqr(overrides):
    A, B = FurutaDynamics(QUBE_SERVO2.replace(overrides), "workbook").linearize()
    P = scipy.linalg.solve_continuous_are(A, B, np.eye(4), np.eye(1))
    return (B.T @ P).ravel()


def test_seed003_pendulum_lqr_gain_with_cable_hub_and_damping_off():
    """Q = I, R = 1, continuous ARE, workbook model: within 4 % per entry (measured 0 / 0.6 / 3.5 / 0.6 %)."""
    K = _continuous_lqr({"K_cable": 0.0, "J_hub": 0.0, "Dr": 0.0, "Dp": 0.0})
    assert np.all(np.abs(K - SEED_003_LQR) <= 0.04 * np.abs(SEED_003_LQR)), K


def test_seed003_gain_is_reproduced_to_the_printed_digits_without_back_emf_and_rotor():
    """The seed's number is a model without back-EMF damping and rotor inertia (km -> 0 in the damping
    only: the stall torque kt / Rm stays): then every entry is within 0.05 % (measured 0 / 0.000 / 0.02 / 0.000 %)."""
    K = _continuous_lqr({"K_cable": 0.0, "J_hub": 0.0, "Dr": 0.0, "Dp": 0.0, "Jm": 0.0, "km": 1e-12})
    assert np.all(np.abs(K - SEED_003_LQR) <= 5e-4 * np.abs(SEED_003_LQR)), K


def test_seed003_gain_difference_with_the_project_defaults():
    """With the cable, hub and damping on: [-1.203, 35.06, -1.333, 3.082], the arm gain 20 % larger (the cable)."""
    K = _continuous_lqr({})
    np.testing.assert_allclose(K, [-1.2032, 35.0552, -1.3329, 3.0822], rtol=1e-3)


# --- ILC ---------------------------------------------------------------------------------------------


def test_lifted_matrix_is_the_sampled_response():
    A, B = analytic_model(QUBE_DISK).linear()
    Ad, Bd = discretize_zoh(A, B, 0.01)
    G = lifted_matrix(Ad, Bd, np.array([1.0, 0.0]), 50)
    u = np.random.default_rng(2).normal(size=50)
    x, y = np.zeros(2), []
    for v in u:
        x = Ad @ x + Bd[:, 0] * v
        y.append(x[0])
    np.testing.assert_allclose(G @ u, y, rtol=1e-12, atol=1e-15)
    assert np.all(np.triu(G, 1) == 0.0) and G[0, 0] > 0.0


def test_norm_optimal_contraction_and_gradient_step():
    G = disk_lifted_model(QUBE_DISK, 0.01, 100)
    noilc = NormOptimalILC(q=1.0, r=0.01).fit(G)
    sigma_min = np.linalg.svd(G, compute_uv=False)[-1]
    assert noilc.contraction() == pytest.approx(0.01 / (0.01 + sigma_min**2), rel=1e-9)
    assert noilc.contraction() == pytest.approx(np.linalg.norm(np.eye(100) - G @ noilc.learning_matrix_, 2), rel=1e-6)
    gradient = GradientILC().fit(G)
    assert gradient.gamma_ == pytest.approx(1.0 / np.linalg.norm(G, 2) ** 2)
    assert gradient.contraction() == pytest.approx(np.linalg.norm(np.eye(100) - gradient.gamma_ * G @ G.T, 2), rel=1e-9)
    e = np.ones(100)
    np.testing.assert_allclose(gradient.update(np.zeros(100), e), gradient.gamma_ * G.T @ e)


def test_ilc_bad_input():
    with pytest.raises(ConfigError, match="not invertible"):
        NormOptimalILC(q=1.0, r=0.0).fit(np.zeros((5, 5)))
    with pytest.raises(ConfigError, match="R"):
        NormOptimalILC(q=1.0, r=-0.1).fit(np.eye(3))
    with pytest.raises(ConfigError, match="unknown update"):
        make_learner("newton")
    with pytest.raises(ConfigError, match="longer than the trial"):
        trial_samples(get_scenario("qube_disk/ilc-v1"), ILCSettings(samples=401))


def test_ilc_on_mujoco_follows_the_lifted_model():
    """Three trials on the MuJoCo plant (ideal sensor): ||e_k|| equals the prior model's prediction
    ``(I - G L)^k r`` to 1e-6 relative (the plant differs only by RK4's 1e-9 rad) and falls."""
    scenario = get_scenario("qube_disk/ilc-v1")
    result = ilc_trials(scenario, ILCSettings(trials=3))
    N = trial_samples(scenario, ILCSettings())
    assert N == 400
    G = disk_lifted_model(QUBE_DISK, 0.01, N)
    learner = NormOptimalILC().fit(G)
    e = raised_cosine(1.0, 4.0)(np.arange(1, N + 1) * 0.01)
    predicted = []
    for _ in range(3):
        predicted.append(np.linalg.norm(e))
        e = e - G @ (learner.learning_matrix_ @ e)
    np.testing.assert_allclose(result.error_norms, predicted, rtol=1e-6)
    assert all(b < a for a, b in zip(result.error_norms, result.error_norms[1:]))


@pytest.mark.slow
def test_norm_optimal_ilc_converges_monotonically_over_100_trials():
    """Issue 11: monotone within 1e-9 relative, final <= 2 % of the first (measured 1.04e-6)."""
    result = ilc_trials(get_scenario("qube_disk/ilc-v1"), ILCSettings(trials=100))
    norms = np.asarray(result.error_norms)
    assert np.all(np.diff(norms) <= 1e-9 * norms[:-1])
    assert norms[-1] <= 0.02 * norms[0]


def test_ilc_command_writes_its_outputs_and_rejects_bad_input(tmp_path, capsys):
    out = tmp_path / "ilc"
    code = main(["--plant", "qube_disk", "--scenario", "ilc-v1", "--trials", "2", "--update", "gradient", "--out", str(out)])
    assert code == 0
    summary = json.loads((out / "ilc.json").read_text())
    assert len(summary["error_norms"]) == 2 and summary["settings"]["update"] == "gradient"
    assert summary["error_norms"][1] < summary["error_norms"][0]
    assert (out / "ilc.png").stat().st_size > 0 and (out / "ilc.rrd").stat().st_size > 0
    capsys.readouterr()
    assert main(["--plant", "nope", "--scenario", "ilc-v1", "--out", str(out)]) == 2
    assert "unknown plant 'nope'" in capsys.readouterr().err
    assert main(["--plant", "qube", "--scenario", "balance-v1", "--trials", "1", "--out", str(out)]) == 2
    assert "has none (use qube_disk)" in capsys.readouterr().err
    assert main(["--plant", "qube_disk", "--scenario", "ilc-v1", "--r", "-1", "--out", str(out)]) == 2
    assert main(["--plant", "qube_disk", "--scenario", "ilc-v1", "--samples", "500", "--out", str(out)]) == 2
    assert "longer than the trial" in capsys.readouterr().err
    assert main(["--plant", "qube_disk", "--scenario", "ilc-v1", "--set", "prior.md=-1", "--trials", "1", "--out", str(out)]) == 2


def test_level_settling_finds_each_change_and_its_settling_time():
    t = np.arange(0, 8.0, 0.01)
    reference = np.where(t < 4.0, 1.0, -1.0)
    angle = np.where(t < 4.0, 1.0 - np.exp(-t / 0.2), -1.0 + 2.0 * np.exp(-(t - 4.0) / 0.2))
    levels = level_settling(t, angle, reference, initial=0.0)
    assert [level.change for level in levels] == [1.0, -2.0]
    assert [level.band for level in levels] == pytest.approx([0.02, 0.04])
    # 1 - exp(-t/0.2) stays within 2 % from t = 0.2 ln(50) = 0.78 s; the 2 rad change from 0.2 ln(50) too
    assert [level.settling_time for level in levels] == pytest.approx([0.79, 0.79], abs=0.011)
    never = level_settling(t, np.zeros_like(t), reference, initial=0.0)
    assert [level.settled for level in never] == [False, False]


def test_mpc_falls_back_to_the_shifted_plan_then_the_lqr_law():
    from furuta_controllers.mpc.qp import QPResult

    controller = load_controller("disk_mpc")(controller_context(get_scenario(SQUARE), {"horizon": 3}))
    controller.reset()
    y = np.array([-1.0, 0.0])
    first = controller.step(y, 0.0)
    plan = controller._plan.copy()
    assert first == pytest.approx(plan[0]) and controller.internals()["solver_failures"] == 0.0
    controller.qp.solve = lambda f, lower, upper: QPResult("infeasible", False, None, 0)
    assert controller.step(y, 0.01) == pytest.approx(plan[1])
    assert controller.internals()["solver_failures"] == 1.0
    assert controller.step(y, 0.02) == pytest.approx(plan[2])
    fallback = controller.step(y, 0.03)  # plan used up: the clipped LQR law towards +60 deg
    assert 0.0 < fallback <= 10.0 and controller.internals()["fallback_steps"] == 1.0


def test_mpc_on_osqp_settles_like_daqp():
    scenario = get_scenario("qube_disk/disk-step-v1")
    daqp, osqp = run(scenario, load_controller("disk_mpc"), 0), run(scenario, load_controller("disk_mpc"), 0, controller_options={"backend": "osqp"})
    assert osqp.internals["solver_failures"].sum() == 0.0
    assert np.max(np.abs(osqp.x[:, 0] - daqp.x[:, 0])) < 1e-2  # eps 1e-4 on the QP: the same motion
    levels = level_settling(osqp.t, osqp.x[:, 0], osqp.reference, 0.0)
    assert [level.settled for level in levels] == [True]


@pytest.mark.parametrize("simulator", ["mujoco", "analytic"])
def test_torque_impulse_coasts_to_impulse_over_damping(simulator):
    """A 1e-4 N m s flick on the disk at 0 V (motor shorted): it coasts to impulse / b = 0.476 rad
    (b = kt km / Rm, the back-EMF damping), whatever the inertia."""
    from furuta_bench.execution.registry import load_controller
    from furuta_bench.sim.scenarios import Disturbance

    base = get_scenario("qube_disk/disk-step-v1").with_settings({"sensor.counts": 0, "simulator": simulator})
    flick = Disturbance(kind="disk_torque", time=0.5, duration=0.02, magnitude=5e-3)
    trajectory = run(dataclasses.replace(base, disturbances=(flick,)), load_controller("zero"), 0)
    assert trajectory.x[-1, 0] == pytest.approx(flick.impulse() / QUBE_DISK.damping, rel=1e-3)


def test_ilc_command_line_can_be_built_without_loading_the_contestants():
    """``furuta_bench.commands.cli`` may add ``build_parser`` as the ``ilc`` sub-command: building it loads no
    ``furuta_controllers`` module (the learner is imported when the study runs)."""
    import subprocess
    import sys

    code = (
        "import argparse, sys; from furuta_bench.studies.ilc_trials import build_parser; build_parser(argparse.ArgumentParser()); "
        "print(sorted(m for m in sys.modules if m.startswith('furuta_controllers')))"
    )
    assert subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, check=True).stdout.strip() == "[]"
