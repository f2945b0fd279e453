"""The results web page, checked in a real headless browser (Debian's chromium driven by Playwright)."""

import io
import json

import numpy as np
import pytest

from furuta_bench.core.errors import ConfigError
from furuta_bench.execution.sweeps import SweepDefinition, build_episodes, parse_grid, run_sweep
from furuta_bench.reporting.leaderboard import leaderboard_data, write_leaderboard
from furuta_bench.sim.scenarios import get_scenario
from furuta_bench.studies.robustness import StudyPlan, run_robustness


@pytest.fixture(scope="module")
def robustness_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("robustness")
    plan = StudyPlan(levels=2, repetitions=1, criteria=("delay", "actuator_response"), duration=3.0)
    run_robustness(get_scenario("qube/balance-v1"), ["zero", "lqr"], plan, out, executor="serial", plot=False, progress=None)
    return out


def column(page, index):
    return page.locator(f"#board tbody tr td:nth-child({index})").all_inner_texts()


def test_page_data_come_from_the_saved_results(robustness_dir):
    saved = json.loads((robustness_dir / "robustness.json").read_text())
    page = write_leaderboard(robustness_dir, draw=False)
    data = json.loads((robustness_dir / "leaderboard.json").read_text())
    assert page.name == "index.html" and data["kind"] == "robustness"
    assert data["episodes_page"] == "episodes/index.html" and (robustness_dir / data["episodes_page"]).is_file()
    assert [r["controller"] for r in data["rows"]] == saved["leaderboard"] == ["lqr", "zero"]
    assert [r["overall"] for r in data["rows"]] == [saved["controllers"][c]["overall"] for c in ("lqr", "zero")]
    text = page.read_text()
    assert "http://" not in text and "https://" not in text and "<script src" not in text and "<link" not in text


def test_the_table_loads_sorts_and_filters_in_a_real_browser(robustness_dir, browse):
    saved = json.loads((robustness_dir / "robustness.json").read_text())
    page_path = write_leaderboard(robustness_dir, draw=False)

    def actions(page):
        seen = {"headers": page.locator("#board thead th").all_inner_texts(), "initial": column(page, 1)}
        seen["overall"] = page.locator("#board tbody tr td[data-key=overall]").all_inner_texts()
        page.locator("#board thead th", has_text="Overall").click()
        seen["ascending"] = column(page, 1)
        page.locator("#board thead th", has_text="Controller").click()
        seen["by_name"] = column(page, 1)
        page.fill("#filter", "zero")
        seen["filtered"] = column(page, 1)
        seen["count"] = page.inner_text("#count")
        page.fill("#filter", "")
        seen["screenshot"] = page.screenshot()
        return seen

    seen, errors = browse(page_path, actions)
    assert errors == []
    assert seen["headers"][0].startswith("Controller") and any(h.startswith("Overall") for h in seen["headers"])
    assert seen["initial"] == ["lqr", "zero"]  # best overall score first
    assert seen["overall"] == [f"{saved['controllers'][c]['overall']:.3f}" for c in ("lqr", "zero")]
    assert seen["ascending"] == ["zero", "lqr"]  # a second click on the sorted column reverses it
    assert seen["by_name"] == ["lqr", "zero"]
    assert seen["filtered"] == ["zero"] and seen["count"] == "1 of 2 rows"
    from matplotlib.image import imread

    pixels = imread(io.BytesIO(seen["screenshot"]), format="png")
    assert pixels.shape[:2] == (800, 1200)
    assert pixels[..., :3].std() > 0.05 and (pixels[..., :3] < 0.5).any()  # not blank: dark text on the page


def test_a_sweep_folder_gives_one_row_per_episode(tmp_path, browse):
    episodes = build_episodes(
        SweepDefinition(("qube/balance-v1",), ("lqr",), parse_grid(["mp=0.022,0.026"]), settings={"duration": 1.0, "success.final_window": 0.5})
    )
    run_sweep(episodes, tmp_path, executor="serial", plot=True, progress=None)
    data = leaderboard_data(tmp_path)
    assert data["kind"] == "episodes" and len(data["rows"]) == 2
    assert [r["settings"] for r in data["rows"]] == [f"duration=1 mp={v:g} success.final_window=0.5" for v in (0.022, 0.026)]
    assert [r["link"] for r in data["rows"]] == [f"episodes/{e.directory_name}.html" for e in episodes]
    page_path = write_leaderboard(tmp_path)
    assert all((tmp_path / r["link"]).is_file() for r in data["rows"])  # the episode pages (tests/test_report_pages.py)

    def actions(page):
        page.locator("#board thead th", has_text="RMS tracked").click()
        return page.locator("#board tbody tr td[data-key=rms_tracked_error]").all_inner_texts(), page.locator("#board tbody a").count()

    (values, links), errors = browse(page_path, actions)
    assert errors == [] and links == 2
    numbers = [float(v) for v in values]
    assert numbers == sorted(numbers, reverse=True) and len(numbers) == 2
    assert np.allclose(sorted(numbers), sorted(r["rms_tracked_error"] for r in data["rows"]), rtol=1e-3)


def test_a_folder_without_results_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="no robustness.json"):
        leaderboard_data(tmp_path)
