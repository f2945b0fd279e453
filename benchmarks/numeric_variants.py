"""What decides a trajectory's last bits: episodes under every start-up variant this machine supports, without and with the pin.

    python benchmarks/numeric_variants.py                          # prints the table
    python benchmarks/regenerate_docs.py --part variants           # writes it into docs/determinism.md

Each variant starts a fresh process with some of OpenBLAS's kernel and thread variables, numpy's
CPU-feature variables and glibc's hwcaps tunable (the libm variant) set. "unpinned" imports numpy
before furuta_bench, so the variables act as given (what a machine of that kind would run);
"pinned" starts through the CLI's entry (``python -m furuta_bench.cli``'s exec rule and
``import furuta_bench`` first), so the pin overrides them. Each cell is the control effort (V^2 s)
and the first digits of the sha256 of the arrays x, y, u_applied.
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
import json, sys
{first}
from furuta_bench import numeric_env
from furuta_bench.goldens import array_hash
from furuta_bench.metrics import episode_metrics
from furuta_bench.registry import load_controller
from furuta_bench.runner import run
from furuta_bench.scenarios import get_scenario
out = []
for scenario_id, controller, duration in json.loads(sys.argv[1]):
    scenario = get_scenario(scenario_id)
    if duration is not None:
        scenario = scenario.with_settings({{"duration": duration}})
    t = run(scenario, load_controller(controller), 0, controller_name=controller)
    out.append([episode_metrics(t, scenario)["control_effort_V2s"], array_hash(t.x, t.y, t.u_applied)[:8]])
env = numeric_env.current()
print(json.dumps({{"cells": out, "env": numeric_env.summary(env)}}))
"""


def _run(first: str, variant: dict[str, str], exec_rule: bool) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in _CLEARED and not k.startswith("FURUTA_BENCH_")}
    env.update(variant, FURUTA_BENCH_QUIET_NUMERIC_ENV="1")
    code = _CHILD.format(first=first)
    if exec_rule:  # the CLI's rule: exec once in the pinned environment when started outside it
        code = "from furuta_bench import numeric_env as _n\n_n.exec_pinned_if_needed()\n" + code
    done = subprocess.run([sys.executable, "-c", code, json.dumps(CASES)], env=env, capture_output=True, text=True, timeout=900, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def table() -> str:
    import platform

    from furuta_bench.numeric_env import _cpu_model

    header = "| started with | " + " | ".join(f"{s} x {c}" for s, c, _ in CASES) + " |"
    lines = [f"CPU: {_cpu_model()} ({platform.machine()}); `python benchmarks/numeric_variants.py`.", "", header, "|---|" + "---|" * len(CASES)]
    for mode, first, exec_rule in (("unpinned", "import numpy, scipy.linalg", False), ("pinned", "", True)):
        for name, variant in VARIANTS.items():
            result = _run(first, variant, exec_rule)
            cells = " | ".join(f"{effort:.4f} `{digest}`" for effort, digest in result["cells"])
            lines.append(f"| {mode}: {name} | {cells} |")
            print(lines[-1], "  #", result["env"], file=sys.stderr, flush=True)
    return "\n".join(lines)


def main() -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    print(table())


if __name__ == "__main__":
    main()
