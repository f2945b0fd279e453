"""MuJoCo against the exact analytic model (the fidelity targets), and the cost of the workbook model."""

import math

import numpy as np
import pytest

from furuta_bench.core.events import Status
from furuta_bench.devices.mjcf import ModelOptions
from furuta_bench.sim.fidelity.furuta import HOLD, OpenLoopEpisode, default_episodes, run_fidelity
from furuta_bench.sim.plant import MujocoPlant, OdePlant


@pytest.fixture(scope="module", params=["qube", "srv02"])
def short_report(request):
    episodes = [e for e in default_episodes(duration=2.0)]
    return run_fidelity(request.param, episodes=episodes)


def test_exact_model_agrees_with_mujoco_within_1e4_rad_over_1s(short_report):
    for name, errors in short_report.errors.items():
        assert errors["exact"]["max_error_1s"] < 1e-4, name
        assert errors["exact"]["time_to_1deg"] is None, name
    assert all(short_report.targets().values())


def test_workbook_model_error_is_reported_not_hidden(short_report):
    swing = short_report.errors["free_swing_120deg"]
    assert swing["workbook"]["max_error_full"] > 100 * swing["exact"]["max_error_full"]
    report = short_report.to_dict()
    assert {"exact", "workbook"} <= set(report["episodes"][0]["errors"])
    assert "| free_swing_120deg | workbook |" in short_report.markdown()


def test_ode_plant_steps_like_mujoco_under_a_voltage():
    mj = MujocoPlant("qube")
    ode = OdePlant(mj.params)
    x0 = [0.1, math.pi - 0.4, 0.0, 0.0]
    mj.reset(x0)
    ode.reset(x0)
    for k in range(200):
        voltage = 12.0 if (k // 50) % 2 == 0 else -3.0  # 12 V exceeds V_max: both clip
        assert mj.advance([voltage], 5) is None
        assert ode.advance([voltage], 5) is None
    np.testing.assert_allclose(mj.state(), ode.state(), atol=1e-6)


def test_divergence_is_detected_not_silently_reset():
    """Inductance at a 1 ms RK4 step is unstable: MuJoCo would reset to t = 0 and carry on."""
    plant = MujocoPlant("qube", options=ModelOptions(timestep=1e-3, motor_inductance=True))
    plant.reset([0.0, math.pi, 0.0, 0.0])
    events = [plant.advance([2.0], 1) for _ in range(100)]
    diverged = [e for e in events if e is not None]
    assert diverged and diverged[0].kind is Status.DIVERGED
    assert plant.data.time > 0.0  # not silently reset to t = 0


def test_bad_initial_state_is_rejected():
    from furuta_bench.core.errors import ConfigError

    with pytest.raises(ConfigError, match="initial state: expected 4 finite numbers"):
        MujocoPlant("qube").reset([0.0, float("nan"), 0.0, 0.0])


def test_episode_times_match_holds():
    e = OpenLoopEpisode("x", "d", (0.0, 0.0, 0.0, 0.0), np.zeros(10))
    assert e.times[-1] == pytest.approx(10 * HOLD)
