"""Gymnasium environment speed: one ``env.step`` against one bare runner tick, and ``reset``.

Run:  pytest benchmarks/test_gym_speed.py
Target (issue 14): env step overhead over the bare runner tick <= 1.5x. Each test records
median and p99 in microseconds in ``extra_info`` (steps/s = 1e6 / median).
"""

import numpy as np
import pytest

ROUNDS = 3000


def _record(benchmark, **extra):
    if benchmark.stats is not None:  # None under --benchmark-disable
        times = np.asarray(benchmark.stats.stats.data) * 1e6
        benchmark.extra_info.update(
            median_us=float(np.median(times)),
            p99_us=float(np.percentile(times, 99)),
            steps_per_s=float(1e6 / np.median(times)),
            **extra,
        )


class _Zero:
    def reset(self):
        pass

    def step(self, y, t):
        return 0.0


def test_runner_tick(benchmark):
    """The baseline: ``EpisodeLoop.tick`` with a controller that returns 0 V (qube/balance-v1)."""
    from furuta_bench.runner import EpisodeLoop
    from furuta_bench.scenarios import get_scenario

    scenario = get_scenario("qube/balance-v1")
    state = {"loop": None, "k": 0}

    def setup():
        loop = state["loop"]
        if loop is None or loop.ended or state["k"] >= loop.n:
            state["loop"], state["k"] = EpisodeLoop(scenario, lambda context: _Zero(), 0, controller_name="zero"), 0
        state["k"] += 1
        return (state["k"] - 1,), {}

    benchmark.pedantic(lambda k: state["loop"].tick(k), setup=setup, rounds=ROUNDS, warmup_rounds=50)
    _record(benchmark)


@pytest.mark.parametrize("wrapped", [False, True], ids=["unwrapped", "gymnasium.make"])
def test_env_step(benchmark, wrapped):
    """``env.step(0)`` on FurutaBench/QubeBalance-v1; ``gymnasium.make`` adds its order and passive checkers."""
    import gymnasium

    import furuta_bench.gym  # noqa: F401

    env = gymnasium.make("FurutaBench/QubeBalance-v1")
    env = env if wrapped else env.unwrapped
    action = np.zeros(1, dtype=np.float32)
    state = {"done": True}

    def setup():
        if state["done"]:
            env.reset(seed=0)
            state["done"] = False
        return (), {}

    def step():
        _, _, terminated, truncated, _ = env.step(action)
        state["done"] = terminated or truncated

    benchmark.pedantic(step, setup=setup, rounds=ROUNDS, warmup_rounds=50)
    _record(benchmark)


def test_env_reset(benchmark):
    """``env.reset(seed)``: a fresh EpisodeLoop (the MJCF model is compiled again)."""
    from furuta_bench.gym import FurutaBenchEnv

    env = FurutaBenchEnv("qube/balance-v1")
    seeds = iter(range(10**6))
    benchmark.pedantic(lambda: env.reset(seed=next(seeds)), rounds=30, warmup_rounds=2)
    _record(benchmark)
