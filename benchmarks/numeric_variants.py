"""What decides a trajectory's last bits: episodes under every start-up variant this machine supports, without and with the pin.

    python benchmarks/numeric_variants.py                          # prints the table
    python benchmarks/regenerate_docs.py --part variants           # commits docs/data/variants.json, writes docs/determinism.md

Each variant starts a fresh process with some of OpenBLAS's kernel and thread variables, numpy's
CPU-feature variables and glibc's hwcaps tunable (the libm variant) set. "unpinned" imports numpy
before furuta_bench, so the variables act as given (what a machine of that kind would run);
"pinned" starts through the CLI's entry (``python -m furuta_bench``'s exec rule and
``import furuta_bench`` first), so the pin overrides them. Each cell is the control effort (V^2 s)
and the first digits of the sha256 of the arrays x, y, u_applied; the CPU time of the four episodes is
machine-dependent (the pin's cost: the matrices are tiny).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CASES = (
    ("qube/square-v1", "lqr", None),
    ("qube/input-pulses-v1", "mpc_disturbance", None),
    ("srv02/tvmpc-case-a-v1", "tvmpc_case_a", 3.0),
    ("qube/square-v1", "nmpc", None),
)
VARIANTS = {
    "as started (this CPU's defaults)": {},
    "OPENBLAS_CORETYPE=SkylakeX (AVX-512)": {"OPENBLAS_CORETYPE": "SkylakeX"},
    "OPENBLAS_CORETYPE=Haswell (AVX2: what an AMD EPYC picks)": {"OPENBLAS_CORETYPE": "Haswell"},
    "OPENBLAS_CORETYPE=Sandybridge (AVX)": {"OPENBLAS_CORETYPE": "Sandybridge"},
    "OPENBLAS_CORETYPE=Prescott (SSE3)": {"OPENBLAS_CORETYPE": "Prescott"},
    "OPENBLAS_NUM_THREADS=1": {"OPENBLAS_NUM_THREADS": "1"},
    "Haswell, 1 thread": {"OPENBLAS_CORETYPE": "Haswell", "OPENBLAS_NUM_THREADS": "1"},
    "Haswell, 1 thread, NPY_ENABLE_CPU_FEATURES=X86_V2": {
        "OPENBLAS_CORETYPE": "Haswell",
        "OPENBLAS_NUM_THREADS": "1",
        "NPY_ENABLE_CPU_FEATURES": "X86_V2",
    },
    "Haswell, 1 thread, libm SSE2 (GLIBC_TUNABLES=glibc.cpu.hwcaps=-FMA,-AVX2)": {
        "OPENBLAS_CORETYPE": "Haswell",
        "OPENBLAS_NUM_THREADS": "1",
        "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-FMA,-AVX2",
    },
}
_CLEARED = (
    "OPENBLAS_CORETYPE",
    "OPENBLAS_NUM_THREADS",
    "OMP_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NPY_ENABLE_CPU_FEATURES",
    "NPY_DISABLE_CPU_FEATURES",
    "GLIBC_TUNABLES",
)
_CHILD = """
import json, sys, time
{first}
from furuta_bench.core import numeric_env
from furuta_bench.execution.goldens import array_hash
from furuta_bench.sim.metrics import episode_metrics
from furuta_bench.execution.registry import load_controller
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import get_scenario
out = []
started = time.process_time()
for scenario_id, controller, duration in json.loads(sys.argv[1]):
    scenario = get_scenario(scenario_id)
    if duration is not None:
        scenario = scenario.with_settings({{"duration": duration}})
    t = run(scenario, load_controller(controller), 0, controller_name=controller)
    out.append([episode_metrics(t, scenario)["control_effort_V2s"], array_hash(t.x, t.y, t.u_applied)[:8]])
env = numeric_env.current()
print(json.dumps({{"cells": out, "cpu_s": time.process_time() - started, "env": numeric_env.summary(env)}}))
"""


def _run(first: str, variant: dict[str, str], exec_rule: bool) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in _CLEARED and not k.startswith("FURUTA_BENCH_")}
    env.update(variant, FURUTA_BENCH_QUIET_NUMERIC_ENV="1")
    code = _CHILD.format(first=first)
    if exec_rule:  # the CLI's rule: exec once in the pinned environment when started outside it
        code = "from furuta_bench.core import numeric_env as _n\n_n.exec_pinned_if_needed()\n" + code
    done = subprocess.run([sys.executable, "-c", code, json.dumps(CASES)], env=env, capture_output=True, text=True, timeout=900, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


MODES = (("unpinned", "import numpy, scipy.linalg", False), ("pinned", "", True))


def measure() -> dict:
    """Every variant's cells, unpinned and pinned (18 processes, about 2 minutes on 2 cores)."""
    import platform

    from furuta_bench.core.numeric_env import cpu_model

    rows = []
    for mode, first, exec_rule in MODES:
        for name, variant in VARIANTS.items():
            result = _run(first, variant, exec_rule)
            rows.append({"mode": mode, "variant": name, "cells": result["cells"], "cpu_s": result["cpu_s"], "environment": result["env"]})
            print(f"{mode}: {name}: {result['cells']}  # {result['env']}", file=sys.stderr, flush=True)
    return {"cpu": f"{cpu_model()} ({platform.machine()})", "cases": [f"{s} x {c}" for s, c, _ in CASES], "rows": rows}


def effort(data: dict, mode: str, variant: str, case: int) -> float:
    """The control effort of one cell of :func:`measure`'s result."""
    (row,) = [r for r in data["rows"] if r["mode"] == mode and r["variant"] == variant]
    return row["cells"][case][0]


def table(data: dict) -> str:
    """:func:`measure`'s result as a Markdown table (the CPU-time column is this machine's)."""
    header = "| started with | " + " | ".join(data["cases"]) + " | CPU s, 4 episodes * |"
    lines = [f"CPU: {data['cpu']}; `python benchmarks/numeric_variants.py`.", "", header, "|---|" + "---|" * (len(data["cases"]) + 1)]
    for row in data["rows"]:
        cells = " | ".join(f"{e:.4f} `{digest}`" for e, digest in row["cells"])
        lines.append(f"| {row['mode']}: {row['variant']} | {cells} | {row['cpu_s']:.2f} |")
    return "\n".join(lines)


def main() -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    print(table(measure()))


if __name__ == "__main__":
    main()
