"""The furuta-bench command: fidelity output files, and clear errors with exit code 2."""

import json
import subprocess
import sys

import pytest

from furuta_bench.commands.cli import main, parse_set_arguments
from furuta_bench.core.errors import ConfigError


@pytest.fixture(scope="module")
def fidelity_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("fidelity")
    code = main(["fidelity", "--plant", "srv02", "--out", str(out), "--set", "Dp=0.003"])
    return code, out


def test_fidelity_writes_json_and_recording(fidelity_run, capsys):
    code, out = fidelity_run
    assert code == 0
    report = json.loads((out / "fidelity.json").read_text())
    assert report["plant"] == "srv02" and report["params"]["Dp"] == 0.003
    assert report["targets"] == {
        "exact_free_swing_max_error_1s_below_1e-4_rad": True,
        "exact_linearization_within_1_percent": True,
    }
    assert len(report["episodes"]) == 6
    assert not list(out.glob(".*.tmp"))  # no temporary files left behind


def test_recording_reads_back_with_overlaid_models(fidelity_run):
    rr = pytest.importorskip("rerun")
    _, out = fidelity_run
    reader = rr.chunk.RrdReader(str(out / "fidelity.rrd"))
    assert [r.recording_id for r in reader.recordings()] == ["fidelity-srv02"]
    paths = {chunk.entity_path for chunk in reader.stream()}
    for model in ("mujoco", "exact", "workbook"):
        assert f"/chirp/alpha/{model}" in paths


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["fidelity", "--plant", "qube", "--set", "mass=1"], "unknown parameter 'mass'"),
        (["fidelity", "--plant", "qube", "--set", "mp"], "expected key=value"),
        (["fidelity", "--plant", "qube", "--set", "mp=heavy"], "FurutaParams.mp: expected a real number"),
        (["fidelity", "--plant", "qube", "--set", "Rm=0"], "FurutaParams.Rm: expected a real number in [0.01, 1000], got 0"),
        (["fidelity", "--plant", "qube", "--out", "/proc/no/such/dir"], "output directory"),
    ],
)
def test_bad_input_gives_one_line_and_exit_code_2(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not any(tmp_path.iterdir())  # a rejected command writes nothing (no default out/ folder)


def test_unknown_plant_exits_2():
    result = subprocess.run([sys.executable, "-P", "-m", "furuta_bench", "fidelity", "--plant", "furuta"], capture_output=True, text=True)
    assert result.returncode == 2 and "invalid choice: 'furuta'" in result.stderr


def test_parse_set_arguments():
    assert parse_set_arguments(["mp=0.026", " Dr = 1e-3"]) == {"mp": 0.026, "Dr": 0.001}
    with pytest.raises(ConfigError, match="given twice"):
        parse_set_arguments(["mp=1", "mp=2"])
