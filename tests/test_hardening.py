"""Issue 16: never lose a result, never score a non-result, never show a traceback.

Each test reproduces one finding of the fault battery and asserts the fixed behaviour.
"""

import io
import json
import os
import pathlib
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import furuta_bench as fb
from furuta_bench.commands.cli import main
from furuta_bench.core.errors import ConfigError
from furuta_bench.core.interrupts import watch_sigint
from furuta_bench.execution.results import SCHEMA_VERSION
from furuta_bench.execution.suite import run_suite
from furuta_bench.sim.metrics import episode_metrics
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import get_scenario, load_scenario_file

SHORT = ["--set", "duration=0.3"]


def _folders(out: pathlib.Path) -> list[pathlib.Path]:
    return sorted(p for p in out.iterdir() if p.is_dir())


def _run(out, *extra, controller="lqr", scenario="balance-v1"):
    return main(["run", "--plant", "qube", "--controller", controller, "--scenario", scenario, "--out", str(out), *SHORT, *extra])


# --- results are never lost or mixed -------------------------------------------------------------
def test_true_and_prior_overrides_go_to_two_folders_with_a_schema_version(tmp_path, capsys):
    assert _run(tmp_path, "--set", "mp=0.0264") in (0, 1)
    assert _run(tmp_path, "--set", "prior.mp=0.0264") in (0, 1)
    folders = _folders(tmp_path)
    assert len(folders) == 2 and all(f.name.startswith("qube__balance-v1__lqr__seed0__") for f in folders)
    for folder in folders:
        metrics = json.loads((folder / "metrics.json").read_text())
        assert metrics["schema_version"] == SCHEMA_VERSION
        assert json.loads((folder / "trajectory.json").read_text())["schema_version"] == SCHEMA_VERSION


def test_a_rejected_command_changes_nothing(tmp_path, capsys):
    assert _run(tmp_path) in (0, 1)
    before = {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*")}
    for bad in (["--set", "ctrl.r=0"], ["--set", "ctrl.no_such_option=1"], ["--set", "duration=1e308"]):
        assert _run(tmp_path, *bad) == 2
    assert {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*")} == before
    fresh = tmp_path / "never"
    assert (
        main(
            ["run", "--plant", "qube", "--controller", "lqr", "--scenario", "balance-v1", "--out", str(fresh), "--set", "actuator.delay_periods=1e9"]
        )
        == 2
    )
    assert not fresh.exists()
    assert "Traceback" not in capsys.readouterr().err


def test_suite_tables_cover_the_whole_folder(tmp_path, capsys):
    run_suite([("qube/balance-v1", "lqr")], tmp_path, settings={"duration": 0.3}, rerun=False, videos="none", progress=None)
    run_suite([("srv02/balance-v1", "lqr")], tmp_path, settings={"duration": 0.3}, rerun=False, videos="none", progress=None)
    episodes = json.loads((tmp_path / "suite.json").read_text())["episodes"]
    assert {e["scenario"] for e in episodes} == {"qube/balance-v1", "srv02/balance-v1"}
    assert (tmp_path / "suite.md").read_text().count("| lqr |") == 2


def test_the_outputs_of_one_folder_come_from_one_run(tmp_path, capsys):
    assert _run(tmp_path, "--rerun") in (0, 1)
    (folder,) = _folders(tmp_path)
    assert (folder / "run.rrd").is_file()
    assert _run(tmp_path) in (0, 1)  # the same run again, without a recording
    (again,) = _folders(tmp_path)
    assert again == folder and not (folder / "run.rrd").exists()
    assert "rerun" not in json.loads((folder / "metrics.json").read_text())["outputs"]


def test_resume_verifies_the_files_and_cleans_up_after_a_killed_run(tmp_path):
    kwargs = dict(settings={"duration": 0.3}, rerun=False, videos="none", progress=None)
    (first,) = run_suite([("qube/balance-v1", "lqr")], tmp_path, **kwargs)
    folder = pathlib.Path(first["output_dir"])
    (folder / ".trajectory.npz.abc123.tmp").write_bytes(b"half")
    (tmp_path / ".staging-something.123").mkdir()
    (resumed,) = run_suite([("qube/balance-v1", "lqr")], tmp_path, **kwargs)
    assert resumed["wall_time_s"] == first["wall_time_s"]  # not run again
    assert not (folder / ".trajectory.npz.abc123.tmp").exists() and not (tmp_path / ".staging-something.123").exists()
    with open(folder / "trajectory.npz", "r+b") as handle:  # truncate it
        handle.truncate(100)
    (rerun,) = run_suite([("qube/balance-v1", "lqr")], tmp_path, **kwargs)
    assert rerun["wall_time_s"] != first["wall_time_s"]
    (folder / "plot.png").unlink()
    (again,) = run_suite([("qube/balance-v1", "lqr")], tmp_path, **kwargs)
    assert again["wall_time_s"] != rerun["wall_time_s"] and (folder / "plot.png").is_file()


# --- a non-result never scores -------------------------------------------------------------------
@pytest.mark.parametrize("setting", ["duration=2", "success.upright_by=100"])
def test_a_criterion_that_cannot_be_evaluated_is_a_failure(tmp_path, capsys, setting):
    code = main(["run", "--plant", "srv02", "--controller", "zero", "--scenario", "swingup-v1", "--set", setting, "--out", str(tmp_path)])
    assert code == 1
    assert "cannot be met" in capsys.readouterr().out


class _Slow:
    def __init__(self, context):
        self.period = context.control_period

    def reset(self):
        pass

    def step(self, y, t):
        time.sleep(1.6 * self.period)
        return 1.0


def test_deadline_misses_make_the_real_time_verdict_fail_and_hold_mode_delays_the_command():
    scenario = get_scenario("qube/balance-v1").with_settings({"duration": 0.1})
    ideal = run(scenario, _Slow)
    metrics = episode_metrics(ideal, scenario)
    assert metrics["deadline_misses_after_warmup"] >= 8 and metrics["realtime_success"] is False
    assert np.all(ideal.u_applied == 1.0)  # ideal: compute time never reaches the plant
    held = run(scenario.with_settings({"deadline": "hold"}), _Slow)
    assert held.u_applied[0] == 0.0 and held.u_applied[1] == 1.0  # the late command acts one period later
    assert np.isnan(held.compute_time).sum() >= 4  # the busy controller is not called every tick


# --- faults are contained --------------------------------------------------------------------------
class _RaisesInStep:
    def __init__(self, context, error):
        self.error = error

    def reset(self):
        pass

    def step(self, y, t):
        raise self.error


class _RaisesInReset:
    def __init__(self, context):
        pass

    def reset(self):
        raise RuntimeError("reset broke")

    def step(self, y, t):
        return 0.0


class _Returns:
    def __init__(self, context, value):
        self.value = value

    def reset(self):
        pass

    def step(self, y, t):
        return self.value


@pytest.mark.parametrize(
    "factory",
    [
        lambda c: _RaisesInStep(c, SystemExit(3)),
        lambda c: _RaisesInStep(c, KeyboardInterrupt()),
        _RaisesInReset,
        lambda c: (_ for _ in ()).throw(ValueError("factory broke")),
        lambda c: _Returns(c, "7.5"),
        lambda c: _Returns(c, True),
        lambda c: _Returns(c, [1.0]),
        lambda c: _Returns(c, 10**400),
    ],
    ids=["SystemExit", "KeyboardInterrupt", "reset", "factory", "string", "bool", "list", "int beyond float"],
)
def test_every_controller_failure_is_a_recorded_fault(factory):
    scenario = get_scenario("qube/balance-v1").with_settings({"duration": 0.2})
    with watch_sigint():
        trajectory = run(scenario, factory)
    assert trajectory.status == "controller_fault"
    assert trajectory.events[0].kind == "controller_fault"
    assert np.all(trajectory.u_applied == 0.0)


def test_a_real_ctrl_c_stops_the_suite_cleanly_and_it_resumes(tmp_path):
    script = textwrap.dedent(
        f"""
        import pathlib, sys
        from furuta_bench.commands.cli import main
        sys.exit(main(["suite", "--plant", "qube", "--controller", "lqr", "--controller", "pid", "--scenario", "balance-v1",
                       "--scenario", "step-v1", "--scenario", "square-v1", "--no-rerun", "--videos", "none",
                       "--out", {str(tmp_path)!r}]))
        """
    )
    process = subprocess.Popen([sys.executable, "-P", "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not any(p.name.startswith("qube__") for p in tmp_path.iterdir()):
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    assert "run the same command again to resume" in err.lower() and "Traceback" not in err
    suite = json.loads((tmp_path / "suite.json").read_text())
    assert 1 <= len(suite["episodes"]) < 6


# --- bad input: one line, exit 2 ------------------------------------------------------------------
@pytest.mark.parametrize(
    "setting",
    [
        "duration=1e308",
        "control_period=1e308",
        "duration=1e300",
        "duration=1e6",
        "actuator.delay_periods=1e9",
        "actuator.delay_periods=1e300",
        "ctrl.q_theta=abc",
        "simulator=odeint",
        "deadline=soon",
        "sensor.nope=1",
        "bogus.section=1",
    ],
)
def test_bad_settings_are_one_line_and_exit_2(tmp_path, capsys, setting):
    assert _run(tmp_path, "--set", setting) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("furuta-bench: error:") and "\n" not in err


def test_a_non_utf8_scenario_file_and_a_disturbance_without_duration_are_clear_errors(tmp_path):
    bad = tmp_path / "latin1.toml"
    bad.write_bytes('plant = "qube"\n[x]\ndescription = "caf\xe9"\n'.encode("latin-1"))
    with pytest.raises(ConfigError, match="not UTF-8"):
        load_scenario_file(bad)
    no_duration = tmp_path / "d.toml"
    no_duration.write_text(
        'plant = "qube"\n[x]\nduration = 1.0\ncontrol_period = 0.01\ninitial_state = {}\n'
        '[[x.disturbances]]\nkind = "arm_torque"\ntime = 0.1\nmagnitude = 0.1\n'
    )
    with pytest.raises(ConfigError, match=r"disturbances\[0\]\.duration: missing"):
        load_scenario_file(no_duration)


def test_run_refuses_two_controllers(tmp_path, capsys):
    assert main(["run", "--plant", "qube", "--controller", "lqr", "--controller", "mpc", "--scenario", "balance-v1", "--out", str(tmp_path)]) == 2
    assert "run takes one controller" in capsys.readouterr().err
    assert not tmp_path.exists() or not any(tmp_path.iterdir())


# --- what a new user needs ---------------------------------------------------------------------------
OWN_CONTROLLER = '''
"""A state-feedback controller in a file of your own: u = -K y, clipped to the amplifier."""


class StateFeedback:
    def __init__(self, context):
        self.limit = context.voltage_limit

    def reset(self):
        pass

    def step(self, y, t):
        theta, alpha, dtheta, dalpha = y
        u = 2.0 * theta - 35.0 * alpha + 1.5 * dtheta - 3.0 * dalpha
        return max(-self.limit, min(self.limit, u))


def make_controller(context):
    return StateFeedback(context)
'''


def test_a_controller_from_a_file_runs_in_run_and_suite(tmp_path, capsys):
    path = tmp_path / "my_pd.py"
    path.write_text(OWN_CONTROLLER)
    spec = f"{path}:make_controller"
    assert main(["run", "--plant", "qube", "--controller", spec, "--scenario", "balance-v1", "--out", str(tmp_path / "r"), *SHORT]) in (0, 1)
    assert main(["suite", "--controller", spec, "--scenario", "qube/balance-v1", "--no-rerun", "--videos", "none", "--out", str(tmp_path / "s")]) == 0
    (episode,) = json.loads((tmp_path / "s" / "suite.json").read_text())["episodes"]
    assert episode["controller"] == spec and episode["success"]  # the README's example balances
    assert (
        main(["run", "--plant", "qube", "--controller", f"{tmp_path}/missing.py:make", "--scenario", "balance-v1", "--out", str(tmp_path / "x")]) == 2
    )


def test_suite_ctrl_options_go_to_the_controllers_that_declare_them(tmp_path, capsys):
    kwargs = dict(rerun=False, videos="none", progress=None)
    results = run_suite([("qube/balance-v1", "lqr"), ("qube/balance-v1", "zero")], tmp_path, settings={"duration": 0.3, "ctrl.r": 2.0}, **kwargs)
    assert results[0]["controller_options"] == {"r": 2.0} and results[1]["controller_options"] == {}
    with pytest.raises(ConfigError, match="no selected controller declares"):
        run_suite([("qube/balance-v1", "zero")], tmp_path, settings={"ctrl.r": 2.0}, **kwargs)


def test_the_python_api_is_at_the_package_root(tmp_path):
    scenario = fb.get_scenario("qube/step-v1").with_settings({"duration": 0.5})
    trajectory = fb.run(scenario, fb.load_controller("lqr"), seed=0, controller_name="lqr")
    metrics = fb.episode_metrics(trajectory, scenario)
    assert metrics["status"] == "completed"
    trajectory.save(tmp_path / "not" / "yet" / "there")
    assert fb.Trajectory.load(tmp_path / "not" / "yet" / "there").status == fb.Status.COMPLETED
    for name in fb.__all__:
        assert getattr(fb, name) is not None and (getattr(fb, name).__doc__ or name.isupper() or name.startswith("_"))


def test_import_furuta_bench_stays_light():
    code = "import sys, furuta_bench; print('mujoco' in sys.modules, 'furuta_controllers' in sys.modules, 'rerun' in sys.modules)"
    out = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, check=True, env={**os.environ}).stdout
    assert out.split() == ["False", "False", "False"]


def test_a_controller_exception_is_shown_with_the_episode_and_its_traceback_kept(tmp_path, capsys):
    """The console names the exception (its last line) with the episode; trajectory.json keeps the traceback."""
    from furuta_bench.commands.cli import main

    path = tmp_path / "boom.py"
    path.write_text(
        "from furuta_bench.interfaces import controller\n"
        "@controller('boom')\n"
        "class Boom:\n"
        "    '''Raises on its 5th step.'''\n"
        "    def __init__(self, context):\n"
        "        self.k = 0\n"
        "    def reset(self):\n"
        "        self.k = 0\n"
        "    def step(self, y, t):\n"
        "        self.k += 1\n"
        "        if self.k == 5:\n"
        "            raise ZeroDivisionError('the gain table ran out')\n"
        "        return 0.0\n"
    )
    out = tmp_path / "out"
    assert (
        main(["run", "--plant", "qube", "--scenario", "balance-v1", "--controller", f"{path}:boom", "--set", "duration=0.2", "--out", str(out)]) == 1
    )
    printed = capsys.readouterr().out
    assert "controller_fault at t = 0.04 s: step() raised ZeroDivisionError: the gain table ran out" in printed
    (folder,) = out.iterdir()
    kept = json.loads((folder / "trajectory.json").read_text())["metadata"]["controller_traceback"]
    assert kept.startswith("Traceback") and "boom.py" in kept and kept.rstrip().endswith("ZeroDivisionError: the gain table ran out")
    from furuta_bench.execution.suite import run_suite

    progress = io.StringIO()
    pairs = (("qube/balance-v1", f"{path}:boom"),)
    run_suite(pairs, tmp_path / "s", settings={"duration": 0.2}, rerun=False, videos="none", progress=progress)
    assert "failed (controller_fault at t = 0.04 s: step() raised ZeroDivisionError: the gain table ran out)" in progress.getvalue()
