"""`furuta-bench reproduce` (issue 15): the paper models, the tolerance file, the verdict rules,
the JSON structure and a handful of numbers against the papers (a full run is `-m slow`)."""

from __future__ import annotations

import dataclasses
import json
import pathlib

import numpy as np
import pytest

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices import get_device
from furuta_bench.devices.furuta.dynamics import FurutaAnalyticModel, FurutaDynamics, discretize_zoh
from furuta_bench.devices.furuta.paper_models import (
    SEED001_PAPER,
    paper_model,
    seed001_model,
    seed001_printed_model,
    seed002_input_scale,
    seed002_upright_model,
)
from furuta_bench.execution.controller_specs import resolve_controller
from furuta_bench.sim.plant import AnalyticPlant
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import get_scenario
from furuta_bench.studies import reproduce as rp

REPO = pathlib.Path(__file__).resolve().parents[1]


# --- paper models ---------------------------------------------------------------------------------


def test_paper_variants_are_registered_after_exact_and_workbook():
    qube, srv02 = get_device("qube"), get_device("srv02")
    assert qube.analytic_variants[:2] == ("exact", "workbook")
    assert srv02.analytic_variants[:2] == ("exact", "workbook")
    assert {"seed001", "seed001_printed", "seed002"} <= set(qube.analytic_variants)
    assert "seed000" in srv02.analytic_variants and "seed000" not in qube.analytic_variants
    # exact / workbook are still the scenario-parameter models (bit-identical behaviour)
    assert isinstance(qube.analytic(qube.params, "exact"), FurutaAnalyticModel)
    with pytest.raises(ConfigError, match="seed000"):
        AnalyticPlant("qube", variant="seed000")


def test_seed001_eq4_is_the_workbook_model_linearised_with_the_paper_table():
    A, B = seed001_model()
    A_ref, B_ref = FurutaDynamics(SEED001_PAPER, "workbook").linearize()
    np.testing.assert_allclose(A, A_ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(B, B_ref, rtol=1e-12, atol=1e-12)


def test_seed001_printed_model_has_rows_3_and_4_swapped():
    A, B = seed001_model()
    A_p, B_p = seed001_printed_model()
    np.testing.assert_array_equal(A_p[2], A[3])
    np.testing.assert_array_equal(A_p[3], A[2])
    np.testing.assert_array_equal(B_p[2:], B[[3, 2]])


def test_seed002_upright_model_follows_the_sign_rules_and_the_papers_discrete_b():
    A, B = seed002_upright_model()
    assert A[2, 3] == -1.696 and A[3, 1] == 244.2 and A[3, 2] == -2.743 and B[3, 0] == 1938.0
    # The paper prints the first columns of its discrete controllability matrix: B_d = [0.0990 0.0959 19.61 19.09]
    _, B_d = discretize_zoh(A, B, 0.01)
    np.testing.assert_allclose(B_d.ravel(), [0.0990, 0.0959, 19.61, 19.09], rtol=0.01)
    assert 41.0 < seed002_input_scale() < 43.0


def test_linear_paper_variant_integrates_its_linear_model():
    plant = AnalyticPlant("qube", variant="seed002")
    x0 = np.array([0.0, 0.01, 0.0, 0.0])
    plant.reset(x0)
    plant.advance(np.array([0.0]), 100)
    A, _ = seed002_upright_model()
    import scipy.linalg

    np.testing.assert_allclose(plant.state(), scipy.linalg.expm(A * 0.1) @ x0, rtol=1e-8, atol=1e-12)
    assert isinstance(paper_model("seed001"), type(paper_model("seed000")))


# --- tolerances and verdicts ----------------------------------------------------------------------


def test_tolerance_file_is_well_formed():
    tolerances = rp.load_tolerances()
    assert len(tolerances) >= 20
    assert all(t["kind"] in rp.TOLERANCE_KINDS and t["reason"] for t in tolerances.values())
    assert {"000", "001", "002", "003"} <= {key.split(".")[0] for key in tolerances}
    assert set(rp.load_tolerances(rp.TOLERANCE_FILE)) <= set(tolerances)


def test_every_tolerance_says_when_it_was_set():
    """Recorded from git (audit: the tolerance files came with or after the numbers): none of today's was set before them."""
    tolerances = rp.load_tolerances()
    assert all(t["timing"] in rp.TOLERANCE_TIMINGS and t["set_in_commit"] for t in tolerances.values())
    assert all(t["values_known_in"] for t in tolerances.values() if t["timing"] == "after_values")
    assert not [key for key, t in tolerances.items() if t["timing"] == "before_code"]
    for key, t in tolerances.items():
        assert t["set_in_commit"] == ("4cffa57" if key.startswith(("003.nxt_", "004.")) else "6052e42"), key
    assert "set in 6052e42, after the values were known (11fd318" in rp.timing_text(tolerances["001.arm_settling_plain"])


def test_every_row_key_of_the_fast_builders_has_a_tolerance():
    """The keys the seeds' builders use (read from the source: running them is the slow test)."""
    import re

    source = pathlib.Path(rp.__file__).read_text()
    keys = set(re.findall(r'key="(\d{3}\.[a-z0-9_]+)"', source))
    keys |= {f"001.{signal}_settling_{case}" for signal in ("pendulum", "arm") for case in rp.SEED001_CASES}
    keys |= set(re.findall(r'\("(000\.case_b_[a-z_]+)"', source))
    assert keys == set(rp.load_tolerances(rp.TOLERANCE_FILE))  # none missing, none unused


BASE_TOLERANCE = '["x.y"]\nkind = "relative"\nvalue = 1\nreason = "r"\n'


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ('["x.y"]\nkind = "roughly"\nreason = "r"\n', "kind"),
        ('["x.y"]\nkind = "relative"\nvalue = -1\nreason = "r"\n', "value"),
        (BASE_TOLERANCE, "set_in_commit"),
        (BASE_TOLERANCE + 'set_in_commit = "6052e42"\ntiming = "early"\n', "timing"),
        (BASE_TOLERANCE + 'set_in_commit = "6052e42"\ntiming = "after_values"\n', "values_known_in"),
    ],
)
def test_a_bad_tolerance_file_is_a_config_error(tmp_path, text, field):
    path = tmp_path / "t.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=field):
        rp.load_tolerances(path)


@pytest.mark.parametrize(
    "kind, width, paper, value, expected",
    [
        ("relative", 0.25, 1.6, 1.9, True),
        ("relative", 0.25, 1.6, 0.26, False),
        ("absolute", 1.0, 20.0, 19.1, True),
        ("log10", 1.0, 2.82e13, 8.4e19, False),
        ("log10", 1.0, 2.82e13, 1.1e13, True),
        ("at_most", 0.0, 0.10, 0.12, False),
        ("at_most", 0.0, 0.10, 0.046, True),
        ("boolean", 0.0, True, False, False),
        ("relative", 0.25, 1.6, None, False),
    ],
)
def test_within(kind, width, paper, value, expected):
    assert rp.within({"kind": kind, "value": width}, paper, value) is expected


def _row(cited, paper_model=rp.NOT_RUN, experiments=()):
    return rp.Row(
        paper_id="001",
        key="001.pendulum_settling_plain",
        quantity="q",
        source="s",
        paper=rp.Column(1.6, "1.6 s"),
        paper_model=paper_model,
        mujoco_cited=rp.Column(cited, str(cited)),
        experiments=experiments,
    )


def _experiment(value, paper_states, diagnostic=False):
    return rp.Experiment(
        "band",
        "mujoco_cited",
        value,
        f"{value} s",
        diagnostic=diagnostic,
        changes="the settling band",
        paper_states=paper_states,
        citation="Table 1 (stated)" if paper_states else "Table 1: the band is not stated",
    )


def test_verdict_rules():
    tolerances = rp.load_tolerances()
    assert rp.judge(_row(1.5), tolerances).verdict == "reproduced_within_tolerance"
    judged = rp.judge(_row(0.26, experiments=(_experiment(1.55, False),)), tolerances)
    assert judged.verdict == "differs_explained" and judged.experiments[0].within_tolerance and judged.experiments[0].explains
    assert rp.judge(_row(0.26, rp.Column(0.3, "0.3 s")), tolerances).verdict == "not_reproducible_as_written"
    assert rp.judge(_row(0.26, rp.Column(None, "did not balance", True)), tolerances).verdict == "not_reproducible_as_written"
    assert rp.judge(_row(0.26, rp.Column(1.7, "1.7 s")), tolerances).verdict == "differs_unexplained"
    with pytest.raises(ConfigError, match="no entry"):
        rp.judge(rp.Row(paper_id="001", key="001.nothing", quantity="q", source="s", paper=rp.Column(1.0, "1")), tolerances)


def test_an_experiment_that_changes_a_stated_setting_never_explains():
    """Rule 2: within tolerance, a paper_states experiment is a diagnostic (whatever its flag) and the row stays unexplained."""
    tolerances = rp.load_tolerances()
    judged = rp.judge(_row(0.26, rp.Column(1.7, "1.7 s"), experiments=(_experiment(1.55, True),)), tolerances)
    (experiment,) = judged.experiments
    assert experiment.within_tolerance and experiment.diagnostic and not experiment.explains
    assert judged.verdict == "differs_unexplained"
    # ... and not_reproducible_as_written where the paper's own model misses too (rule 4)
    judged = rp.judge(_row(0.26, rp.Column(0.3, "0.3 s"), experiments=(_experiment(1.55, True),)), tolerances)
    assert judged.verdict == "not_reproducible_as_written"
    # a diagnostic that leaves the paper's settings alone does not explain either
    judged = rp.judge(_row(0.26, rp.Column(1.7, "1.7 s"), experiments=(_experiment(1.55, False, diagnostic=True),)), tolerances)
    assert judged.verdict == "differs_unexplained" and not judged.experiments[0].explains
    # an unstated setting that moves the number explains, even next to a stated one
    judged = rp.judge(_row(0.26, experiments=(_experiment(1.55, True), _experiment(1.5, False))), tolerances)
    assert judged.verdict == "differs_explained" and [e.explains for e in judged.experiments] == [False, True]
    text = rp.markdown([judged])
    assert "diagnostic: changes the settling band, which the paper states (Table 1 (stated)); within tolerance" in text
    assert "explains: moves into tolerance; changes the settling band, which the paper leaves open (Table 1: the band is not stated)" in text


@pytest.mark.parametrize("missing", ["changes", "paper_states", "citation"])
def test_a_row_with_an_undeclared_experiment_is_refused(missing):
    declared = _experiment(1.55, False)
    undeclared = dataclasses.replace(declared, **{missing: None if missing == "paper_states" else ""})
    with pytest.raises(ConfigError, match="declare what it changes"):
        rp.judge(_row(0.26, experiments=(declared, undeclared)), rp.load_tolerances())
    with pytest.raises(ConfigError, match="declare"):
        rp.judge(_row(0.26, experiments=(rp.Experiment("old style", "mujoco_cited", 1.55, "1.55 s"),)), rp.load_tolerances())


def test_the_committed_report_explains_no_row_through_a_stated_setting():
    """docs/reproduction.md (kept current by test_docs_current): every differs_explained row names an experiment that
    explains (changes what the paper leaves open); no experiment that changes what the paper states is marked as explaining."""
    text = (REPO / "docs" / "reproduction.md").read_text()
    assert "reproduction_tolerances.toml`, committed before the numbers" not in text and "were **not** committed before" in text
    assert "**The rule for explanations.**" in text
    sections = text.split("\n**")[1:]
    explained = [s for s in sections if s.split("\n", 1)[0].endswith("(differs_explained)")]
    assert explained
    for section in explained:
        lines = [line for line in section.splitlines() if line.startswith("- experiment")]
        assert any("(explains: moves into tolerance; changes " in line and "which the paper leaves open" in line for line in lines), section[:80]
    for line in text.splitlines():
        if line.startswith("- experiment") and "which the paper states" in line:
            assert "explains:" not in line.rsplit("(diagnostic:", 1)[-1], line


def test_row_has_exactly_the_issue_fields():
    row = rp.judge(_row(1.5), rp.load_tolerances()).as_dict()
    assert tuple(row) == rp.ROW_FIELDS
    assert row["verdict"] in rp.VERDICTS


# --- a handful of numbers against the papers, within the committed tolerances --------------------


def test_seed003_lqr_gain_reproduces_without_back_emf():
    tolerances = rp.load_tolerances()
    no_emf = rp._seed003_gain({"K_cable": 0.0, "J_hub": 0.0, "Dr": 0.0, "Dp": 0.0, "Jm": 0.0, "km": 1e-12})
    assert rp.within(tolerances["003.lqr_gain"], 0.0, rp._gain_error(no_emf))
    cited = rp._seed003_gain({})
    assert not rp.within(tolerances["003.lqr_gain"], 0.0, rp._gain_error(cited))


def test_seed000_case_b_condition_number_within_tolerance():
    result = rp._tvmpc(get_scenario("srv02/tvmpc-case-b-v1"), "b")
    assert result["completed"]
    assert rp.within(rp.load_tolerances()["000.case_b_condition"], 12.45, result["condition"]), result["condition"]
    assert rp.within(rp.load_tolerances()["000.case_b_rate_error"], 0.10, result["rate_error"])


def test_seed002_lqr_equals_mpc_and_its_paper_lqr_needs_the_input_scale():
    """Shortened to 3 s (the step is at 1 s) to keep the default run fast; the full run uses the scenarios' lengths."""
    exact = dataclasses.replace(get_scenario("qube/step-v1"), duration=3.0).with_settings(
        {"sensor.arm_counts": 0, "sensor.pendulum_counts": 0, "sensor.velocity": "ideal"}
    )
    mpc = run(exact, resolve_controller("mpc").factory, 0, controller_options={"preview": False})
    lqr = run(exact, resolve_controller("lqr").factory, 0)
    assert rp.within(rp.load_tolerances()["002.lqr_equals_mpc"], 0.0, float(np.abs(mpc.x - lqr.x).max()))
    balance = dataclasses.replace(get_scenario("qube/balance-v1"), duration=3.0).with_settings(
        {"sensor.velocity": "ideal", "sensor.arm_counts": 0, "sensor.pendulum_counts": 0}
    )
    assert not rp._balanced(run(balance, rp._seed002_factory(1.0), 0))
    assert rp._balanced(run(balance, rp._seed002_factory(seed002_input_scale()), 0))


def test_seed002_feedforward_gain_is_not_the_papers():
    """G from Table III with the paper's Q, R is -2.39, not 0.242 (audit: |G| = 2.39)."""
    _, G = rp.seed002_lqr_design()
    assert abs(abs(G) - 2.386) < 0.01
    assert not rp.within(rp.load_tolerances()["002.feedforward_gain"], 0.242, abs(G))


# --- the command ----------------------------------------------------------------------------------


def test_bad_input_exits_2(tmp_path, capsys):
    assert rp.main(["--paper", "007", "--out", str(tmp_path)]) == 2
    assert "--paper" in capsys.readouterr().err
    assert rp.main(["--seed", "-1", "--out", str(tmp_path)]) == 2


def _module_missing(seed):
    raise ModuleNotFoundError("No module named 'furuta_bench.studies.reproduce_seed004'", name="furuta_bench.studies.reproduce_seed004")


def test_hooked_papers_without_their_module_are_not_attempted(tmp_path, monkeypatch):
    module_name, _, what = rp.HOOKS["004"]
    monkeypatch.setitem(rp.HOOKS, "004", (module_name, _module_missing, what))  # as before the module existed (its rows take ~2 min)
    assert rp.main(["--paper", "004", "--out", str(tmp_path), "--no-plot"]) == 0
    rows = json.loads((tmp_path / "reproduce.json").read_text())["rows"]
    assert rows and all(tuple(r) == rp.ROW_FIELDS for r in rows)
    assert [r["verdict"] for r in rows] == ["not_attempted"]
    assert "not importable" in rows[0]["differences"][0]
    assert (tmp_path / "reproduce.md").read_text().startswith("# Reproducing the seed papers")


@pytest.mark.slow
def test_full_run_is_the_committed_report(tmp_path):
    markdown = tmp_path / "reproduction.md"
    assert rp.main(["--out", str(tmp_path), "--markdown", str(markdown)]) == 0
    rows = json.loads((tmp_path / "reproduce.json").read_text())["rows"]
    assert {r["paper_id"] for r in rows} == set(rp.PAPERS)
    for row in rows:
        assert tuple(row) == rp.ROW_FIELDS and row["verdict"] in rp.VERDICTS
        if row["verdict"] == "differs_explained":
            assert any(e["explains"] and e["within_tolerance"] and not e["paper_states"] for e in row["experiments"]), row["quantity"]
        for e in row["experiments"]:
            assert e["changes"] and isinstance(e["paper_states"], bool) and e["citation"], e["name"]
            assert not (e["paper_states"] and e["explains"]), e["name"]
    assert markdown.read_text() == (REPO / "docs" / "reproduction.md").read_text()
