"""What the sweep does per episode besides the episode itself: keys hashed once, several episodes
per message to a pool worker (a crash still blamed on its own episode), the worker's scratch
folder, and the client's commit (staged files formatted as every results JSON, no fsync each)."""

import dataclasses
import json
import pickle

import numpy as np

from furuta_bench.core.io import write_json_atomic
from furuta_bench.execution.results import flush_to_disk, verified_metrics, write_manifest
from furuta_bench.execution.sweeps import SignalPerturbation, SweepDefinition, build_episodes, parse_grid, run_sweep, work
from furuta_bench.execution.sweeps.executors import MAX_CHUNK, chunk_size
from furuta_bench.execution.sweeps.work import Task, execute, execute_chunk
from furuta_bench.sim.scenarios import Scenario

SHORT = {"duration": 1.0, "success.final_window": 0.5}


def episodes(grid=("mp=0.022,0.026",), controllers=("lqr",)):
    return build_episodes(SweepDefinition(("qube/balance-v1",), tuple(controllers), parse_grid(list(grid)), settings=SHORT))


def test_an_episode_hashes_its_scenario_once_and_a_pickled_one_carries_its_key(monkeypatch):
    calls = []
    original = Scenario.spec_hash

    def counting(self):
        calls.append(self.id)
        return original(self)

    monkeypatch.setattr(Scenario, "spec_hash", counting)
    episode = episodes()[0]
    calls.clear()
    key, name = episode.key, episode.directory_name
    assert episode.key == key and episode.directory_name == name and len(calls) == 1
    travelled = pickle.loads(pickle.dumps(episode))
    assert travelled.key == key and travelled == episode and len(calls) == 1
    lagged = dataclasses.replace(episode, perturbation=SignalPerturbation(actuator_response=0.5))
    assert lagged.key != key and len(calls) == 2  # a changed episode is hashed anew


def test_chunks_shrink_towards_the_end_and_after_a_crash():
    assert chunk_size(748, 2) == MAX_CHUNK
    assert [chunk_size(n, 2) for n in (31, 16, 15, 8, 7, 1)] == [3, 2, 1, 1, 1, 1]
    assert chunk_size(748, 2, crashed=True) == 1
    assert chunk_size(1, 8) == 1


def test_a_chunk_runs_its_episodes_in_order_with_the_results_of_one_by_one():
    tasks = tuple(Task(i, e) for i, e in enumerate(episodes()))
    together = execute_chunk(tasks)
    alone = [execute(t) for t in tasks]
    assert [o.index for o in together] == [0, 1]
    for a, b in zip(together, alone):
        assert a.error is None and set(a.files) == set(b.files) == {"manifest.json", "metrics.json", "trajectory.json", "trajectory.npz"}
        assert json.loads(a.files["trajectory.json"]) == json.loads(b.files["trajectory.json"])


def test_the_scratch_folder_does_not_change_the_results(tmp_path, monkeypatch):
    task = Task(0, episodes()[0])
    root = work._scratch_root()
    assert root is None or root == "/dev/shm"
    on_default = execute(task)
    monkeypatch.setattr(work, "_SCRATCH_ROOTS", (str(tmp_path / "missing"),))
    assert work._scratch_root() is None
    monkeypatch.setattr(work, "_SCRATCH_ROOTS", (str(tmp_path),))
    monkeypatch.setattr(work, "_SCRATCH_MIN_FREE", 1 << 62)  # no file system has that much room
    assert work._scratch_root() is None
    monkeypatch.setattr(work, "_SCRATCH_MIN_FREE", 0)
    assert work._scratch_root() == str(tmp_path)
    on_disk = execute(task)
    assert not list(tmp_path.iterdir())  # the scratch folder is removed
    arrays = []
    for outcome in (on_default, on_disk):
        path = tmp_path / "check.npz"
        path.write_bytes(outcome.files["trajectory.npz"])
        with np.load(path) as data:
            arrays.append({k: data[k].tobytes() for k in data.files if k != "compute_time"})
    assert arrays[0] == arrays[1]


def test_the_client_writes_metrics_as_every_results_json_and_they_verify(tmp_path):
    (episode,) = episodes(grid=("mp=0.024",))
    result = run_sweep([episode], tmp_path / "out", executor="serial", progress=None)
    folder = tmp_path / "out" / episode.directory_name
    text = (folder / "metrics.json").read_text(encoding="utf-8")
    write_json_atomic(tmp_path / "reference.json", json.loads(text))
    assert text == (tmp_path / "reference.json").read_text(encoding="utf-8")
    saved = verified_metrics(folder, episode.key)
    assert saved is not None and saved["output_dir"] == str(folder) and saved["worker"]["pid"] == result.episodes[0]["worker"]["pid"]
    assert not [p for p in (tmp_path / "out").iterdir() if p.name.startswith(".")]
    flush_to_disk(tmp_path / "out")
    flush_to_disk(tmp_path / "no-such-folder")  # best effort: nothing to flush is not an error


def test_a_crash_inside_a_chunk_is_blamed_on_its_own_episode(tmp_path, crasher_file):
    path = crasher_file(0.0255)
    values = [0.021 + 0.0002 * i for i in range(8)]
    values[1] = 0.026  # the second episode shares the first chunk (8 episodes on 1 worker: chunks of 2 first)
    assert chunk_size(len(values), 1) == 2
    grid = "prior.mp=" + ",".join(f"{v:.4f}" for v in values)
    crashing = build_episodes(SweepDefinition(("qube/balance-v1",), (f"{path}:make",), parse_grid([grid]), settings=SHORT))
    result = run_sweep(crashing, tmp_path / "out", executor="processes", workers=1, progress=None)
    statuses = [r["status"] for r in result.episodes]
    assert statuses[1] == "worker_crash" and result.episodes[1]["success"] is False
    assert "worker_crash" not in statuses[:1] + statuses[2:]
    assert all((tmp_path / "out" / e.directory_name / "metrics.json").is_file() for i, e in enumerate(crashing) if i != 1)
    assert not (tmp_path / "out" / crashing[1].directory_name).exists()


def test_a_schema_2_folder_is_read_with_the_current_metric_names(tmp_path):
    """Schema 2 named the metrics after the Furuta angles (max_abs_alpha); resume and the reports read such a
    folder with the current names (max_abs_balanced), and a folder of an unknown schema is not trusted."""
    from furuta_bench.sim.metrics import METRIC_RENAMES

    (episode,) = episodes(grid=("mp=0.024",))
    run_sweep([episode], tmp_path / "out", executor="serial", progress=None)
    folder = tmp_path / "out" / episode.directory_name
    current = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
    assert "max_abs_balanced" in current and "max_abs_alpha" not in current
    old_names = {old: new for old, new in METRIC_RENAMES.items() if new in current}
    old = {next((o for o, n in old_names.items() if n == k), k): v for k, v in current.items()}
    write_json_atomic(folder / "metrics.json", dict(old, schema_version=2))
    assert verified_metrics(folder, episode.key) is None  # hand-written: it no longer matches the folder's manifest
    write_manifest(folder)  # a consistent schema-2 folder
    assert "max_abs_alpha" in json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
    assert verified_metrics(folder, episode.key) == dict(current, schema_version=2)  # every value, under today's names
    write_json_atomic(folder / "metrics.json", dict(old, schema_version=1))
    write_manifest(folder)
    assert verified_metrics(folder, episode.key) is None
