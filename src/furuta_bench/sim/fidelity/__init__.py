"""Fidelity of any device's analytic models against its MuJoCo model, through the Plant protocol.

One job, one open-loop runner: :func:`open_loop` holds each input row on any
:class:`~furuta_bench.sim.plant.Plant` (MuJoCo or an analytic model) and samples the state after
each hold; every device's comparison runs through it. The device modules add only what is the
device's own: the Furuta plants' detailed report and Jacobians against ``mjd_transitionFD``
(:mod:`~furuta_bench.sim.fidelity.furuta`), the NXT's wheel-slip meter and linearisation
(:mod:`~furuta_bench.sim.fidelity.nxt`), the inertia disk's exact zero-order-hold reference
(:mod:`~furuta_bench.sim.fidelity.qube_disk`). Every device with analytic models also gets the
generic report here: open-loop episodes with piecewise-constant voltages (held for 10 ms) from the
device's rest state, run on :class:`~furuta_bench.sim.plant.MujocoPlant` and on
:class:`~furuta_bench.sim.plant.AnalyticPlant` for each variant (RK4 at the same physics step), and
the largest difference of every position channel over the first second and the whole episode.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.series import Series
from furuta_bench.devices import get_device
from furuta_bench.sim.plant import AnalyticPlant, MujocoPlant, Plant

__all__ = ["HOLD", "TARGET_MAX_ERROR_1S", "open_loop", "DeviceEpisode", "default_device_episodes", "DeviceFidelityReport", "run_device_fidelity"]

HOLD = 0.01
"""Input hold, s."""
TARGET_MAX_ERROR_1S = 1e-4
"""The first (default) analytic variant must stay this close to MuJoCo over the first second (position units)."""


@dataclasses.dataclass(frozen=True)
class DeviceEpisode:
    name: str
    description: str
    voltages: np.ndarray
    """(n, n_inputs) volts, each held for :data:`HOLD`."""

    @property
    def times(self) -> np.ndarray:
        return np.arange(len(self.voltages) + 1) * HOLD


def default_device_episodes(plant: str, duration: float = 3.0, seed: int = 0) -> list[DeviceEpisode]:
    """Random steps at half the voltage limit (new level every 0.2 s), a constant 1 V, and 0 V."""
    device = get_device(plant)
    limit = device.voltage_limit(device.params)
    n = int(round(duration / HOLD))
    rng = np.random.default_rng(seed)
    levels = rng.uniform(-0.5 * limit, 0.5 * limit, size=(n // 20 + 1, device.n_inputs))
    steps = np.repeat(levels, 20, axis=0)[:n]
    return [
        DeviceEpisode("random_steps", f"random levels in +-{0.5 * limit:g} V, 0.2 s each", steps),
        DeviceEpisode("constant_1V", "1 V on every input", np.ones((n, device.n_inputs))),
        DeviceEpisode("zero", "0 V from rest", np.zeros((n, device.n_inputs))),
    ]


def open_loop(plant: Plant, x0, inputs, steps_per_hold: int, *, divergence: str = "stop", name: str = "open loop") -> np.ndarray:
    """The states of ``plant`` from ``x0`` with each row of ``inputs`` (volts, ``(n, n_inputs)``)
    held for ``steps_per_hold`` physics steps: ``(n + 1, n_state)``, row 0 the start.

    On divergence the rest is NaN (``divergence="stop"``) or a ConfigError naming ``name``
    (``"raise"``: a reference model must not diverge)."""
    inputs = np.asarray(inputs, dtype=float)
    plant.reset(x0)
    first = plant.state()
    out = np.full((len(inputs) + 1, len(first)), np.nan)
    out[0] = first
    for k, u in enumerate(inputs):
        event = plant.advance(u, steps_per_hold)
        if event is not None:
            if divergence == "raise":
                raise ConfigError(f"{name}: the plant diverged ({event.detail})")
            break
        out[k + 1] = plant.state()
    return out


def _trajectory(plant, x0, episode: DeviceEpisode) -> np.ndarray:
    return open_loop(plant, x0, episode.voltages, int(round(HOLD / plant.timestep)))


@dataclasses.dataclass
class DeviceFidelityReport:
    plant: str
    params: dict
    mujoco_version: str
    timestep: float
    episodes: list[DeviceEpisode]
    trajectories: dict[str, dict[str, np.ndarray]]
    errors: dict[str, dict[str, dict[str, float]]]
    """episode -> variant -> {"max_error_1s", "max_error_full"} (largest position-channel difference)"""

    def targets(self) -> dict[str, bool]:
        first = get_device(self.plant).analytic_variants[0]
        return {
            f"{first}_max_error_1s_below_{TARGET_MAX_ERROR_1S:g}": all(e[first]["max_error_1s"] < TARGET_MAX_ERROR_1S for e in self.errors.values())
        }

    def to_dict(self) -> dict:
        device = get_device(self.plant)
        return {
            "plant": self.plant,
            "params": self.params,
            "mujoco": {"version": self.mujoco_version, "timestep": self.timestep},
            "hold_period": HOLD,
            "error_definition": f"max over the position channels {', '.join(device.state_names[: device.n_state // 2])} of |model - mujoco|",
            "episodes": [{"name": e.name, "description": e.description, "errors": self.errors[e.name]} for e in self.episodes],
            "targets": self.targets(),
        }

    def markdown(self) -> str:
        device = get_device(self.plant)
        lines = [
            f"Fidelity of the analytic models against MuJoCo {self.mujoco_version} (RK4, {self.timestep * 1e3:g} ms) - {device.title}",
            "",
            "| episode | model | max err 1 s | max err full |",
            "|---|---|---|---|",
        ]
        for e in self.episodes:
            for variant, m in self.errors[e.name].items():
                lines.append(f"| {e.name} | {variant} | {m['max_error_1s']:.2e} | {m['max_error_full']:.2e} |")
        lines += ["", "Targets: " + ", ".join(f"{k}: {'PASS' if v else 'FAIL'}" for k, v in self.targets().items())]
        return "\n".join(lines)

    def recording_series(self) -> tuple[list[Series], list[tuple[str, str]]]:
        device = get_device(self.plant)
        palette = [(40, 40, 40), (31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189)]
        series, views = [], []
        for e in self.episodes:
            for index, channel in enumerate(device.state[: device.n_state // 2]):
                origin = f"/{e.name}/{channel.name}"
                views.append((f"{e.name}: {channel.name} ({channel.unit})", origin))
                for k, (model, states) in enumerate(self.trajectories[e.name].items()):
                    series.append(Series(f"{origin}/{model}", e.times, states[:, index], model, palette[k % len(palette)]))
        return series, views


def run_device_fidelity(plant: str, *, overrides=None, model_overrides=None, episodes: list[DeviceEpisode] | None = None) -> DeviceFidelityReport:
    """Every episode on MuJoCo and on each analytic variant of the device.

    ``overrides`` change the parameters of both sides (a different plant, still modelled exactly);
    ``model_overrides`` those of the analytic models only (a wrong model: what a mismatched prior costs).
    """
    device = get_device(plant)
    params = device.params.replace(dict(overrides or {}))
    model_params = params.replace(dict(model_overrides or {}))
    mj = MujocoPlant(plant, params)
    models = {variant: AnalyticPlant(plant, model_params, variant=variant, timestep=mj.timestep) for variant in device.analytic_variants}
    x0 = np.asarray(device.initial_state({}), dtype=float)
    episodes = default_device_episodes(plant) if episodes is None else episodes
    n_pos = device.n_state // 2
    one_second = int(round(1.0 / HOLD)) + 1
    trajectories, errors = {}, {}
    for episode in episodes:
        reference = _trajectory(mj, x0, episode)
        trajectories[episode.name] = {"mujoco": reference}
        errors[episode.name] = {}
        for variant, model in models.items():
            states = _trajectory(model, x0, episode)
            trajectories[episode.name][variant] = states
            difference = np.abs(states[:, :n_pos] - reference[:, :n_pos])
            errors[episode.name][variant] = {
                "max_error_1s": float(np.nanmax(difference[:one_second])) if np.isfinite(difference[:one_second]).any() else float("inf"),
                "max_error_full": float(np.max(np.where(np.isfinite(difference), difference, np.inf))),
            }
    return DeviceFidelityReport(plant, params.as_dict(), mujoco.__version__, mj.timestep, episodes, trajectories, errors)
