"""A Gymnasium environment over any scenario, driving the benchmark's own episode loop.

Spec sheet of the ``FurutaBench/...-v1`` ids (the version is the scenario's; changing any
line below means a new version):

- **Episode**: one :class:`furuta_bench.sim.runner.EpisodeLoop` per ``reset``, so the plant,
  sensors, delay, disturbances, watchdogs, voltage limit and amplifier are the benchmark's,
  line for line. ``step(a)`` is the loop's ``apply(k, volts)`` then ``observe(k + 1)``: the
  same seed and the same volts give the trajectory ``furuta-bench run`` gives
  (tests/test_gym.py checks it bit for bit).
- **Action**: ``Box(-1, 1, (n_inputs,), float32)``, volts = ``a * voltage_limit`` (the SB3
  convention); ``action_units="volts"`` gives ``Box(-V, V)`` in volts instead. Out-of-range
  actions are saturated by the amplifier, as a controller's are. A wrong shape or a non-finite
  action raises ConfigError and changes nothing.
- **Observation**: the sensor model's reading, encoded by
  :mod:`furuta_bench.gym.observation` (QUBE: ``[cos theta, sin theta, cos alpha, sin alpha,
  dtheta, dalpha]`` float32); the true state is ``info["state"]``.
- **Reward**: :mod:`furuta_bench.gym.reward` (``reward="default"``: gym-brt's
  ``max(0, 1 - (0.8|alpha| + 0.2|theta - ref|)/pi)``; ``"quadratic_exp"``: SimuRLacra's).
- **terminated**: a watchdog tripped (the QUBE's arm trip ``|theta| > 2 rad``), the plant
  diverged, or the command was refused (a fault); ``info["status"]`` says which.
  **truncated**: the scenario's duration is over (balance 10 s = 1000 steps, swing-up 15 s).
  The environment counts the ticks itself, so it registers no ``TimeLimit``.
- **info** every step: ``time`` (s, of the new observation), ``state`` (true, float64),
  ``measurement`` (the sensor's ``y``), ``command`` (volts asked) and ``voltage`` (volts on
  the terminals); at the episode's end also ``status``, ``events`` and ``metrics``
  (:func:`furuta_bench.sim.metrics.episode_metrics`, as ``furuta-bench run`` reports them).
- **Seeds**: ``reset(seed=s)`` runs the episode of ``--seed s`` (sensor noise and every other
  stream); ``reset()`` draws the next episode seed from the generator ``reset(seed=...)``
  seeded. ``reset(options={"randomize": {"mp": (0.020, 0.028), ...}})`` draws each named
  ``--set`` setting uniformly from its range, from the episode seed (a stream of its own), and
  puts the values in ``info["settings"]``.
- **Render**: ``render_mode="rgb_array"``: MuJoCo's off-screen renderer at 640 x 480 from the
  model's ``front`` camera; needs ``MUJOCO_GL=egl`` (or ``osmesa``) set before mujoco is
  imported.

Spec sheet of the ``FurutaBench/...-v2`` ids (``spec_version=2``): one per built-in version-1
*balance* scenario whose device balances a channel (:func:`furuta_bench.gym.env_ids_v2`: 22 ids,
the QUBE's, the SRV02's and the NXT's; ``FurutaBench/QubeBalance-v2`` is ``qube/balance-v1``).
Everything above holds, except what changed from v1:

- **terminated** also when the balanced channel (the pendulum angle alpha on the Furuta devices,
  the body pitch psi on the NXT; the device's ``balanced`` channel), wrapped, leaves the balance
  band ``|x_bal| <= b`` after a step, ``b`` the scenario's own success band
  ``success.balanced_band`` (0.35 rad = 20 deg on the QUBE and SRV02: gym-brt's balance env ends
  at the same 20 deg; 0.2 rad on the NXT, 0.3 rad on ``nxt/balance-0.2-v1``): outside it the
  scenario's balance criterion has failed, so nothing can be won by going on.
  ``info["status"]`` is then ``fell`` and ``info["events"]`` says by how much. On by default
  (as Gymnasium's ``InvertedPendulum-v5`` ends at ``|angle| > 0.2 rad``);
  ``gymnasium.make(id, terminate_on_fall=False)`` turns it off (the watchdogs still end the
  episode). The last step's state is checked too (a fall then terminates, not truncates).
- **start**: ``reset(seed=s)`` draws the initial state uniformly in a box around the scenario's
  ``initial_state`` (:mod:`furuta_bench.gym.balance`: +-0.1 b on the balanced channel, +-0.05 rad
  on every other position, +-0.1 rad/s on every velocity; QUBE: theta +-0.05, alpha +-0.035,
  dtheta and dalpha +-0.1), from its own stream (``SeedSequence(s, spawn_key=(START_STREAM,))``),
  so the sensor noise and the other streams are those of ``--seed s``: different seeds give
  different starts, one seed always the same start, bit for bit.
  ``reset(options={"initial_state": [...]})`` (``n_state`` numbers, or a mapping channel ->
  value) sets it instead. The episode is then ``furuta-bench run`` of the scenario with that
  ``initial_state`` (``dataclasses.replace``), kept as ``env.episode_scenario``;
  ``info["initial_state"]`` at ``reset`` says which.
- **reward**: ``"alive"`` by default (:mod:`furuta_bench.gym.reward`: ``1 - 0.5 min(1, (x_bal/b)^2)
  - 0.3 (1 - exp(-((x_track - ref)/s)^2)) - 0.1 mean((u/V)^2)``, ``s = max(0.5 rad,
  tracked_error_band)``, in [0.1, 1]): every step alive pays, falling forfeits the rest, spinning
  earns nothing extra. ``reward="default"`` or ``"quadratic_exp"`` still work.
- **info** every step (and at ``reset``) also ``time_in_band`` (s: the control periods so far
  whose new state lies in the band) and ``revolutions`` (net turns of the balanced channel so
  far, ``|x_bal(t) - x_bal(0)| / 2 pi``); at the end ``metrics`` carries both as well (the
  environment's copy only: the benchmark's ``episode_metrics`` are unchanged).

The swing-up scenarios get no ``-v2``: their pendulum starts hanging, so a fall band has no
meaning before the catch, and the v1 reward already pays for coming up; the inertia disk has
no balanced channel. ``spec_version=2`` on such a scenario is a ConfigError.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from furuta_bench.core import numeric_env
from furuta_bench.core.errors import ConfigError
from furuta_bench.core.events import Event, Status
from furuta_bench.gym.balance import BandProgress, check_balance_scenario, draw_start, explicit_start
from furuta_bench.gym.observation import observation_layout
from furuta_bench.gym.reward import REWARDS, make_reward
from furuta_bench.sim.metrics import episode_metrics
from furuta_bench.sim.runner import EpisodeLoop
from furuta_bench.sim.scenarios import Scenario, get_scenario
from furuta_bench.sim.settings import parse_settings

__all__ = ["ACTION_UNITS", "RANDOMIZE_STREAM", "SPEC_VERSIONS", "FurutaBenchEnv"]

ACTION_UNITS = ("normalized", "volts")
SPEC_VERSIONS = (1, 2)
"""The environment spec sheets (the module docstring): 1 for the ``-v1`` ids, 2 for the ``-v2`` balance ids."""
RANDOMIZE_STREAM = 0x67796D
"""Spawn key of the domain-randomisation stream (``SeedSequence(seed, spawn_key=(this,))``):
apart from the runner's own streams, so randomising never changes the sensor noise."""

MAX_RENDER_SIZE = 4096
"""Largest rendered frame side, pixels (MuJoCo's offscreen buffer is allocated at that size)."""

CONTROLLER_NAME = "gymnasium"
"""The name the episode's Trajectory records as its controller."""


class _Agent:
    """The episode loop's controller slot: the agent acts through ``apply``, never ``step``."""

    def reset(self) -> None:
        pass

    def step(self, y, t):
        raise RuntimeError("the Gymnasium environment drives EpisodeLoop.apply itself")


def _agent_factory(context) -> _Agent:
    return _Agent()


def _resolve(scenario: str | Scenario, overrides: Mapping[str, object] | None) -> Scenario:
    if isinstance(scenario, str):
        scenario = get_scenario(scenario)
    elif not isinstance(scenario, Scenario):
        raise ConfigError(f"scenario: expected a scenario id or a Scenario, got {type(scenario).__name__}")
    settings = parse_settings({} if overrides is None else overrides, scenario, where="overrides")
    if settings.controller:
        raise ConfigError(f"overrides: ctrl.{sorted(settings.controller)[0]}: ctrl. settings configure a controller; the environment has none")
    return settings.apply(scenario) if settings.raw else scenario


class FurutaBenchEnv(gymnasium.Env):
    """One benchmark scenario as a Gymnasium environment (spec sheet: the module docstring).

    Args:
        scenario: a scenario id (``qube/balance-v1``), ``path/to/file.toml:NAME``, or a Scenario.
        overrides: ``--set`` settings (``{"mp": 0.03, "sensor.angle_noise_std": 1e-3,
            "actuator.delay_periods": 1}``); ``ctrl.`` keys are refused.
        reward: one of :data:`~furuta_bench.gym.reward.REWARDS`; None: the spec sheet's default
            (``"default"`` for ``spec_version=1``, ``"alive"`` for 2).
        action_units: ``"normalized"`` (Box(-1, 1), volts = a * V) or ``"volts"``.
        render_mode: None or ``"rgb_array"``.
        width, height: the rendered frame's size in pixels.
        spec_version: 1 (the ``-v1`` ids) or 2 (the ``-v2`` balance ids: random start,
            ``initial_state`` reset option, band counters, ``terminate_on_fall`` on by default).
        terminate_on_fall: end the episode (status ``fell``) when the balanced channel leaves the
            scenario's balance band; None: the spec sheet's default (off for 1, on for 2).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(
        self,
        scenario: str | Scenario = "qube/balance-v1",
        overrides: Mapping[str, object] | None = None,
        reward: str | None = None,
        action_units: str = "normalized",
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        spec_version: int = 1,
        terminate_on_fall: bool | None = None,
    ) -> None:
        if isinstance(spec_version, bool) or spec_version not in SPEC_VERSIONS:
            raise ConfigError(f"spec_version: expected one of {', '.join(map(str, SPEC_VERSIONS))}, got {spec_version!r}")
        if terminate_on_fall is not None and not isinstance(terminate_on_fall, bool):
            raise ConfigError(f"terminate_on_fall: expected true, false or none, got {terminate_on_fall!r}")
        if reward is None:
            reward = "alive" if spec_version == 2 else "default"
        if reward not in REWARDS:
            raise ConfigError(f"reward: expected one of {', '.join(REWARDS)}, got {reward!r}")
        if action_units not in ACTION_UNITS:
            raise ConfigError(f"action_units: expected one of {', '.join(ACTION_UNITS)}, got {action_units!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(f"render_mode: expected None or one of {', '.join(self.metadata['render_modes'])}, got {render_mode!r}")
        self.scenario = _resolve(scenario, overrides)
        self.spec_version = spec_version
        self.terminate_on_fall = (spec_version == 2) if terminate_on_fall is None else terminate_on_fall
        if spec_version == 2:
            check_balance_scenario(self.scenario, "spec_version=2")
        if self.terminate_on_fall:
            check_balance_scenario(self.scenario, "terminate_on_fall")
        device = self.device = self.scenario.device
        self.layout = observation_layout(self.scenario)
        self.voltage_limit = self.scenario.voltage_limit()
        self.volts_per_unit = self.voltage_limit if action_units == "normalized" else 1.0
        bound = self._action_bound = 1.0 if action_units == "normalized" else self.voltage_limit
        self.action_space = spaces.Box(-bound, bound, (device.n_inputs,), dtype=np.float32)
        low, high = self.layout.bounds()
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.scenario.control_period)}
        for name, size in (("width", width), ("height", height)):
            if isinstance(size, bool) or not isinstance(size, int) or not 1 <= size <= MAX_RENDER_SIZE:
                raise ConfigError(f"{name}: expected a whole number of pixels in [1, {MAX_RENDER_SIZE}], got {size!r}")
        self.render_mode, self.width, self.height = render_mode, width, height
        self.reward_name = reward
        self._reward = make_reward(reward, device, self.voltage_limit, self.scenario)
        self._reference = self.scenario.reference()
        self.fall_band = self.scenario.success.balanced_band if device.balanced is not None else None
        """The balance band (rad): ``terminate_on_fall`` ends the episode outside it; ``time_in_band`` counts inside it."""
        balanced = device.balanced_index
        self._progress = (
            BandProgress(self.fall_band, self.scenario.control_period, wrapped=device.state[balanced].angle) if spec_version == 2 else None
        )
        self._loop: EpisodeLoop | None = None
        self._k = 0
        self._done = True
        self._obs: np.ndarray | None = None
        self._renderer = None
        self.episode_scenario = self.scenario
        self.trajectory = None
        """The last finished episode's Trajectory (the record ``furuta-bench run`` saves)."""
        record = numeric_env.current()
        numeric_env.notice_once(record)  # one line when gymnasium (so numpy) was imported before furuta_bench
        self.numeric_environment = numeric_env.tag(record)
        """The numeric environment this process runs (docs/determinism.md); also in ``reset``'s info."""

    # --- Gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: Mapping[str, Any] | None = None):
        super().reset(seed=seed)
        self._loop, self._done = None, True  # a reset that fails leaves no episode to step on
        episode_seed = int(seed) if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
        options = dict(options or {})
        known = ("randomize", "initial_state") if self.spec_version == 2 else ("randomize",)
        unknown = sorted(set(options) - set(known))
        if unknown:
            raise ConfigError(f"reset options: unknown {unknown[0]!r}; expected {' or '.join(repr(k) for k in known)}")
        settings = self._sample_settings(options.get("randomize") or {}, episode_seed)
        parsed = parse_settings(settings, self.scenario, where="reset options: randomize")
        if parsed.controller:
            raise ConfigError(
                f"reset options: randomize: ctrl.{sorted(parsed.controller)[0]}: ctrl. settings configure a controller; the environment has none"
            )
        scenario = parsed.apply(self.scenario) if settings else self.scenario
        if self.spec_version == 2:  # the start: drawn from its own stream, or the one asked for
            given = options.get("initial_state")
            start = draw_start(scenario, episode_seed) if given is None else explicit_start(given, scenario)
            scenario = dataclasses.replace(scenario, initial_state=tuple(start.tolist()))
        self.episode_scenario, self.episode_seed = scenario, episode_seed
        self._loop = EpisodeLoop(scenario, _agent_factory, episode_seed, controller_name=CONTROLLER_NAME)
        self._volts_buffer = np.zeros(self.device.n_inputs)
        self._k, self._done, self.trajectory = 0, False, None
        if self._progress is not None:
            self._progress.start(scenario.initial_state[self.device.balanced_index])
        y = self._loop.observe(0)
        if y is None:  # the initial state is already past a watchdog
            self._done = True
            self._obs = np.zeros(self.layout.size, dtype=np.float32)
            info = self._end_info(self._info(0))
        else:
            self._obs = self.layout.encode(y, self._reference(0.0))
            info = self._info(0)
        info.update(seed=episode_seed, settings=settings, numeric_environment=dict(self.numeric_environment))
        if self._progress is not None:
            info["initial_state"] = np.array(scenario.initial_state)
            info.update(self._progress.as_dict())
            if "metrics" in info:
                info["metrics"].update(self._progress.as_dict())
        return self._obs.copy(), info

    def step(self, action):
        if self._loop is None:
            raise gymnasium.error.ResetNeeded("Cannot call env.step() before calling env.reset()")
        if self._done:
            raise gymnasium.error.ResetNeeded("the episode has ended (terminated or truncated): call env.reset() before env.step()")
        volts = self._volts(action)
        loop, k = self._loop, self._k
        command = volts[0] if loop.n_inputs == 1 else volts.copy()
        running = loop.apply(k, command)
        k1 = self._k = k + 1
        measured = None
        if running and k1 < loop.n:
            y = loop.observe(k1)
            if y is not None:
                self._obs = self.layout.encode(y, self._reference(k1 * loop.T))
                measured = y
        if running and self.terminate_on_fall and not loop.ended:
            self._check_fall(loop, k1)
        info = self._info(k1, command=volts, voltage=loop.U[k].copy())
        if loop.ended or k1 >= loop.n:
            info = self._end_info(info, measured)  # records x_{k+1} in loop.X[k1] (finish)
        if self._progress is not None:
            self._progress.update(loop.X[k1][self.device.balanced_index])
            info.update(self._progress.as_dict())
            if "metrics" in info:
                info["metrics"].update(self._progress.as_dict())
        reward = self._reward(loop.X[k1], float(loop.reference[k1]), volts)
        if not math.isfinite(reward):
            reward = 0.0
        terminated = self._done and self.trajectory.status != Status.COMPLETED
        truncated = self._done and not terminated
        return self._obs.copy(), reward, terminated, truncated, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._loop is None:
            raise gymnasium.error.ResetNeeded("Cannot call env.render() before calling env.reset()")
        return self._render_state(self._loop.X[min(self._k, self._loop.n)] if not self._done else self.trajectory.x[-1])

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer[0].close()
            self._renderer = None

    # --- helpers -------------------------------------------------------------------------------
    def _volts(self, action) -> np.ndarray:
        """The command in volts (float64, shape (n_inputs,)); ConfigError for a bad action."""
        n = self.device.n_inputs
        try:
            raw = np.asarray(action)
        except (TypeError, ValueError):
            raw = np.asarray(None)
        if raw.dtype.kind not in "fiu":  # strings, booleans, objects: not volts
            raise ConfigError(f"action: expected a real array of shape ({n},), got {type(action).__name__}: {action!r}")
        a = raw.astype(np.float64, copy=False)
        if a.shape != (n,) and not (n == 1 and a.shape == ()):
            raise ConfigError(f"action: expected shape ({n},), got {a.shape}")
        if not np.isfinite(a).all():
            raise ConfigError(f"action: expected finite values, got {a.tolist()!r}")
        out = self._volts_buffer
        out[:] = np.clip(a.reshape(n), -self._action_bound, self._action_bound) * self.volts_per_unit  # clip first: 1e308 * V is inf
        return out

    def _info(self, k: int, command=None, voltage=None) -> dict[str, Any]:
        loop = self._loop
        info: dict[str, Any] = {"time": k * loop.T, "state": loop.X[k].copy()}
        if k < loop.n and not loop.ended:
            info["measurement"] = loop.Y[k].copy()
        if command is not None:
            info["command"], info["voltage"] = command.copy(), voltage
        return info

    def _check_fall(self, loop: EpisodeLoop, k1: int) -> None:
        """``terminate_on_fall``: end the episode (status ``fell``) when ``x_{k+1}`` is outside the balance band."""
        x = loop.X[k1] if k1 < loop.n else loop.plant.state()  # the last state is recorded by finish()
        index = self.device.balanced_index
        value = float(x[index])
        if self.device.state[index].angle:
            value = (value + math.pi) % (2.0 * math.pi) - math.pi
        if math.isfinite(value) and abs(value) > self.fall_band:
            name = self.device.balanced
            detail = f"|{name}| = {abs(value):.3f} rad > {self.fall_band:.3f} rad (the balance band; terminate_on_fall)"
            loop.stop(Event(k1 * loop.T, Status.FELL, detail), k1)  # the loop's own end: finish() builds the Trajectory

    def _end_info(self, info: dict[str, Any], measured: np.ndarray | None = None) -> dict[str, Any]:
        """Finish the episode: the Trajectory, its metrics, and the last observation (``measured``: the
        sensor has already read the final state, as when the pendulum left the band)."""
        self._done = True
        trajectory = self.trajectory = self._loop.finish()
        x_end = trajectory.x[-1]
        info["state"] = x_end.copy()
        if measured is not None:
            info["measurement"] = np.array(measured, dtype=float)
        elif np.all(np.isfinite(x_end)):  # the sensor's reading of the final state (never stored)
            y = self._loop.sensor.measure(x_end)
            self._obs = self.layout.encode(y, self._reference(trajectory.t[-1]))
            info["measurement"] = np.array(y, dtype=float)
        info.update(
            status=trajectory.status.value,
            events=[f"{event.time:.3f} s {event.kind.value}: {event.detail}" for event in trajectory.events],
            metrics=episode_metrics(trajectory, self.episode_scenario),
        )
        return info

    def _sample_settings(self, ranges: Mapping[str, object], seed: int) -> dict[str, float]:
        """One value per ``--set`` key, uniform in its ``(low, high)``, from the episode seed."""
        if not isinstance(ranges, Mapping):
            raise ConfigError(f"reset options: randomize: expected a mapping of setting -> (low, high), got {ranges!r}")
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(RANDOMIZE_STREAM,)))
        settings = {}
        for key in sorted(ranges):
            bounds = ranges[key]
            try:
                low, high = (float(b) for b in bounds)
            except (TypeError, ValueError):
                raise ConfigError(f"randomize.{key}: expected (low, high), got {bounds!r}") from None
            if not (math.isfinite(low) and math.isfinite(high) and low <= high):
                raise ConfigError(f"randomize.{key}: expected finite low <= high, got {bounds!r}")
            settings[key] = float(rng.uniform(low, high))
        return settings

    def _render_state(self, x: np.ndarray) -> np.ndarray:
        import mujoco

        if self._renderer is None:
            from furuta_bench.devices.mjcf import load_model

            # The device's MJCF model with its textures, for the picture only: the simulating
            # plant's model is compiled without them (ModelOptions(visual=False)), or is analytic.
            model, _ = load_model(self.scenario.plant, self.episode_scenario.true_params())
            try:
                renderer = mujoco.Renderer(model, height=self.height, width=self.width)
            except Exception as error:  # noqa: BLE001  (GLFW, EGL and PyOpenGL each fail their own way)
                from furuta_bench.outputs.gl import RenderingUnavailable

                raise RenderingUnavailable(
                    f"render_mode='rgb_array' needs MUJOCO_GL=egl or osmesa set before mujoco is imported ({type(error).__name__}: {error})"
                ) from None
            camera = "front" if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "front") >= 0 else (0 if model.ncam else -1)
            data = mujoco.MjData(model)
            self._renderer = (renderer, model, data, self.device.mujoco_state.bind(model), camera)
        renderer, model, data, codec, camera = self._renderer
        codec.write(data, np.asarray(x, dtype=float))
        mujoco.mj_kinematics(model, data)
        mujoco.mj_camlight(model, data)
        renderer.update_scene(data, camera=camera)
        return np.array(renderer.render())
