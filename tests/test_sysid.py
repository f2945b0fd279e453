"""System identification (seed 002 Algorithm 1): exact on noise-free data, bounded on the plant."""

import json

import numpy as np
import pytest

from furuta_bench.commands.cli import main
from furuta_bench.core.errors import ConfigError
from furuta_bench.devices.furuta.dynamics import HANGING, UPRIGHT, FurutaDynamics, discretize_zoh
from furuta_bench.devices.furuta.params import params_for
from furuta_bench.studies.identification import STAGES, IdentificationSettings, identification_study
from furuta_controllers.sysid.identify import StructuredIdentifier, vaf
from furuta_controllers.sysid.structured import flip_to_upright


def linear_data(plant: str, n: int = 3000, seed: int = 0):
    A, B = FurutaDynamics(params_for(plant)).linearize(HANGING)
    A_d, B_d = discretize_zoh(A, B, 0.01)
    u = np.where(np.random.default_rng(seed).standard_normal(n) >= 0, 1.0, -1.0)
    x, y = np.zeros(4), np.empty((n, 2))
    for k in range(n):
        y[k] = x[:2]
        x = A_d @ x + B_d[:, 0] * u[k]
    return u, y


@pytest.mark.parametrize("plant", ["qube", "srv02"])
def test_noise_free_data_recover_the_true_linear_model(plant):
    u, y = linear_data(plant)
    model = StructuredIdentifier(0.01).fit(u, y)
    assert isinstance(model, StructuredIdentifier)
    dynamics = FurutaDynamics(params_for(plant))
    for identified, (A, B) in ((model.A_hanging_, dynamics.linearize(HANGING)), (model.A_upright_, dynamics.linearize(UPRIGHT))):
        poles, true = np.sort_complex(np.linalg.eigvals(identified)), np.sort_complex(np.linalg.eigvals(A))
        assert np.all(np.abs(poles - true) <= 0.01 * np.maximum(np.abs(true), 1e-3))
        np.testing.assert_allclose(identified, A, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(model.B_upright_, dynamics.linearize(UPRIGHT)[1], rtol=1e-6)


@pytest.mark.parametrize("plant", ["qube", "srv02"])
def test_flip_rule_turns_the_hanging_linearisation_into_the_upright_one(plant):
    dynamics = FurutaDynamics(params_for(plant).replace({"K_cable": 2e-3}))
    A, B = flip_to_upright(*dynamics.linearize(HANGING))
    A_u, B_u = dynamics.linearize(UPRIGHT)
    np.testing.assert_allclose(A, A_u, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(B, B_u, rtol=1e-12, atol=1e-12)


def test_identification_on_the_mujoco_plant_with_encoders_stays_within_bounds():
    messages = []
    report = identification_study("qube", IdentificationSettings(compare_prediction_error=False), progress=messages.append)
    # one line per stage, in order, then the total (the prediction-error comparison is off here)
    expected = [stage for stage in STAGES if stage != "prediction-error comparison"]
    assert [m.split(": ")[1] for m in messages[:-1]] == expected, messages
    assert all(m.startswith("identify qube: ") for m in messages)
    assert messages[-1].startswith("identify qube: done in ")
    assert report["validation"]["square_8_rad_s"]["vaf_percent_prediction_error_model"] is None
    truth = report["ground_truth"]
    assert truth["upright_poles"]["max_rel_error"] < 0.05  # measured 2.8 %
    assert truth["hanging_poles"]["max_rel_error"] < 0.05
    assert truth["upright_B"]["max_rel_entry_error"] < 0.05
    for name, v in report["validation"].items():
        assert min(v["vaf_percent"]) > 95.0, name
    for name, m in report["closed_loop"].items():
        assert m["success"], name
    assert abs(report["dead_zone"]["estimated_dead_zone_V"] - report["dead_zone"]["true_dead_zone_V"]) <= 0.03
    grey = report["grey_box"]
    for name in ("Dr", "K_cable"):
        assert abs(grey["fitted"][name] - grey["true"][name]) < 0.05 * grey["true"][name], name
    assert abs(grey["arm_damping_fitted"] - grey["arm_damping_true"]) < 0.05 * grey["arm_damping_true"]


def test_bad_data_get_clear_errors():
    u, y = linear_data("qube", n=3000)
    with pytest.raises(ConfigError, match="too short"):
        StructuredIdentifier(0.01).fit(u[:100], y[:100])
    with pytest.raises(ConfigError, match="the input is constant"):
        StructuredIdentifier(0.01).fit(np.ones_like(u), y)
    y_bad = y.copy()
    y_bad[1234, 1] = np.nan
    with pytest.raises(ConfigError, match="1 samples are NaN or infinite \\(first at index 1234\\)"):
        StructuredIdentifier(0.01).fit(u, y_bad)
    with pytest.raises(ConfigError, match="expected u \\(N,\\) and y \\(N, 2\\)"):
        StructuredIdentifier(0.01).fit(u, y[:, 0])


def test_vaf_of_a_perfect_and_a_useless_prediction():
    y = np.column_stack([np.sin(np.linspace(0, 10, 500)), np.cos(np.linspace(0, 7, 500))])
    assert np.allclose(vaf(y, y), 100.0)
    assert np.all(vaf(y, np.zeros_like(y) + y.mean(axis=0)) < 1e-9)


def test_the_study_refuses_a_plant_without_calibration_settings():
    with pytest.raises(ConfigError, match="plant 'no_such_plant' has no dead-zone calibration friction; expected one of qube, srv02"):
        identification_study("no_such_plant")


def test_cli_identify_refuses_an_amplitude_that_trips_the_arm(tmp_path, capsys):
    assert main(["identify", "--plant", "qube", "--amplitude", "6", "--out", str(tmp_path)]) == 2
    assert "lower the amplitude" in capsys.readouterr().err


def test_furuta_bench_identify_end_to_end(tmp_path, capsys):
    """The whole command on the SRV02 with a short experiment: report, model file and validation plot."""
    assert main(["identify", "--plant", "srv02", "--duration", "10", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("# Identification of the srv02 plant (seed 002 Algorithm 1)")
    model = json.loads((tmp_path / "identified_model.json").read_text())
    assert model["ground_truth"]["upright_poles"]["max_rel_error"] < 0.05  # a 10 s PRBS still finds the poles
    report = (tmp_path / "report.md").read_text()
    assert "## Identified model against the true plant's linearisation" in report and report.strip() in printed  # the file is what it printed
    assert (tmp_path / "validation.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
