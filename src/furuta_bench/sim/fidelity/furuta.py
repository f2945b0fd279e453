"""Fidelity check: where do the analytic models and the MuJoCo rigid-body simulation part?

Open-loop episodes (free swings from several angles, a chirp and a PRBS voltage) are run on
the MuJoCo plant and on each analytic model variant with the same piecewise-constant input.
For each model we report the max and RMS angle error over the first second and the whole
episode and the time until the error first exceeds 1 degree. The analytic Jacobians at the
upright point are compared with MuJoCo's finite-difference ``mjd_transitionFD``.

The angle error at time t is ``max(|theta_model - theta_mujoco|, |alpha_model - alpha_mujoco|)``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import mujoco
import numpy as np
import scipy.integrate
import scipy.signal

from furuta_bench.core.series import Series
from furuta_bench.devices.furuta.dynamics import UPRIGHT, VARIANTS, FurutaDynamics
from furuta_bench.devices.furuta.params import FurutaParams, params_for
from furuta_bench.devices.mjcf import ModelOptions, load_model
from furuta_bench.sim.fidelity import open_loop
from furuta_bench.sim.plant import MujocoPlant

__all__ = [
    "HOLD",
    "OpenLoopEpisode",
    "default_episodes",
    "error_metrics",
    "mujoco_continuous_jacobians",
    "linearization_errors",
    "FidelityReport",
    "run_fidelity",
]

HOLD = 5e-3
"""Input hold period, s: voltages change every 5 ms (a 200 Hz zero-order hold)."""
DURATION = 5.0
ONE_DEGREE = math.radians(1.0)
TARGET_EXACT_MAX_ERROR_1S = 1e-4
TARGET_LINEARIZATION_REL_ERROR = 0.01


@dataclasses.dataclass(frozen=True)
class OpenLoopEpisode:
    """An open-loop experiment: initial state and one voltage per hold period."""

    name: str
    description: str
    x0: tuple[float, float, float, float]
    voltages: np.ndarray

    @property
    def times(self) -> np.ndarray:
        """Sample times 0, HOLD, ..., n HOLD (the state is sampled at the start of each hold and at the end)."""
        return np.arange(len(self.voltages) + 1) * HOLD


def default_episodes(duration: float = DURATION) -> list[OpenLoopEpisode]:
    """The standard fidelity episodes (deterministic: the PRBS is a maximum-length sequence)."""
    n = int(round(duration / HOLD))
    t = np.arange(n) * HOLD
    hanging = math.pi
    episodes = [
        OpenLoopEpisode(
            f"free_swing_{deg}deg", f"0 V, released at rest {deg} deg from hanging", (0.0, hanging - math.radians(deg), 0.0, 0.0), np.zeros(n)
        )
        for deg in (6, 60, 120)
    ]
    episodes.append(OpenLoopEpisode("fall_from_30deg", "0 V, released at rest 30 deg from upright", (0.0, math.radians(30.0), 0.0, 0.0), np.zeros(n)))
    f0, f1, amplitude = 0.2, 5.0, 2.0
    phase = 2.0 * math.pi * (f0 * t + (f1 - f0) * t**2 / (2.0 * duration))
    chirp = f"{amplitude:g} V chirp {f0:g}-{f1:g} Hz from hanging"
    episodes.append(OpenLoopEpisode("chirp", chirp, (0.0, hanging, 0.0, 0.0), amplitude * np.sin(phase)))
    bit_holds = 4  # 20 ms per PRBS bit
    bits = scipy.signal.max_len_seq(8)[0].astype(float) * 2.0 - 1.0
    prbs = 1.5 * np.resize(np.repeat(bits, bit_holds), n)
    episodes.append(OpenLoopEpisode("prbs", "+-1.5 V PRBS (8-bit MLS, 20 ms bits) from hanging", (0.0, hanging, 0.0, 0.0), prbs))
    return episodes


def _mujoco_trajectory(plant: MujocoPlant, episode: OpenLoopEpisode) -> np.ndarray:
    steps = int(round(HOLD / plant.timestep))
    return open_loop(plant, episode.x0, episode.voltages[:, None], steps, divergence="raise", name=f"fidelity episode {episode.name} on MuJoCo")


def _model_trajectory(dynamics: FurutaDynamics, episode: OpenLoopEpisode) -> np.ndarray:
    """Integrate the analytic model once per run of equal voltages (DOP853, rtol 1e-11)."""
    v_max = dynamics.params.V_max
    voltages = np.clip(episode.voltages, -v_max, v_max)
    states = np.empty((len(voltages) + 1, 4))
    states[0] = episode.x0
    change = np.flatnonzero(np.diff(voltages)) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [len(voltages)]])
    x = np.asarray(episode.x0, dtype=float)
    for start, end in zip(starts, ends):
        voltage = float(voltages[start])
        t_eval = (np.arange(start + 1, end + 1) - start) * HOLD
        solution = scipy.integrate.solve_ivp(
            lambda _t, y: dynamics.f(y, voltage), (0.0, t_eval[-1]), x, method="DOP853", rtol=1e-11, atol=1e-12, t_eval=t_eval
        )
        states[start + 1 : end + 1] = solution.y.T
        x = solution.y[:, -1]
    return states


def error_metrics(times: np.ndarray, reference: np.ndarray, candidate: np.ndarray) -> dict[str, float | None]:
    """Max / RMS angle error over the first second and the whole episode, and time to 1 degree."""
    error = np.max(np.abs(candidate[:, :2] - reference[:, :2]), axis=1)
    first_second = times <= 1.0 + 1e-12
    above = np.flatnonzero(error > ONE_DEGREE)
    return {
        "max_error_1s": float(error[first_second].max()),
        "rms_error_1s": float(np.sqrt(np.mean(error[first_second] ** 2))),
        "max_error_full": float(error.max()),
        "rms_error_full": float(np.sqrt(np.mean(error**2))),
        "time_to_1deg": float(times[above[0]]) if above.size else None,
    }


def mujoco_continuous_jacobians(plant: str, params: FurutaParams, x0=UPRIGHT, u0: float = 0.0, step: float = 1e-5) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time ``(A, B)`` of the MJCF from ``mjd_transitionFD`` (centred differences).

    ``mjd_transitionFD`` does not support RK4, so the model is compiled with the (semi-implicit)
    Euler integrator at a tiny step ``h``. Its velocity update is ``v' = v + h qdd(q, v, u)``, so
    the acceleration rows are ``(A_d[2:] - [0 I]) / h`` and ``B_d[2:] / h`` (error O(h)); the
    kinematic rows ``d q / dt = v`` hold by definition.
    """
    model, _ = load_model(plant, params, options=ModelOptions(integrator="Euler", timestep=step))
    data = mujoco.MjData(model)
    data.qpos[:] = x0[:2]
    data.qvel[:] = x0[2:]
    data.ctrl[0] = u0
    mujoco.mj_forward(model, data)
    A_d = np.zeros((4, 4))
    B_d = np.zeros((4, 1))
    mujoco.mjd_transitionFD(model, data, 1e-6, True, A_d, B_d, None, None)
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    A[2:, :] = (A_d[2:, :] - np.eye(4)[2:, :]) / step
    B = np.zeros((4, 1))
    B[2:, :] = B_d[2:, :] / step
    return A, B


def linearization_errors(analytic: np.ndarray, reference: np.ndarray) -> dict[str, float]:
    """Largest relative error over the reference's nonzero entries, largest absolute error elsewhere."""
    scale = np.abs(reference).max()
    nonzero = np.abs(reference) > 1e-6 * scale
    relative = np.abs(analytic - reference)[nonzero] / np.abs(reference[nonzero])
    zero_entries = np.abs(analytic - reference)[~nonzero]
    return {
        "max_rel_error": float(relative.max()),
        "max_abs_error_zero_entries": float(zero_entries.max()) if zero_entries.size else 0.0,
    }


@dataclasses.dataclass
class FidelityReport:
    """Everything the fidelity command prints, saves as JSON and records for rerun."""

    plant: str
    params: FurutaParams
    mujoco_version: str
    integrator: str
    timestep: float
    episodes: list[OpenLoopEpisode]
    trajectories: dict[str, dict[str, np.ndarray]]
    """episode name -> model name ("mujoco", "exact", "workbook") -> states (n+1, 4)"""
    errors: dict[str, dict[str, dict[str, float | None]]]
    """episode name -> analytic variant -> error metrics"""
    linearization: dict[str, dict[str, dict[str, float]]]
    """analytic variant -> "A" / "B" -> errors against mjd_transitionFD at upright"""

    def targets(self) -> dict[str, bool]:
        """The fidelity targets: exact model within 1e-4 rad over 1 s of every free swing; linearisation within 1 %."""
        free = [e.name for e in self.episodes if e.name.startswith(("free_swing", "fall"))]
        return {
            "exact_free_swing_max_error_1s_below_1e-4_rad": all(
                self.errors[name]["exact"]["max_error_1s"] < TARGET_EXACT_MAX_ERROR_1S for name in free
            ),
            "exact_linearization_within_1_percent": all(
                self.linearization["exact"][m]["max_rel_error"] < TARGET_LINEARIZATION_REL_ERROR for m in ("A", "B")
            ),
        }

    def to_dict(self) -> dict:
        return {
            "plant": self.plant,
            "params": self.params.as_dict(),
            "mujoco": {"version": self.mujoco_version, "integrator": self.integrator, "timestep": self.timestep},
            "hold_period": HOLD,
            "error_definition": "max(|theta_model - theta_mujoco|, |alpha_model - alpha_mujoco|), rad",
            "episodes": [
                {
                    "name": e.name,
                    "description": e.description,
                    "x0": list(e.x0),
                    "duration": float(len(e.voltages) * HOLD),
                    "errors": self.errors[e.name],
                }
                for e in self.episodes
            ],
            "linearization_upright_vs_mjd_transitionFD": self.linearization,
            "targets": self.targets(),
        }

    def markdown(self) -> str:
        """The report as Markdown tables (what the CLI prints)."""
        lines = [
            f"Fidelity of the analytic models against MuJoCo {self.mujoco_version} ({self.integrator}, "
            f"{self.timestep * 1e3:g} ms) - {self.params.device}",
            "",
            "| episode | model | max err 1 s (rad) | RMS err 1 s (rad) | max err full (rad) | RMS err full (rad) | time to 1 deg (s) |",
            "|---|---|---|---|---|---|---|",
        ]
        for e in self.episodes:
            for variant, m in self.errors[e.name].items():
                to_1deg = "never" if m["time_to_1deg"] is None else f"{m['time_to_1deg']:.3f}"
                lines.append(
                    f"| {e.name} | {variant} | {m['max_error_1s']:.2e} | {m['rms_error_1s']:.2e} | "
                    f"{m['max_error_full']:.2e} | {m['rms_error_full']:.2e} | {to_1deg} |"
                )
        lines += ["", "| model | A: max rel. error | B: max rel. error | A: max abs. error on zero entries |", "|---|---|---|---|"]
        for variant, lin in self.linearization.items():
            lines.append(
                f"| {variant} | {lin['A']['max_rel_error']:.2e} | {lin['B']['max_rel_error']:.2e} | {lin['A']['max_abs_error_zero_entries']:.1e} |"
            )
        lines += ["", "Targets: " + ", ".join(f"{k}: {'PASS' if v else 'FAIL'}" for k, v in self.targets().items())]
        return "\n".join(lines)

    def recording_series(self) -> tuple[list[Series], list[tuple[str, str]]]:
        """Series and panels for the rerun recording: per episode, theta and alpha of every model overlaid."""
        colors = {"mujoco": (40, 40, 40), "exact": (31, 119, 180), "workbook": (214, 39, 40)}
        series: list[Series] = []
        views: list[tuple[str, str]] = []
        for e in self.episodes:
            times = e.times
            for index, angle in ((0, "theta"), (1, "alpha")):
                origin = f"/{e.name}/{angle}"
                views.append((f"{e.name}: {angle} (rad)", origin))
                for model_name, states in self.trajectories[e.name].items():
                    series.append(Series(f"{origin}/{model_name}", times, states[:, index], model_name, colors[model_name]))
            origin = f"/{e.name}/voltage"
            views.append((f"{e.name}: voltage (V)", origin))
            series.append(Series(origin, times[:-1], e.voltages, "V", (44, 160, 44)))
        return series, views


def run_fidelity(
    plant: str,
    *,
    params: FurutaParams | None = None,
    overrides: Mapping[str, object] | None = None,
    episodes: list[OpenLoopEpisode] | None = None,
) -> FidelityReport:
    """Run every episode on MuJoCo and on each analytic variant; compare; check the Jacobians."""
    base = params if params is not None else params_for(plant)
    mj_plant = MujocoPlant(plant, base, overrides=overrides)
    used = mj_plant.params
    episodes = default_episodes() if episodes is None else episodes
    models = {variant: FurutaDynamics(used, variant) for variant in VARIANTS}
    trajectories: dict[str, dict[str, np.ndarray]] = {}
    errors: dict[str, dict[str, dict[str, float | None]]] = {}
    for episode in episodes:
        reference = _mujoco_trajectory(mj_plant, episode)
        trajectories[episode.name] = {"mujoco": reference}
        errors[episode.name] = {}
        for variant, dynamics in models.items():
            states = _model_trajectory(dynamics, episode)
            trajectories[episode.name][variant] = states
            errors[episode.name][variant] = error_metrics(episode.times, reference, states)
    A_mj, B_mj = mujoco_continuous_jacobians(plant, used)
    linearization = {}
    for variant, dynamics in models.items():
        A, B = dynamics.linearize(UPRIGHT, 0.0)
        linearization[variant] = {"A": linearization_errors(A, A_mj), "B": linearization_errors(B, B_mj)}
    integrator = mujoco.mjtIntegrator(mj_plant.model.opt.integrator).name.removeprefix("mjINT_")
    return FidelityReport(
        plant=plant,
        params=used,
        mujoco_version=mujoco.__version__,
        integrator=integrator,
        timestep=mj_plant.timestep,
        episodes=episodes,
        trajectories=trajectories,
        errors=errors,
        linearization=linearization,
    )
