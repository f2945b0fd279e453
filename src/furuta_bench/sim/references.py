"""Arm-angle reference signals ``theta_ref(t)`` (rad), callable on floats and numpy arrays.

Built from plain data (a scenario's ``[reference]`` table) by :func:`make_reference`, so a
scenario file fully describes its reference. All are pure functions of time: a controller may
evaluate them ahead for preview.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from furuta_bench.core.errors import ConfigError

__all__ = [
    "Constant",
    "Step",
    "SquareWave",
    "Ramp",
    "CubicPolynomial",
    "Sinusoids",
    "RaisedCosine",
    "REFERENCE_KINDS",
    "make_reference",
]


@dataclasses.dataclass(frozen=True)
class Constant:
    """``theta_ref = value``."""

    value: float = 0.0

    def __call__(self, t):
        return np.full(np.shape(t), self.value) if np.ndim(t) else float(self.value)


@dataclasses.dataclass(frozen=True)
class Step:
    """``initial`` before ``time``, ``value`` from then on (seed 002 Fig. 26/31: pi/4)."""

    value: float
    time: float = 0.0
    initial: float = 0.0

    def __call__(self, t):
        out = np.where(np.asarray(t, dtype=float) >= self.time, self.value, self.initial)
        return out if np.ndim(t) else float(out)


@dataclasses.dataclass(frozen=True)
class SquareWave:
    """``+-amplitude`` around ``offset``, starting positive at ``start`` (seed 002 Fig. 20: pi/4)."""

    amplitude: float
    period: float
    start: float = 0.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        if not self.period > 0.0:
            raise ConfigError(f"square reference: period must be > 0 s, got {self.period!r}")

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        phase = np.floor((t - self.start) / (0.5 * self.period))
        value = np.where(t < self.start, self.offset, self.offset + np.where(phase % 2 == 0, self.amplitude, -self.amplitude))
        return value if value.ndim else float(value)


@dataclasses.dataclass(frozen=True)
class Ramp:
    """``initial + slope * (t - start)`` after ``start`` (seed 002 Fig. 29 drives it into |theta| <= pi/2)."""

    slope: float
    start: float = 0.0
    initial: float = 0.0

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        value = self.initial + self.slope * np.maximum(t - self.start, 0.0)
        return value if value.ndim else float(value)


@dataclasses.dataclass(frozen=True)
class CubicPolynomial:
    """Seed 000 eq. (38)-(39): position ``theta0 -> theta_f`` over ``[0, t_f]`` with a linear acceleration.

    The boundary accelerations solve eq. (38) for the boundary velocities ``v0``, ``v_f``;
    eq. (39) gives ``theta(t) = theta0 + v0 t + w0 t^2 / 2 + (w_f - w0) t^3 / (6 t_f)``. After
    ``t_f`` it continues at the final velocity ``v_f`` (so it holds ``theta_f`` when ``v_f = 0``).
    """

    theta0: float
    theta_f: float
    t_f: float
    v0: float = 0.0
    v_f: float = 0.0

    def __post_init__(self) -> None:
        if not self.t_f > 0.0:
            raise ConfigError(f"cubic reference: t_f must be > 0 s, got {self.t_f!r}")

    def accelerations(self) -> tuple[float, float]:
        """``(w0, w_f)`` from eq. (38)."""
        tf = self.t_f
        matrix = np.array([[tf - tf / 2.0, tf / 2.0], [tf**2 / 2.0 - tf**2 / 6.0, tf**2 / 6.0]])
        rhs = np.array([self.v_f - self.v0, self.theta_f - self.theta0 - self.v0 * tf])
        w0, wf = np.linalg.solve(matrix, rhs)
        return float(w0), float(wf)

    def __call__(self, t):
        w0, wf = self.accelerations()
        tc = np.clip(np.asarray(t, dtype=float), 0.0, self.t_f)
        value = self.theta0 + self.v0 * tc + 0.5 * w0 * tc**2 + (wf - w0) * tc**3 / (6.0 * self.t_f)
        late = np.asarray(t, dtype=float) > self.t_f
        value = np.where(late, self.theta_f + self.v_f * (np.asarray(t, dtype=float) - self.t_f), value)
        return value if value.ndim else float(value)


@dataclasses.dataclass(frozen=True)
class Sinusoids:
    """``a1 sin(w1 t) + a2 sin(w2 t)`` (seed 004: ``0.6 sin t + 0.4 sin 4t``)."""

    a1: float = 0.6
    w1: float = 1.0
    a2: float = 0.4
    w2: float = 4.0

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        value = self.a1 * np.sin(self.w1 * t) + self.a2 * np.sin(self.w2 * t)
        return value if value.ndim else float(value)


@dataclasses.dataclass(frozen=True)
class RaisedCosine:
    """``amplitude (1 - cos(2 pi (t - start) / period))`` after ``start``, 0 before (seed 003's ILC
    trial ``r = 1 - cos(2 pi t / T)``: from rest, one period out and back)."""

    amplitude: float
    period: float
    start: float = 0.0

    def __post_init__(self) -> None:
        if not self.period > 0.0:
            raise ConfigError(f"raised_cosine reference: period must be > 0 s, got {self.period!r}")

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        value = np.where(t < self.start, 0.0, self.amplitude * (1.0 - np.cos(2.0 * math.pi * (t - self.start) / self.period)))
        return value if value.ndim else float(value)


REFERENCE_KINDS = {
    "constant": Constant,
    "step": Step,
    "square": SquareWave,
    "ramp": Ramp,
    "cubic": CubicPolynomial,
    "sinusoids": Sinusoids,
    "raised_cosine": RaisedCosine,
}


def make_reference(table: Mapping[str, object], where: str = "reference"):
    """Build a reference from ``{"kind": ..., <its fields>}``; ConfigError names the bad field.

    Angles may be given in degrees with a ``_deg`` suffix (``theta0_deg = -20``).
    """
    fields = dict(table)
    kind = fields.pop("kind", "constant")
    if kind not in REFERENCE_KINDS:
        raise ConfigError(f"{where}.kind: unknown reference {kind!r}; expected one of: {', '.join(REFERENCE_KINDS)}")
    cls = REFERENCE_KINDS[kind]
    known = {f.name for f in dataclasses.fields(cls)}
    values: dict[str, float] = {}
    for key, value in fields.items():
        name, factor = (key[:-4], math.pi / 180.0) if key.endswith("_deg") else (key, 1.0)
        if name not in known:
            raise ConfigError(f"{where}.{key}: not a field of a {kind} reference (fields: {', '.join(sorted(known))})")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"{where}.{key}: expected a finite number, got {value!r}")
        values[name] = float(value) * factor
    try:
        return cls(**values)
    except TypeError as error:
        raise ConfigError(f"{where}: {kind} reference: {error}") from None
