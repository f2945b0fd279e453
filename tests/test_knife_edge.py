"""Knife-edge verdicts (furuta_bench.execution.knife_edge): rows whose success flips under a half-count shift of the start."""

import numpy as np

from furuta_bench.commands.cli import main
from furuta_bench.execution.knife_edge import HALF_COUNT_RAD, knife_edge_verdicts, shifted_scenario
from furuta_bench.execution.suite import run_suite
from furuta_bench.sim.scenarios import get_scenario


def test_the_shift_moves_every_angle_of_the_start_and_nothing_else():
    scenario = get_scenario("qube/balance-v1")
    shifted = shifted_scenario(scenario, HALF_COUNT_RAD)
    moved = np.subtract(shifted.initial_state, scenario.initial_state)
    angles = [channel.angle for channel in scenario.device.state]
    assert np.allclose(moved[angles], HALF_COUNT_RAD) and np.all(moved[np.logical_not(angles)] == 0.0)
    assert HALF_COUNT_RAD == np.pi / 2048  # half of one count of a 2048-count encoder


def test_an_unshifted_start_gives_the_suites_own_verdict_and_a_wrong_one_is_flagged(tmp_path):
    rows = run_suite([("qube/balance-v1", "lqr"), ("qube/balance-v1", "zero")], tmp_path / "suite", rerun=False, videos="none", progress=None)
    assert [r["success"] for r in rows] == [True, False]
    unshifted = knife_edge_verdicts(rows, offsets=(0.0,))
    assert set(unshifted.values()) == {"-"}, "the check's episode is not the suite's own"
    lying = [dict(rows[0], success=False)]
    assert knife_edge_verdicts(lying)[rows[0]["key"]].startswith("flips at +1.53e-03 rad, -1.53e-03 rad")


def test_suite_knife_edge_adds_the_column(tmp_path, capsys):
    out = tmp_path / "suite"
    code = main(
        ["suite", "--controller", "lqr", "--scenario", "qube/balance-v1", "--no-rerun", "--videos", "none", "--knife-edge", "--out", str(out)]
    )
    assert code == 0
    table = (out / "suite.md").read_text()
    assert "knife-edge (+-1/2 count start)" in table and "| qube/balance-v1 | lqr | True | - |" in table


def test_a_row_whose_worker_crashed_is_not_run_again_here():
    row = {"key": "k", "scenario": "qube/balance-v1", "controller": "crasher.py:make", "status": "worker_crash", "success": False}
    assert knife_edge_verdicts([row]) == {"k": "not checked (worker_crash)"}
