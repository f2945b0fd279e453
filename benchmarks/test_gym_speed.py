"""Gymnasium environment speed: one ``env.step`` against one bare runner tick, ``reset``, and
parallel throughput (whole rollouts on a 2-worker process pool; per-tick ``AsyncVectorEnv``).

Run:  pytest benchmarks/test_gym_speed.py -s      (or ``python benchmarks/test_gym_speed.py``:
the two throughput measurements only, as JSON)
Targets (issue 14): env step overhead over the bare runner tick <= 1.5x; whole-rollout
throughput on 2 workers >= 1.7x a single env. Each step test records median and p99 in
microseconds in ``extra_info`` (steps/s = 1e6 / median); the throughput tests record their
measurement dicts there (and print them with ``-s``), with the load average around them.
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
    from furuta_bench.sim.runner import EpisodeLoop
    from furuta_bench.sim.scenarios import get_scenario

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


# --- parallel throughput (issue 14: >= 1.7x on 2 workers) -----------------------------------------
EPISODES = 8
"""Whole 10 s episodes of FurutaBench/QubeBalance-v1 (1000 steps) per batch, under the ars_balance policy."""
BATCH_ROUNDS = 3
VECTOR_STEPS = 2000

_ROLLOUT = None


def _rollout_init() -> None:
    """Worker start: one environment and the committed ars_balance policy (spawned workers, one BLAS thread)."""
    global _ROLLOUT
    import importlib.resources

    from furuta_bench.gym import FurutaBenchEnv
    from furuta_controllers.learned import load_policy

    with importlib.resources.as_file(importlib.resources.files("furuta_controllers") / "policies/ars_balance.json") as path:
        policy = load_policy(path)
    _ROLLOUT = (FurutaBenchEnv("qube/balance-v1"), policy.act)


def _episode(seed: int) -> tuple[int, float, float]:
    """One whole episode from ``reset(seed)``: (steps, wall s, CPU s of this process). One message per episode."""
    import time

    if _ROLLOUT is None:
        _rollout_init()
    env, act = _ROLLOUT
    started, cpu = time.perf_counter(), time.process_time()
    obs, _ = env.reset(seed=seed)
    steps = 0
    while True:
        obs, _, terminated, truncated, _ = env.step(act(obs))
        steps += 1
        if terminated or truncated:
            return steps, time.perf_counter() - started, time.process_time() - cpu


def measure_rollouts(episodes: int = EPISODES, rounds: int = BATCH_ROUNDS) -> dict[str, float]:
    """Serial batches and 2-worker process-pool batches, alternating (a load change hits both).

    The pool (``spawn``, one BLAS thread, warmed by one episode per worker) is started once, outside
    the timing; each batch maps one whole episode per message. Returns wall times, steps/s, the
    speedup (serial / pool, per round: median and min), the per-worker slowdown (an episode's
    wall time inside a pool worker over its time in the serial process), the CPU ratio (an
    episode's CPU time in a worker over serial: 1 when the pool adds no work) and the cores each
    side actually got (CPU seconds / wall seconds: 1 and 2 on a free machine).
    """
    import concurrent.futures
    import multiprocessing
    import os
    import time

    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")  # inherited by the spawned workers
    load_before = os.getloadavg()[0]
    serial_s, pool_s, serial_runs, pool_runs, steps = [], [], [], [], 0
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(2, mp_context=context, initializer=_rollout_init) as pool:
        list(pool.map(_episode, [10**6, 10**6 + 1]))  # start both workers
        _episode(10**6)
        for r in range(rounds):
            seeds = range(r * episodes, (r + 1) * episodes)
            started = time.perf_counter()
            serial = [_episode(s) for s in seeds]
            serial_s.append(time.perf_counter() - started)
            started = time.perf_counter()
            parallel = list(pool.map(_episode, seeds))
            pool_s.append(time.perf_counter() - started)
            assert [run[0] for run in serial] == [run[0] for run in parallel]
            steps = sum(run[0] for run in serial)
            serial_runs += serial
            pool_runs += parallel
    speedups = np.array(serial_s) / np.array(pool_s)
    serial_runs, pool_runs = np.array(serial_runs), np.array(pool_runs)  # columns: steps, wall, cpu
    return {
        "episodes_per_batch": episodes,
        "steps_per_batch": steps,
        "serial_batch_s": float(np.median(serial_s)),
        "pool_batch_s": float(np.median(pool_s)),
        "serial_steps_per_s": float(steps / np.median(serial_s)),
        "pool_steps_per_s": float(steps / np.median(pool_s)),
        "speedup_median": float(np.median(speedups)),
        "speedup_min": float(speedups.min()),
        "per_worker_slowdown": float(np.median(pool_runs[:, 1]) / np.median(serial_runs[:, 1])),
        "cpu_ratio": float(np.median(pool_runs[:, 2]) / np.median(serial_runs[:, 2])),
        "serial_cores_obtained": float(serial_runs[:, 2].sum() / np.sum(serial_s)),
        "pool_cores_obtained": float(pool_runs[:, 2].sum() / np.sum(pool_s)),
        "load_average_before": load_before,
        "load_average_after": os.getloadavg()[0],
        "sched_autogroup": _autogroup(),
    }


def _autogroup() -> bool:
    """Whether Linux schedules by session (autogroup): then a pool's workers share their session's one
    fair share of the cores with the parent, and other sessions' load caps the pool as it caps serial."""
    try:
        with open("/proc/sys/kernel/sched_autogroup_enabled") as file:
            return file.read().strip() == "1"
    except OSError:
        return False


def measure_async_vector(steps: int = VECTOR_STEPS) -> dict[str, float]:
    """Per-tick ``AsyncVectorEnv`` over 2 copies against one env's ``step`` (same action stream).

    Throughput ratio = env steps/s of the vector (2 per tick) / env steps/s of the single env.
    """
    import multiprocessing
    import os
    import time

    import gymnasium

    from furuta_bench.gym import FurutaBenchEnv

    load_before = os.getloadavg()[0]
    context = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
    make = lambda: FurutaBenchEnv("qube/balance-v1")  # noqa: E731  (AsyncVectorEnv cloudpickles it)
    vector = gymnasium.vector.AsyncVectorEnv([make, make], context=context)
    single = FurutaBenchEnv("qube/balance-v1")
    try:
        vector.reset(seed=[0, 1])
        single.reset(seed=0)
        zeros_vector, zeros_single = np.zeros((2, 1), dtype=np.float32), np.zeros(1, dtype=np.float32)
        for _ in range(50):  # warm-up
            vector.step(zeros_vector)
        started = time.perf_counter()
        for _ in range(steps):  # autoreset after every 1000 steps, as in training
            vector.step(zeros_vector)
        vector_s = time.perf_counter() - started
        started, done = time.perf_counter(), False
        for _ in range(steps):
            if done:
                single.reset()
            _, _, terminated, truncated, _ = single.step(zeros_single)
            done = terminated or truncated
        single_s = time.perf_counter() - started
    finally:
        vector.close()
    return {
        "ticks": steps,
        "vector_tick_us": 1e6 * vector_s / steps,
        "single_step_us": 1e6 * single_s / steps,
        "vector_env_steps_per_s": 2 * steps / vector_s,
        "single_env_steps_per_s": steps / single_s,
        "throughput_ratio": (2 * steps / vector_s) / (steps / single_s),
        "load_average_before": load_before,
        "load_average_after": os.getloadavg()[0],
    }


def test_whole_rollouts_on_two_workers(benchmark):
    """Whole-episode rollouts: a 2-worker spawn pool against the serial loop (target >= 1.7x)."""
    info = benchmark.pedantic(measure_rollouts, rounds=1, iterations=1)
    benchmark.extra_info.update(info)
    print("\nwhole rollouts:", {k: round(v, 3) if isinstance(v, float) else v for k, v in info.items()})
    assert info["steps_per_batch"] == EPISODES * 1000  # every episode ran to its end (the policy balances)


def test_async_vector_env_per_tick(benchmark):
    """Per-tick AsyncVectorEnv round trips (2 copies) against one env stepping alone."""
    info = benchmark.pedantic(measure_async_vector, rounds=1, iterations=1)
    benchmark.extra_info.update(info)
    print("\nAsyncVectorEnv per tick:", {k: round(v, 3) for k, v in info.items()})
    assert info["vector_env_steps_per_s"] > 0


if __name__ == "__main__":  # python benchmarks/test_gym_speed.py: the two throughput tables
    import json

    print(json.dumps({"whole_rollouts": measure_rollouts(), "async_vector_env": measure_async_vector()}, indent=1))
