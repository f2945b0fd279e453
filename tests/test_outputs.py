"""Run outputs: trajectory files, metrics, rerun recording, video, plot, the run/suite CLI."""

import json
import os
import pathlib

import numpy as np
import pytest

from furuta_bench.cli import main
from furuta_bench.mjcf import load_model
from furuta_bench.runner import run
from furuta_bench.scenarios import get_scenario
from furuta_bench.trajectory import Trajectory
from furuta_bench.viz.gl import RenderingUnavailable, choose_backend
from furuta_controllers.swingup import make_swingup_lqr


@pytest.fixture(scope="module")
def short_swingup(tmp_path_factory):
    scenario = get_scenario("qube/swingup-v1").with_settings({"duration": 1.5})
    trajectory = run(scenario, make_swingup_lqr, 0, controller_name="swingup_lqr")
    directory = tmp_path_factory.mktemp("run")
    trajectory.save(directory)
    return scenario, trajectory, directory


def test_trajectory_round_trips_through_npz_and_json(short_swingup):
    _, trajectory, directory = short_swingup
    loaded = Trajectory.load(directory)
    for name in ("t", "x", "y", "u_cmd", "u_applied", "reference", "compute_time"):
        assert np.array_equal(getattr(loaded, name), getattr(trajectory, name))
    assert loaded.internals.keys() == trajectory.internals.keys()
    meta = json.loads((directory / "trajectory.json").read_text())
    assert meta["metadata"]["environment"]["mujoco"] == "4.0.1"
    assert meta["metadata"]["seed"] == 0 and meta["metadata"]["scenario_id"] == "qube/swingup-v1"


def test_run_recording_is_readable_and_has_moving_bodies(short_swingup, tmp_path):
    rr = pytest.importorskip("rerun")
    from furuta_bench.viz.recording import write_run_recording

    scenario, trajectory, _ = short_swingup
    model, _ = load_model("qube", scenario.true_params())
    path = write_run_recording(tmp_path / "run.rrd", trajectory, model, recording_id="test")
    reader = rr.chunk.RrdReader(str(path))
    paths = {chunk.entity_path for chunk in reader.stream()}
    assert {"/world/pendulum", "/world/arm", "/signals/theta/true", "/signals/voltage/applied", "/signals/internals/energy"} <= paths
    assert "/world/pendulum/pendulum_rod" in paths


def test_rendered_video_frames_are_not_blank(short_swingup, tmp_path):
    try:
        choose_backend()
    except RenderingUnavailable as error:
        if os.environ.get("CI") == "true":  # .ci/run installs the GL libraries: CI must render
            raise
        pytest.skip(str(error))
    av = pytest.importorskip("av")
    from furuta_bench.viz.video import render_video

    _, trajectory, directory = short_swingup
    path = render_video(directory, tmp_path / "video.mp4", width=320, height=240, fps=20)
    with av.open(str(path)) as container:
        frames = [frame.to_ndarray(format="rgb24") for frame in container.decode(video=0)]
    assert len(frames) == int(trajectory.t[-1] * 20) + 1
    first, last = frames[0].astype(float), frames[-1].astype(float)
    assert first.std() > 10.0  # a scene, not a flat colour
    red = (first[..., 0] > 150) & (first[..., 1] < 80) & (first[..., 2] < 80)
    assert red.sum() > 50  # the red pendulum is in view
    assert np.abs(first - last).mean() > 0.5  # and it moved


def test_plot_is_a_png(short_swingup, tmp_path):
    pytest.importorskip("matplotlib")
    from furuta_bench.viz.plots import plot_run

    _, trajectory, _ = short_swingup
    path = plot_run(trajectory, tmp_path / "plot.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_run_writes_results_and_reports_success(tmp_path, capsys):
    code = main(["run", "--plant", "qube", "--controller", "lqr", "--scenario", "balance-v1", "--out", str(tmp_path), "--rerun"])
    assert code == 0
    out = capsys.readouterr().out
    directory = tmp_path / "qube__balance-v1__lqr__seed0"
    metrics = json.loads((directory / "metrics.json").read_text())
    assert metrics["success"] is True and metrics["status"] == "completed"
    assert (directory / "run.rrd").is_file() and (directory / "plot.png").is_file()
    assert "| qube/balance-v1 | lqr | True |" in out and "run.rrd" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "--plant", "qube", "--controller", "nope", "--scenario", "balance-v1"], "unknown controller 'nope'"),
        (["run", "--plant", "qube", "--controller", "lqr", "--scenario", "nope-v1"], "unknown scenario 'qube/nope-v1'"),
        (["run", "--controller", "lqr", "--scenario", "balance-v1"], "give --plant too"),
        (["run", "--plant", "srv02", "--controller", "lqr", "--scenario", "qube/balance-v1"], "is for plant qube"),
        (["run", "--plant", "qube", "--controller", "lqr", "--scenario", "balance-v1", "--set", "mp"], "expected key=value"),
        (["run", "--plant", "qube", "--controller", "lqr", "--scenario", "balance-v1", "--set", "mp=heavy"], "FurutaParams.mp: expected a real number"),
        (["run", "--plant", "qube", "--controller", "lqr", "--scenario", "balance-v1", "--set", "ctrl.q=1"], "unknown option(s) ctrl.q"),
        (["run", "--plant", "qube", "--controller", "lqr", "--scenario", "balance-v1", "--out", "/proc/x/y"], "output directory"),
        (["suite", "--set", "sensor.colour=1", "--no-rerun", "--out", "/tmp/never"], "sensor.colour: unknown field"),
    ],
)
def test_cli_bad_input_gives_one_line_and_exit_code_2(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_suite_resumes_without_rerunning_finished_episodes(tmp_path):
    from furuta_bench.suite import run_suite

    pairs = [("qube/balance-v1", "lqr"), ("qube/balance-v1", "zero")]
    settings = {"duration": 4.0}
    first = run_suite(pairs, tmp_path, settings=settings, rerun=False, videos="none", progress=open("/dev/null", "w"))
    npz = pathlib.Path(first[0]["output_dir"]) / "trajectory.npz"
    stamp = npz.stat().st_mtime_ns
    (pathlib.Path(first[1]["output_dir"]) / "metrics.json").unlink()  # as if killed before finishing
    second = run_suite(pairs, tmp_path, settings=settings, rerun=False, videos="none", progress=open("/dev/null", "w"))
    assert npz.stat().st_mtime_ns == stamp  # not run again
    assert [r["success"] for r in second] == [r["success"] for r in first] == [True, False]
    assert (tmp_path / "suite.csv").read_text().count("\n") == 3
    table = (tmp_path / "suite.md").read_text()
    assert "| qube/balance-v1 | zero | False |" in table
