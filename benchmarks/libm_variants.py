"""Where glibc's two x86-64 libm variants (FMA and SSE2) differ: the source of furuta_bench.core.numeric_env's libm canaries.

    python benchmarks/libm_variants.py

Evaluates math.sin, cos, tan, atan, tanh, exp, log, atan2 and pow on 50,000 random arguments in a
process started as is (glibc picks the FMA variant on an AVX2 + FMA CPU) and in one started with
``GLIBC_TUNABLES=glibc.cpu.hwcaps=-FMA,-AVX2`` (the SSE2 variant), and prints, per function, how
many results differ in their last bits and the first argument that does (docs/determinism.md).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

COUNT = 50_000
_CHILD = """
import json, math, random
random.seed(1)
xs = [random.uniform(-10, 10) for _ in range({count})]
out = {{}}
for name in ("sin", "cos", "tan", "atan", "tanh", "exp"):
    out[name] = [getattr(math, name)(x).hex() for x in xs]
out["log"] = [math.log(abs(x) + 1e-3).hex() for x in xs]
out["atan2"] = [math.atan2(abs(x), 1.7).hex() for x in xs]
out["pow"] = [math.pow(abs(x), 1.7).hex() for x in xs]
print(json.dumps({{"xs": [x.hex() for x in xs], "out": out}}))
"""


def _evaluate(tunables: str | None) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "GLIBC_TUNABLES"}
    if tunables:
        env["GLIBC_TUNABLES"] = tunables
    done = subprocess.run([sys.executable, "-c", _CHILD.format(count=COUNT)], env=env, capture_output=True, text=True, check=True, timeout=600)
    return json.loads(done.stdout)


def table() -> str:
    """The Markdown table of the two variants' differences on this machine's glibc."""
    import platform

    fma, sse2 = _evaluate(None), _evaluate("glibc.cpu.hwcaps=-FMA,-AVX2")
    lines = [
        f"{' '.join(platform.libc_ver())}; `python benchmarks/libm_variants.py`.",
        "",
        f"| function | results differing of {COUNT} | first such argument: FMA variant / SSE2 variant |",
        "|---|---|---|",
    ]
    for name, values in fma["out"].items():
        differing = [i for i, (a, b) in enumerate(zip(values, sse2["out"][name])) if a != b]
        example = f"{fma['xs'][differing[0]]}: {values[differing[0]]} / {sse2['out'][name][differing[0]]}" if differing else "-"
        lines.append(f"| {name} | {len(differing)} ({100.0 * len(differing) / COUNT:.3f} %) | {example} |")
    return "\n".join(lines)


def main() -> None:
    print(table())


if __name__ == "__main__":
    main()
