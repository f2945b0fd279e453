"""Print a Markdown table (median / p99 / max in microseconds, unsolved) from a pytest-benchmark JSON.

Usage:  python benchmarks/summarize.py benchmarks/results/<machine>/mpc.json
"""

import json
import sys


def main(path: str) -> None:
    data = json.load(open(path))
    print(f"machine: {data['machine_info'].get('cpu', {}).get('brand_raw', '?')}, {data['machine_info'].get('node', '')}")
    print("| benchmark | median (us) | p99 (us) | max (us) | unsolved / solves |")
    print("|---|---|---|---|---|")
    for bench in data["benchmarks"]:
        info, stats = bench.get("extra_info", {}), bench["stats"]
        p99 = info.get("p99_us")
        unsolved = f"{info['unsolved']} / {info['solves']}" if "unsolved" in info else "-"
        print(f"| {bench['name']} | {stats['median'] * 1e6:.1f} | {'-' if p99 is None else f'{p99:.1f}'} | {stats['max'] * 1e6:.1f} | {unsolved} |")


if __name__ == "__main__":
    main(sys.argv[1])
