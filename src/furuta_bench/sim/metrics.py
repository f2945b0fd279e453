"""Metrics computed from a recorded Trajectory (never from inside the loop).

Time-domain indicators of seed 001 Table 1 (settling time of pendulum and arm, overshoot,
rise time, steady-state error) plus tracking errors, control effort, saturation, constraint
violations, swing-up time, success and controller compute time. The bands are stated with
each value, so a table is never ambiguous.

Definitions:
- settling time: the first time after which the signal stays inside ``target +- band`` to the
  end (None if it never settles). Bands: pendulum 2 deg around upright; arm 2 % of the
  reference change (our choice, the usual 2 % criterion: seed 001 states none), at least 1 deg.

The channels come from the scenario's device: "theta" below is its tracked channel and "alpha"
its balanced one (wrapped to [-pi, pi) when it is an angle). A device without a balanced
channel (the inertia disk) has no pendulum metrics and no balance criterion.
- overshoot: for a reference step, the peak beyond the final reference as % of the step.
- rise time: 10 % -> 90 % of the step.
- steady-state error: mean |theta - theta_ref| over the last second.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices.furuta.conventions import wrap_to_pi
from furuta_bench.sim.scenarios import Scenario, SuccessSpec
from furuta_bench.sim.trajectory import Trajectory

__all__ = [
    "PENDULUM_BAND",
    "settling_time",
    "LevelSettling",
    "level_settling",
    "rise_time",
    "overshoot_percent",
    "integral",
    "compute_time_stats",
    "TIMING_KEYS",
    "WARMUP_TICKS",
    "success",
    "episode_metrics",
]

PENDULUM_BAND = math.radians(2.0)
ARM_BAND_FRACTION = 0.02
ARM_BAND_MIN = math.radians(1.0)


def settling_time(t: np.ndarray, signal: np.ndarray, target, band: float, start: float = 0.0) -> float | None:
    """Time, counted from ``start``, after which ``|signal - target| <= band`` holds to the end.

    None if the signal is still outside the band at the last sample.
    """
    t = np.asarray(t, dtype=float)
    error = np.abs(np.asarray(signal, dtype=float) - target)
    considered = t >= start - 1e-12
    outside = np.flatnonzero(considered & (error > band))
    if outside.size == 0:
        return float(t[considered][0]) - start if considered.any() else None
    last = outside[-1]
    if last + 1 >= len(t):
        return None
    return float(t[last + 1]) - start


def rise_time(t: np.ndarray, signal: np.ndarray, initial: float, final: float, start: float = 0.0) -> float | None:
    """Time from 10 % to 90 % of a step ``initial -> final`` that starts at ``start``."""
    t = np.asarray(t, dtype=float)
    step = final - initial
    if step == 0.0:
        return None
    progress = (np.asarray(signal, dtype=float) - initial) / step
    after = t >= start - 1e-12
    ten = np.flatnonzero(after & (progress >= 0.1))
    ninety = np.flatnonzero(after & (progress >= 0.9))
    if ten.size == 0 or ninety.size == 0:
        return None
    return float(t[ninety[0]] - t[ten[0]])


def overshoot_percent(signal: np.ndarray, initial: float, final: float) -> float | None:
    """Peak beyond ``final`` in the step's direction, % of ``|final - initial|`` (0 if none)."""
    step = final - initial
    if step == 0.0:
        return None
    beyond = (np.asarray(signal, dtype=float) - final) * math.copysign(1.0, step)
    return float(max(beyond.max(), 0.0) / abs(step) * 100.0)


def integral(t: np.ndarray, values: np.ndarray) -> float:
    """Zero-order-hold integral of per-tick values: ``sum(values) * T``."""
    if len(values) == 0:
        return 0.0
    return float(np.sum(values) * (t[1] - t[0]))


TIMING_KEYS = (
    "compute_median_us",
    "compute_p99_us",
    "compute_max_us",
    "compute_first_tick_us",
    "deadline_misses",
    "deadline_misses_after_warmup",
    "realtime_success",
    "wall_time_s",
    "real_time_factor",
)
"""Metrics that depend on the machine (wall time); tables keep them apart from the deterministic ones."""

WARMUP_TICKS = 1
"""The first tick may build caches or JIT code (swingup_lqr's first step takes ~16 ms): its
compute time is reported on its own and not counted against the real-time verdict."""


def compute_time_stats(compute_time: np.ndarray, period: float) -> dict[str, float | int | bool | None]:
    """Median, p99 and max of the controller's compute time (microseconds), deadline misses, and
    the real-time verdict: no ``step`` after the warm-up tick took longer than the control period.

    Machine-dependent (see :data:`TIMING_KEYS`). A tick the controller skipped because it was still
    busy (``deadline = "hold"``) has no compute time and is not counted twice.
    """
    measured = np.asarray(compute_time, dtype=float)
    if measured.size == 0 or np.all(np.isnan(measured)):
        return {
            "compute_median_us": math.nan,
            "compute_p99_us": math.nan,
            "compute_max_us": math.nan,
            "compute_first_tick_us": math.nan,
            "deadline_misses": 0,
            "deadline_misses_after_warmup": 0,
            "realtime_success": None,
        }
    us = measured[~np.isnan(measured)] * 1e6
    after = measured[WARMUP_TICKS:]
    misses_after = int(np.sum(after[~np.isnan(after)] > period))
    return {
        "compute_median_us": float(np.median(us)),
        "compute_p99_us": float(np.percentile(us, 99)),
        "compute_max_us": float(us.max()),
        "compute_first_tick_us": float(measured[0] * 1e6) if not np.isnan(measured[0]) else math.nan,
        "deadline_misses": int(np.sum(measured[~np.isnan(measured)] > period)),
        "deadline_misses_after_warmup": misses_after,
        "realtime_success": misses_after == 0,
    }


@dataclasses.dataclass(frozen=True)
class LevelSettling:
    """One level of the reference: when it began, its change, the band, and how it went."""

    start: float
    """Time of the change, s."""
    level: float
    """The new level, rad."""
    change: float
    """New level minus the previous one, rad."""
    band: float
    """``fraction * |change|``, rad."""
    settling_time: float | None
    """From the change until the angle stays inside the band up to the next change, s (None: never)."""
    settled: bool


def level_settling(t: np.ndarray, angle: np.ndarray, reference: np.ndarray, initial: float, fraction: float = 0.02) -> list[LevelSettling]:
    """Settling of ``angle`` (samples at times ``t``) at each level of the sampled ``reference``.

    ``initial`` is the level before the first sample (the initial angle for a scenario that
    starts at rest: a reference equal to it at t = 0 is no change).
    """
    t, angle, reference = (np.asarray(v, dtype=float) for v in (t, angle, reference))
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    changes = [0] if reference[0] != initial else []
    changes += [int(i) for i in np.nonzero(np.diff(reference) != 0.0)[0] + 1]
    changes = [i for i in changes if i < len(t) - 1]  # a change at the last sample acts after the episode
    results = []
    for n, begin in enumerate(changes):
        end = changes[n + 1] if n + 1 < len(changes) else len(t)
        level = float(reference[begin])
        previous = float(reference[begin - 1]) if begin > 0 else float(initial)
        band = fraction * abs(level - previous)
        outside = np.nonzero(np.abs(angle[begin:end] - level) > band)[0]
        if len(outside) == 0:
            settling = 0.0
        elif outside[-1] == end - begin - 1:
            settling = None
        else:
            settling = float(t[begin + outside[-1]] - t[begin]) + dt
        results.append(LevelSettling(float(t[begin]), level, level - previous, band, settling, settling is not None))
    return results


def _step_of(trajectory: Trajectory) -> tuple[float, float, float] | None:
    """(start time, initial, final) of the first reference change, if the reference is a single step."""
    ref = trajectory.reference
    changes = np.flatnonzero(np.abs(np.diff(ref)) > 1e-12)
    if changes.size == 0:
        return None
    # a single jump (not a ramp or a smooth curve)
    if changes.size == 1 or np.all(np.abs(ref[changes[0] + 1 :] - ref[changes[0] + 1]) < 1e-12):
        return float(trajectory.t[changes[0] + 1]), float(ref[changes[0]]), float(ref[changes[0] + 1])
    return None


def _channels(trajectory: Trajectory, scenario: Scenario) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(tracked, balanced-from-upright) columns of the true state, either None if the device has none."""
    device = scenario.device
    x = trajectory.x
    tracked = x[:, device.tracked_index] if device.tracked is not None else None
    balanced = None
    if device.balanced is not None:
        column = x[:, device.balanced_index]
        balanced = wrap_to_pi(column) if device.state[device.balanced_index].angle else column
    return tracked, balanced


def success(trajectory: Trajectory, spec: SuccessSpec, tracked_limit: float | None, scenario: Scenario | None = None) -> tuple[bool, list[str]]:
    """Whether the episode meets its scenario's criteria, and the reasons when it does not.

    A criterion that cannot be evaluated counts as not met: an upright deadline after the
    episode's end, or a final window longer than the episode.
    """
    reasons = []
    if trajectory.status != "completed":
        event = next((e for e in trajectory.events if e.kind == trajectory.status and e.detail), None)
        reasons.append(f"episode ended early: {trajectory.status}" + (f" at t = {event.time:g} s: {event.detail}" if event else ""))
    t = trajectory.t
    if scenario is not None:
        theta, alpha = _channels(trajectory, scenario)
        duration = scenario.duration
        tracked, balanced = scenario.device.tracked, scenario.device.balanced
    else:  # the Furuta layout
        theta, alpha = trajectory.x[:, 0], wrap_to_pi(trajectory.x[:, 1])
        duration = float(t[-1])
        tracked, balanced = "theta", "alpha"
    if alpha is not None:
        if spec.upright_by > duration + 1e-12:
            reasons.append(f"upright_by = {spec.upright_by} s is after the episode's end ({duration} s): cannot be met")
        late = t >= spec.upright_by - 1e-12
        if late.any() and np.abs(alpha[late]).max() > spec.balanced_band:
            reasons.append(f"|{balanced}| reached {np.abs(alpha[late]).max():.3f} rad > {spec.balanced_band} rad after t = {spec.upright_by} s")
    if spec.tracked_error_band is not None and theta is not None:
        if spec.final_window > duration + 1e-12:
            reasons.append(f"final_window = {spec.final_window} s is longer than the episode ({duration} s): cannot be evaluated")
        final = t >= t[-1] - spec.final_window - 1e-12
        error = np.abs(theta[final] - trajectory.reference[final]).max()
        if error > spec.tracked_error_band:
            reasons.append(f"|{tracked} - {tracked}_ref| = {error:.3f} > {spec.tracked_error_band} in the last {spec.final_window} s")
    if spec.level_band_fraction is not None and theta is not None:
        initial = float(theta[0])
        levels = level_settling(t, theta, trajectory.reference, initial, spec.level_band_fraction)
        unsettled = [f"{lv.start:g} s" for lv in levels if not lv.settled]
        if not levels:
            reasons.append("level_band_fraction: the reference has no level change to evaluate")
        elif unsettled:
            reasons.append(
                f"not within {spec.level_band_fraction:.0%} of the level change before the next one at the change(s) at {', '.join(unsettled)}"
            )
    if tracked_limit is not None and theta is not None:
        excess = np.abs(theta).max() - tracked_limit
        if excess > spec.tracked_limit_tolerance:
            reasons.append(f"|{tracked}| exceeded the limit {tracked_limit:.3f} by {excess:.3f}")
    return not reasons, reasons


def _finite_prefix(trajectory: Trajectory, n_states: int) -> Trajectory:
    if n_states == len(trajectory.t):
        return trajectory
    import dataclasses

    ticks = max(n_states - 1, 0)
    return dataclasses.replace(
        trajectory,
        t=trajectory.t[:n_states],
        x=trajectory.x[:n_states],
        reference=trajectory.reference[:n_states],
        y=trajectory.y[:ticks],
        u_cmd=trajectory.u_cmd[:ticks],
        u_applied=trajectory.u_applied[:ticks],
        compute_time=trajectory.compute_time[:ticks],
        internals={k: v[:ticks] for k, v in trajectory.internals.items()},
    )


METRIC_RENAMES = {
    "rms_theta_error": "rms_tracked_error",
    "max_abs_theta": "max_abs_tracked",
    "rms_alpha": "rms_balanced",
    "max_abs_alpha": "max_abs_balanced",
    "pendulum_band_rad": "balanced_band",
    "settling_time_pendulum": "settling_time_balanced",
    "arm_band_rad": "tracked_band",
    "settling_time_arm": "settling_time_tracked",
    "rise_time_arm": "rise_time_tracked",
    "cvar_0.5_rms_theta_error": "cvar_0.5_rms_tracked_error",
}
"""Schema 2's metric keys (named after the Furuta arm and pendulum) -> schema 3's (named by the channel's role:
the tracked channel, the balanced one), for every device. Readers of saved results apply it."""


def with_current_names(metrics: Mapping) -> dict:
    """``metrics`` with schema 2's keys renamed to the current ones (a current dict comes back equal)."""
    return {METRIC_RENAMES.get(key, key): value for key, value in metrics.items()}


def episode_metrics(trajectory: Trajectory, scenario: Scenario) -> dict[str, object]:
    """All metrics of one episode as a flat, JSON-ready dict.

    A diverged episode's last state may be non-finite: state metrics use the finite samples
    (the episode is not a success anyway); an episode that ended before its first tick gives
    None where there is nothing to measure.
    """
    recorded = trajectory.metadata.get("device")
    if recorded is not None and recorded != scenario.plant:
        raise ConfigError(f"episode_metrics: the trajectory is of device {recorded}, the scenario {scenario.id} of {scenario.plant}")
    if trajectory.x.ndim != 2 or trajectory.x.shape[1] != scenario.device.n_state:
        raise ConfigError(
            f"episode_metrics: the trajectory's states have shape {trajectory.x.shape}; {scenario.plant} has {scenario.device.n_state} states"
        )
    finite = np.all(np.isfinite(trajectory.x), axis=1)
    finite[1:] &= np.cumprod(finite[:-1]).astype(bool)  # stop at the first non-finite sample
    trajectory = _finite_prefix(trajectory, int(finite.sum()))
    t, u = trajectory.t, trajectory.u_applied
    T = scenario.control_period
    theta, alpha = _channels(trajectory, scenario)
    v_limit = scenario.voltage_limit()
    ok, reasons = success(trajectory, scenario.success, scenario.tracked_limit, scenario)
    metrics: dict[str, object] = {
        "scenario": scenario.id,
        "device": scenario.plant,
        "simulator": scenario.simulator,
        "controller": trajectory.metadata.get("controller"),
        "seed": trajectory.metadata.get("seed"),
        "status": trajectory.status.value,
        "success": ok,
        "failure_reasons": reasons,
        "duration_run": float(t[-1]),
        "control_effort_V2s": integral(t, u**2),
        "max_abs_voltage": float(np.abs(u).max()) if len(u) else 0.0,
        "saturated_fraction": float(np.mean(np.abs(u) >= v_limit - 1e-9)) if len(u) else 0.0,
    }
    if theta is not None:
        theta_error = theta - trajectory.reference
        metrics.update(
            rms_tracked_error=float(np.sqrt(np.mean(theta_error**2))),
            max_abs_tracked=float(np.abs(theta).max()),
            steady_state_error=float(np.mean(np.abs(theta_error[t >= t[-1] - 1.0 - 1e-12]))),
        )
    if alpha is not None:
        metrics.update(
            rms_balanced=float(np.sqrt(np.mean(alpha**2))),
            max_abs_balanced=float(np.abs(alpha).max()),
            balanced_band=PENDULUM_BAND,
            settling_time_balanced=settling_time(t, alpha, 0.0, PENDULUM_BAND),
        )
    step = _step_of(trajectory)
    if theta is None:
        pass
    elif step is not None:
        start, initial, final = step
        band = max(ARM_BAND_FRACTION * abs(final - initial), ARM_BAND_MIN)
        metrics.update(
            tracked_band=band,
            settling_time_tracked=settling_time(t, theta, final, band, start=start),
            rise_time_tracked=rise_time(t, theta, initial, final, start=start),
            overshoot_percent=overshoot_percent(theta[t >= start - 1e-12], initial, final),
        )
    else:
        band = ARM_BAND_MIN
        metrics.update(
            tracked_band=band,
            settling_time_tracked=settling_time(t, theta_error, 0.0, band),
            rise_time_tracked=None,
            overshoot_percent=None,
        )
    if scenario.success.level_band_fraction is not None and theta is not None:
        levels = level_settling(t, theta, trajectory.reference, float(theta[0]), scenario.success.level_band_fraction)
        times = [lv.settling_time for lv in levels]
        metrics["levels_settled"] = sum(lv.settled for lv in levels)
        metrics["levels"] = len(levels)
        metrics["level_settling_max"] = None if not levels or None in times else float(max(times))
    if scenario.tracked_limit is not None and theta is not None:
        over = np.abs(theta) - scenario.tracked_limit
        metrics["constraint_violation_max"] = float(max(over.max(), 0.0))
        metrics["constraint_violation_steps"] = int(np.sum(over > 1e-9))
    if alpha is not None and not np.abs(alpha[0]) < scenario.success.balanced_band:  # a swing-up: when did it come up for good?
        metrics["swingup_time"] = settling_time(t, alpha, 0.0, scenario.success.balanced_band)
    metrics.update(compute_time_stats(trajectory.compute_time, T))
    for key in ("solver_failures", "fallback_steps"):
        if key in trajectory.internals:
            metrics[key] = int(np.nansum(trajectory.internals[key]))
    return metrics
