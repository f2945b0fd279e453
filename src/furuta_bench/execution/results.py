"""The result-folder contract: one folder per run, named by what determines the run, never mixed.

A run (an episode) is identified by its **key**: the sha256 of the scenario's full data (with
the resolved parameters and every ``--set`` applied), the controller's name, its options (the
device's tuning for it and the user's), and the seed. The key holds no code version or git
revision, so a new commit neither renames folders nor breaks resume. The folder is
``<scenario>__<controller>__seed<N>__<first 10 hex digits of the key>``: readable, and two
different runs never share one (``--set mp=0.0264`` and ``--set prior.mp=0.0264`` are two
folders).

Outputs of one run always come from that run: everything is written into a hidden staging
folder beside the target and swapped in when complete, so a folder holds either a whole run or
nothing; ``metrics.json`` records the size and sha256 of every output file, and resume trusts a
folder only when they match. :func:`clean_output_dir` removes what a killed run left behind.
Every results JSON carries :data:`SCHEMA_VERSION`.

Durability: the swap is what makes a folder whole or absent when the writing process dies
(SIGINT, SIGKILL: the kernel keeps every byte it was given). Files inside a staging folder
therefore need no temporary file and no fsync of their own (:func:`write_staged_json`); a sweep
asks the kernel to write its folder to disk once, at its end (:func:`flush_to_disk`). Should the
machine itself go down before the kernel wrote a folder back, the folder's recorded sizes and
hashes do not match and resume runs that episode again: a result is never trusted half-written.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import hashlib
import json
import os
import pathlib
import shutil
from collections.abc import Mapping

from furuta_bench.core.io import (
    SCHEMA_VERSION,  # written into every results file, trajectories included
    json_safe,
    remove_stale_temporaries,
    safe_name,
)
from furuta_bench.sim.metrics import with_current_names

__all__ = [
    "SCHEMA_VERSION",
    "run_key",
    "folder_name",
    "file_record",
    "verified_metrics",
    "MANIFEST",
    "write_manifest",
    "manifest_problem",
    "staging_dir",
    "write_staged_json",
    "commit_staging",
    "flush_to_disk",
    "clean_output_dir",
    "ALLOW_MIXED_FLAG",
    "folder_numeric_environments",
    "check_numeric_environment",
]

ALLOW_MIXED_FLAG = "--allow-numeric-env-mismatch"
"""The flag that lets one folder (resume) or one comparison hold results of two numeric environments."""

READABLE_SCHEMAS = (2, SCHEMA_VERSION)
"""Schema versions resume and the reports read: version 2 differs only in metric names (``sim.metrics.METRIC_RENAMES``)."""

_STAGING, _REPLACED = ".staging-", ".replaced-"


def run_key(scenario_hash: str, controller: str, options: Mapping[str, object], seed: int) -> str:
    """sha256 of what determines a run's result (no code version: see the module docstring)."""
    data = {
        "scenario": scenario_hash,
        "controller": controller,
        "options": {k: options[k] for k in sorted(options)},
        "seed": seed,
    }
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()


def folder_name(scenario_id: str, controller: str, seed: int, key: str) -> str:
    """``qube__balance-v1__lqr__seed0__1a2b3c4d5e``: readable parts made safe, plus the key's start."""
    parts = [safe_name(part) for part in scenario_id.split("/")]
    return "__".join([*parts, safe_name(controller), f"seed{seed}", key[:10]])


def file_record(path: pathlib.Path) -> dict[str, object]:
    """Size and sha256 of a written output file (metrics.json lists one per output)."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return {"size": path.stat().st_size, "sha256": digest.hexdigest()}


MANIFEST = "manifest.json"
"""Written last into every episode folder: the sha256 and size of each of its files, ``metrics.json``
included. It catches accidents and hand edits (a flipped ``success``, a swapped ``trajectory.npz``),
not deliberate forgery: whoever edits a file can rewrite the manifest too."""


def write_manifest(folder: pathlib.Path) -> pathlib.Path:
    """Record every regular file of ``folder`` (but the manifest) in its manifest; call it last."""
    files = {path.name: file_record(path) for path in sorted(folder.iterdir()) if path.is_file() and path.name != MANIFEST}
    write_staged_json(folder / MANIFEST, {"schema_version": SCHEMA_VERSION, "files": files})
    return folder / MANIFEST


def manifest_problem(directory: pathlib.Path) -> str | None:
    """Why ``directory``'s files do not verify against its manifest (a missing manifest included), or None."""
    try:
        manifest = json.loads((directory / MANIFEST).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return f"no {MANIFEST} (written by an older version, or the run was cut short)"
    except (OSError, ValueError) as error:
        return f"{MANIFEST} is not readable ({error})"
    files = manifest.get("files") if isinstance(manifest, dict) else None
    if not isinstance(files, dict) or "metrics.json" not in files:
        return f"{MANIFEST} lists no metrics.json"
    for name, record in sorted(files.items()):
        path = directory / name
        try:
            if not isinstance(record, dict) or path.stat().st_size != record.get("size") or file_record(path)["sha256"] != record.get("sha256"):
                return f"{name} does not match its record in {MANIFEST} (edited or replaced after the run)"
        except OSError:
            return f"{name} is missing"
    return None


def verified_metrics(directory: pathlib.Path, key: str) -> dict | None:
    """The saved metrics if ``directory`` holds the complete run ``key``: the manifest verifies
    (every file, ``metrics.json`` included), and the schema, key and every recorded file's size and
    hash match (a truncated trajectory, a deleted plot or a hand-edited metric does not)."""
    if manifest_problem(directory) is not None:
        return None
    try:
        metrics = json.loads((directory / "metrics.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(metrics, dict) or metrics.get("schema_version") not in READABLE_SCHEMAS or metrics.get("key") != key:
        return None
    files = metrics.get("files")
    if not isinstance(files, dict) or "trajectory.npz" not in files:
        return None
    for name, record in files.items():
        path = directory / name
        try:
            if path.stat().st_size != record.get("size") or file_record(path)["sha256"] != record.get("sha256"):
                return None
        except (OSError, AttributeError):
            return None
    return with_current_names(metrics)


def staging_dir(target: pathlib.Path) -> pathlib.Path:
    """A fresh hidden folder beside ``target`` to write a run's outputs into."""
    staging = target.parent / f"{_STAGING}{target.name}.{os.getpid()}"
    if staging.exists():
        shutil.rmtree(staging)
    staging.mkdir(parents=True)
    return staging


def write_staged_json(path: pathlib.Path, obj: object) -> pathlib.Path:
    """Write ``obj`` into a file of a staging folder, formatted as :func:`furuta_bench.core.io.write_json_atomic`
    does (indented, sorted keys, NaN -> null); no temporary file or fsync: the folder is swapped in whole."""
    path.write_text(json.dumps(json_safe(obj), indent=2, sort_keys=True, allow_nan=False) + "\n", encoding="utf-8")
    return path


def commit_staging(staging: pathlib.Path, target: pathlib.Path) -> pathlib.Path:
    """Write the staging folder's manifest, then swap it in whole for ``target`` (the same run's older outputs go)."""
    write_manifest(staging)
    replaced = None
    if target.exists():
        replaced = target.parent / f"{_REPLACED}{target.name}.{os.getpid()}"
        os.replace(target, replaced)
    os.replace(staging, target)
    if replaced is not None:
        shutil.rmtree(replaced, ignore_errors=True)
    return target


def flush_to_disk(directory: pathlib.Path) -> None:
    """Ask the kernel to write the file system holding ``directory`` to disk now (Linux ``syncfs``,
    else ``os.sync``); best effort: a platform without either keeps the kernel's own write-back."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
        if libc.syncfs(fd) != 0:
            raise OSError(ctypes.get_errno(), "syncfs")
    except (OSError, AttributeError, TypeError):
        if hasattr(os, "sync"):
            os.sync()
    finally:
        os.close(fd)


def clean_output_dir(directory: pathlib.Path) -> None:
    """Remove what a killed run left: staging folders, hidden temporary files; restore a replaced
    folder whose swap was cut short (the old complete run is not lost)."""
    if not directory.is_dir():
        return
    for entry in directory.iterdir():
        name = entry.name
        if name.startswith(_STAGING) and entry.is_dir():
            shutil.rmtree(entry, ignore_errors=True)
        elif name.startswith(_REPLACED) and entry.is_dir():
            original = directory / name[len(_REPLACED) :].rsplit(".", 1)[0]
            if original.exists():
                shutil.rmtree(entry, ignore_errors=True)
            else:
                os.replace(entry, original)
    remove_stale_temporaries(directory, recursive=True)


def folder_numeric_environments(directory: pathlib.Path) -> dict[str, tuple[str, str]]:
    """numeric-environment id -> (its summary, one episode folder holding it) over the episodes in
    ``directory`` (``unrecorded`` for results made before environments were recorded)."""
    found: dict[str, tuple[str, str]] = {}
    if not directory.is_dir():
        return found
    for entry in sorted(directory.iterdir()):
        if entry.name.startswith(".") or not entry.is_dir():
            continue
        try:
            metrics = json.loads((entry / "metrics.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if not isinstance(metrics, dict) or "key" not in metrics:
            continue
        record = metrics.get("numeric_environment")
        if not isinstance(record, dict):
            record = {"id": "unrecorded", "summary": "not recorded"}
        found.setdefault(str(record.get("id")), (str(record.get("summary")), entry.name))
    return found


def check_numeric_environment(directory: pathlib.Path, expected: Mapping[str, object], allow: bool) -> None:
    """Refuse to resume into ``directory`` when it holds episodes of another numeric environment than
    ``expected`` (the tag of the processes that will run this one): their bits are not this run's.
    Read-only, so a refused command changes nothing."""
    from furuta_bench.core.errors import ConfigError

    if allow:
        return
    others = {k: v for k, v in folder_numeric_environments(directory).items() if k != expected.get("id")}
    if others:
        other, (text, example) = next(iter(others.items()))
        raise ConfigError(
            f"{directory}: holds results of numeric environment {other} ({text}; e.g. {example}), this run's is "
            f"{expected.get('id')} ({expected.get('summary')}): use another --out, or {ALLOW_MIXED_FLAG} to mix them"
        )
