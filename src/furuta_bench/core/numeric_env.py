"""The numeric environment: the one set of kernels every simulation runs with, on any supported CPU.

A trajectory's last bits depend on more than the code: the OpenBLAS kernel (chosen from the CPU
when the library loads), its thread count, numpy's CPU-dispatched SIMD loops and glibc's libm
variant (chosen from the CPU when the process starts). Encoder quantisation turns a last-bit
difference into a different trajectory, so without a pin an Intel Xeon and an AMD EPYC give
different tables (``docs/determinism.md`` has the measurements). The pin (:data:`PINNED_VARIABLES`):

* OpenBLAS: the ``Haswell`` kernels (AVX2 + FMA) in numpy's and scipy's separate OpenBLAS builds,
  one thread (CasADi's own OpenBLAS is a fixed CORE2 build: only its threads are pinned);
* numpy: no dispatched SIMD loop above its x86-64-v2 baseline (``NPY_ENABLE_CPU_FEATURES``);
* libm: glibc's FMA variant, which glibc picks on every CPU with AVX2 and FMA (no
  ``glibc.cpu.hwcaps`` tunable may disable it).

So the supported CPUs are the x86-64-v3 ones (AVX2 and FMA: Intel since Haswell, AMD since
Excavator/Zen) on Linux with the pinned numpy, scipy and MuJoCo. OpenBLAS and numpy read their
variables when they load, glibc when the process starts: :func:`apply_to_environ` sets them
before numpy is imported (``import furuta_bench`` does it first), the CLI re-executes itself once
when the process was started with a conflicting glibc tunable (:func:`exec_pinned_if_needed`),
pool, Dask and Ray workers are started with :func:`pinned_environ`. :func:`current` reports what
really runs, verified (threadpoolctl's kernel names and thread counts, numpy's enabled features,
libm's results on inputs where its variants differ): a process where the pin could not apply (numpy
imported first, another CPU or OS) records its own environment and says so, never the pinned one.

This module imports nothing but the standard library at import time (it runs before numpy loads).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import json
import os
import platform
import sys
from collections.abc import Mapping, MutableMapping

__all__ = [
    "PIN_VERSION",
    "PINNED_VARIABLES",
    "OPENBLAS_KERNEL",
    "NOTICE_VARIABLE",
    "apply_to_environ",
    "pinned_environ",
    "pinned_variables",
    "needs_exec",
    "exec_pinned_if_needed",
    "supported_machine",
    "current",
    "pinned_identity",
    "summary",
    "tag",
    "expected_for_workers",
    "notice_once",
    "limit_threads",
]

PIN_VERSION = 1
"""Bumped whenever :data:`PINNED_VARIABLES` or the checks change: results of another pin are another environment."""
OPENBLAS_KERNEL = "Haswell"
PINNED_VARIABLES: Mapping[str, str] = {
    "OPENBLAS_CORETYPE": OPENBLAS_KERNEL,
    "OPENBLAS_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NPY_ENABLE_CPU_FEATURES": "X86_V2",
}
"""Read by OpenBLAS and numpy when they load. One BLAS thread: a thread count changes how OpenBLAS
splits a product, and with it TV-MPC's trajectory (``docs/determinism.md``)."""
_REMOVED = ("NPY_DISABLE_CPU_FEATURES",)  # numpy refuses it beside NPY_ENABLE_CPU_FEATURES
_TUNABLES = "GLIBC_TUNABLES"
NOTICE_VARIABLE = "FURUTA_BENCH_QUIET_NUMERIC_ENV"
"""Set to 1 to silence the one-line notice of a process that runs outside the pinned environment."""
_REEXEC_MARK = "FURUTA_BENCH_PINNED_EXEC"
_DECIDING_PACKAGES = ("numpy", "scipy", "mujoco-core", "daqp", "osqp")
"""The wheels every episode's bits depend on (pinned exactly in pyproject.toml): part of the identity."""
_OPTIONAL_PACKAGES = ("casadi", "scikit-learn")
"""Wheels only some results depend on (the NMPC rows, gp-train): recorded, not part of the identity, so
an install without an extra is the same environment for every result it can make."""
_NUMPY_BASELINE = "X86_V2"

# libm canaries: inputs where glibc 2.36's FMA variant and its SSE2 variant differ in the last bit
# (found by `python benchmarks/libm_variants.py`: 50,000 random arguments per function under both).
_LIBM_CANARIES = {
    "sin": ("0x1.720dc197cadc0p-1", "0x1.52aaa0ebe1262p-1", "0x1.52aaa0ebe1261p-1"),
    "cos": ("0x1.ff96934d042a8p+2", "-0x1.1cf0add4189efp-3", "-0x1.1cf0add4189eep-3"),
    "exp": ("0x1.b0198d129a698p+2", "0x1.abb223cd583c1p+9", "0x1.abb223cd583c0p+9"),
    "atan": ("-0x1.0bc8660025220p-2", "-0x1.05eadfcdc39bfp-2", "-0x1.05eadfcdc39bep-2"),
}
"""function -> (argument, FMA variant's result, SSE2 variant's result), as float hex."""

_STATE: dict[str, object] = {"numpy_loaded_before_pin": None}


def supported_machine() -> bool:
    """Linux on x86-64: where the pin is defined (the CPU's own features are checked by :func:`current`)."""
    return sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")


def _without_hwcaps(tunables: str) -> str:
    """``GLIBC_TUNABLES`` without its ``glibc.cpu.hwcaps`` entry (the other tunables kept)."""
    return ":".join(part for part in tunables.split(":") if part and not part.startswith("glibc.cpu.hwcaps"))


def _pin_applies() -> bool:
    """Linux on an x86-64-v3 CPU: forcing the Haswell kernels elsewhere would stop at an illegal instruction."""
    return supported_machine() and {"avx2", "fma"} <= _cpu_flags()


def pinned_environ(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """``base`` (default: this process's environment) with the pin applied: for a process started from here.
    On a machine the pin does not apply to, only the thread counts are set."""
    env = dict(os.environ if base is None else base)
    applies = _pin_applies()
    env.update(PINNED_VARIABLES if applies else _thread_variables())
    if applies:
        for name in _REMOVED:
            env.pop(name, None)
        if _TUNABLES in env:
            rest = _without_hwcaps(env[_TUNABLES])
            if rest:
                env[_TUNABLES] = rest
            else:
                del env[_TUNABLES]
    return env


def pinned_variables() -> dict[str, str]:
    """The variables the pin sets on this machine (for a worker's ``env``: Dask's nanny, Ray's runtime_env)."""
    return dict(PINNED_VARIABLES) if _pin_applies() else _thread_variables()


def _thread_variables() -> dict[str, str]:
    return {name: value for name, value in PINNED_VARIABLES.items() if name.endswith("_NUM_THREADS")}


def _conflicts(env: Mapping[str, str]) -> list[str]:
    """What in ``env`` differs from the pin (names of the variables)."""
    wanted = pinned_environ(env)
    return sorted(name for name in set(env) | set(wanted) if env.get(name) != wanted.get(name))


def apply_to_environ(environ: MutableMapping[str, str] | None = None) -> None:
    """Set the pin in ``os.environ``: in force for this process's numpy and scipy if they are not loaded
    yet, and for every process started from it. Called by ``import furuta_bench`` before numpy loads."""
    if _STATE["numpy_loaded_before_pin"] is None:
        _STATE["numpy_loaded_before_pin"] = "numpy" in sys.modules
    target = os.environ if environ is None else environ
    pinned = pinned_environ(target)
    for name in [n for n in target if n not in pinned]:
        del target[name]
    target.update(pinned)


def needs_exec() -> bool:
    """True when this process was started outside the pin in a way that cannot be fixed in-process: a glibc
    tunable (glibc reads it at start-up) or numpy loaded before ``import furuta_bench``; never twice."""
    if not _pin_applies() or os.environ.get(_REEXEC_MARK) == "1":
        return False
    started_with = _STATE.get("start_environ") or {}
    return _TUNABLES in _conflicts(started_with) or bool(_STATE["numpy_loaded_before_pin"])


def exec_pinned_if_needed(argv: list[str] | None = None) -> None:
    """Re-execute this process once in the pinned environment when :func:`needs_exec` (the CLI and the
    test session do); a failed exec leaves the process as it is (and :func:`current` records it so)."""
    if not needs_exec():
        return
    env = pinned_environ(os.environ)
    env[_REEXEC_MARK] = "1"
    args = list(sys.orig_argv if argv is None else argv)
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        os.execve(sys.executable, [sys.executable, *args[1:]], env)
    except OSError:
        return


def limit_threads() -> None:
    """One BLAS thread in this process even where the libraries loaded before the pin (threadpoolctl)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return
    threadpool_limits(1)


@functools.lru_cache(maxsize=1)
def _cpu_flags() -> frozenset[str]:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            for line in handle:
                if line.startswith("flags"):
                    return frozenset(line.split(":", 1)[1].split())
    except OSError:
        pass
    return frozenset()


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``; ``platform.processor()`` where there is none): recorded, never part of the pinned id."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            return next((line.split(":", 1)[1].strip() for line in handle if line.startswith("model name")), platform.processor())
    except OSError:
        return platform.processor()


def _libm_variant() -> str:
    """Which glibc libm variant this process runs: ``fma``, ``sse2``, or ``unknown`` (another libm)."""
    import math

    seen = set()
    for name, (argument, fma, sse2) in _LIBM_CANARIES.items():
        value = getattr(math, name)(float.fromhex(argument))
        seen.add("fma" if value == float.fromhex(fma) else "sse2" if value == float.fromhex(sse2) else "unknown")
    return seen.pop() if len(seen) == 1 else "unknown"


def _casadi_blas_threads() -> int | None:
    """Threads of CasADi's own OpenBLAS (IPOPT's MUMPS), when this process has loaded it (only after
    ``import casadi``; the library, once found, is kept)."""
    if "casadi" not in sys.modules:
        return None
    library = _STATE.get("casadi_blas")
    if library is None:
        library = _STATE["casadi_blas"] = _find_casadi_blas()
    if not library:
        _STATE.pop("casadi_blas")  # not loaded yet: look again next time
        return None
    try:
        return int(library.openblas_get_num_threads())  # type: ignore[union-attr]
    except AttributeError:
        return None


def _find_casadi_blas():
    try:
        with open("/proc/self/maps", encoding="utf-8") as handle:
            paths = {line.split()[-1] for line in handle if "casadi-tp-openblas" in line}
    except OSError:
        return None
    if not paths:
        return None
    import ctypes

    try:
        return ctypes.CDLL(sorted(paths)[0])
    except OSError:
        return None


@functools.lru_cache(maxsize=1)
def _versions_cached() -> tuple[tuple[str, str | None], ...]:
    return tuple(_versions().items())


def _versions(names=_DECIDING_PACKAGES) -> dict[str, str | None]:
    found: dict[str, str | None] = {}
    for name in names:
        try:
            found[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            found[name] = None
    return found


@functools.lru_cache(maxsize=1)
def _glibc() -> str:
    name, version = platform.libc_ver()
    return f"{name} {version}".strip() or "unknown"


def _base_facts() -> dict[str, object]:
    """What every environment record holds, pinned or not: machine, OS, C library, Python, numeric wheels."""
    return {
        "machine": platform.machine(),
        "system": platform.system(),
        "libc": _glibc(),
        "python": ".".join(platform.python_version_tuple()[:2]),  # 3.12 changed sum() of floats
        "packages": dict(_versions_cached()),
    }


def _identity(deciding: Mapping[str, object]) -> str:
    return hashlib.sha256(json.dumps(deciding, sort_keys=True).encode()).hexdigest()[:16]


def pinned_identity() -> str:
    """The identity a process pinned on this machine has (the same on every supported CPU)."""
    return _identity({"pin": PIN_VERSION, **_base_facts()})


@functools.lru_cache(maxsize=1)
def _measured() -> dict[str, object]:
    import numpy as np
    import scipy.linalg  # noqa: F401  (loads scipy's OpenBLAS, so both builds are checked)
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    try:
        from threadpoolctl import threadpool_info

        blas = [
            {
                "library": "numpy"
                if "numpy" in str(info.get("filepath"))
                else "scipy"
                if "scipy" in str(info.get("filepath"))
                else str(info.get("prefix")),
                "internal_api": info.get("internal_api"),
                "version": info.get("version"),
                "kernel": info.get("architecture"),
                "threads": info.get("num_threads"),
            }
            for info in threadpool_info()
            if info.get("user_api") == "blas"
        ]
    except ImportError:
        blas = []
    flags = _cpu_flags()
    return {
        "cpu": cpu_model(),
        "cpu_has_avx2_fma": {"avx2", "fma"} <= flags,
        "blas": sorted(blas, key=lambda b: str(b["library"])),
        "numpy_simd": [name for name in __cpu_dispatch__ if __cpu_features__.get(name)],
        "numpy_version": np.__version__,
        "libm": _libm_variant(),
        "optional_packages": _versions(_OPTIONAL_PACKAGES),
    }


def _problems(measured: Mapping[str, object]) -> list[str]:
    """Why this process is not in the pinned environment (empty: it is)."""
    if not supported_machine():
        return [f"{platform.system()} on {platform.machine()} (the pin is defined for Linux on x86-64)"]
    problems = []
    if not measured["cpu_has_avx2_fma"]:
        problems.append("the CPU lacks AVX2 or FMA")
    libraries = {b["library"]: b for b in measured["blas"]}  # type: ignore[index, union-attr]
    for name in ("numpy", "scipy"):
        info = libraries.get(name)
        if info is None:
            problems.append(f"{name}'s OpenBLAS not found by threadpoolctl")
        elif info["kernel"] != OPENBLAS_KERNEL:
            problems.append(f"{name}'s OpenBLAS runs {info['kernel']} kernels (pinned: {OPENBLAS_KERNEL}; numpy was imported before furuta_bench?)")
    if measured["numpy_simd"]:
        problems.append(f"numpy dispatches {', '.join(measured['numpy_simd'])} loops (pinned: its {_NUMPY_BASELINE} baseline only)")  # type: ignore[arg-type]
    if measured["libm"] != "fma":
        problems.append(f"libm runs its {measured['libm']} variant (pinned: the FMA variant; a glibc.cpu.hwcaps tunable?)")
    return problems


def _threads_problems(measured: Mapping[str, object]) -> list[str]:
    problems = [f"{b['library']}'s OpenBLAS uses {b['threads']} threads (pinned: 1)" for b in measured["blas"] if b["threads"] != 1]  # type: ignore[union-attr]
    casadi = _casadi_blas_threads()
    if casadi not in (None, 1):
        problems.append(f"CasADi's OpenBLAS uses {casadi} threads (pinned: 1)")
    return problems


def current() -> dict[str, object]:
    """The numeric environment this process really runs, verified; ``id`` names it.

    ``pinned`` is true only when every check passed; then ``id`` is :func:`pinned_identity`, the
    same on every supported CPU. Otherwise ``problems`` says why and ``id`` also covers the CPU, the
    kernels, the SIMD loops and the libm variant that decided this process's bits.
    """
    measured = _measured_threads(_measured())
    problems = _problems(measured) + _threads_problems(measured)
    record: dict[str, object] = {**_base_facts(), **measured, "pin": PIN_VERSION, "pinned": not problems, "problems": problems}
    if not problems:
        record["id"] = pinned_identity()
    else:
        deciding = {k: record[k] for k in ("machine", "system", "libc", "python", "packages", "cpu", "numpy_simd", "libm")}
        deciding["blas"] = [{k: b[k] for k in ("library", "version", "kernel", "threads")} for b in measured["blas"]]  # type: ignore[union-attr]
        record["id"] = "unpinned-" + _identity(deciding)
    return record


@functools.lru_cache(maxsize=1)
def _blas_controllers() -> tuple:
    """threadpoolctl's handles on the loaded BLAS libraries (found once: asking a handle its thread count
    is a C call, a fresh search of the loaded libraries costs ~1 ms, too much per episode)."""
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:
        return ()
    return tuple(lib for lib in ThreadpoolController().lib_controllers if lib.user_api == "blas")


def _measured_threads(measured: Mapping[str, object]) -> dict[str, object]:
    """``measured`` with the BLAS thread counts read now (threadpoolctl may have changed them since)."""
    threads = {str(lib.filepath): lib.num_threads for lib in _blas_controllers()}
    blas = []
    for entry in measured["blas"]:  # type: ignore[union-attr]
        count = next((n for path, n in threads.items() if entry["library"] in path), entry["threads"])
        blas.append({**entry, "threads": count})
    return {**measured, "blas": blas}


def summary(record: Mapping[str, object]) -> str:
    """One line naming an environment record: ``pinned <id> (...)`` or ``unpinned <id>: why``."""
    if record.get("pinned"):
        kernels = f"OpenBLAS {OPENBLAS_KERNEL} x1, numpy {_NUMPY_BASELINE}, libm FMA"
        return f"pinned {record['id']} ({kernels}; {record.get('libc')}, Python {record.get('python')})"
    problems = record.get("problems") or ["not recorded"]
    return f"{record.get('id', 'unrecorded')} on {record.get('cpu', 'an unknown CPU')}: {'; '.join(problems)}"  # type: ignore[arg-type]


def tag(record: Mapping[str, object] | None) -> dict[str, object]:
    """The short form of a record kept in ``metrics.json`` (resume and comparisons read it)."""
    if not record:
        return {"id": "unrecorded", "pinned": False, "summary": "not recorded"}
    return {"id": record.get("id", "unrecorded"), "pinned": bool(record.get("pinned")), "summary": summary(record)}


def expected_for_workers(local: bool = True) -> dict[str, object]:
    """The tag of the environment that worker processes started from here run in: the pinned one where
    the pin applies (they start with :func:`pinned_environ`), else this process's own."""
    if local and _pin_applies():
        return {"id": pinned_identity(), "pinned": True, "summary": f"pinned {pinned_identity()}"}
    return tag(current())


def notice_once(record: Mapping[str, object], stream=None) -> None:
    """Say in one line, once per process, that results are made outside the pinned environment."""
    if record.get("pinned") or _STATE.get("noticed") or os.environ.get(NOTICE_VARIABLE) == "1":
        return
    _STATE["noticed"] = True
    print(f"furuta-bench: numeric environment not pinned, results are recorded as {summary(record)}", file=stream or sys.stderr, flush=True)


_STATE["start_environ"] = dict(os.environ)
