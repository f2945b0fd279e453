"""Run outputs: trajectory files, metrics, rerun recording, video, plot, the run/suite CLI."""

import json
import os
import pathlib
import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from furuta_bench.commands.cli import main
from furuta_bench.devices.mjcf import load_model
from furuta_bench.execution.registry import load_controller
from furuta_bench.outputs.gl import (
    RenderingUnavailable,
    requested_backend_problem,
)
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import get_scenario
from furuta_bench.sim.trajectory import Trajectory


def episode_folder(out: pathlib.Path, readable: str) -> pathlib.Path:
    """The one episode folder under ``out`` whose name starts with ``readable`` (a key hash may follow)."""
    found = [p for p in out.iterdir() if p.is_dir() and p.name.startswith(readable)]
    assert len(found) == 1, sorted(p.name for p in out.iterdir())
    return found[0]


@pytest.fixture(scope="module")
def short_swingup(tmp_path_factory):
    scenario = get_scenario("qube/swingup-v1").with_settings({"duration": 1.5})
    trajectory = run(scenario, load_controller("swingup_lqr"), 0, controller_name="swingup_lqr")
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
    from furuta_bench.outputs.recording import write_run_recording

    scenario, trajectory, _ = short_swingup
    model, _ = load_model("qube", scenario.true_params())
    path = write_run_recording(tmp_path / "run.rrd", trajectory, model, recording_id="test")
    reader = rr.chunk.RrdReader(str(path))
    paths = {chunk.entity_path for chunk in reader.stream()}
    expected = {"/world/pendulum", "/world/arm", "/signals/theta/true", "/signals/internals/energy"}
    assert expected | {"/signals/voltage/applied_motor", "/signals/voltage/commanded_motor"} <= paths  # one pair per input
    assert "/world/pendulum/pendulum_rod" in paths


def _threads() -> int:
    with open("/proc/self/status") as status:
        return next(int(line.split()[1]) for line in status if line.startswith("Threads:"))


def test_writing_many_recordings_leaves_no_thread_or_stream_behind(short_swingup, tmp_path):
    # rerun-sdk 0.41's save(default_blueprint=...) kept two threads and ~0.9 MB per recording.
    rr = pytest.importorskip("rerun")
    from furuta_bench.outputs.recording import write_run_recording

    scenario, trajectory, _ = short_swingup
    model, _ = load_model("qube", scenario.true_params())
    write_run_recording(tmp_path / "warm.rrd", trajectory, model, recording_id="warm")
    before = _threads()
    for k in range(4):
        write_run_recording(tmp_path / f"run{k}.rrd", trajectory, model, recording_id=f"run{k}")
    assert _threads() <= before
    reader = rr.chunk.RrdReader(str(tmp_path / "run3.rrd"))
    assert [store.kind for store in reader.blueprints()] == ["blueprint"]  # the layout is still in the file
    assert [store.recording_id for store in reader.recordings()] == ["run3"]


def test_rendered_video_frames_are_not_blank(short_swingup, tmp_path, rendering):
    av = pytest.importorskip("av")
    from furuta_bench.outputs.video import render_video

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
    from furuta_bench.outputs.plots import plot_run

    _, trajectory, _ = short_swingup
    path = plot_run(trajectory, tmp_path / "plot.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_run_writes_results_and_reports_success(tmp_path, capsys):
    code = main(["run", "--plant", "qube", "--controller", "lqr", "--scenario", "balance-v1", "--out", str(tmp_path), "--rerun"])
    assert code == 0
    out = capsys.readouterr().out
    directory = episode_folder(tmp_path, "qube__balance-v1__lqr__seed0")
    metrics = json.loads((directory / "metrics.json").read_text())
    assert metrics["success"] is True and metrics["status"] == "completed"
    assert (directory / "run.rrd").is_file() and (directory / "plot.png").is_file()
    assert re.search(r"\| qube/balance-v1 \| lqr \| (.* \| )?True \|", out) and "run.rrd" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "--plant", "qube", "--controller", "nope", "--scenario", "balance-v1"], "unknown controller 'nope'"),
        (["run", "--plant", "qube", "--controller", "lqr", "--scenario", "nope-v1"], "unknown scenario 'qube/nope-v1'"),
        (["run", "--controller", "lqr", "--scenario", "balance-v1"], "give --plant too"),
        (["run", "--plant", "srv02", "--controller", "lqr", "--scenario", "qube/balance-v1"], "is for plant qube"),
        (["run", "--plant", "qube", "--controller", "lqr", "--scenario", "balance-v1", "--set", "mp"], "expected key=value"),
        (
            ["run", "--plant", "qube", "--controller", "lqr", "--scenario", "balance-v1", "--set", "mp=heavy"],
            "--set mp: expected a real number in [0.0001, 100]",
        ),
        (["run", "--plant", "qube", "--controller", "lqr", "--scenario", "balance-v1", "--set", "ctrl.q=1"], "unknown option(s) ctrl.q"),
        (["run", "--plant", "qube", "--controller", "lqr", "--scenario", "balance-v1", "--out", "/proc/x/y"], "output directory"),
        (["suite", "--set", "sensor.colour=1", "--no-rerun", "--out", "/tmp/never"], "sensor.colour: unknown field"),
    ],
)
def test_cli_bad_input_gives_one_line_and_exit_code_2(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a default --out lands here, never in the checkout
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_suite_resumes_without_rerunning_finished_episodes(tmp_path):
    from furuta_bench.execution.suite import run_suite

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
    assert re.search(r"\| qube/balance-v1 \| zero \| (.* \| )?False \|", table)


# MUJOCO_GL values whose backend cannot load on this machine: an unknown value always, and
# osmesa / egl where their libraries are missing (OSMesa is not installed on the dev machine).
UNUSABLE_GL = ["no-such-backend", *(b for b in ("osmesa", "egl") if requested_backend_problem(b) is not None)]


@pytest.mark.parametrize("backend", ["no-such-backend"])
def test_an_unusable_mujoco_gl_breaks_a_bare_mujoco_import(backend, tmp_path):
    # The control: this is the 30-line traceback the guard below exists for (mujoco 4.0.1). With PyOpenGL
    # 4.0 a missing libOSMesa no longer breaks the import itself (it did with 3.1), an unknown name still does.
    env = dict(os.environ, MUJOCO_GL=backend)
    result = subprocess.run([sys.executable, "-c", "import mujoco"], env=env, cwd=tmp_path, capture_output=True, text=True, check=False, timeout=120)
    assert result.returncode != 0 and "Traceback" in result.stderr


@pytest.mark.parametrize("backend", UNUSABLE_GL)
def test_an_unusable_mujoco_gl_still_runs_and_says_why_the_video_is_skipped(backend, tmp_path):
    # What src/furuta_bench/__init__.py does first (import_mujoco_for_physics), then the CLI's run.
    script = textwrap.dedent(
        f"""
        import sys
        from furuta_bench.outputs.gl import import_mujoco_for_physics
        import_mujoco_for_physics()
        from furuta_bench.commands.cli import main
        sys.exit(main(["run", "--plant", "qube", "--controller", "lqr", "--scenario", "balance-v1", "--video", "--out", {str(tmp_path)!r}]))
        """
    )
    env = dict(os.environ, MUJOCO_GL=backend)
    result = subprocess.run([sys.executable, "-c", script], env=env, cwd=tmp_path, capture_output=True, text=True, check=False, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    skipped = [line for line in result.stderr.splitlines() if "video skipped" in line]
    assert len(skipped) == 1 and f"MUJOCO_GL={backend}" in skipped[0] and "unset MUJOCO_GL" in skipped[0]
    directory = episode_folder(tmp_path, "qube__balance-v1__lqr__seed0")
    metrics = json.loads((directory / "metrics.json").read_text())
    assert metrics["success"] is True and f"MUJOCO_GL={backend}" in metrics["output_errors"]["video"]
    assert not (directory / "video.mp4").exists()


def test_render_video_with_an_unusable_mujoco_gl_is_one_line_naming_the_package(short_swingup, tmp_path, monkeypatch):
    from furuta_bench.outputs.video import render_video

    _, _, directory = short_swingup
    monkeypatch.setattr("furuta_bench.outputs.gl._osmesa_problem", lambda: "libOSMesa (Debian: libosmesa6)")
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    with pytest.raises(RenderingUnavailable) as raised:
        render_video(directory, tmp_path / "video.mp4")
    message = str(raised.value)
    assert message.startswith("MUJOCO_GL=osmesa but this machine lacks libOSMesa") and "apt-get install -y libosmesa6" in message
    assert "\n" not in message and not (tmp_path / "video.mp4").exists()
    monkeypatch.setenv("MUJOCO_GL", "off")
    with pytest.raises(RenderingUnavailable, match="MUJOCO_GL=off turns rendering off: unset it to render videos"):
        render_video(directory, tmp_path / "video.mp4")
