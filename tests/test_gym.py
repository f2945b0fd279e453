"""The Gymnasium environment (furuta_bench.gym) and learned policies as contestants.

The environment must be the benchmark: the same seed and the same volts give the runner's
trajectory bit for bit, and a policy that acts in the environment acts identically as a
controller in ``run``. Episodes are shortened with the ``duration`` override to keep this fast.
"""

from __future__ import annotations

import dataclasses
import functools
import multiprocessing
import os
import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.envs.registration import ENV_ID_RE
from gymnasium.utils.env_checker import check_env

import furuta_bench.gym as fgym
from furuta_bench.core.errors import ConfigError
from furuta_bench.execution.registry import load_controller
from furuta_bench.gym import FurutaBenchEnv, make_id
from furuta_bench.sim.metrics import TIMING_KEYS, episode_metrics
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import builtin_scenarios, get_scenario
from furuta_controllers.learned import (
    ObservationEncoder,
    Policy,
    ProductFeatures,
    load_policy,
    make_learned,
    policy_factory,
    save_policy,
)

SHORT = {"duration": 0.5}
REPRESENTATIVE = ["qube/balance-v1", "qube/step-v1", "srv02/swingup-v1", "qube_disk/disk-step-v1", "nxt/balance-v1"]
INF_BOUND_WARNINGS = ("minimum value is -infinity", "maximum value is infinity")


class Replay:
    """A controller that plays back a list of volts (the runner's side of the bit-for-bit check)."""

    def __init__(self, volts):
        self.volts, self.k = volts, 0

    def reset(self):
        self.k = 0

    def step(self, y, t):
        v = self.volts[self.k]
        self.k += 1
        return v


def play(env, actions, seed):
    """Step ``env`` through ``actions`` from ``reset(seed)``; returns observations, rewards and the last step."""
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.array(observations), np.array(rewards), (terminated, truncated, info)


def cloned_lqr(scenario_id, duration):
    """A linear policy fitted by least squares to LQR's actions (behaviour cloning) in the env's observation."""
    env = FurutaBenchEnv(scenario_id, overrides={"duration": duration})
    scenario, layout = env.scenario, env.layout
    record = run(scenario, load_controller("lqr"), 0, controller_name="lqr")
    reference, period = scenario.reference(), scenario.control_period
    features = np.array([layout.encode(y, reference(k * period)) for k, y in enumerate(record.y)], dtype=float)
    design = np.column_stack([features, np.ones(len(features))])
    solution, *_ = np.linalg.lstsq(design, record.u_cmd / scenario.voltage_limit(), rcond=None)
    return env, Policy((solution[None, :-1],), (solution[-1:],), scenario.plant, layout.measurement_labels, layout.labels)


# --- registration ------------------------------------------------------------------------------
def test_every_builtin_scenario_has_a_valid_unique_id():
    ids = fgym.env_ids()
    assert sorted(ids.values()) == sorted(builtin_scenarios())
    assert len(set(ids)) == len(ids)
    for env_id in ids:
        match = ENV_ID_RE.fullmatch(env_id)
        assert match and match["namespace"] == "FurutaBench" and match["version"] == "1", env_id
        assert env_id in gymnasium.registry
    for name in ("QubeBalance-v1", "QubeSwingup-v1", "Srv02Balance-v1", "Srv02Swingup-v1"):
        assert f"FurutaBench/{name}" in ids
    assert make_id("qube_disk/disk-step-v1") == "FurutaBench/QubeDiskDiskStep-v1"


def test_make_builds_every_id_with_the_scenario_and_one_step_works():
    for env_id, scenario_id in fgym.env_ids().items():
        env = gymnasium.make(env_id, overrides=SHORT)
        assert env.unwrapped.scenario.id == scenario_id
        obs, _ = env.reset(seed=0)
        assert obs in env.observation_space and obs.dtype == np.float32
        obs, reward, _, _, info = env.step(env.action_space.sample())
        assert obs in env.observation_space and np.isfinite(reward) and info["state"].shape == (env.unwrapped.device.n_state,)
        env.close()


def test_make_with_module_prefix_imports_the_package():
    env = gymnasium.make("furuta_bench.gym:FurutaBench/QubeSwingup-v1")
    assert env.unwrapped.scenario.id == "qube/swingup-v1"


@pytest.mark.parametrize("env_id", sorted(fgym.env_ids()))
def test_check_env_passes_on_every_registered_id(env_id):
    env = gymnasium.make(env_id, overrides=SHORT)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    unexpected = [str(w.message) for w in caught if not any(text in str(w.message) for text in INF_BOUND_WARNINGS)]
    assert unexpected == []


def test_spaces_follow_the_device():
    qube = FurutaBenchEnv("qube/balance-v1")
    assert qube.layout.labels == ("cos(theta)", "sin(theta)", "cos(alpha)", "sin(alpha)", "dtheta", "dalpha")
    assert qube.action_space.shape == (1,) and qube.action_space.high[0] == 1.0 and qube.action_space.dtype == np.float32
    assert FurutaBenchEnv("qube/step-v1").layout.labels[-1] == "theta - ref"
    nxt = FurutaBenchEnv("nxt/balance-v1")
    assert nxt.action_space.shape == (2,)
    assert nxt.observation_space.shape == (len(nxt.device.measurement_labels),)
    volts = FurutaBenchEnv("qube/sinusoid-v1", action_units="volts")
    assert volts.action_space.high[0] == pytest.approx(5.0)  # that scenario's 5 V limit


# --- the environment is the benchmark --------------------------------------------------------
BIT_FOR_BIT = {
    "qube/step-v1": {"duration": 1.0, "sensor.angle_noise_std": 1e-3, "actuator.delay_periods": 1},
    "srv02/balance-v1": {"duration": 0.5, "simulator": "analytic"},
    "nxt/balance-v1": {"duration": 0.4},
}


@pytest.mark.parametrize("scenario_id", sorted(BIT_FOR_BIT))
def test_same_seed_and_volts_give_the_runners_trajectory_bit_for_bit(scenario_id):
    env = FurutaBenchEnv(scenario_id, overrides=BIT_FOR_BIT[scenario_id])
    n_inputs = env.device.n_inputs
    actions = np.random.default_rng(1).uniform(-0.3, 0.3, (200, n_inputs)).astype(np.float32)
    _, _, (terminated, truncated, info) = play(env, actions, seed=11)
    assert terminated != truncated and terminated == (info["status"] != "completed")
    volts = [float(a[0]) * env.voltage_limit if n_inputs == 1 else a.astype(np.float64) * env.voltage_limit for a in actions]
    reference = run(env.scenario, lambda context: Replay(volts), 11)
    assert reference.status == info["status"] and (scenario_id == "nxt/balance-v1" or info["status"] == "completed")
    for name in ("t", "x", "y", "u_cmd", "u_applied", "reference"):
        assert np.array_equal(getattr(env.trajectory, name), getattr(reference, name)), name
    if scenario_id == "qube/step-v1":
        other = run(env.scenario, lambda context: Replay(volts), 12)
        assert not np.array_equal(other.y, reference.y)  # the seed reaches the sensor noise


def test_reset_with_a_seed_is_bit_identical_and_reset_without_continues_deterministically():
    env = FurutaBenchEnv(
        "qube/balance-noise-v1" if "qube/balance-noise-v1" in builtin_scenarios() else "qube/balance-v1",
        overrides={"duration": 0.3, "sensor.angle_noise_std": 1e-3},
    )
    actions = np.full((30, 1), 0.1, dtype=np.float32)
    first, rewards_first, _ = play(env, actions, seed=3)
    second, rewards_second, _ = play(env, actions, seed=3)
    assert first.tobytes() == second.tobytes() and rewards_first.tobytes() == rewards_second.tobytes()
    _, info_a = env.reset(seed=3)
    _, info_b = env.reset()
    _, info_c = env.reset(seed=3)
    _, info_d = env.reset()
    assert info_a["seed"] == info_c["seed"] == 3 and info_b["seed"] == info_d["seed"]


def test_info_carries_true_state_measurement_and_end_metrics():
    env = FurutaBenchEnv("qube/balance-v1", overrides={"duration": 0.2})
    obs, info = env.reset(seed=0)
    assert info["state"][1] == pytest.approx(np.deg2rad(10.0))
    assert obs[3] == np.float32(np.sin(info["measurement"][1]))  # sin(alpha) from the sensor, not the state
    _, _, terminated, truncated, info = env.step(np.array([0.5], dtype=np.float32))
    assert info["command"][0] == 5.0 and info["voltage"][0] == 5.0 and info["time"] == pytest.approx(0.01)
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
    metrics = episode_metrics(env.trajectory, env.scenario)
    deterministic = [key for key in metrics if key not in TIMING_KEYS]
    assert {key: info["metrics"][key] for key in deterministic} == {key: metrics[key] for key in deterministic}
    assert np.array_equal(info["state"], env.trajectory.x[-1])


def test_arm_trip_terminates_the_duration_truncates_and_stepping_after_the_end_needs_reset():
    env = FurutaBenchEnv("qube/balance-v1")
    env.reset(seed=0)
    steps = 0
    while True:
        _, _, terminated, truncated, info = env.step(np.ones(1, dtype=np.float32))
        steps += 1
        if terminated or truncated:
            break
    assert terminated and not truncated and info["status"] == "arm_trip" and steps < env.trajectory.t.size + 1
    assert abs(info["state"][0]) > 2.0
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(np.zeros(1, dtype=np.float32))
    short = FurutaBenchEnv("qube/balance-v1", overrides={"duration": 0.05})
    _, _, (terminated, truncated, info) = play(short, np.zeros((10, 1), dtype=np.float32), seed=0)
    assert truncated and not terminated and len(short.trajectory.t) == 6


def test_bad_actions_raise_and_change_nothing():
    env = FurutaBenchEnv("qube/balance-v1", overrides={"duration": 0.1})
    env.reset(seed=0)
    for bad in (np.array([np.nan], dtype=np.float32), np.zeros(2, dtype=np.float32), "1.0", [[0.1, 0.2]]):
        with pytest.raises(ConfigError, match="action"):
            env.step(bad)
    after_bad = env.step(np.array([0.2], dtype=np.float32))[0]
    clean = FurutaBenchEnv("qube/balance-v1", overrides={"duration": 0.1})
    clean.reset(seed=0)
    assert np.array_equal(after_bad, clean.step(np.array([0.2], dtype=np.float32))[0])


def test_bad_overrides_and_arguments_are_one_line_config_errors():
    with pytest.raises(ConfigError, match="ctrl"):
        FurutaBenchEnv("qube/balance-v1", overrides={"ctrl.q_theta": 1.0})
    with pytest.raises(ConfigError):
        FurutaBenchEnv("qube/balance-v1", overrides={"no_such_parameter": 1.0})
    with pytest.raises(ConfigError, match="unknown scenario"):
        FurutaBenchEnv("qube/nothing-v1")
    with pytest.raises(ConfigError, match="reward"):
        FurutaBenchEnv("qube/balance-v1", reward="sparse")
    with pytest.raises(gymnasium.error.Error):
        gymnasium.make("FurutaBench/NoSuchScenario-v1")
    env = FurutaBenchEnv("qube/balance-v1")
    with pytest.raises(ConfigError, match="randomize.mp"):
        env.reset(seed=0, options={"randomize": {"mp": (0.03, 0.02)}})


def test_overrides_reach_the_plant():
    env = FurutaBenchEnv("qube/balance-v1", overrides={"mp": 0.03, "actuator.delay_periods": 2})
    env.reset(seed=0)
    assert env._loop.plant.params.mp == 0.03 and len(env._loop.pending) == 2


def test_domain_randomisation_is_drawn_from_the_seed_and_matches_the_runner():
    env = FurutaBenchEnv("qube/balance-v1", overrides={"duration": 0.3})
    ranges = {"mp": (0.020, 0.030), "Dr": (0.0, 1e-4)}
    _, info = env.reset(seed=4, options={"randomize": ranges})
    _, again = env.reset(seed=4, options={"randomize": ranges})
    _, other = env.reset(seed=5, options={"randomize": ranges})
    assert info["settings"] == again["settings"] != other["settings"]
    assert 0.020 <= info["settings"]["mp"] <= 0.030 and 0.0 <= info["settings"]["Dr"] <= 1e-4
    actions = np.full((30, 1), -0.05, dtype=np.float32)
    play_options = {"randomize": ranges}
    env.reset(seed=4, options=play_options)
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    volts = [float(a[0]) * env.voltage_limit for a in actions]
    reference = run(env.scenario.with_settings(info["settings"]), lambda context: Replay(volts), 4)
    assert np.array_equal(env.trajectory.x, reference.x)


def test_volts_action_units_give_the_same_episode():
    actions = np.random.default_rng(2).uniform(-0.5, 0.5, (20, 1)).astype(np.float32)
    normalized = FurutaBenchEnv("qube/balance-v1", overrides={"duration": 0.2})
    in_volts = FurutaBenchEnv("qube/balance-v1", overrides={"duration": 0.2}, action_units="volts")
    play(normalized, actions, seed=0)
    play(in_volts, [a.astype(np.float64) * 10.0 for a in actions], seed=0)  # volts = a x 10 V, as the env scales
    assert np.array_equal(normalized.trajectory.u_cmd, in_volts.trajectory.u_cmd)
    assert np.array_equal(normalized.trajectory.x, in_volts.trajectory.x)


def test_rewards_follow_the_spec_sheet():
    from furuta_bench.gym.reward import make_reward

    device = get_scenario("qube/balance-v1").device
    default, quadratic = make_reward("default", device, 10.0), make_reward("quadratic_exp", device, 10.0)
    upright, hanging = np.zeros(4), np.array([0.0, np.pi, 0.0, 0.0])
    assert default(upright, 0.0, np.zeros(1)) == 1.0 and quadratic(upright, 0.0, np.zeros(1)) == 1.0
    assert default(hanging, 0.0, np.zeros(1)) == pytest.approx(0.2)
    assert default(np.array([0.5, 0.0, 0, 0]), 0.5, np.zeros(1)) == 1.0  # on the reference
    assert default(np.array([0.0, 2 * np.pi + 0.1, 0, 0]), 0.0, np.zeros(1)) == pytest.approx(1 - 0.08 / np.pi)
    assert quadratic(upright, 0.0, np.array([5.0])) == pytest.approx(np.exp(-4e-3 * 25))
    assert quadratic(upright, 0.0, np.array([50.0])) == pytest.approx(np.exp(-4e-3 * 100))  # saturated at 10 V
    assert quadratic(np.array([0.0, 0.0, 0.0, 2.0]), 0.0, np.zeros(1)) == pytest.approx(np.exp(-5e-3 * 4))
    disk = make_reward("default", get_scenario("qube_disk/disk-step-v1").device, 10.0)
    assert disk(np.array([1.0, 0.0]), 1.0 + np.pi / 2, np.zeros(1)) == pytest.approx(0.5)
    env = FurutaBenchEnv("qube/balance-v1", overrides={"duration": 0.05}, reward="quadratic_exp")
    _, rewards, _ = play(env, np.zeros((5, 1), dtype=np.float32), seed=0)
    assert np.all((0 < rewards) & (rewards < 1))


def test_render_gives_frames_or_names_what_is_missing(tmp_path):
    script = (
        "import gymnasium, numpy as np, furuta_bench.gym\n"
        "from gymnasium.utils.env_checker import check_env\n"
        "from furuta_bench.outputs.gl import RenderingUnavailable\n"
        "env = gymnasium.make('FurutaBench/QubeBalance-v1', overrides={'duration': 0.1}, render_mode='rgb_array')\n"
        "env.reset(seed=0)\n"
        "try:\n"
        "    frame = env.render()\n"
        "except RenderingUnavailable as error:\n"
        "    print('UNAVAILABLE', error); raise SystemExit(0)\n"
        "check_env(env.unwrapped)\n"
        "env.step(np.ones(1, dtype=np.float32)); env.step(np.ones(1, dtype=np.float32))\n"
        "moved = env.render()\n"
        "print('FRAME', frame.shape, frame.dtype, float(frame.std()), bool((moved != frame).any()))\n"
        "env.close(); env.close()\n"
    )
    from furuta_bench.outputs.gl import RenderingUnavailable, choose_backend

    try:
        backend = choose_backend()
    except RenderingUnavailable:
        backend = "disable"
    result = subprocess.run(
        [sys.executable, "-P", "-c", script],
        env=dict(os.environ, MUJOCO_GL=backend),
        capture_output=True,
        text=True,
        timeout=240,
        cwd=tmp_path,
        check=False,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    if backend == "disable":
        assert "MUJOCO_GL=egl" in result.stdout
    else:
        assert "FRAME (480, 640, 3) uint8" in result.stdout and result.stdout.strip().endswith("True"), result.stdout


# --- learned policies as contestants ---------------------------------------------------------
def test_controller_side_encoder_rebuilds_the_env_observation_bit_for_bit():
    rng = np.random.default_rng(0)
    for scenario_id in REPRESENTATIVE + ["qube_disk/disk-square-v1", "nxt/drive-v1"]:
        layout = FurutaBenchEnv(scenario_id).layout
        encoder = ObservationEncoder(layout.labels, layout.measurement_labels)
        for _ in range(20):
            y = rng.normal(0.0, 3.0, len(layout.measurement_labels))
            ref = float(rng.normal())
            assert layout.encode(y, ref).tobytes() == encoder.encode(y, ref).tobytes(), scenario_id


@pytest.mark.parametrize("suffix", [".npz", ".json"])
def test_a_policy_cloned_in_the_env_scores_in_the_runner_exactly_as_in_the_env(tmp_path, suffix):
    env, policy = cloned_lqr("qube/step-v1", 1.5)
    path = save_policy(tmp_path / f"policy{suffix}", policy)
    loaded = load_policy(path)
    assert all(np.array_equal(a, b) for a, b in zip(loaded.weights, policy.weights))

    obs, _ = env.reset(seed=9)
    while True:
        obs, _, terminated, truncated, info = env.step(loaded.act(obs))
        if terminated or truncated:
            break
    in_env = env.trajectory
    in_runner = run(env.scenario, make_learned, 9, controller_name="learned", controller_options={"policy": str(path)})
    assert in_env.status == in_runner.status
    for name in ("x", "y", "u_cmd", "u_applied"):
        assert np.array_equal(getattr(in_env, name), getattr(in_runner, name)), name
    runner_metrics = episode_metrics(in_runner, env.scenario)
    for key, value in info["metrics"].items():
        if key not in TIMING_KEYS and key != "controller":
            assert value == runner_metrics[key], key
    assert runner_metrics["max_abs_balanced"] < 0.35  # the clone balances as LQR does


def test_learned_factory_refuses_bad_policies(tmp_path):
    from furuta_bench.sim.runner import controller_context

    scenario = get_scenario("qube/balance-v1")
    with pytest.raises(ConfigError, match="ctrl.policy"):
        make_learned(controller_context(scenario, {}))
    with pytest.raises(ConfigError, match="ctrl.policy: expected the path of a readable file or none"):
        make_learned(controller_context(scenario, {"policy": str(tmp_path / "missing.npz")}))
    (tmp_path / "bad.json").write_text('{"format": "other"}')
    with pytest.raises(ConfigError, match="format"):
        load_policy(tmp_path / "bad.json")
    _, policy = cloned_lqr("qube/balance-v1", 0.3)
    with pytest.raises(ConfigError, match="device"):
        policy_factory(policy)(controller_context(get_scenario("qube_disk/disk-step-v1"), {}))
    with pytest.raises(ConfigError, match="do not fit"):
        Policy((np.zeros((1, 3)),), (np.zeros(1),), "qube", policy.measurement_labels, policy.observation_labels)


def test_vector_env_runs_each_copy_as_the_single_env():
    vector = gymnasium.make_vec("FurutaBench/QubeBalance-v1", num_envs=2, vectorization_mode="sync", overrides={"duration": 0.1})
    single = FurutaBenchEnv("qube/balance-v1", overrides={"duration": 0.1})
    actions = np.random.default_rng(3).uniform(-0.2, 0.2, (5, 2, 1)).astype(np.float32)
    observations, _ = vector.reset(seed=[7, 8])
    expected, _ = single.reset(seed=8)
    assert np.array_equal(observations[1], expected)
    for action in actions:
        observations, rewards, _, _, _ = vector.step(action)
        expected, reward, _, _, _ = single.step(action[1])
        assert np.array_equal(observations[1], expected) and rewards[1] == reward
    vector.close()


def test_the_committed_ars_policy_balances_the_qube_and_passes_the_conformance_check():
    import importlib.resources

    from furuta_bench.execution.registry import load_controller
    from furuta_bench.testing import check_controller, default_context

    check_controller(load_controller("ars_balance"), default_context("qube"))
    with importlib.resources.as_file(importlib.resources.files("furuta_controllers") / "policies/ars_balance.json") as path:
        info = load_policy(path).info
    assert info["seed"] == 0 and info["command"].startswith("python benchmarks/train_linear_policy.py")
    scenario = get_scenario("qube/balance-v1").with_settings({"duration": 3.0})
    trajectory = run(scenario, load_controller("ars_balance"), 0, controller_name="ars_balance")
    metrics = episode_metrics(trajectory, scenario)
    assert trajectory.status == "completed" and metrics["max_abs_balanced"] < np.deg2rad(10.5) and metrics["rms_balanced"] < 0.05
    with pytest.raises(ConfigError, match="ctrl"):
        load_controller("ars_balance")(dataclasses.replace(default_context("qube"), options={"policy": "x"}))


def test_async_vector_env_gives_each_copy_the_single_envs_episodes_bit_for_bit():
    """AsyncVectorEnv (worker processes): steps, seeded resets and autoresets per copy are the single env's.

    Forked workers start at once; spawned ones import gymnasium, MuJoCo and the benchmark again (1.8 s of
    CPU each, measured), so ``fork`` keeps the test short where the platform has it."""
    overrides = {"duration": 0.08, "sensor.angle_noise_std": 1e-3}  # 8 steps; noise, so the seed matters
    make = functools.partial(gymnasium.make, "furuta_bench.gym:FurutaBench/QubeBalance-v1", overrides=overrides)
    singles = [FurutaBenchEnv("qube/balance-v1", overrides=overrides) for _ in range(2)]
    actions = np.random.default_rng(5).uniform(-0.3, 0.3, (9, 2, 1)).astype(np.float32)
    context = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
    vector = gymnasium.vector.AsyncVectorEnv([make, make], context=context)
    try:
        for seeds in ([7, 8], [8, 7]):
            observations, infos = vector.reset(seed=seeds)
            for i, (env, seed) in enumerate(zip(singles, seeds)):
                expected, info = env.reset(seed=seed)
                assert observations[i].tobytes() == expected.tobytes() and np.array_equal(infos["state"][i], info["state"])
            states = [[], []]
            for k, action in enumerate(actions):
                observations, rewards, terminated, truncated, infos = vector.step(action)
                for i, env in enumerate(singles):
                    if k < 8:  # the episode: 8 steps, the last one truncated
                        expected, reward, term, trunc, info = env.step(action[i])
                        states[i].append(infos["state"][i].copy())
                        assert np.array_equal(info["state"], states[i][-1])
                    else:  # the next step autoresets the copy, as env.reset() without a seed does
                        (expected, info), reward, term, trunc = env.reset(), 0.0, False, False
                    assert observations[i].tobytes() == expected.tobytes(), (seeds, k, i)
                    assert (rewards[i], terminated[i], truncated[i]) == (reward, term, trunc), (seeds, k, i)
                assert truncated.all() == (k == 7)
            assert not np.array_equal(states[0], states[1])  # the two copies ran different episodes
    finally:
        vector.close()


# --- feature policies: ars_swingup -----------------------------------------------------------
QUBE_LABELS = ("cos(theta)", "sin(theta)", "cos(alpha)", "sin(alpha)", "dtheta", "dalpha")


def test_product_features_are_the_pendulum_energy_the_gate_and_products():
    from furuta_bench.devices.furuta.dynamics import FurutaDynamics

    prior = get_scenario("qube/swingup-v1").prior_params()
    coefficient = prior.Jp_pivot / (2.0 * prior.mp * prior.g * prior.lp)
    products = (("energy",), ("gate",), ("1-gate",), ("1-gate", "energy", "dalpha", "cos(alpha)"), ("sin(theta)", "dtheta"))
    features = ProductFeatures(products, angle="alpha", energy_coefficient=coefficient, gate_power=40.0)
    phi = features.compile(QUBE_LABELS)
    assert features.labels[3] == "1-gate*energy*dalpha*cos(alpha)"
    dynamics = FurutaDynamics(prior)
    for x in np.random.default_rng(0).uniform([-1, -4, -5, -20], [1, 4, 5, 20], (20, 4)):
        obs = np.array([np.cos(x[0]), np.sin(x[0]), np.cos(x[1]), np.sin(x[1]), x[2], x[3]])
        energy, gate, ungate, pump, arm = phi(obs)
        assert energy == pytest.approx(dynamics.pendulum_energy(x) / (prior.mp * prior.g * prior.lp), rel=1e-12, abs=1e-12)
        assert gate == pytest.approx(((1 + np.cos(x[1])) / 2) ** 40) and ungate == 1 - gate
        assert pump == pytest.approx(ungate * energy * x[3] * np.cos(x[1])) and arm == pytest.approx(np.sin(x[0]) * x[2])
    upright, hanging = np.array([1, 0, 1, 0, 0, 0.0]), np.array([1, 0, -1, 0, 0, 0.0])
    assert tuple(phi(upright)[:3]) == (0.0, 1.0, 0.0) and tuple(phi(hanging)[:3]) == (-2.0, 0.0, 1.0)
    assert ((1 + np.cos(np.deg2rad(5))) / 2) ** 40 > 0.9 > 0.1 > ((1 + np.cos(np.deg2rad(30))) / 2) ** 40  # the catch region


def test_feature_policies_refuse_bad_factors_and_round_trip_through_files(tmp_path):
    with pytest.raises(ConfigError, match="unknown factor 'speed'"):
        ProductFeatures((("gate", "speed"),), energy_coefficient=0.004).compile(QUBE_LABELS)
    with pytest.raises(ConfigError, match="cos\\(alpha\\)"):
        ProductFeatures((("energy",),), energy_coefficient=0.004).compile(("cos(disk)", "sin(disk)", "ddisk"))
    with pytest.raises(ConfigError, match="gate_power"):
        ProductFeatures((("gate",),), gate_power=0.0)
    features = ProductFeatures((("gate", "sin(alpha)"), ("1-gate", "energy", "dalpha", "cos(alpha)")), energy_coefficient=0.004, gate_power=40.0)
    policy = Policy((np.array([[-2.5, -1.0]]),), (np.zeros(1),), "qube", ("theta", "alpha", "dtheta", "dalpha"), QUBE_LABELS, {"seed": 1}, features)
    with pytest.raises(ConfigError, match="do not fit"):
        Policy((np.zeros((1, 6)),), (np.zeros(1),), "qube", policy.measurement_labels, QUBE_LABELS, {}, features)
    observations = np.random.default_rng(1).uniform(-3, 3, (10, 6)).astype(np.float32)
    for suffix in (".json", ".npz"):
        loaded = load_policy(save_policy(tmp_path / f"features{suffix}", policy))
        assert loaded.features == features and loaded.info == {"seed": 1}
        assert all(loaded.act(o).tobytes() == policy.act(o).tobytes() for o in observations)
    (tmp_path / "bad.json").write_text((tmp_path / "features.json").read_text().replace('"gate_power"', '"gate_exponent"'))
    with pytest.raises(ConfigError, match="gate_exponent"):
        load_policy(tmp_path / "bad.json")


def test_the_committed_ars_swingup_policy_swings_up_and_catches_as_in_the_env():
    """The ARS feature policy succeeds on the full qube/swingup-v1, and the runner reproduces the env's episode bit for bit."""
    import importlib.resources

    from furuta_bench.execution.registry import load_controller
    from furuta_bench.testing import check_controller, default_context

    check_controller(load_controller("ars_swingup"), default_context("qube"))
    assert load_controller("ars_swingup").supports.tasks == ("swingup",) and load_controller("ars_swingup").supports.devices == ("qube",)
    with pytest.raises(ConfigError, match="ctrl"):
        load_controller("ars_swingup")(dataclasses.replace(default_context("qube"), options={"policy": "x"}))
    with importlib.resources.as_file(importlib.resources.files("furuta_controllers") / "policies/ars_swingup.json") as path:
        policy = load_policy(path)
    assert policy.features is not None and policy.info["seed"] == 0
    assert policy.info["command"].startswith("python benchmarks/train_linear_policy.py --scenario qube/swingup-v1 --features swingup")
    env = FurutaBenchEnv("qube/swingup-v1")
    obs, _ = env.reset(seed=0)
    while True:
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
        if terminated or truncated:
            break
    assert info["status"] == "completed" and info["metrics"]["success"] is True
    trajectory = run(env.scenario, load_controller("ars_swingup"), 0, controller_name="ars_swingup")
    for name in ("x", "y", "u_cmd", "u_applied"):
        assert np.array_equal(getattr(env.trajectory, name), getattr(trajectory, name)), name
    metrics = episode_metrics(trajectory, env.scenario)
    assert metrics["success"] is True and metrics["max_abs_tracked"] < 2.0


@pytest.mark.parametrize("scenario", ["qube/balance-v1", "nxt/balance-v1"])
def test_an_env_copies_and_pickles_to_the_same_next_step(scenario):
    """copy.deepcopy and pickle give an environment whose next steps are the original's, bit for bit
    (the MuJoCo plant rebinds its views to the copy's data; devices and rewards pickle)."""
    import copy
    import pickle

    env = FurutaBenchEnv(scenario, overrides={"duration": 0.2}, reward="quadratic_exp")
    env.reset(seed=3)
    action = np.full(env.action_space.shape, 0.1, dtype=np.float32)
    env.step(action)
    copies = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]
    for _ in range(3):
        expected = env.step(action)
        for other in copies:
            got = other.step(action)
            assert np.array_equal(got[0], expected[0]) and got[1] == expected[1]


def test_hostile_actions_sizes_and_a_failed_reset():
    env = FurutaBenchEnv("qube/balance-v1", overrides={"duration": 0.1})
    env.reset(seed=0)
    _, _, terminated, _, info = env.step(np.array([1e308]))  # clipped to the box, then scaled: 10 V, no fault
    assert not terminated and info["voltage"][0] == pytest.approx(10.0)
    with pytest.raises(ConfigError, match="reset options: randomize mp"):
        env.reset(seed=0, options={"randomize": {"mp": (1e29, 1e30)}})
    with pytest.raises(gymnasium.error.ResetNeeded):  # the failed reset left no episode to continue
        env.step(np.array([0.0]))
    for size in (0, -5, 100_000, 640.0, True):
        with pytest.raises(ConfigError, match=r"width: expected a whole number of pixels in \[1, 4096\]"):
            FurutaBenchEnv("qube/balance-v1", width=size)
