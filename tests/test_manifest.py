"""Every episode folder's manifest (issue 25 item 2): resume reruns a folder that does not verify."""

from __future__ import annotations

import io
import json

import numpy as np

from furuta_bench.execution.results import MANIFEST, manifest_problem
from furuta_bench.execution.suite import run_suite

PAIRS = (("qube/balance-v1", "lqr"),)
SHORT = {"duration": 0.3, "success.final_window": 0.1}


def _run(out, progress=None):
    return run_suite(PAIRS, out, settings=SHORT, rerun=False, videos="none", progress=progress or io.StringIO())


def test_a_hand_edited_metric_is_caught_and_the_episode_run_again(tmp_path):
    (first,) = _run(tmp_path)
    folder = tmp_path / first["output_dir"].rsplit("/", 1)[1]
    manifest = json.loads((folder / MANIFEST).read_text())
    assert set(manifest["files"]) == {p.name for p in folder.iterdir()} - {MANIFEST} and manifest_problem(folder) is None
    metrics = json.loads((folder / "metrics.json").read_text())
    metrics["success"] = not metrics["success"]  # a flipped verdict
    (folder / "metrics.json").write_text(json.dumps(metrics))
    assert "metrics.json does not match" in manifest_problem(folder)
    progress = io.StringIO()
    (again,) = _run(tmp_path, progress)
    assert "already done" not in progress.getvalue() and again["success"] == first["success"]
    assert manifest_problem(folder) is None


def test_a_swapped_trajectory_or_a_missing_manifest_is_run_again(tmp_path):
    (first,) = _run(tmp_path)
    folder = tmp_path / first["output_dir"].rsplit("/", 1)[1]
    with np.load(folder / "trajectory.npz") as data:
        arrays = {k: data[k] for k in data.files}
    arrays["x"] = arrays["x"] * 1.01
    np.savez(folder / "trajectory.npz", **arrays)
    assert "trajectory.npz does not match" in manifest_problem(folder)
    _run(tmp_path)
    (folder / MANIFEST).unlink()
    assert "no manifest.json" in manifest_problem(folder)
    progress = io.StringIO()
    _run(tmp_path, progress)
    assert "already done" not in progress.getvalue() and manifest_problem(folder) is None


def test_the_episode_page_says_when_a_folder_does_not_verify(tmp_path):
    from furuta_bench.reporting.episodes import saved_episodes, write_episode_pages

    (first,) = _run(tmp_path)
    folder = tmp_path / first["output_dir"].rsplit("/", 1)[1]
    (episode,) = saved_episodes(tmp_path)
    assert episode.integrity_problem is None
    metrics = json.loads((folder / "metrics.json").read_text())
    (folder / "metrics.json").write_text(json.dumps({**metrics, "schema_version": 99}))
    (episode,) = saved_episodes(tmp_path)
    assert "schema_version 99" in episode.integrity_problem
    write_episode_pages(tmp_path, [episode], draw=False)
    page = (tmp_path / "episodes" / f"{folder.name}.html").read_text()
    assert 'id="integrity"' in page and "do not verify" in page
