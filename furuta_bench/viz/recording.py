"""rerun recordings (``.rrd``) written in one go with ``send_columns`` (one call per series).

rerun-sdk is an optional dependency (``pip install "furuta-bench[viz]"``, pinned exactly:
files load only one minor version back). Per-call logging costs ~100 us in Python, so series
are sent as whole columns after the run, never from inside a loop over time steps.
"""

from __future__ import annotations

import dataclasses
import os
import pathlib
from collections.abc import Sequence

import numpy as np

from furuta_bench.errors import ConfigError
from furuta_bench.io import write_atomic

__all__ = ["RERUN_INSTALL_HINT", "Series", "require_rerun", "write_timeseries_recording"]

RERUN_INSTALL_HINT = 'rerun recordings need rerun-sdk: pip install "furuta-bench[viz]"  (or pass --no-rerun)'


@dataclasses.dataclass(frozen=True)
class Series:
    """One scalar time series: entity path, times (s), values, display name and RGB colour."""

    path: str
    times: np.ndarray
    values: np.ndarray
    name: str
    color: tuple[int, int, int]


def require_rerun():
    """Import rerun or raise ConfigError with the install command."""
    try:
        import rerun
    except ImportError:
        raise ConfigError(RERUN_INSTALL_HINT) from None
    return rerun


def write_timeseries_recording(
    path: str | os.PathLike,
    *,
    application_id: str,
    recording_id: str,
    series: Sequence[Series],
    views: Sequence[tuple[str, str]],
) -> pathlib.Path:
    """Write an ``.rrd`` with the given series on a ``time`` (duration) timeline.

    Args:
        views: ``(title, origin)`` pairs, one time-series panel each, stacked in the default
            blueprint; ``origin`` is an entity-path prefix of the series it shows.
    """
    rr = require_rerun()
    import rerun.blueprint as rrb

    blueprint = rrb.Blueprint(
        rrb.Vertical(*(rrb.TimeSeriesView(origin=origin, name=title) for title, origin in views)),
        collapse_panels=True,
    )

    def write(temp: pathlib.Path) -> None:
        recording = rr.RecordingStream(application_id, recording_id=recording_id)
        recording.save(str(temp), default_blueprint=blueprint)
        for s in series:
            recording.log(s.path, rr.SeriesLines(colors=[list(s.color)], names=[s.name]), static=True)
            recording.send_columns(
                s.path,
                indexes=[rr.TimeColumn("time", duration=np.asarray(s.times, dtype=float))],
                columns=rr.Scalars.columns(scalars=np.asarray(s.values, dtype=float)),
            )
        recording.flush()
        recording.disconnect()

    return write_atomic(path, write)
