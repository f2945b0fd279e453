"""MuJoCo's warnings reach Python logging; a blown-up simulation leaves no MUJOCO_LOG.TXT behind."""

import logging
import subprocess
import sys
import textwrap

import mujoco
import pytest

from furuta_bench.core.mujoco_log import LOGGER_NAME, route_mujoco_log_to_logging

TINY_MODEL = '<mujoco><worldbody><body><joint type="hinge"/><geom size="0.1" mass="1"/></body></worldbody></mujoco>'
BLOW_UP = textwrap.dedent(
    f"""
    import mujoco
    model = mujoco.MjModel.from_xml_string({TINY_MODEL!r})
    data = mujoco.MjData(model)
    data.qvel[:] = 1e300  # MuJoCo warns "Nan, Inf or huge value in QVEL" and resets the state
    mujoco.mj_step(model, data)
    assert data.warning[mujoco.mjtWarning.mjWARN_BADQVEL].number == 1
    """
)


def blow_up_tiny_model() -> None:
    """The same blow-up as BLOW_UP, in this process."""
    model = mujoco.MjModel.from_xml_string(TINY_MODEL)
    data = mujoco.MjData(model)
    data.qvel[:] = 1e300
    mujoco.mj_step(model, data)
    assert data.warning[mujoco.mjtWarning.mjWARN_BADQVEL].number == 1


@pytest.fixture
def restore_warning_handler():
    previous = mujoco.get_mju_user_warning()
    yield
    mujoco.set_mju_user_warning(previous)


def test_without_a_handler_mujoco_writes_its_log_into_the_working_directory(tmp_path):
    # The control: the blow-up below really does make MuJoCo write MUJOCO_LOG.TXT.
    subprocess.run([sys.executable, "-c", BLOW_UP], cwd=tmp_path, check=True, capture_output=True, timeout=120)
    assert "QVEL" in (tmp_path / "MUJOCO_LOG.TXT").read_text()


def test_a_blown_up_simulation_logs_to_python_logging_and_writes_no_file(tmp_path, monkeypatch, caplog, restore_warning_handler):
    monkeypatch.chdir(tmp_path)
    assert route_mujoco_log_to_logging() is True
    with caplog.at_level(logging.WARNING, logger=LOGGER_NAME):
        blow_up_tiny_model()
    assert list(tmp_path.iterdir()) == []
    assert [r.name for r in caplog.records] == [LOGGER_NAME]
    assert caplog.records[0].getMessage().startswith("MuJoCo: Nan, Inf or huge value in QVEL at DOF 0")


def test_a_fresh_process_that_routes_the_log_writes_no_file(tmp_path):
    script = "from furuta_bench.core.mujoco_log import route_mujoco_log_to_logging\nroute_mujoco_log_to_logging()\n" + BLOW_UP
    result = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, check=False, timeout=120)
    assert result.returncode == 0, result.stderr
    assert list(tmp_path.iterdir()) == []
    assert "MuJoCo: Nan, Inf or huge value in QVEL" in result.stderr  # logging's last-resort handler


def test_routing_is_idempotent_and_keeps_a_handler_someone_else_installed(restore_warning_handler):
    mujoco.set_mju_user_warning(None)
    assert route_mujoco_log_to_logging() is True
    ours = mujoco.get_mju_user_warning()
    assert route_mujoco_log_to_logging() is True and mujoco.get_mju_user_warning() is ours

    def theirs(message):
        pass

    mujoco.set_mju_user_warning(theirs)
    assert route_mujoco_log_to_logging() is False
    assert mujoco.get_mju_user_warning() is theirs
