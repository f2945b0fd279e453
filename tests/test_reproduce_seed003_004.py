"""The reproduce rows of seed 003 part A (the NXT) and seed 004 (GP): structure, tolerances, a few numbers.

The closed-loop NXT rows and every seed 004 row run episodes (about 40 s and 110 s): they are `-m slow`.
"""

from __future__ import annotations

import pathlib
import re

import pytest

from furuta_bench.studies import reproduce as rp
from furuta_bench.studies import reproduce_seed003 as s003
from furuta_bench.studies import reproduce_seed004 as s004


def _keys(module) -> set[str]:
    return set(re.findall(r'"(\d{3}\.[a-z][a-z0-9_.]*)"', pathlib.Path(module.__file__).read_text()))


def _judged(rows):
    tolerances = rp.load_tolerances()
    return [rp.judge(row, tolerances) for row in rows]


@pytest.mark.parametrize(("module", "paper"), [(s003, "003"), (s004, "004")])
def test_every_row_key_has_exactly_one_tolerance_in_its_own_file(module, paper):
    own = rp.load_tolerances(rp.TOLERANCE_FILE.with_name(f"reproduction_tolerances_seed{paper}.toml"))
    assert _keys(module) == set(own)  # none missing, none unused
    assert all(key.startswith(f"{paper}.") for key in own)
    assert not set(own) & set(rp.load_tolerances(rp.TOLERANCE_FILE))  # not given twice with part B
    assert set(own) <= set(rp.load_tolerances())  # the loader picks the file up


def test_nxt_gain_pole_and_input_column_rows_reproduce():
    rows = {row.key: row for row in _judged(s003._gain_rows())}
    gain = rows["003.nxt_servo_lqr_gain"]
    assert gain.mujoco_cited.value < 1e-3  # the document's gain to 0.1 %
    assert gain.verdict == "reproduced_within_tolerance"
    assert not any(e.within_tolerance for e in gain.experiments)  # without 0.85 / discrete design: not the document's
    assert all(e.paper_states and e.diagnostic and not e.explains for e in gain.experiments)  # both change what the document states
    pole = rows["003.nxt_unstable_pole"]
    assert pole.paper.value == pytest.approx(7.4367, abs=1e-3)
    assert abs(pole.mujoco_cited.value / pole.paper.value - 1.0) < 0.02
    assert rows["003.nxt_input_column"].mujoco_cited.value < 0.02
    for row in rows.values():
        assert tuple(row.as_dict()) == rp.ROW_FIELDS and row.verdict in rp.VERDICTS and row.paper_id == "003"


def test_nxt_falls_toward_its_lean_on_both_models():
    row = _judged([s003._fall_row()])[0]
    assert row.paper_model.value is True and row.mujoco_cited.value is True
    assert row.verdict == "reproduced"
    assert "+0.1" in row.mujoco_cited.text and "-0.1" in row.mujoco_cited.text


def test_seed004_paper_ratio_and_sizes():
    assert s004.PAPER_SIGMA[-1] / s004.PAPER_SIGMA[0] == pytest.approx(0.4235, abs=1e-4)
    assert s004.FAILING_RHO > 80.0
    assert s004.FITTED_SIZES == (200, 400, 600)  # 800 is the shipped model


@pytest.mark.slow
def test_nxt_closed_loop_rows():
    rows = {row.key: row for row in _judged(s003._closed_loop_rows(0))}
    assert rows["003.nxt_single_pid_drives_away"].verdict == "reproduced"
    assert rows["003.nxt_cascade_pid_balances"].verdict == "reproduced"
    assert rows["003.nxt_mpc_balances_from_0.2"].verdict == "reproduced"
    assert rows["003.nxt_mpc_less_jitter_than_pid"].mujoco_cited.value is False  # the seed's comparison does not hold here


@pytest.mark.slow
def test_seed004_rows():
    rows = {row.key: row for row in _judged(s004.rows_seed004(0))}
    assert set(rows) == _keys(s004)
    assert rows["004.error_falls_with_data"].verdict == "reproduced"
    ratio = rows["004.rho_sigma_ratio"]
    assert ratio.mujoco_cited.value == pytest.approx(1.0, abs=0.05)  # the rho study does not reproduce (docs/gp.md)
    assert ratio.verdict != "reproduced_within_tolerance"
    # rho = 1e6 trips the arm, but rho is a stated setting (Fig. 4b): a diagnostic, not an explanation
    failing = rows["004.rho_fails_above_80"]
    assert failing.verdict == "differs_unexplained" and not any(e.explains for e in failing.experiments)
    for row in rows.values():
        assert not any(e.paper_states and e.explains for e in row.experiments)
