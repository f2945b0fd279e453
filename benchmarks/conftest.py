"""Benchmark setup: one BLAS thread (small-matrix work stalls on a busy second core), the
headless GL backend chosen before mujoco is imported (MuJoCo reads MUJOCO_GL at import), and
the fixtures the benchmark files share.

benchmarks/ is not a package (no ``__init__.py``): the files share code through fixtures here.

Tests marked ``slow`` (the memory soak) stay out of a plain run (``-m 'not slow'`` in
pyproject.toml's addopts); ``pytest benchmarks/test_soak.py -m slow`` runs them.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from furuta_bench.outputs.gl import RenderingUnavailable, choose_backend  # noqa: E402  (no mujoco import)

try:
    os.environ.setdefault("MUJOCO_GL", choose_backend())
    GL_PROBLEM = None
except RenderingUnavailable as error:
    GL_PROBLEM = str(error)


def pytest_addoption(parser):
    parser.addoption("--soak-episodes", type=int, default=5000, help="episodes of the memory soak (benchmarks/test_soak.py)")


@pytest.fixture
def rendering_backend():
    """The headless GL backend in use; the test is skipped with the install hint when there is none."""
    if GL_PROBLEM is not None:
        pytest.skip(GL_PROBLEM)
    return os.environ["MUJOCO_GL"]


@pytest.fixture
def solve_each_state(benchmark):
    """``solve(controller, scenario, states)``: one timed ``controller.step`` per round.

    Consecutive rounds see consecutive closed-loop states (setup feeds the next one, so warm
    starts see real state changes). Records median / p99 / max in microseconds and the number
    of unsolved problems (the controller's ``solver_failures`` internal) in ``extra_info``.
    """

    def solve(controller, scenario, states):
        controller.reset()
        period = scenario.control_period
        feed = iter(enumerate(states))
        failures = []
        solved = []

        def next_state():
            k, y = next(feed)
            return (y, k * period), {}

        def step(y, t):
            u = controller.step(y, t)
            solved.append(t)
            internals = getattr(controller, "internals", None)
            if internals is not None:
                failures.append(internals().get("solver_failures", 0.0))
            return u

        benchmark.pedantic(step, setup=next_state, rounds=len(states), iterations=1, warmup_rounds=0)
        benchmark.extra_info.update(unsolved=int(np.sum(failures)), solves=len(solved))
        if benchmark.stats is not None:  # None under --benchmark-disable (one untimed round)
            times = np.asarray(benchmark.stats.stats.data) * 1e6
            benchmark.extra_info.update(median_us=float(np.median(times)), p99_us=float(np.percentile(times, 99)), max_us=float(times.max()))
        return benchmark.extra_info

    return solve


class _Replay:
    """Returns the recorded commands, tick by tick (the controller's compute taken out)."""

    def __init__(self, commands: np.ndarray) -> None:
        self.commands = list(commands)
        self.k = 0

    def reset(self) -> None:
        self.k = 0

    def step(self, y, t):
        self.k += 1
        return self.commands[self.k - 1]


@pytest.fixture
def replay_of():
    """``replay_of(commands)``: a controller factory that replays recorded commands (the runner without the controller's compute)."""
    return lambda commands: lambda context: _Replay(commands)
