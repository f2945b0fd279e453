"""The generic fidelity report: any device's analytic models against MuJoCo through the Plant protocol."""

from furuta_bench.commands.cli import main
from furuta_bench.sim.fidelity import TARGET_MAX_ERROR_1S, default_device_episodes, run_device_fidelity


def test_the_disk_models_agree_with_mujoco_and_the_report_says_so(tmp_path, capsys):
    episodes = [e for e in default_device_episodes("qube_disk", duration=1.0) if e.name != "zero"]
    report = run_device_fidelity("qube_disk", episodes=episodes)
    assert set(report.errors["random_steps"]) == {"exact", "first_order"}
    assert report.errors["random_steps"]["exact"]["max_error_full"] < 1e-9
    assert all(report.targets().values())
    assert "| random_steps | exact |" in report.markdown()
    series, views = report.recording_series()
    assert len(views) == 2 and len(series) == 2 * 3  # one channel; mujoco + two variants per episode


def test_an_override_reaches_both_sides_so_they_still_agree(tmp_path, capsys):
    report = run_device_fidelity("qube_disk", overrides={"D_disk": 1e-4}, episodes=default_device_episodes("qube_disk", duration=1.0)[:1])
    assert report.params["D_disk"] == 1e-4
    assert report.errors["random_steps"]["exact"]["max_error_1s"] < 1e-9
    assert all(report.targets().values())
    assert main(["fidelity", "--plant", "qube_disk", "--no-rerun", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fidelity.json").is_file()


def test_a_mismatched_model_is_reported_as_a_failed_target():
    episodes = default_device_episodes("qube_disk", duration=1.0)[:1]
    report = run_device_fidelity("qube_disk", model_overrides={"D_disk": 1e-4}, episodes=episodes)  # damping wrong in the model only
    assert report.params["D_disk"] != 1e-4  # MuJoCo keeps the preset
    assert report.errors["random_steps"]["exact"]["max_error_1s"] > TARGET_MAX_ERROR_1S
    assert report.targets() == {f"exact_max_error_1s_below_{TARGET_MAX_ERROR_1S:g}": False}
    assert report.to_dict()["targets"] == report.targets()
