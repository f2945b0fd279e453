"""Every count a command or file may ask for, with its cap: checked before anything is built.

A count beyond its cap (``--grid mp=0.02:0.03:1000000000``, ``--seeds 1e9``, ``levels = 10**7``)
would otherwise exhaust memory or run for years before any check saw it; here it is one line,
exit 2. The caps are generous for real studies (a full RealAIGym study is 21 levels x 10
repetitions) and stated in ``furuta-bench list --settings``.
"""

from __future__ import annotations

from furuta_bench.core.errors import ConfigError

__all__ = ["COUNT_CAPS", "check_count"]

COUNT_CAPS = {
    "grid values": 100_000,
    "grid points": 100_000,
    "seeds": 100_000,
    "episodes": 1_000_000,
    "levels": 1_000,
    "repetitions": 1_000,
    "perturbation episodes": 10_000,
}
"""What is counted -> the largest count one command may ask for."""


def check_count(what: str, count: object, where: str, *, low: int = 1) -> int:
    """``count`` if it is a whole number in ``[low, COUNT_CAPS[what]]``, else a ConfigError naming ``where``."""
    cap = COUNT_CAPS[what]
    if isinstance(count, bool) or not isinstance(count, int) or not low <= count <= cap:
        shown = f"{count:,}" if isinstance(count, int) and not isinstance(count, bool) else repr(count)
        raise ConfigError(f"{where}: expected a whole number of {what} in [{low}, {cap:,}], got {shown}")
    return count
