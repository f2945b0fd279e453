"""How an episode ends and what happened in it: a closed set of statuses and typed events.

The strings are the values written to results files and shown in tables, so they never change.
"""

from __future__ import annotations

import dataclasses
import enum

__all__ = ["Status", "Event"]


class Status(str, enum.Enum):
    """Why an episode ended. ``COMPLETED`` is the only status of an episode that ran its whole duration."""

    COMPLETED = "completed"
    ARM_TRIP = "arm_trip"
    """A Furuta arm beyond its watchdog angle (the QUBE's cable limit)."""
    FELL = "fell"
    """A balancing robot's body pitch beyond its watchdog angle."""
    WATCHDOG_TRIP = "watchdog_trip"
    """Any other device watchdog."""
    DIVERGED = "diverged"
    """The simulated state became non-finite or exploded, or MuJoCo flagged an instability."""
    CONTROLLER_FAULT = "controller_fault"
    """The controller raised, or returned something that is not a finite command of the right shape."""

    def __str__(self) -> str:
        return self.value


@dataclasses.dataclass(frozen=True)
class Event:
    """One thing that happened at simulated time ``time`` (s): a trip, a divergence, a fault."""

    time: float
    kind: Status
    detail: str

    def to_dict(self) -> dict[str, object]:
        return {"time": self.time, "kind": self.kind.value, "detail": self.detail}

    @classmethod
    def from_dict(cls, data) -> Event:
        return cls(time=float(data["time"]), kind=Status(data["kind"]), detail=str(data["detail"]))
