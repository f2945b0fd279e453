"""The ``FurutaBench/...-v2`` balance ids: falls terminate, starts are drawn, the reward is learnable.

Spec sheet: :mod:`furuta_bench.gym.env` (the v2 list) and :mod:`furuta_bench.gym.balance`. The
``-v1`` ids are unchanged (tests/test_gym.py); here each v2 rule is checked against the v1
behaviour it replaces, so every check fails if the v2 rule is missing.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import furuta_bench.gym as fgym
from furuta_bench.core.errors import ConfigError
from furuta_bench.execution.registry import load_controller
from furuta_bench.gym import FurutaBenchEnv
from furuta_bench.gym.balance import START_STREAM, BandProgress, draw_start, start_half_widths
from furuta_bench.gym.env import RANDOMIZE_STREAM
from furuta_bench.gym.reward import make_reward
from furuta_bench.sim.runner import controller_context, run
from furuta_bench.sim.scenarios import builtin_scenarios, get_scenario

BALANCE = "qube/balance-v1"
INF_BOUND_WARNINGS = ("minimum value is -infinity", "maximum value is infinity")
ZERO = np.zeros(1, dtype=np.float32)


def wrap(angle):
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def roll(env, policy, seed=None, options=None):
    """One episode of ``policy(info) -> action``; returns the total reward, the step count and the last info."""
    _, info = env.reset(seed=seed, options=options)
    total, steps = 0.0, 0
    while True:
        _, reward, terminated, truncated, info = env.step(policy(info))
        total += reward
        steps += 1
        if terminated or truncated:
            return total, steps, terminated, info


def lqr_policy(env):
    """The registered ``lqr`` controller, built by its factory with the episode's context, acting in volts."""
    state = {}

    def policy(info):
        if "controller" not in state:  # built at the first step, when the episode (its start) exists
            controller = load_controller("lqr")(controller_context(env.unwrapped.episode_scenario, {}, "lqr"))
            controller.reset()
            state["controller"] = controller
        return np.array([float(state["controller"].step(info["measurement"], info["time"]))])

    return policy


def spin_policy(info):
    """Pump the pendulum's energy (bang-bang on dalpha cos alpha) while keeping the arm near 0: it spins the pendulum."""
    theta, alpha, dtheta, dalpha = info["state"]
    return np.array([np.clip(np.sign(dalpha * np.cos(alpha) + 1e-9) - 0.3 * theta - 0.05 * dtheta, -1.0, 1.0)], dtype=np.float32)


# --- registration --------------------------------------------------------------------------------
def test_every_balance_scenario_that_balances_a_channel_has_a_v2_id_and_the_v1_ids_stay():
    v2 = fgym.env_ids_v2()
    expected = sorted(s for s in builtin_scenarios() if get_scenario(s).task == "balance" and get_scenario(s).device.balanced is not None)
    assert sorted(v2.values()) == expected and len(v2) == 22
    assert {get_scenario(s).plant for s in v2.values()} == {"qube", "srv02", "nxt"}
    assert "FurutaBench/QubeBalance-v2" in v2 and "FurutaBench/QubeSwingup-v2" not in v2 and "FurutaBench/QubeDiskDiskStep-v2" not in v2
    for env_id, scenario_id in v2.items():
        spec = gymnasium.spec(env_id)
        assert spec.kwargs == {"scenario": scenario_id, "spec_version": 2}
        assert gymnasium.spec(env_id.replace("-v2", "-v1")).kwargs == {"scenario": scenario_id}  # the v1 id as it was
    assert sorted(fgym.env_ids().values()) == sorted(builtin_scenarios())  # env_ids(): the v1 ids only
    with pytest.raises(ConfigError, match="swingup"):
        FurutaBenchEnv("qube/swingup-v1", spec_version=2)
    with pytest.raises(ConfigError, match="no balanced channel"):
        FurutaBenchEnv("qube_disk/disk-step-v1", spec_version=2)
    with pytest.raises(ConfigError, match="spec_version"):
        FurutaBenchEnv(BALANCE, spec_version=3)


@pytest.mark.parametrize("env_id", sorted(fgym.env_ids_v2()))
def test_check_env_passes_on_every_v2_id(env_id):
    env = gymnasium.make(env_id, overrides={"duration": 0.5})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    unexpected = [str(w.message) for w in caught if not any(text in str(w.message) for text in INF_BOUND_WARNINGS)]
    assert unexpected == []
    assert env.unwrapped.spec_version == 2 and env.unwrapped.terminate_on_fall and env.unwrapped.reward_name == "alive"


# --- termination ----------------------------------------------------------------------------------
def test_a_v2_episode_terminates_when_the_pendulum_leaves_the_band_and_v1_does_not():
    short = {"duration": 2.0}
    v2 = gymnasium.make("FurutaBench/QubeBalance-v2", overrides=short)
    _, steps, terminated, info = roll(v2, lambda info: ZERO, seed=0)
    band = get_scenario(BALANCE).success.balanced_band
    alpha = wrap(v2.unwrapped.trajectory.x[:, 1])
    assert band == 0.35 and v2.unwrapped.fall_band == band
    assert terminated and info["status"] == "fell" and "fell" in info["events"][0]
    assert abs(alpha[-1]) > band and np.all(np.abs(alpha[:-1]) <= band)  # ends at the first state outside, not before
    assert steps == len(alpha) - 1 < 50 and info["metrics"]["success"] is False

    v1 = gymnasium.make("FurutaBench/QubeBalance-v1", overrides=short)
    _, steps_v1, terminated_v1, info_v1 = roll(v1, lambda info: ZERO, seed=0)
    assert not terminated_v1 and info_v1["status"] == "completed" and steps_v1 == 200
    assert np.abs(wrap(v1.unwrapped.trajectory.x[:, 1])).max() > 3.0  # the pendulum fell and hung, the episode went on
    assert "time_in_band" not in info_v1 and "time_in_band" not in info_v1["metrics"]  # v1's info as it was


def test_terminate_on_fall_false_runs_the_fallen_episode_to_its_end():
    env = gymnasium.make("FurutaBench/QubeBalance-v2", overrides={"duration": 2.0}, terminate_on_fall=False)
    _, steps, terminated, info = roll(env, lambda info: ZERO, seed=0)
    assert not terminated and steps == 200 and info["status"] == "completed"
    assert np.abs(wrap(env.unwrapped.trajectory.x[:, 1])).max() > 3.0
    assert 0.0 < info["time_in_band"] < 0.5 and info["metrics"]["time_in_band"] == info["time_in_band"]
    with pytest.raises(ConfigError, match="terminate_on_fall"):
        FurutaBenchEnv("qube/swingup-v1", terminate_on_fall=True)


# --- the start ---------------------------------------------------------------------------------
def test_seeds_draw_different_starts_in_the_box_and_one_seed_the_same_start_bit_for_bit():
    env = gymnasium.make("FurutaBench/QubeBalance-v2", overrides={"duration": 0.1})
    scenario = get_scenario(BALANCE)
    x_init, half = np.array(scenario.initial_state), start_half_widths(scenario)
    assert np.allclose(half, [0.05, 0.035, 0.1, 0.1])
    starts = []
    for seed in range(10):
        _, info = env.reset(seed=seed)
        _, again = env.reset(seed=seed)
        assert info["initial_state"].tobytes() == again["initial_state"].tobytes()
        assert np.array_equal(info["state"], info["initial_state"])
        assert np.all(np.abs(info["initial_state"] - x_init) <= half)
        starts.append(info["initial_state"])
    assert len({s.tobytes() for s in starts}) == 10
    assert np.all(np.ptp(np.array(starts), axis=0) > 0.5 * half)  # each channel really varies, across the box
    _, first = env.reset(seed=3)
    _, next_a = env.reset()
    env.reset(seed=3)
    _, next_b = env.reset()
    assert next_a["initial_state"].tobytes() == next_b["initial_state"].tobytes() != first["initial_state"].tobytes()
    v1 = gymnasium.make("FurutaBench/QubeBalance-v1", overrides={"duration": 0.1})
    assert all(np.array_equal(v1.reset(seed=seed)[1]["state"], x_init) for seed in range(3))  # v1: the fixed start


def test_the_initial_state_option_sets_the_start_and_bad_ones_are_refused():
    env = FurutaBenchEnv(BALANCE, spec_version=2, overrides={"duration": 0.1})
    _, info = env.reset(seed=0, options={"initial_state": [0.1, -0.05, 0.0, 0.2]})
    assert info["state"].tolist() == [0.1, -0.05, 0.0, 0.2] and env.episode_scenario.initial_state == (0.1, -0.05, 0.0, 0.2)
    _, info = env.reset(seed=0, options={"initial_state": {"alpha": 0.01}})
    assert info["state"].tolist() == [0.0, 0.01, 0.0, 0.0]
    for bad in ([0.0, 0.1], [0.0, math.nan, 0.0, 0.0], "0 0 0 0", {"beta": 1.0}):
        with pytest.raises(ConfigError, match="initial_state"):
            env.reset(seed=0, options={"initial_state": bad})
    with pytest.raises(ConfigError, match="unknown 'initial_state'"):
        FurutaBenchEnv(BALANCE, overrides={"duration": 0.1}).reset(seed=0, options={"initial_state": [0.0] * 4})  # not on v1


def test_the_start_is_the_runners_episode_from_that_initial_state_bit_for_bit():
    overrides = {"duration": 0.3, "sensor.angle_noise_std": 1e-3}
    env = FurutaBenchEnv(BALANCE, spec_version=2, overrides=overrides, terminate_on_fall=False)  # the runner has no fall band
    actions = np.random.default_rng(4).uniform(-0.2, 0.2, (30, 1)).astype(np.float32)
    env.reset(seed=6)
    for action in actions:
        env.step(action)
    scenario = dataclasses.replace(env.scenario, initial_state=tuple(draw_start(env.scenario, 6).tolist()))
    volts = [float(a[0]) * env.voltage_limit for a in actions]

    class Replay:
        def __init__(self):
            self.k = 0

        def reset(self):
            self.k = 0

        def step(self, y, t):
            self.k += 1
            return volts[self.k - 1]

    reference = run(scenario, lambda context: Replay(), 6)
    for name in ("x", "y", "u_cmd", "u_applied"):
        assert np.array_equal(getattr(env.trajectory, name), getattr(reference, name)), name


def test_the_start_draw_leaves_the_sensor_noise_stream_as_it_was():
    """The measurement noise of ``reset(seed=s)`` is the first draw of the runner's sensor stream for
    ``--seed s``, as in v1, whatever the start; and the start's draws are none of the runner's streams'."""
    overrides = {"sensor.angle_noise_std": 1e-3, "sensor.arm_counts": 0, "sensor.pendulum_counts": 0, "duration": 0.1}
    v2 = FurutaBenchEnv(BALANCE, spec_version=2, overrides=overrides)
    v1 = FurutaBenchEnv(BALANCE, overrides=overrides)
    half = start_half_widths(v2.scenario)
    for seed in range(5):
        _, info = v2.reset(seed=seed)
        _, info_v1 = v1.reset(seed=seed)
        noise = info["measurement"][:2] - info["state"][:2]
        noise_v1 = info_v1["measurement"][:2] - info_v1["state"][:2]
        sensor_stream = np.random.SeedSequence(seed).spawn(2)[0]
        expected = np.random.default_rng(sensor_stream).normal(0.0, 1e-3, 2)
        assert np.allclose(noise, expected, rtol=0, atol=1e-15) and np.allclose(noise_v1, expected, rtol=0, atol=1e-15)
        assert not np.array_equal(info["state"], info_v1["state"])  # while the starts differ
        unit = (info["initial_state"] - np.array(v2.scenario.initial_state)) / half  # the start's uniform draws in [-1, 1]
        for other in (*np.random.SeedSequence(seed).spawn(2), np.random.SeedSequence(seed, spawn_key=(RANDOMIZE_STREAM,)), seed):
            assert not np.allclose(unit, np.random.default_rng(other).uniform(-1.0, 1.0, 4))
        assert np.allclose(unit, np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(START_STREAM,))).uniform(-1.0, 1.0, 4))


# --- the starts are fair, the reward is learnable ------------------------------------------------
def test_lqr_through_the_v2_env_meets_the_success_criteria_from_10_seeded_starts():
    env = gymnasium.make("FurutaBench/QubeBalance-v2", action_units="volts")
    starts = set()
    for seed in range(10):
        total, steps, terminated, info = roll(env, lqr_policy(env), seed=seed)
        failed = info["metrics"]["failure_reasons"]
        assert not terminated and steps == 1000 and info["metrics"]["success"] is True, (seed, failed)
        assert info["time_in_band"] == pytest.approx(10.0) and info["revolutions"] < 0.1
        assert total > 0.95 * steps
        starts.add(env.unwrapped.episode_scenario.initial_state)
        if seed < 2:  # the same episode as the runner's, from that start: the env drives the controller faithfully
            reference = run(env.unwrapped.episode_scenario, load_controller("lqr"), seed, controller_name="lqr")
            assert np.array_equal(env.unwrapped.trajectory.x, reference.x)
    assert len(starts) == 10


def test_a_spinning_policy_earns_less_than_lqr_with_and_without_the_fall_termination():
    for terminate in (True, False):
        env = gymnasium.make("FurutaBench/QubeBalance-v2", terminate_on_fall=terminate)
        spin_total, spin_steps, _, spin_info = roll(env, spin_policy, seed=0)
        volts = gymnasium.make("FurutaBench/QubeBalance-v2", terminate_on_fall=terminate, action_units="volts")
        lqr_total, _, _, lqr_info = roll(volts, lqr_policy(volts), seed=0)
        assert lqr_info["metrics"]["success"] is True
        assert spin_total < 0.5 * lqr_total, (terminate, spin_total, lqr_total)
        if terminate:
            assert spin_info["status"] == "fell" and spin_steps < 100
        else:
            assert spin_info["revolutions"] > 10 and spin_steps == 1000  # it really spins, and is paid less
            assert spin_info["metrics"]["revolutions"] == spin_info["revolutions"]


def test_the_alive_reward_follows_its_spec_sheet():
    scenario = get_scenario(BALANCE)
    reward = make_reward("alive", scenario.device, 10.0, scenario)
    b = scenario.success.balanced_band
    assert reward(np.zeros(4), 0.0, np.zeros(1)) == 1.0
    assert reward(np.array([0.0, b, 0.0, 0.0]), 0.0, np.zeros(1)) == pytest.approx(0.5)
    assert reward(np.array([0.0, np.pi, 0.0, 0.0]), 0.0, np.zeros(1)) == pytest.approx(0.5)  # fallen: saturated, never more
    assert reward(np.array([0.0, 2 * np.pi + 0.1, 0, 0]), 0.0, np.zeros(1)) == pytest.approx(1 - 0.5 * (0.1 / b) ** 2)
    assert reward(np.array([0.8, 0.0, 0, 0]), 0.3, np.zeros(1)) == pytest.approx(1 - 0.3 * (1 - np.exp(-1.0)))  # s = 0.5 rad
    assert reward(np.zeros(4), 0.0, np.array([50.0])) == pytest.approx(0.9)  # saturated at 10 V
    assert reward(np.array([100.0, np.pi, 0, 0]), 0.0, np.array([-10.0])) == pytest.approx(0.1)  # the floor
    nxt = get_scenario("nxt/balance-v1")
    assert make_reward("alive", nxt.device, 8.0, nxt).tracked_scale == 1.0  # its tracked_error_band, 1 rad, is wider
    env = FurutaBenchEnv(BALANCE, spec_version=2, overrides={"duration": 0.1})
    assert env.reward_name == "alive" and FurutaBenchEnv(BALANCE).reward_name == "default"


# --- the band counters -------------------------------------------------------------------------
def test_band_counters_on_a_constructed_sequence():
    progress = BandProgress(band=0.35, period=0.01)
    progress.start(0.0)
    for alpha in (0.1, 0.4, -0.3, 2 * np.pi + 0.1, 4 * np.pi + 0.36, math.nan, -0.2):
        progress.update(alpha)
    assert progress.time_in_band == pytest.approx(0.04)  # 0.1, -0.3, 2 pi + 0.1 (wrapped 0.1), -0.2
    assert progress.revolutions == pytest.approx(0.2 / (2 * np.pi))  # net: back at -0.2 rad after two turns
    progress.start(1.0)
    assert progress.as_dict() == {"time_in_band": 0.0, "revolutions": 0.0}


def test_band_counters_in_an_episode_that_spins_the_pendulum():
    """Start upright spinning at 40 rad/s, no fall termination, no arm trip (the spin whips the arm), 0 V:
    every step's counters are the ones computed from the true states the env reports."""
    env = FurutaBenchEnv(BALANCE, spec_version=2, terminate_on_fall=False, overrides={"duration": 1.0, "arm_trip": 1000.0})
    _, info = env.reset(seed=0, options={"initial_state": [0.0, 0.0, 0.0, 40.0]})
    assert (info["time_in_band"], info["revolutions"]) == (0.0, 0.0)
    alphas, inside = [0.0], 0
    while True:
        _, _, terminated, truncated, info = env.step(ZERO)
        alpha = info["state"][1]
        alphas.append(alpha)
        inside += abs(wrap(alpha)) <= 0.35
        assert info["time_in_band"] == pytest.approx(inside * 0.01, abs=1e-12)
        assert info["revolutions"] == pytest.approx(abs(alpha) / (2 * np.pi), rel=1e-12)
        if terminated or truncated:
            break
    assert truncated and info["revolutions"] > 2.0 and 0.0 < info["time_in_band"] < 0.5
    assert info["metrics"]["time_in_band"] == info["time_in_band"] and info["metrics"]["revolutions"] == info["revolutions"]
    assert np.array_equal(np.array(alphas), env.trajectory.x[:, 1])
