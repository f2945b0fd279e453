"""The robustness study: criteria and their episode counts, the RealAIGym scoring rules, a real short study."""

import argparse
import json
import types

import pytest

from furuta_bench.core.errors import ConfigError
from furuta_bench.sim.scenarios import get_scenario
from furuta_bench.studies import robustness
from furuta_bench.studies.robustness import StudyPlan, Variation, scores, torque_pulses, variations


def test_full_plan_counts_match_realaigym_v2_on_the_qube():
    plan_variations = variations(get_scenario("qube/balance-v1"), StudyPlan())
    counts = {c: len(v) for c, v in plan_variations.items()}
    # 12 parameters x 21 levels; 21 x 10 noise; 21 responses; 0-4 periods; 50 pulse episodes.
    assert counts == {"model": 252, "velocity_noise": 210, "voltage_noise": 210, "actuator_response": 21, "delay": 5, "perturbations": 50}
    model = plan_variations["model"]
    mp = [v.value for v in model if v.quantity == "mp"]
    assert mp[0] == pytest.approx(0.75 * 0.024) and mp[-1] == pytest.approx(1.25 * 0.024) and len(mp) == 21
    assert [v.value for v in model if v.quantity == "Dr"][0] == 0.0
    assert [v.settings for v in plan_variations["delay"]] == [{"actuator.delay_periods": d} for d in range(5)]
    assert plan_variations["delay"][-1].value == pytest.approx(0.04)
    srv02 = {c: len(v) for c, v in variations(get_scenario("srv02/balance-v1"), StudyPlan()).items()}
    assert srv02["model"] == 11 * 21  # the SRV02 has no cable stiffness to scale


def test_torque_pulses_are_seeded_spaced_and_inside_the_episode():
    scenario = get_scenario("qube/balance-v1")
    first = torque_pulses(scenario.device, scenario, 0)
    assert first == torque_pulses(scenario.device, scenario, 0) != torque_pulses(scenario.device, scenario, 1)
    for kind in ("arm_torque", "pendulum_torque"):
        times = sorted(t for k, t, _, _ in first if k == kind)
        assert len(times) == 3
        assert all(b - a >= 1.0 for a, b in zip(times, times[1:], strict=False))
        assert 1.0 <= times[0] and times[-1] <= scenario.duration - 2.0


def test_bad_plans_are_config_errors():
    with pytest.raises(ConfigError, match="criterion"):
        StudyPlan(criteria=("model", "wind"))
    with pytest.raises(ConfigError, match="levels"):
        StudyPlan(levels=1)
    with pytest.raises(ConfigError, match="not a qube parameter"):
        variations(get_scenario("qube/balance-v1"), StudyPlan(parameters=("mass",)))
    with pytest.raises(ConfigError, match="no criteria for device"):
        variations(get_scenario("qube_disk/ilc-v1"), StudyPlan())


def _row(controller, criterion, value, key):
    return (controller, criterion, Variation(criterion, "q", value), types.SimpleNamespace(key=key))


def test_scores_follow_the_realaigym_rules():
    rows, results = [], {}

    def add(criterion, value, ok, rms):
        key = f"k{len(rows)}"
        rows.append(_row("c", criterion, value, key))
        results[key] = {"success": ok, "rms_tracked_error": rms, "status": "completed"}

    add("model", 1.0, True, 1.0)
    add("model", 2.0, False, 2.0)  # model: 1 of 2
    for ok in (True, True, False):  # level 0: 2 of 3 > half: passes
        add("velocity_noise", 0.0, ok, 3.0)
    for ok in (True, False):  # level 1: 1 of 2 is not more than half: fails
        add("velocity_noise", 1.0, ok, 4.0)
    board = scores(rows, results)["c"]
    assert board["model"] == 0.5 and board["velocity_noise"] == 0.5
    assert board["overall"] == 0.5
    assert board["failure_rate"] == pytest.approx(3 / 7)
    assert board["cvar_0.5_rms_tracked_error"] == pytest.approx((4 + 4 + 3 + 3) / 4)  # the worse half of 7, rounded up
    assert board["episodes"] == {"model": 2, "velocity_noise": 5}


def test_a_short_real_study_scores_writes_and_resumes(tmp_path):
    plan = StudyPlan(levels=2, repetitions=1, criteria=("delay", "velocity_noise"), duration=3.0)
    scenario = get_scenario("qube/balance-v1")
    data = robustness.run_robustness(scenario, ["lqr", "zero"], plan, tmp_path, executor="serial", plot=True, progress=None)
    assert data["episodes_per_criterion"] == {"delay": 2, "velocity_noise": 2}
    board = data["controllers"]
    # The scores are the fractions of the saved episodes' own success flags.
    sweep = {e["key"]: e for e in json.loads((tmp_path / "sweep.json").read_text())["episodes"]}
    assert len(sweep) == data["distinct_episodes"] == 6  # noise level 0 is the nominal delay-0 episode
    delay_ok = [
        sweep[k]["success"] for k in sweep if sweep[k]["controller"] == "lqr" and sweep[k]["settings"].get("actuator.delay_periods") is not None
    ]
    assert board["lqr"]["delay"] == sum(delay_ok) / len(delay_ok)
    assert board["zero"]["overall"] == 0.0 and board["zero"]["failure_rate"] == 1.0
    assert board["lqr"]["overall"] > board["zero"]["overall"]
    assert data["leaderboard"] == ["lqr", "zero"]
    markdown = (tmp_path / "robustness.md").read_text().splitlines()
    assert markdown[2].startswith("| lqr |") and markdown[3].startswith("| zero |")
    assert (tmp_path / "robustness.csv").read_text().splitlines()[0].startswith("controller,model,")
    for name in ("criterion_delay.png", "criterion_velocity_noise.png", "scores_lqr.png", "scores_zero.png"):
        assert (tmp_path / name).stat().st_size > 1000
    again = robustness.run_robustness(scenario, ["lqr", "zero"], plan, tmp_path, executor="serial", plot=False, progress=None)
    assert again["episodes_run"] == 0 and again["controllers"] == board


def test_command_refuses_bad_input_before_running(tmp_path):
    parser = robustness.build_parser(argparse.ArgumentParser())
    args = parser.parse_args(["--plant", "qube", "--controller", "lqr", "--criterion", "wind", "--out", str(tmp_path / "o")])
    with pytest.raises(ConfigError, match="wind"):
        robustness.command(args)
    args = parser.parse_args(["--plant", "srv02", "--scenario", "qube/balance-v1", "--controller", "lqr", "--out", str(tmp_path / "o")])
    with pytest.raises(ConfigError, match="not srv02"):
        robustness.command(args)
    assert not (tmp_path / "o").exists()


def test_the_recorded_command_is_the_one_given(tmp_path):
    from furuta_bench.commands.cli import main

    argv = ["robustness", "--plant", "qube", "--controller", "lqr", "--quick", "--criterion", "delay", "--executor", "serial", "--no-plot"]
    argv += ["--out", str(tmp_path / "my out")]
    assert main(argv) == 0
    recorded = json.loads((tmp_path / "my out" / "robustness.json").read_text())["command"]
    assert recorded == "furuta-bench " + " ".join(argv[:-1]) + f" '{tmp_path / 'my out'}'"
