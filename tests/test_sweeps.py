"""The sweep engine: grids, executors (serial, process pool, a real Dask LocalCluster, a local Ray),
identical results for any worker count, resume, crashes, refusals."""

import json
import os
import pathlib
import signal
import socket
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from furuta_bench.core import numeric_env
from furuta_bench.core.errors import ConfigError
from furuta_bench.execution.sweeps import SignalPerturbation, SweepDefinition, build_episodes, parse_grid, run_sweep
from furuta_bench.execution.sweeps.executors import check_address
from furuta_bench.execution.sweeps.grid import grid_points, load_sweep_file, parse_values
from furuta_bench.execution.sweeps.work import PerturbedController

SHORT = {"duration": 1.0, "success.final_window": 0.5}
"""1 s balance episodes (the success window fits the episode)."""


def short_episodes(controllers=("lqr",), grid=("mp=0.022,0.026",)):
    return build_episodes(SweepDefinition(("qube/balance-v1",), tuple(controllers), parse_grid(list(grid)), settings=SHORT))


def arrays(folder: pathlib.Path) -> dict[str, bytes]:
    """Every deterministic array of an episode (compute_time is the wall time of step: machine-dependent)."""
    with np.load(folder / "trajectory.npz") as data:
        return {k: data[k].tobytes() for k in data.files if k != "compute_time"}


@pytest.fixture(scope="module")
def serial_reference(tmp_path_factory):
    episodes = short_episodes()
    out = tmp_path_factory.mktemp("serial")
    result = run_sweep(episodes, out, executor="serial", progress=None)
    return episodes, out, result


def test_grid_values_and_product_order():
    assert parse_values("mp", "0.02:0.03:3") == pytest.approx([0.02, 0.025, 0.03])
    assert parse_values("mp", "0.02:0.03:3")[-1] == 0.03
    assert parse_values("sensor.velocity", "ideal,filtered") == ["ideal", "filtered"]
    assert parse_values("actuator.delay_periods", "0,2") == [0, 2]
    points = grid_points(parse_grid(["mp=1,2", "Dr=3,4,5"]))
    assert points[:4] == [{"mp": 1, "Dr": 3}, {"mp": 1, "Dr": 4}, {"mp": 1, "Dr": 5}, {"mp": 2, "Dr": 3}]
    assert len(points) == 6
    assert grid_points({}) == [{}]
    for bad in (["mp="], ["mp=1:2"], ["mp=1:2:0"], ["mp"], ["mp=1,,2"], ["mp=1", "mp=2"]):
        with pytest.raises(ConfigError):
            parse_grid(bad)


def test_sweep_file_matches_command_line(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(
        textwrap.dedent("""
        scenarios = ["qube/balance-v1"]
        controllers = ["lqr"]
        seeds = 2
        [grid]
        mp = "0.022,0.026"
        [set]
        duration = 1.0
        "success.final_window" = 0.5
    """)
    )
    definition = load_sweep_file(path)
    assert definition.seeds == (0, 1)
    episodes = build_episodes(definition)
    assert [e.seed for e in episodes] == [0, 1, 0, 1]
    assert {e.key for e in episodes if e.seed == 0} == {e.key for e in short_episodes()}
    (tmp_path / "bad.toml").write_text('scenarios = ["qube/balance-v1"]\ncontrollers = ["lqr"]\ncolour = 1\n')
    with pytest.raises(ConfigError, match="colour"):
        load_sweep_file(tmp_path / "bad.toml")


def test_bad_definitions_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="no selected controller declares"):
        build_episodes(SweepDefinition(("qube/balance-v1",), ("lqr",), parse_grid(["ctrl.no_such_option=1,2"])))
    with pytest.raises(ConfigError):
        build_episodes(SweepDefinition(("qube/balance-v1",), ("lqr",), parse_grid(["no_such_parameter=1,2"])))
    with pytest.raises(ConfigError, match="no episodes"):
        run_sweep([], tmp_path, executor="serial", progress=None)
    with pytest.raises(ConfigError, match="executor"):
        run_sweep(short_episodes(), tmp_path / "x", executor="threads", progress=None)


def test_perturbed_controller_laws():
    class Constant:
        def reset(self):
            pass

        def step(self, y, t):
            self.seen = np.array(y)
            return 1.0

    lagged = PerturbedController(Constant(), SignalPerturbation(actuator_response=0.5), seed=0, n_inputs=1)
    assert [lagged.step(np.zeros(4), 0.0) for _ in range(3)] == [0.5, 0.75, 0.875]
    lagged.reset()
    assert lagged.step(np.zeros(4), 0.0) == 0.5
    inner = Constant()
    noisy = PerturbedController(inner, SignalPerturbation(velocity_noise_std=0.1, voltage_noise_std=0.2), seed=7, n_inputs=1)
    first = [noisy.step(np.zeros(4), 0.0) for _ in range(50)]
    assert np.all(inner.seen[:2] == 0.0) and np.all(inner.seen[2:] != 0.0)
    assert 0.1 < np.std(first) < 0.3
    noisy.reset()
    assert [noisy.step(np.zeros(4), 0.0) for _ in range(50)] == first  # the same seed, the same noise
    with pytest.raises(ConfigError, match="actuator_response"):
        SignalPerturbation(actuator_response=3.0)


def test_perturbation_is_part_of_the_key():
    nominal = short_episodes()[0]
    import dataclasses

    lagged = dataclasses.replace(nominal, perturbation=SignalPerturbation(actuator_response=0.5))
    assert lagged.key != nominal.key and lagged.directory_name != nominal.directory_name


def test_process_pool_is_bit_identical_for_1_and_2_workers_and_resumes(tmp_path, serial_reference):
    episodes, serial_out, _ = serial_reference
    one = run_sweep(episodes, tmp_path / "one", executor="processes", workers=1, progress=None)
    two = run_sweep(episodes, tmp_path / "two", executor="processes", workers=2, progress=None)
    assert one.ran == two.ran == 2
    for e in episodes:
        reference = arrays(serial_out / e.directory_name)
        assert arrays(tmp_path / "one" / e.directory_name) == reference
        assert arrays(tmp_path / "two" / e.directory_name) == reference
    assert [r["key"] for r in one.episodes] == [r["key"] for r in two.episodes] == [e.key for e in episodes]
    assert [r["rms_tracked_error"] for r in one.episodes] == [r["rms_tracked_error"] for r in two.episodes]
    assert {r["worker"]["pid"] for r in two.episodes} != {os.getpid()}
    again = run_sweep(episodes, tmp_path / "two", executor="processes", workers=2, progress=None)
    assert (again.ran, again.resumed) == (0, 2)
    # A damaged result is not trusted: only that episode runs again.
    damaged = tmp_path / "two" / episodes[1].directory_name / "trajectory.npz"
    damaged.write_bytes(damaged.read_bytes()[:100])
    repaired = run_sweep(episodes, tmp_path / "two", executor="serial", progress=None)
    assert (repaired.ran, repaired.resumed) == (1, 1)
    assert arrays(damaged.parent) == arrays(serial_out / episodes[1].directory_name)
    table = json.loads((tmp_path / "two" / "sweep.json").read_text())
    assert [r["key"] for r in table["episodes"]] == [e.key for e in episodes]


def test_a_crashing_worker_is_recorded_and_the_sweep_goes_on(tmp_path, crasher_file):
    path = crasher_file(0.025)
    # prior.mp reaches the controller: one episode kills its worker, every time.
    episodes = build_episodes(SweepDefinition(("qube/balance-v1",), (f"{path}:make",), parse_grid(["prior.mp=0.022,0.026,0.024"]), settings=SHORT))
    result = run_sweep(episodes, tmp_path / "out", executor="processes", workers=2, progress=None)
    statuses = [r["status"] for r in result.episodes]
    assert statuses[1] == "worker_crash" and result.episodes[1]["success"] is False
    assert statuses[0] != "worker_crash" and statuses[2] != "worker_crash"
    assert (tmp_path / "out" / episodes[0].directory_name / "metrics.json").is_file()
    assert not (tmp_path / "out" / episodes[1].directory_name).exists()


@pytest.mark.parametrize("executor", ["dask", "ray"])
def test_a_crash_inside_a_chunk_on_a_cluster_blames_only_its_episode(tmp_path, crasher_file, executor, monkeypatch):
    """Dask and Ray get chunks of episodes: a chunk whose worker dies twice is split, each episode
    goes again alone, and only the one that kills its worker again is ``worker_crash``."""
    from furuta_bench.execution.sweeps.executors import chunks_of
    from furuta_bench.execution.sweeps.work import Task

    monkeypatch.chdir(tmp_path)  # Ray puts the driver's working directory on the workers' sys.path
    path = crasher_file(0.025)
    masses = ["0.021", "0.026", *(f"0.02{d}" for d in "2345"), *(f"0.0{v}" for v in ("201", "202", "203", "204", "205", "206"))]
    episodes = build_episodes(SweepDefinition(("qube/balance-v1",), (f"{path}:make",), parse_grid([f"prior.mp={','.join(masses)}"]), settings=SHORT))
    first = chunks_of([Task(i, e) for i, e in enumerate(episodes)], 1)[0]
    assert [t.index for t in first] == [0, 1, 2]  # the crashing episode shares its first chunk
    result = run_sweep(episodes, tmp_path / "out", executor=executor, workers=1, progress=None)
    statuses = [r["status"] for r in result.episodes]
    assert statuses[1] == "worker_crash" and result.episodes[1]["success"] is False
    assert "worker_crash" not in statuses[:1] + statuses[2:]
    assert all((tmp_path / "out" / e.directory_name / "metrics.json").is_file() for i, e in enumerate(episodes) if i != 1)


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"executor": "processes", "workers": 0}, "--workers"),
        ({"executor": "nosuch"}, "--executor"),
        ({"executor": "processes", "address": "127.0.0.1:1"}, "--address"),
    ],
)
def test_a_rejected_executor_setting_writes_nothing(tmp_path, settings, message):
    episodes = build_episodes(SweepDefinition(("qube/balance-v1",), ("lqr",), parse_grid(["mp=0.021"]), settings=SHORT))
    with pytest.raises(ConfigError, match=message):
        run_sweep(episodes, tmp_path / "out", progress=None, **settings)
    assert not (tmp_path / "out").exists()


def test_recordings_and_videos_on_a_flag_rerun_the_episodes_that_lack_them(tmp_path, rendering):
    """``--rerun`` / ``--video``: the workers write run.rrd and video.mp4 into the episode's folder; a
    folder done before without them runs again, one that has them is resumed."""
    av = pytest.importorskip("av")
    rr = pytest.importorskip("rerun")
    episodes = build_episodes(SweepDefinition(("qube/balance-v1",), ("lqr",), parse_grid(["mp=0.021"]), settings=SHORT))
    plain = run_sweep(episodes, tmp_path, executor="processes", workers=1, progress=None)
    assert plain.ran == 1 and not (tmp_path / episodes[0].directory_name / "video.mp4").exists()
    both = run_sweep(episodes, tmp_path, executor="processes", workers=1, rerun=True, video=True, progress=None)
    assert (both.ran, both.resumed) == (1, 0) and both.episodes[0]["output_errors"] == {}
    folder = tmp_path / episodes[0].directory_name
    with av.open(str(folder / "video.mp4")) as container:
        assert sum(1 for _ in container.decode(video=0)) > 10
    assert [store.recording_id for store in rr.chunk.RrdReader(str(folder / "run.rrd")).recordings()] == [episodes[0].directory_name]
    again = run_sweep(episodes, tmp_path, executor="processes", workers=1, rerun=True, video=True, progress=None)
    assert (again.ran, again.resumed) == (0, 1)  # the swapped-in folder verifies


def test_another_definition_is_refused(tmp_path, serial_reference):
    episodes, _, _ = serial_reference
    run_sweep(episodes[:1], tmp_path, executor="serial", progress=None)
    with pytest.raises(ConfigError, match="another sweep"):
        run_sweep(episodes, tmp_path, executor="serial", progress=None)


KILLED_SWEEP = """
import pathlib, sys
from furuta_bench.execution.sweeps import SweepDefinition, build_episodes, parse_grid, run_sweep
episodes = build_episodes(SweepDefinition(("qube/balance-v1",), ("lqr",), parse_grid(["mp=0.021,0.023,0.025,0.027"]),
                                          settings={"duration": 1.0, "success.final_window": 0.5}))
run_sweep(episodes, pathlib.Path(sys.argv[1]), executor="serial", progress=None)
"""


def test_a_killed_sweep_resumes_without_running_finished_episodes(tmp_path):
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-P", "-c", KILLED_SWEEP, str(out)])
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and process.poll() is None:
            # a committed episode folder (a staging folder, hidden, holds metrics.json before its manifest and the swap)
            if out.is_dir() and any((d / "metrics.json").is_file() for d in out.iterdir() if d.is_dir() and not d.name.startswith(".")):
                break
            time.sleep(0.05)
        os.kill(process.pid, signal.SIGKILL)
    finally:
        process.wait()
    finished = {d.name for d in out.iterdir() if d.is_dir() and not d.name.startswith(".") and (d / "metrics.json").is_file()}
    assert finished, "the sweep was killed before any episode finished"
    episodes = build_episodes(SweepDefinition(("qube/balance-v1",), ("lqr",), parse_grid(["mp=0.021,0.023,0.025,0.027"]), settings=SHORT))
    result = run_sweep(episodes, out, executor="serial", progress=None)
    assert result.resumed >= len(finished) and result.ran == 4 - result.resumed
    assert not [p for p in out.iterdir() if p.name.startswith(".")]
    assert all(r["status"] == "completed" for r in result.episodes)


UNGUARDED_SCRIPT = """
import pathlib, sys
from furuta_bench.execution.sweeps import SweepDefinition, build_episodes, parse_grid, run_sweep
episodes = build_episodes(SweepDefinition(("qube/balance-v1",), ("lqr",), parse_grid(["mp=0.021,0.023"]),
                                          settings={"duration": 1.0, "success.final_window": 0.5}))
run_sweep(episodes, pathlib.Path(sys.argv[1]), executor="processes", workers=2, progress=None)
"""


def test_a_script_without_a_main_guard_gets_the_reason_not_a_worker_crash_per_episode(tmp_path):
    """spawn re-imports the main module in each worker; a script that sweeps at its top level makes
    every worker die at start-up. The client says why once, instead of retrying episode after episode."""
    from furuta_bench.execution.sweeps.executors import START_UP_FAILURE

    script = tmp_path / "unguarded.py"
    script.write_text(UNGUARDED_SCRIPT, encoding="utf-8")
    done = subprocess.run([sys.executable, "-P", str(script), str(tmp_path / "out")], capture_output=True, text=True, timeout=300)
    assert done.returncode != 0
    assert START_UP_FAILURE in done.stderr
    assert "bootstrapping phase" not in done.stderr  # no traceback from multiprocessing's own check in the workers
    assert done.stderr.count("Traceback") == 1  # the client's ConfigError only


def test_an_unreachable_address_fails_fast():
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    started = time.monotonic()
    with pytest.raises(ConfigError, match="no dask cluster answers"):
        check_address(f"tcp://127.0.0.1:{port}", "dask")
    with pytest.raises(ConfigError, match="HOST:PORT"):
        check_address("nonsense", "ray")
    assert time.monotonic() - started < 10


def test_dask_local_cluster_gives_the_serial_results(tmp_path, serial_reference):
    episodes, serial_out, _ = serial_reference
    result = run_sweep(episodes, tmp_path, executor="dask", workers=2, progress=None)
    assert result.ran == 2 and [r["status"] for r in result.episodes] == ["completed", "completed"]
    assert {r["worker"]["pid"] for r in result.episodes} != {os.getpid()}
    assert {r["worker"]["numeric_environment"]["id"] for r in result.episodes} == {numeric_env.expected_for_workers()["id"]}
    assert all(r["numeric_environment"]["pinned"] for r in result.episodes) or not numeric_env.expected_for_workers()["pinned"]
    for e in episodes:
        assert arrays(tmp_path / e.directory_name) == arrays(serial_out / e.directory_name)


def test_local_ray_gives_the_serial_results(tmp_path, serial_reference, monkeypatch):
    monkeypatch.chdir(tmp_path)  # Ray puts the driver's working directory on the workers' sys.path: not the source tree
    episodes, serial_out, _ = serial_reference
    result = run_sweep(episodes, tmp_path, executor="ray", workers=2, progress=None)
    assert result.ran == 2 and [r["status"] for r in result.episodes] == ["completed", "completed"]
    assert {r["worker"]["pid"] for r in result.episodes} != {os.getpid()}
    assert {r["worker"]["numeric_environment"]["id"] for r in result.episodes} == {numeric_env.expected_for_workers()["id"]}
    for e in episodes:
        assert arrays(tmp_path / e.directory_name) == arrays(serial_out / e.directory_name)


def test_the_sweep_command_runs_a_grid_and_refuses_files_on_a_remote_cluster(tmp_path, capsys):
    import argparse

    from furuta_bench.commands import sweep as command

    parser = command.build_parser(argparse.ArgumentParser())
    args = parser.parse_args(
        [
            "--plant",
            "qube",
            "--scenario",
            "balance-v1",
            "--controller",
            "lqr",
            "--grid",
            "mp=0.022:0.026:2",
            "--set",
            "duration=1",
            "--set",
            "success.final_window=0.5",
            "--executor",
            "serial",
            "--out",
            str(tmp_path / "out"),
        ]
    )
    assert command.command(args) == 0
    assert "2 episodes (2 run, 0 resumed)" in capsys.readouterr().out
    assert [e["settings"]["mp"] for e in json.loads((tmp_path / "out" / "sweep.json").read_text())["episodes"]] == [0.022, 0.026]
    (tmp_path / "mine.py").write_text("def make(context):\n    raise RuntimeError\n")
    args = parser.parse_args(
        [
            "--plant",
            "qube",
            "--scenario",
            "balance-v1",
            "--controller",
            f"{tmp_path / 'mine.py'}:make",
            "--executor",
            "dask",
            "--address",
            "tcp://127.0.0.1:1",
            "--out",
            str(tmp_path / "remote"),
        ]
    )
    with pytest.raises(ConfigError, match="not shipped to a remote cluster"):
        command.command(args)
    assert not (tmp_path / "remote").exists()


def test_a_dask_wait_on_a_cluster_without_workers_ends_with_the_reason(monkeypatch):
    """The Dask crash test once waited forever when the local cluster lost its workers: every wait is bounded."""
    from distributed import Client

    from furuta_bench.execution.sweeps import executors

    monkeypatch.setattr(executors, "DASK_STALL_S", 3.0)
    with executors.local_dask_cluster(1) as cluster, Client(cluster) as client:
        assert client.submit(sum, [1, 2], pure=False).result(timeout=60) == 3
        cluster.scale(0)
        deadline = time.monotonic() + 60
        while client.scheduler_info(n_workers=-1)["workers"] and time.monotonic() < deadline:
            time.sleep(0.2)
        future = client.submit(sum, [3, 4], pure=False)
        started = time.monotonic()
        with pytest.raises(ConfigError, match="no worker left in the cluster for 3 s while waiting for the test's task"):
            executors._bounded_wait(client, [future], "the test's task")
        assert time.monotonic() - started < 30


def test_a_ray_wait_without_a_live_node_ends_with_the_reason(tmp_path, monkeypatch):
    """Ray's waits are bounded too. Losing the only node would end this test's own driver, so the node list is
    the one thing replaced here: a real local Ray, a real task that does not finish, no node reported alive."""
    import ray

    from furuta_bench.execution.sweeps import executors

    monkeypatch.chdir(tmp_path)
    executors.start_local_ray(1)
    try:
        pending = ray.remote(num_cpus=1)(lambda seconds: time.sleep(seconds)).remote(120)  # by value: no test module on the worker
        assert executors._ray_bounded_wait([ray.remote(num_cpus=0)(lambda x: -x).remote(2)], "a quick task") != []
        monkeypatch.setattr(executors, "RAY_STALL_S", 3.0)
        monkeypatch.setattr(ray, "nodes", lambda: [{"Alive": False, "Resources": {"CPU": 1.0}}])
        started = time.monotonic()
        with pytest.raises(ConfigError, match="no node with a CPU left in the cluster for 3 s while waiting for the sleeper"):
            executors._ray_bounded_wait([pending], "the sleeper")
        assert time.monotonic() - started < 30
        ray.cancel(pending, force=True)
    finally:
        ray.shutdown()
