"""The Lego NXT two-wheeled balancing robot (NXTway-GS, issue 12): parameters, analytic model
against the document, MJCF against the analytic model (open loop, slip, linearisation),
sensors and PWM input model, device record and the servo LQR on the MuJoCo robot."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices.nxt.dynamics import (
    NXTDynamics,
    document_state_space,
    linear_matrices,
)
from furuta_bench.devices.nxt.mjcf import NXTStateCodec, load_nxt_model
from furuta_bench.devices.nxt.params import NXTWAY_GS, NXTParams
from furuta_bench.devices.nxt.sensors import (
    NXTSensor,
    NXTSensorSpec,
    pwm_duty,
    pwm_input_model,
)
from furuta_bench.execution.registry import load_controller
from furuta_bench.sim.fidelity.nxt import (
    mujoco_linearization,
    reduced_pitch_wheel,
    run_analytic,
    run_mujoco,
)

P = NXTWAY_GS


# --- parameters ---------------------------------------------------------------------------------


def test_preset_holds_the_document_values():
    # Yamamoto 2009 sec. 3.1
    assert (P.m, P.R, P.M, P.W, P.D, P.H) == (0.03, 0.04, 0.6, 0.14, 0.04, 0.144)
    assert (P.Jm, P.Rm, P.Kb, P.Kt, P.n, P.fm, P.fw) == (1e-5, 6.69, 0.468, 0.317, 1.0, 0.0022, 0.0)
    assert P.Jw == pytest.approx(P.m * P.R**2 / 2)
    assert P.L == pytest.approx(P.H / 2)
    assert P.J_psi == pytest.approx(P.M * P.L**2 / 3)
    assert P.J_phi == pytest.approx(P.M * (P.W**2 + P.D**2) / 12)
    # eq. 6.1 at 8000 mV, the K_PWM = 8.087 of roslovets/GMP
    assert P.V_max == pytest.approx(8.087, abs=1e-12)


def test_params_validate_and_replace():
    with pytest.raises(ConfigError, match="unknown parameter 'mass'"):
        P.replace({"mass": 1.0})
    with pytest.raises(ConfigError, match="derived quantity"):
        P.replace({"V_max": 7.0})
    with pytest.raises(ConfigError, match=r"NXTParams\.M: expected a real number in \[0\.0001, 1000\]"):
        P.replace({"M": -0.6})
    with pytest.raises(ConfigError, match=r"NXTParams\.fm: expected a real number in \[0, 100\]"):
        P.replace({"fm": -1e-3})
    with pytest.raises(ConfigError, match=r"NXTParams\.R: expected a real number"):
        P.replace({"R": True})
    with pytest.raises(ConfigError, match=r"NXTParams\.V_B"):
        P.replace({"V_B": 0.5})
    heavier = P.replace({"M": 0.7})
    assert heavier.M == 0.7 and P.M == 0.6
    assert heavier.as_dict()["M"] == 0.7 and set(heavier.as_dict()) == {f.name for f in dataclasses.fields(NXTParams)}


# --- analytic model against the document -------------------------------------------------------


def test_state_space_matches_the_documents_closed_form_entries():
    """Eq. 3.35's entries written out (Yamamoto 2009 p. 11) against the E \\ G, E \\ F, E \\ H solve."""
    A1, B1, A2, B2 = document_state_space(P)
    mats = linear_matrices(P)
    E = mats.E
    det = E[0, 0] * E[1, 1] - E[0, 1] ** 2
    g, M, L, a, b, fw = P.g, P.M, P.L, P.alpha, P.beta, P.fw
    expected = {
        (2, 1): -g * M * L * E[0, 1] / det,
        (3, 1): g * M * L * E[0, 0] / det,
        (2, 2): -2 * ((b + fw) * E[1, 1] + b * E[0, 1]) / det,
        (3, 2): 2 * ((b + fw) * E[0, 1] + b * E[0, 0]) / det,
        (2, 3): 2 * b * (E[1, 1] + E[0, 1]) / det,
        (3, 3): -2 * b * (E[0, 0] + E[0, 1]) / det,
    }
    for (i, j), value in expected.items():
        assert A1[i, j] == pytest.approx(value, rel=1e-12)
    assert B1[2, 0] == B1[2, 1] == pytest.approx(a * (E[1, 1] + E[0, 1]) / det, rel=1e-12)
    assert B1[3, 0] == B1[3, 1] == pytest.approx(-a * (E[0, 0] + E[0, 1]) / det, rel=1e-12)
    assert A2[1, 1] == pytest.approx(-mats.J / mats.I) and B2[1, 1] == pytest.approx(mats.K / mats.I) == -B2[1, 0]
    # the upright pitch pole (the number the MuJoCo linearisation is compared with)
    assert np.linalg.eigvals(A1).real.max() == pytest.approx(7.4367, abs=1e-4)


def test_controllers_prior_model_equals_the_judges():
    """The contestants build the document's model from the prior record themselves."""
    from furuta_controllers.nxt.model import document_matrices

    changed = P.replace({"M": 0.7, "n": 2.0, "fw": 1e-3})
    for params in (P, changed):
        for ours, judge in zip(document_matrices(params), document_state_space(params), strict=True):
            np.testing.assert_allclose(ours, judge, rtol=1e-12, atol=1e-12)


def test_servo_lqr_gain_reproduces_the_document():
    """Yamamoto 2009 sec. 4.2: k_f = [-0.8351, -34.1896, -1.0995, -2.8141], k_i = -0.4472 (1 % asked)."""
    from furuta_controllers.nxt.model import prior_model
    from furuta_controllers.nxt.servo_lqr import (
        DOCUMENT_K_F,
        DOCUMENT_K_I,
        servo_lqr_gain,
    )

    k_f, k_i = servo_lqr_gain(prior_model(P))
    np.testing.assert_allclose(k_f, DOCUMENT_K_F, rtol=1e-4)
    assert k_i == pytest.approx(DOCUMENT_K_I, rel=1e-4)
    # without the 0.85 factor the third gain is the LQR's own
    k_raw, _ = servo_lqr_gain(prior_model(P), velocity_factor=1.0)
    assert k_raw[2] == pytest.approx(DOCUMENT_K_F[2] / 0.85, rel=1e-4)


def test_nonlinear_model_linearises_to_the_document_model():
    model = NXTDynamics(P)
    A, B = model.linearize()
    x0, u0, eps = np.zeros(6), np.zeros(2), 1e-6
    A_fd = np.column_stack([(model.f(x0 + eps * e, u0) - model.f(x0 - eps * e, u0)) / (2 * eps) for e in np.eye(6)])
    B_fd = np.column_stack([(model.f(x0, u0 + eps * e) - model.f(x0, u0 - eps * e)) / (2 * eps) for e in np.eye(2)])
    np.testing.assert_allclose(A_fd, A, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(B_fd, B, rtol=1e-6, atol=1e-6)
    # the linear variant is exactly (A, B)
    x = np.array([0.1, 0.05, 0.2, 1.0, -0.5, 0.3])
    u = np.array([1.0, 2.0])
    np.testing.assert_allclose(NXTDynamics(P, "linear").f(x, u), A @ x + B @ u, rtol=1e-12, atol=1e-12)
    # sign conventions: positive voltage rolls forward and pitches the body back; leaning forward falls forward
    xdot = model.f(np.zeros(6), np.array([1.0, 1.0]))
    assert xdot[3] > 0 and xdot[4] < 0
    assert model.f(np.array([0, 0.1, 0, 0, 0, 0]), np.zeros(2))[4] > 0
    assert model.f(np.zeros(6), np.array([-1.0, 1.0]))[5] > 0  # right wheel faster: turns left (CCW)
    with pytest.raises(ConfigError, match="unknown 'exact'"):
        NXTDynamics(P, "exact")


# --- MJCF ----------------------------------------------------------------------------------------


def test_mjcf_file_equals_the_preset():
    """The XML as written is the preset: apply_params changes nothing it compiles to."""
    from furuta_bench.devices.mjcf import model_path

    raw = mujoco.MjModel.from_xml_path(str(model_path("nxt")))
    applied = load_nxt_model(P)
    for name in (
        "body_mass", "body_inertia", "body_ipos", "body_pos", "dof_damping", "dof_armature", "actuator_gainprm",
        "actuator_biasprm", "actuator_ctrlrange", "actuator_gear", "geom_size", "pair_friction", "pair_solref",
        "pair_solimp",
    ):  # fmt: skip
        np.testing.assert_allclose(getattr(applied, name), getattr(raw, name), rtol=1e-12, atol=1e-15, err_msg=name)
    assert raw.opt.timestep == applied.opt.timestep == 1e-3
    assert raw.opt.integrator == applied.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4


def test_apply_params_writes_overrides():
    changed = P.replace({"M": 0.7, "R": 0.035, "V_B": 7.0, "Kt": 0.3, "fm": 0.003, "floor_friction": 0.6})
    model = load_nxt_model(changed)
    body = model.body("body").id
    assert model.body_mass[body] == pytest.approx(0.7)
    assert model.geom("contact_left").size[0] == pytest.approx(0.035)
    assert model.actuator("motor_right").ctrlrange[1] == pytest.approx(changed.V_max)
    assert model.dof_damping[model.jnt_dofadr[model.joint("wheel_left").id]] == pytest.approx(0.003)
    assert model.pair_friction[0][0] == pytest.approx(0.6)
    # dcmotor stall torque per volt = n Kt / Rm
    data = mujoco.MjData(model)
    data.ctrl[:] = [1.0, 1.0]
    mujoco.mj_forward(model, data)
    assert data.actuator_force[0] == pytest.approx(changed.alpha, rel=1e-9)


def test_state_codec_round_trip():
    model = load_nxt_model(P)
    data = mujoco.MjData(model)
    codec = NXTStateCodec().bind(model)
    x = np.array([0.3, -0.1, 0.25, 1.5, 0.4, -0.2])
    codec.write(data, x)
    np.testing.assert_allclose(codec.read(data), x, atol=1e-15)
    assert -1e-5 < codec.rest_height < 0.0  # the settled contact: sub-micrometre to micrometre penetration


@pytest.mark.parametrize(
    ("x0", "u", "duration"),
    [((0.0, math.radians(5.0), 0.0, 0.0, 0.0, 0.0), (0.0, 0.0), 0.4), ((0.0, 0.0, 0.0, 0.0, 0.0, 0.0), (2.0, 2.0), 0.3)],
    ids=["fall-from-5deg", "voltage-step"],
)
def test_mujoco_agrees_with_the_analytic_model_open_loop(x0, u, duration):
    """Planar motion: MuJoCo (RK4, 1 ms, contacts) vs eq. 3.13-3.15 (RK4, 1 ms).

    Measured: max |error| 1.4e-5 rad / 1.4e-4 rad/s (fall), 3e-6 rad / 8e-5 rad/s (2 V step);
    slip 0.002 % of the distance rolled (docs/nxt.md)."""
    mj = run_mujoco(P, x0, u, duration)
    ode = run_analytic(P, x0, u, duration)
    error = np.abs(mj.x - ode.x).max(axis=0)
    assert error[:3].max() < 1e-4
    assert error[3:].max() < 1e-3
    assert abs(mj.x[-1, 1] - x0[1]) > 0.1  # it really moved (fell or pitched back)
    assert mj.rolled > 0.02
    assert mj.slip_ratio < 0.01


def test_yaw_agrees_within_the_documents_yaw_simplification():
    """The document's yaw model leaves out the wheels' diameter inertia and the body's inertia
    tensor turning with the pitch; measured 1.8e-3 rad of yaw error after 0.3 s at +-1 V."""
    x0 = (0.0, math.radians(5.0), 0.0, 0.0, 0.0, 0.0)
    mj = run_mujoco(P, x0, (1.0, -1.0), 0.3)
    ode = run_analytic(P, x0, (1.0, -1.0), 0.3)
    assert abs(mj.x[-1, 2]) > 0.2
    assert np.abs(mj.x[:, 2] - ode.x[:, 2]).max() < 5e-3
    assert mj.slip_ratio < 0.01


def test_mujoco_linearisation_matches_the_document_model():
    """Unstable pitch pole and input column of [theta'', psi''] within 2 % (issue 12).

    Measured: pole 7.43687 vs 7.43672 rad/s (0.002 %), input column -0.9 % (theta''), -0.08 % (psi'')."""
    A_d, B_d, h = mujoco_linearization(P)
    pole, columns = reduced_pitch_wheel(A_d, B_d, h)
    A, B = NXTDynamics(P).linearize()
    assert pole == pytest.approx(np.linalg.eigvals(A).real.max(), rel=0.02)
    np.testing.assert_allclose(columns, B[3:5], rtol=0.02)


# --- sensors and input model ---------------------------------------------------------------------


def test_pwm_quantisation_by_battery_voltage():
    assert P.V_max == pytest.approx(8.087)
    np.testing.assert_array_equal(pwm_duty(np.array([8.087 / 2, -20.0]), P), [50.0, -100.0])
    np.testing.assert_array_equal(pwm_duty(np.array([0.0808, -0.0808]), P), [0.0, 0.0])  # truncates, as (int8_T)
    applied = pwm_input_model(np.array([1.0, -1.0]), P)
    np.testing.assert_allclose(applied, [0.12 * 8.087, -0.12 * 8.087])
    weak = P.replace({"V_B": 7.0})
    assert pwm_input_model(np.array([100.0, 0.0]), weak)[0] == pytest.approx(1.089 * 7.0 - 0.625)


def test_encoders_count_whole_degrees_relative_to_the_body():
    sensor = NXTSensor(NXTSensorSpec(), 0.004, np.random.default_rng(0), P)
    x = np.array([0.5, 0.1, 0.0, 0.0, 0.0, 0.0])
    y = sensor.measure(x)
    step = math.radians(1.0)
    assert y[0] == y[1] == pytest.approx(math.trunc(0.4 / step) * step)
    sensor.reset(x)
    turned = sensor.measure(np.array([0.0, 0.0, 0.1, 0.0, 0.0, 0.0]))
    half = P.W / (2 * P.R) * 0.1
    assert turned[1] == pytest.approx(math.trunc(half / step) * step) == -turned[0]


def test_gyro_offset_drift_and_sample_rate():
    spec = NXTSensorSpec(gyro_offset=0.05, gyro_drift=0.01, gyro_resolution=0.0)
    sensor = NXTSensor(spec, 0.001, np.random.default_rng(0), P)
    readings = [sensor.measure(np.array([0, 0, 0, 0, 0.2, 0]))[2] for _ in range(1000)]
    assert readings[0] == pytest.approx(0.25)
    # 300 samples per second read every 1 ms: the held value changes 300 times in 1 s
    assert len(set(readings)) == 300
    assert readings[-1] == pytest.approx(0.25 + 0.01 * 0.997, abs=1e-9)
    quantised = NXTSensor(NXTSensorSpec(), 0.004, np.random.default_rng(0), P)
    assert quantised.measure(np.array([0, 0, 0, 0, math.radians(2.7), 0]))[2] == pytest.approx(math.radians(2.0))


def test_gyro_noise_is_seeded():
    spec = NXTSensorSpec(gyro_noise_std=0.01, gyro_bias_walk=0.01)

    def readings(seed):
        sensor = NXTSensor(spec, 0.004, np.random.default_rng(seed), P)
        return [sensor.measure(np.zeros(6))[2] for _ in range(200)]

    assert readings(1) == readings(1)
    assert readings(1) != readings(2)
    with pytest.raises(ConfigError, match="sensor.gyro_rate"):
        NXTSensorSpec(gyro_rate=0.0)
    with pytest.raises(ConfigError, match="sensor.encoder_counts: expected a whole number"):
        NXTSensorSpec(encoder_counts=360.5)
    assert type(NXTSensorSpec(encoder_counts=360.0).encoder_counts) is int  # a --set value (a float) is normalised


# --- device, scenarios, controllers --------------------------------------------------------------


def test_device_record():
    from furuta_bench.devices import get_device

    device = get_device("nxt")
    assert device.state_names == ("theta", "psi", "phi", "dtheta", "dpsi", "dphi")
    assert device.inputs == ("motor_left", "motor_right")
    assert device.balanced == "psi" and device.tracked == "theta"
    assert device.watchdog("fall").limit == pytest.approx(math.radians(45.0))
    assert device.voltage_limit(P) == pytest.approx(8.087)


def _run(scenario_id, factory, options=None):
    from furuta_bench.sim.metrics import success
    from furuta_bench.sim.runner import run
    from furuta_bench.sim.scenarios import get_scenario

    scenario = get_scenario(scenario_id)
    trajectory = run(scenario, factory, seed=0, controller_options=options)
    return trajectory, success(trajectory, scenario.success, scenario.tracked_limit, scenario)


def test_servo_lqr_balances_the_mujoco_robot_from_0_1_rad():

    trajectory, (ok, reasons) = _run("nxt/balance-v1", load_controller("nxt_servo_lqr"))
    assert ok, reasons
    x = np.asarray(trajectory.x)
    assert np.abs(x[len(x) // 2 :, 1]).max() < 0.02  # upright within about 1 deg in the second half
    u = np.asarray(trajectory.u_cmd)
    assert u.shape[1] == 2 and np.isfinite(u).all()


def test_kalman_filter_finds_the_initial_pitch_and_the_gyro_offset():
    """The absolute pitch is observable from theta - psi and dpsi + b through gravity: the filter
    recovers the 0.1 rad start it was not told, and the 2 deg/s gyro offset of gyro-offset-v1."""

    trajectory, (ok, reasons) = _run("nxt/gyro-offset-v1", load_controller("nxt_servo_lqr"))
    assert ok, reasons
    psi_hat = np.asarray(trajectory.internals["x_hat.psi"])  # one per tick
    t = np.asarray(trajectory.t)[: len(psi_hat)]
    x = np.asarray(trajectory.x)[: len(psi_hat)]
    bias = np.asarray(trajectory.internals["gyro_bias"])
    late = t > 3.0  # measured: |psi_hat - psi| <= 0.025 rad after 1 s, 0.008 after 3 s; bias within 0.014 rad/s
    assert np.abs(psi_hat[late] - x[late, 1]).max() < 0.02
    true_bias = 0.0349 + 0.00175 * t
    assert np.abs(bias[late] - true_bias[late]).max() < 0.03
    assert abs(psi_hat[0] - x[0, 1]) > 0.09  # it started not knowing the 0.1 rad pitch


_SLOW = pytest.mark.slow


@pytest.mark.parametrize(
    "scenario_id",
    [
        "nxt/drive-v1",
        pytest.param("nxt/balance-0.2-v1", marks=_SLOW),
        pytest.param("nxt/balance-v1", marks=_SLOW),
        pytest.param("nxt/impulse-v1", marks=_SLOW),
        pytest.param("nxt/gyro-offset-v1", marks=_SLOW),
        pytest.param("nxt/noise-v1", marks=_SLOW),
    ],
)
def test_wheels_roll_without_slip_in_every_scenario(scenario_id):
    """Issue 12: slip <= 1 % of the distance rolled in every NXT scenario (measured: 6e-6 to 9e-6;
    the one that rolls farthest runs by default, all with ``-m slow``)."""
    from furuta_bench.sim.fidelity.nxt import closed_loop_slip
    from furuta_bench.sim.scenarios import get_scenario

    result = closed_loop_slip(get_scenario(scenario_id), load_controller("nxt_servo_lqr"))
    assert len(result.t) == round(get_scenario(scenario_id).duration / 0.004)  # it did not fall
    assert result.rolled > 0.1
    assert result.slip_ratio < 0.01


@pytest.mark.slow
def test_every_nxt_scenario_succeeds_with_every_nxt_controller():
    from furuta_bench.execution.registry import load_controller
    from furuta_bench.sim.scenarios import builtin_scenarios

    ids = sorted(i for i, s in builtin_scenarios().items() if s.plant == "nxt")
    assert len(ids) == 6
    for factory in (load_controller("nxt_servo_lqr"), load_controller("nxt_mpc"), load_controller("nxt_cascade_pid")):
        for scenario_id in ids:
            _, (ok, reasons) = _run(scenario_id, factory)
            assert ok, (scenario_id, factory.__name__, reasons)


def test_body_torque_on_the_pitch_joint_is_the_documents_F_psi():
    """The ``body_torque`` disturbance (qfrc_applied on the pitch joint) = generalized force on psi."""
    model = load_nxt_model(P)
    data = mujoco.MjData(model)
    codec = NXTStateCodec().bind(model)
    codec.write(data, np.zeros(6))
    mujoco.mj_forward(model, data)
    pitch_dof = model.jnt_dofadr[model.joint("pitch").id]
    dynamics = NXTDynamics(P)
    x = np.zeros(6)
    h = model.opt.timestep
    force = np.array([0.0, 0.05, 0.0])
    for _ in range(200):
        data.qfrc_applied[pitch_dof] = force[1]
        mujoco.mj_step(model, data)
        k1 = dynamics.f(x, np.zeros(2), force)
        k2 = dynamics.f(x + h / 2 * k1, np.zeros(2), force)
        k3 = dynamics.f(x + h / 2 * k2, np.zeros(2), force)
        k4 = dynamics.f(x + h * k3, np.zeros(2), force)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert x[1] > 0.1  # the push pitched it forward
    np.testing.assert_allclose(codec.read(data), x, atol=1e-4)


def test_analytic_simulator_runs_the_nxt_scenarios():
    from furuta_bench.sim.metrics import success
    from furuta_bench.sim.runner import run
    from furuta_bench.sim.scenarios import get_scenario

    scenario = get_scenario("nxt/balance-v1").with_settings({"simulator": "analytic"})
    trajectory = run(scenario, load_controller("nxt_servo_lqr"), seed=0)
    ok, reasons = success(trajectory, scenario.success, scenario.tracked_limit, scenario)
    assert ok, reasons


def _nxt_context(options=None):
    from furuta_bench.sim.runner import controller_context
    from furuta_bench.sim.scenarios import get_scenario

    return controller_context(get_scenario("nxt/balance-0.2-v1"), options)


def test_mpc_unconstrained_is_the_discrete_lqr_and_respects_the_limit():
    """With inactive bounds the MPC's first move is -K s of the DARE it uses as terminal cost."""
    import scipy.linalg

    from furuta_controllers.nxt.model import prior_model, zoh

    context = _nxt_context({"horizon": 15})
    mpc = load_controller("nxt_mpc")(context)
    T, s = context.control_period, mpc.settings
    model = prior_model(context.prior)
    Ad4, bd4 = zoh(model.A1, model.b1, T)
    A = np.block([[Ad4, np.zeros((4, 1))], [T * np.eye(1, 4), np.eye(1)]])
    b = np.vstack([bd4, [[0.0]]])
    Q = np.diag([s.q_theta, s.q_psi, s.q_dtheta, s.q_dpsi, s.q_integral]) * T
    R = np.array([[2 * s.r * T]])
    P = scipy.linalg.solve_discrete_are(A, b, Q, R)
    K = np.linalg.solve(R + b.T @ P @ b, b.T @ P @ A).ravel()
    rng = np.random.default_rng(3)
    for _ in range(5):
        state = rng.normal(scale=[0.05, 0.005, 0.05, 0.02, 0.01])
        mpc._z = state[4]
        v = mpc._pitch_command(np.append(state[:4], 0.0), 1.0, 0.0, 0.0)
        assert abs(v) < context.voltage_limit
        assert v == pytest.approx(-K @ state, rel=1e-6, abs=1e-9)
    mpc._z = 0.0
    tilted = mpc._pitch_command(np.array([0.0, 0.3, 0.0, 0.0, 0.0]), 1.0, 0.0, 0.0)
    assert tilted == pytest.approx(context.voltage_limit)  # the bound is active


def test_mpc_balances_from_0_2_rad_on_the_mujoco_robot():
    """Seed 003's MPC run: psi0 = 0.2 rad, Kalman estimator (measured: max|psi| 0.032 rad after 2 s)."""

    trajectory, (ok, reasons) = _run("nxt/balance-0.2-v1", load_controller("nxt_mpc"))
    assert ok, reasons
    assert int(np.sum(trajectory.internals["solver_failures"])) == 0
    u = np.asarray(trajectory.u_cmd)
    assert u.shape[1] == 2 and np.abs(u).max() <= 8.087 + 1e-9


def test_ultimate_gain_experiment_and_ziegler_nichols():
    """Seed 003's tuning rule on the prior model at 4 ms: Ku = 939 V/rad, Tu = 19.3 ms (measured)."""
    from furuta_controllers.nxt.cascade_pid import ultimate_gain, ziegler_nichols
    from furuta_controllers.nxt.model import prior_model, zoh

    model = prior_model(P)
    Ku, Tu = ultimate_gain(model, 0.004)
    assert Ku == pytest.approx(939.1, rel=1e-3) and Tu == pytest.approx(0.01934, rel=1e-3)
    Ad, bd = zoh(model.A1, model.b1, 0.004)

    def oscillatory_radius(K):
        eigenvalues = np.linalg.eigvals(Ad + K * np.outer(bd[:, 0], [0.0, 1.0, 0.0, 0.0]))
        return np.abs(eigenvalues[np.abs(eigenvalues.imag) > 1e-9]).max()

    assert oscillatory_radius(0.99 * Ku) < 1.0 < oscillatory_radius(1.01 * Ku)
    assert ziegler_nichols(Ku, Tu) == pytest.approx((0.6 * Ku, 1.2 * Ku / Tu, 3 * Ku * Tu / 40))


def test_single_pid_balances_but_drives_away_and_the_cascade_holds_the_wheels():
    """Seed 003: a PID on psi alone leaves theta uncontrolled; the cascade fixes it."""

    single, (ok_single, _) = _run("nxt/balance-v1", load_controller("nxt_single_pid"))
    x = np.asarray(single.x)
    assert single.status == "completed" and np.abs(x[len(x) // 2 :, 1]).max() < 0.05  # balanced...
    assert not ok_single and abs(x[-1, 0]) > 5.0  # ...but 20 cm and more away (measured 10.8 rad)
    cascade, (ok, reasons) = _run("nxt/balance-v1", load_controller("nxt_cascade_pid"))
    assert ok, reasons
    assert abs(np.asarray(cascade.x)[-1, 0]) < 0.5
