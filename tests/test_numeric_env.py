"""The pinned numeric environment (furuta_bench.core.numeric_env, docs/determinism.md).

Acceptance: a trajectory's bits do not depend on the OpenBLAS kernel, numpy feature set, libm
variant or thread count a process was started with; outside the pin a process says so and records
what really ran; a folder of another environment is refused for resume.
"""

import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from furuta_bench.commands.cli import main
from furuta_bench.core import numeric_env
from furuta_bench.core.errors import ConfigError
from furuta_bench.execution.results import check_numeric_environment, folder_numeric_environments
from furuta_bench.execution.suite import run_suite

CLI = [sys.executable, "-m", "furuta_bench"]
PIN_APPLIES = numeric_env.supported_machine() and numeric_env.current()["cpu_has_avx2_fma"]
needs_pin = pytest.mark.skipif(not PIN_APPLIES, reason="the pin is defined for Linux on x86-64-v3 CPUs (docs/determinism.md)")


def _cpu_flags() -> set[str]:
    text = pathlib.Path("/proc/cpuinfo").read_text(encoding="utf-8") if pathlib.Path("/proc/cpuinfo").exists() else ""
    return set(next((line.split(":", 1)[1].split() for line in text.splitlines() if line.startswith("flags")), []))


def _variants() -> dict[str, dict[str, str]]:
    """Every start-up variant this machine supports: OpenBLAS kernels, numpy features, libm, threads."""
    flags = _cpu_flags()
    variants = {
        "as started": {},
        "OpenBLAS Prescott, 2 threads": {"OPENBLAS_CORETYPE": "Prescott", "OPENBLAS_NUM_THREADS": "2", "OMP_NUM_THREADS": "2"},
        "OpenBLAS Sandybridge": {"OPENBLAS_CORETYPE": "Sandybridge"},
        "numpy without its AVX-512 loops": {"NPY_DISABLE_CPU_FEATURES": "X86_V4"},
        "numpy X86_V3 only": {"NPY_ENABLE_CPU_FEATURES": "X86_V3"},
        "libm SSE2 variant": {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-FMA,-AVX2"},
    }
    if "avx512f" in flags:
        variants["OpenBLAS SkylakeX"] = {"OPENBLAS_CORETYPE": "SkylakeX"}
    return variants


def _run_cli(tmp_path: pathlib.Path, name: str, extra_env: dict[str, str], arguments: list[str]) -> pathlib.Path:
    out = tmp_path / name.replace(" ", "_").replace(",", "")
    env = {k: v for k, v in os.environ.items() if k not in ("GLIBC_TUNABLES", "FURUTA_BENCH_PINNED_EXEC")}
    env.update(extra_env)
    # cwd: outside the source tree (python -m would import ./furuta_bench uninstalled there)
    result = subprocess.run([*CLI, *arguments, "--out", str(out)], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300, check=False)
    assert result.returncode in (0, 1) and "Traceback" not in result.stderr, result.stderr  # run: 0 met its criteria, 1 not
    assert "not pinned" not in result.stderr, result.stderr
    (folder,) = [p for p in out.iterdir() if p.is_dir() and not p.name.startswith(".")]
    return folder


def _arrays(folder: pathlib.Path) -> bytes:
    with np.load(folder / "trajectory.npz") as data:
        return b"".join(np.ascontiguousarray(data[name]).tobytes() for name in ("x", "y", "u_cmd", "u_applied", "reference"))


@needs_pin
@pytest.mark.parametrize(
    "arguments",
    [
        ["run", "--plant", "qube", "--controller", "lqr", "--scenario", "square-v1"],  # BLAS kernel and libm decide its bits
        ["run", "--plant", "srv02", "--controller", "tvmpc_case_a", "--scenario", "tvmpc-case-a-v1", "--set", "duration=3"],  # and threads
    ],
    ids=["qube-lqr-square", "srv02-tvmpc-a"],
)
def test_the_bits_do_not_depend_on_how_the_process_was_started(tmp_path, arguments):
    folders = {name: _run_cli(tmp_path, name, env, arguments) for name, env in _variants().items()}
    reference = _arrays(folders["as started"])
    differing = [name for name, folder in folders.items() if _arrays(folder) != reference]
    assert not differing, f"trajectories differ from the plain start under {differing}"
    ids = {json.loads((f / "metrics.json").read_text())["numeric_environment"]["id"] for f in folders.values()}
    assert ids == {numeric_env.pinned_identity()}


CONTROL = """
import numpy  # before furuta_bench: the pin cannot apply to this process's OpenBLAS
import sys
from furuta_bench.execution.goldens import array_hash
from furuta_bench.execution.registry import load_controller
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import get_scenario
t = run(get_scenario("qube/square-v1"), load_controller("lqr"), 0, controller_name="lqr")
print(array_hash(t.x, t.y, t.u_applied), t.metadata["numeric_environment"]["id"], t.metadata["numeric_environment"]["pinned"])
"""


@needs_pin
def test_the_control_without_the_pin_the_kernel_changes_the_bits_and_the_record_says_so(tmp_path):
    """The acceptance test above can fail: a process that loaded numpy first runs the kernel it was started with."""
    seen = {}
    for kernel in ("Sandybridge", "Prescott"):
        env = dict(os.environ, OPENBLAS_CORETYPE=kernel, OPENBLAS_NUM_THREADS="1")
        result = subprocess.run([sys.executable, "-c", CONTROL], env=env, capture_output=True, text=True, timeout=300, check=True, cwd=tmp_path)
        digest, identity, pinned = result.stdout.split()
        assert pinned == "False" and identity.startswith("unpinned-")
        notices = [line for line in result.stderr.splitlines() if "numeric environment not pinned" in line]
        assert len(notices) == 1 and f"runs {kernel if kernel != 'Prescott' else 'Katmai'} kernels" in notices[0], result.stderr
        seen[kernel] = (digest, identity)
    assert seen["Sandybridge"][0] != seen["Prescott"][0], "the control did not change the bits: the acceptance test proves nothing"
    assert seen["Sandybridge"][1] != seen["Prescott"][1], "two unpinned environments share an id"


@needs_pin
def test_this_session_and_its_records_are_pinned():
    here = numeric_env.current()
    assert here["pinned"], numeric_env.summary(here)
    assert {b["library"]: (b["kernel"], b["threads"]) for b in here["blas"]} == {"numpy": ("Haswell", 1), "scipy": ("Haswell", 1)}
    assert here["numpy_simd"] == [] and here["libm"] == "fma"
    assert here["id"] == numeric_env.pinned_identity() == numeric_env.expected_for_workers()["id"]


def test_pinned_environ_sets_the_pin_and_keeps_other_tunables():
    env = numeric_env.pinned_environ(
        {"GLIBC_TUNABLES": "glibc.malloc.arena_max=2:glibc.cpu.hwcaps=-FMA", "NPY_DISABLE_CPU_FEATURES": "X86_V4", "HOME": "/x"}
    )
    assert env["HOME"] == "/x" and env["OPENBLAS_NUM_THREADS"] == "1"
    if PIN_APPLIES:
        assert env["GLIBC_TUNABLES"] == "glibc.malloc.arena_max=2"
        assert "NPY_DISABLE_CPU_FEATURES" not in env and env["OPENBLAS_CORETYPE"] == "Haswell" and env["NPY_ENABLE_CPU_FEATURES"] == "X86_V2"
    assert "GLIBC_TUNABLES" not in numeric_env.pinned_environ({"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2"}) or not PIN_APPLIES


def _fake_episode(folder: pathlib.Path, identity: str) -> None:
    folder.mkdir(parents=True)
    record = {"id": identity, "pinned": False, "summary": f"{identity} on another CPU"}
    (folder / "metrics.json").write_text(json.dumps({"key": "k", "numeric_environment": record}))


def test_resume_into_a_folder_of_another_environment_is_refused_before_the_disk_is_touched(tmp_path):
    out = tmp_path / "suite"
    _fake_episode(out / "qube__balance-v1__lqr__seed0__0000000000", "unpinned-0123456789abcdef")
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    with pytest.raises(ConfigError) as refused:
        run_suite([("qube/balance-v1", "zero")], out, rerun=False, videos="none", progress=None)
    message = str(refused.value)
    assert "unpinned-0123456789abcdef" in message and numeric_env.current()["id"] in message and "--allow-numeric-env-mismatch" in message
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before
    assert main(["suite", "--controller", "zero", "--scenario", "qube/balance-v1", "--no-rerun", "--videos", "none", "--out", str(out)]) == 2
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before
    results = run_suite([("qube/balance-v1", "zero")], out, rerun=False, videos="none", progress=None, allow_mixed_env=True)
    assert results[0]["numeric_environment"]["id"] == numeric_env.current()["id"]
    assert set(folder_numeric_environments(out)) == {"unpinned-0123456789abcdef", numeric_env.current()["id"]}


def test_results_without_a_recorded_environment_are_another_environment(tmp_path):
    folder = tmp_path / "old" / "episode"
    folder.mkdir(parents=True)
    (folder / "metrics.json").write_text(json.dumps({"key": "k"}))
    with pytest.raises(ConfigError, match="unrecorded"):
        check_numeric_environment(tmp_path / "old", numeric_env.tag(numeric_env.current()), allow=False)
    check_numeric_environment(tmp_path / "old", numeric_env.tag(numeric_env.current()), allow=True)


def test_an_unpinned_record_never_claims_the_pin():
    record = dict(numeric_env.current(), problems=["numpy's OpenBLAS runs SkylakeX kernels"], pinned=False, id="unpinned-1")
    assert numeric_env.summary(record).startswith("unpinned-1") and "SkylakeX" in numeric_env.summary(record)
    assert numeric_env.tag(record)["pinned"] is False and numeric_env.tag(None)["id"] == "unrecorded"


def test_a_comparison_of_two_environments_is_refused_unless_allowed(tmp_path):
    _fake_episode(tmp_path / "a" / "episode", "unpinned-aaaaaaaaaaaaaaaa")
    _fake_episode(tmp_path / "b" / "episode", "unpinned-bbbbbbbbbbbbbbbb")
    assert main(["report", str(tmp_path / "a"), str(tmp_path / "b")]) == 2
    assert not (tmp_path / "compare-a-vs-b").exists()
    from furuta_bench.reporting.leaderboard import check_comparable

    with pytest.raises(ConfigError, match="unpinned-aaaaaaaaaaaaaaaa.*unpinned-bbbbbbbbbbbbbbbb.*--allow-numeric-env-mismatch"):
        check_comparable(tmp_path / "a", tmp_path / "b", allow=False)
    check_comparable(tmp_path / "a", tmp_path / "b", allow=True)
    check_comparable(tmp_path / "a", tmp_path / "a", allow=False)


def test_a_gymnasium_env_reports_the_environment_it_runs():
    import gymnasium

    import furuta_bench.gym  # noqa: F401

    env = gymnasium.make("FurutaBench/QubeBalance-v1")
    _, info = env.reset(seed=0)
    assert info["numeric_environment"]["id"] == numeric_env.current()["id"]
    assert info["numeric_environment"]["pinned"] is numeric_env.current()["pinned"]
    env.close()
