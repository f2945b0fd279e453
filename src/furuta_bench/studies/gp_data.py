"""The GP data experiment of seed 004 eq. (25) on the MuJoCo plant, and the model fit behind it.

Excitation (eq. 25), played through the judge's runner at 100 Hz with the scenario's sensors::

    V = a1 sin(w1 t) + a2 sin(w2 t)    while |alpha| <= pi/3      (a1 = 3, a2 = 1.5 V, w1 = 8, w2 = 40 rad/s)

The paper pushes the fallen pendulum back up by hand ("an initial velocity when |alpha| >=
pi/2"). Here the hand is scripted: the scenario carries a pendulum-torque pulse every
``push_period`` seconds that gives the resting pendulum 0.95 of the energy to reach upright, so
it turns inside the band (the judge's disturbance channel: the controller never touches the
pendulum); outside the band only an arm-centring PD acts for a second after each push (eq. 25
has 0 V there) and otherwise a calming law that brings the pendulum to rest hanging and the
arm to 0 for the next push. Only
the in-band samples are kept, exactly as the paper records only while |alpha| <= pi/3. (An
energy swing-up + LQR catch as the hand was tried first: on the MuJoCo QUBE, starting from a
fast fall with the arm moving, it swung for tens of seconds and tripped the arm.)

Velocities and accelerations come from the *encoder angles* (the measured ``y[:, :2]``, with
their quantisation), not from the simulator's state: a Savitzky-Golay filter
(``scipy.signal.savgol_filter``, quadratic, 5 samples = 50 ms by default; the paper says only
"numerically differentiating joint angles with low pass filters") over the whole log, then the
in-band samples are picked, so no burst edge is differentiated across a gap. The voltage of
sample k is held over [kT, (k+1)T], so each sample's inputs and accelerations are the mean of
the filtered values at kT and (k+1)T (the midpoint of the interval the voltage acted over).

Data sets of N points are the first N in-band samples in time (200 points = the first 2 s in
band). Same settings + seed -> the same arrays, bit for bit.

Run it (writes ``DIR/gp_model.npz`` and ``DIR/gp_data.npz``)::

    python -m furuta_bench.studies.gp_data --plant qube --points 800 --seed 0 --out DIR [--set mp=0.03 ...]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import pathlib
import sys
import time

import numpy as np
import scipy.signal

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices.furuta.conventions import wrap_to_pi
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import Disturbance, Scenario, get_scenario

__all__ = [
    "ExcitationController",
    "ExcitationSettings",
    "GPData",
    "collect_gp_data",
    "excitation_scenario",
    "excitation_trajectory",
    "gp_data_from_trajectory",
    "main",
    "push_times",
    "train_gp_model",
    "true_midpoint_rates",
]


@dataclasses.dataclass(frozen=True)
class ExcitationSettings:
    """Eq. (25) and the data pipeline. Amplitudes in V, frequencies in rad/s, angles in rad."""

    a1: float = 3.0
    w1: float = 8.0
    a2: float = 1.5
    w2: float = 40.0
    band: float = math.pi / 3.0
    """Record (and excite) only while |alpha| <= band (seed 004: pi/3)."""
    sample_period: float = 0.01
    """Logging and excitation rate (seed 004: 100 Hz)."""
    points: int = 800
    """In-band samples to collect (seed 004: 200..800; 800 = 8 s in band)."""
    max_duration: float = 150.0
    """Longest experiment, s; ConfigError if it has not collected ``points`` by then."""
    savgol_window: int = 5
    """Savitzky-Golay window, samples (50 ms at 100 Hz)."""
    savgol_order: int = 2
    """Savitzky-Golay polynomial order. 5 / 2 against 7 / 3 and 9 / 3: the held-out voltage error
    of each, docs/gp.md (``python benchmarks/regenerate_docs.py --part gp-window``)."""
    push_period: float = 3.0
    """Seconds between the hand's pushes (the pendulum is calmed to rest hanging in between)."""
    push_duration: float = 0.02
    """Length of each push (a pendulum-torque pulse), s."""
    push_energy: float = 0.95
    """Energy each push gives, as a multiple of the energy from rest hanging to upright: a little
    short of it, so the pendulum turns inside the band (at 1.0-1.05 it often whirls over the top
    and the arm trips; measured on the nominal QUBE and with mp = 0.03, Dr = 6e-4)."""
    swing_window: float = 1.0
    """After a push, only the arm centring outside the band for this long, then the calm law, s."""
    arm_kp: float = 2.0
    """Arm centring outside the band, V/rad (the QUBE trips at |theta| = 2 rad)."""
    arm_kd: float = 0.2
    """See ``arm_kp``, V s/rad."""
    calm_gain: float = 0.3
    """Pendulum damping of the ``calm`` mode, V per rad/s of ``dalpha cos(alpha)``."""

    def __post_init__(self) -> None:
        for name in (
            "a1",
            "w1",
            "a2",
            "w2",
            "band",
            "sample_period",
            "max_duration",
            "push_period",
            "push_duration",
            "push_energy",
            "swing_window",
            "calm_gain",
            "arm_kp",
            "arm_kd",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ConfigError(f"gp data {name}: expected a finite number >= 0, got {value!r}")
        for name in ("points", "savgol_window", "savgol_order"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ConfigError(f"gp data {name}: expected a whole number >= 1, got {value!r}")
        if self.savgol_window % 2 == 0 or self.savgol_window <= self.savgol_order or self.savgol_order < 2:
            raise ConfigError(
                f"gp data savgol_window: expected an odd number of samples above savgol_order >= 2, got {self.savgol_window} / {self.savgol_order}"
            )


@dataclasses.dataclass(frozen=True, eq=False)
class GPData:
    """In-band samples, time-ordered: the filtered encoder angles, their rates, accelerations, V.

    Arrays (n,) each: ``t`` (interval midpoints, s), ``theta``, ``alpha`` (wrapped, 0 upright),
    ``dtheta``, ``dalpha``, ``ddtheta``, ``ddalpha``, ``voltage``; ``metadata`` is the JSON-able
    header (plant, true parameters, settings, seed, experiment length).
    """

    t: np.ndarray
    theta: np.ndarray
    alpha: np.ndarray
    dtheta: np.ndarray
    dalpha: np.ndarray
    ddtheta: np.ndarray
    ddalpha: np.ndarray
    voltage: np.ndarray
    metadata: dict

    _FIELDS = ("t", "theta", "alpha", "dtheta", "dalpha", "ddtheta", "ddalpha", "voltage")

    @property
    def points(self) -> int:
        return int(self.t.shape[0])

    def first(self, n: int) -> GPData:
        """The first ``n`` samples (a shorter experiment); ConfigError if there are fewer."""
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= self.points:
            raise ConfigError(f"gp data: asked for {n!r} points, the data set has {self.points}")
        return dataclasses.replace(self, **{f: getattr(self, f)[:n].copy() for f in self._FIELDS}, metadata={**self.metadata, "points": n})

    def inputs(self) -> np.ndarray:
        """(n, 5) inputs of eq. (13): theta, dtheta, alpha, dalpha, ddalpha."""
        return np.column_stack([self.theta, self.dtheta, self.alpha, self.dalpha, self.ddalpha])

    def save(self, path) -> pathlib.Path:
        path = pathlib.Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez(tmp, header=np.array(json.dumps(self.metadata, sort_keys=True)), **{f: getattr(self, f) for f in self._FIELDS})
        tmp.replace(path)
        return path


class ExcitationController:
    """Eq. (25) in the band, 0 V while the hand's push swings the pendulum up, a calming law between.

    In ``|alpha| <= band``: ``V = a1 sin(w1 t) + a2 sin(w2 t)`` (eq. 25, on the episode's clock,
    so every burst starts at another phase). Outside it, for ``swing_window`` seconds after each
    of the scenario's pushes (``push_times``): only an arm-centring PD ``-arm_kp theta - arm_kd
    dtheta`` (eq. 25 says 0 V; without the PD the QUBE's arm drifts to its +-2 rad trip within a
    few bursts, measured). Otherwise the *calm* law, the PD plus ``-calm_gain dalpha
    cos(alpha)``: pivot acceleration against
    ``dalpha cos(alpha)`` takes the pendulum's energy out (``dE/dt = mp lp cos(alpha) dalpha a``)
    and the PD centres the arm, so the next push starts from rest hanging with the arm at 0.
    """

    EXCITE, SWING, CALM = 0, 1, 2

    def __init__(self, context, settings: ExcitationSettings) -> None:
        self.settings = settings
        self._pushes = push_times(settings)
        self.reset()

    def reset(self) -> None:
        self._mode = self.CALM

    def step(self, y, t: float) -> float:
        s = self.settings
        theta, alpha, dtheta, dalpha = (float(v) for v in y)
        if abs(float(wrap_to_pi(alpha))) <= s.band:
            self._mode = self.EXCITE
            return s.a1 * math.sin(s.w1 * t) + s.a2 * math.sin(s.w2 * t)
        last = int(np.searchsorted(self._pushes, t + 1e-9)) - 1
        centring = -s.arm_kp * theta - s.arm_kd * dtheta
        if last >= 0 and t - self._pushes[last] < s.swing_window:
            self._mode = self.SWING
            return centring
        self._mode = self.CALM
        return centring - s.calm_gain * dalpha * math.cos(alpha)

    def internals(self) -> dict[str, float]:
        return {"mode": float(self._mode)}


def push_times(settings: ExcitationSettings) -> np.ndarray:
    """When the scripted hand pushes the pendulum (s): every ``push_period`` from ``push_period / 2``."""
    return np.arange(0.5 * settings.push_period, settings.max_duration - settings.swing_window, settings.push_period)


def excitation_scenario(plant: str, settings: ExcitationSettings, overrides=None) -> Scenario:
    """``<plant>/balance-v1`` turned into the data experiment.

    100 Hz, ``max_duration``, from rest hanging, no success band, and the hand's pushes as
    pendulum-torque pulses (``push_duration`` long, alternating in sign). Each push gives the
    resting pendulum ``push_energy`` times the energy it needs to reach upright,
    ``J_pivot w^2 / 2 = 2 mp g lp`` with ``J_pivot = Jp + mp lp^2`` of the *true* plant (the
    hand feels the real pendulum), as the impulse ``J_pivot w``.
    """
    base = get_scenario(f"{plant}/balance-v1").with_settings(dict(overrides or {}))
    p = base.true_params()
    j_pivot = p.Jp + p.mp * p.lp**2
    omega = math.sqrt(settings.push_energy * 4.0 * p.mp * p.g * p.lp / j_pivot)
    torque = j_pivot * omega / settings.push_duration
    pushes = tuple(
        Disturbance("pendulum_torque", float(t), settings.push_duration, torque if i % 2 == 0 else -torque)
        for i, t in enumerate(push_times(settings))
    )
    return dataclasses.replace(
        base,
        id=f"{plant}/gp-data",
        description="seed 004 eq. (25) excitation in |alpha| <= pi/3; scripted pendulum pushes bring it back",
        duration=settings.max_duration,
        control_period=settings.sample_period,
        initial_state=(0.0, math.pi, 0.0, 0.0),
        disturbances=base.disturbances + pushes,
        success=dataclasses.replace(base.success, balanced_band=10.0, tracked_error_band=None),
    )


def _in_band_intervals(trajectory, settings: ExcitationSettings) -> np.ndarray:
    """Sample indices k with |alpha| <= band at both ends of [kT, (k+1)T], away from the log's ends."""
    angles = trajectory.y[:, :2]
    inside = np.abs(wrap_to_pi(angles[:, 1])) <= settings.band
    half = settings.savgol_window // 2
    k = np.arange(half, len(angles) - half - 1)  # the filter covers both ends fully
    return k[inside[k] & inside[k + 1]]


def _versions() -> dict[str, str]:
    import mujoco
    import scipy

    return {"numpy": np.__version__, "scipy": scipy.__version__, "mujoco": mujoco.__version__}


MAX_EXPERIMENT_DURATION = 1200.0
"""Longest data experiment, s (20 minutes of simulated excitation): :func:`collect_gp_data` doubles
``max_duration`` up to this when the band holds too few samples."""


class TooFewInBandSamples(ConfigError):
    """The experiment ended with fewer in-band samples than asked (:func:`collect_gp_data` runs it longer)."""


def collect_gp_data(plant: str = "qube", settings: ExcitationSettings = ExcitationSettings(), *, seed: int = 0, overrides=None) -> GPData:
    """Run the experiment and return the first ``settings.points`` in-band samples.

    When ``max_duration`` gives fewer in-band samples than asked (a heavier pendulum spends less
    time in the band), the experiment is run again twice as long, up to
    :data:`MAX_EXPERIMENT_DURATION`; the data's metadata then says ``extended_from``. ConfigError
    (one line) if the arm trips or the plant diverges during the experiment (an infeasible
    excitation), or if even the longest experiment gives too few samples.
    """
    attempt = settings
    while True:
        scenario = excitation_scenario(plant, attempt, overrides)
        trajectory = excitation_trajectory(scenario, attempt, seed)
        try:
            data = gp_data_from_trajectory(trajectory, scenario, attempt, plant=plant, seed=seed, overrides=overrides)
        except TooFewInBandSamples as error:
            if attempt.max_duration >= MAX_EXPERIMENT_DURATION:
                raise ConfigError(f"{error}; that is the longest experiment ({MAX_EXPERIMENT_DURATION:g} s): ask for fewer --points") from None
            attempt = dataclasses.replace(attempt, max_duration=min(2.0 * attempt.max_duration, MAX_EXPERIMENT_DURATION))
            continue
        if attempt.max_duration != settings.max_duration:
            data.metadata["extended_from"] = settings.max_duration  # what it did, recorded with the data
        return data


def excitation_trajectory(scenario: Scenario, settings: ExcitationSettings, seed: int = 0):
    """The data experiment's episode on ``scenario`` (:func:`excitation_scenario`): the whole log, in band or not."""
    return run(scenario, lambda context: ExcitationController(context, settings), seed, controller_name="gp_excitation")


def gp_data_from_trajectory(trajectory, scenario: Scenario, settings: ExcitationSettings, *, plant: str, seed: int, overrides=None) -> GPData:
    """The first ``settings.points`` in-band samples of an experiment's log (:func:`collect_gp_data` without the run)."""
    T = settings.sample_period
    if trajectory.status != "completed":
        # the experiment is over once it has its points; a trip after that does not matter
        status = str(getattr(trajectory.status, "value", trajectory.status))
        event = trajectory.events[-1] if trajectory.events else None
        when = float(getattr(event, "time", math.nan))
        detail = getattr(event, "detail", status)
        enough = _in_band_intervals(trajectory, settings)
        if len(enough) < settings.points or not (enough[settings.points - 1] + 1 + settings.savgol_window) * T <= when:
            raise ConfigError(
                f"gp data experiment infeasible: {status} at t = {when:.2f} s ({detail}) "
                f"before {settings.points} points were collected; lower a1/a2 or push_energy"
            )
    window, order = settings.savgol_window, settings.savgol_order
    angles = trajectory.y[:, :2]
    smooth = scipy.signal.savgol_filter(angles, window, order, axis=0)
    rate = scipy.signal.savgol_filter(angles, window, order, deriv=1, delta=T, axis=0)
    accel = scipy.signal.savgol_filter(angles, window, order, deriv=2, delta=T, axis=0)
    alpha_wrapped = wrap_to_pi(angles[:, 1])
    k = _in_band_intervals(trajectory, settings)
    if len(k) < settings.points:
        raise TooFewInBandSamples(f"gp data: {len(k)} in-band samples in {settings.max_duration:g} s, fewer than the {settings.points} asked")
    k = k[: settings.points]

    def mid(a):
        return 0.5 * (a[k] + a[k + 1])

    # unwrap-safe: the midpoint of alpha on the wrapped branch of sample k
    alpha_mid = mid(smooth[:, 1]) + (alpha_wrapped[k] - angles[k, 1])
    true_params = scenario.true_params()
    metadata = {
        "plant": plant,
        "true_params": true_params.as_dict(),
        "overrides": {key: value for key, value in dict(overrides or {}).items()},
        "settings": dataclasses.asdict(settings),
        "seed": seed,
        "experiment_duration": float(trajectory.t[k[-1] + 1]),
        "points": len(k),
        "versions": _versions(),
    }
    return GPData(
        t=(k + 0.5) * T,
        theta=mid(smooth[:, 0]),
        alpha=alpha_mid,
        dtheta=mid(rate[:, 0]),
        dalpha=mid(rate[:, 1]),
        ddtheta=mid(accel[:, 0]),
        ddalpha=mid(accel[:, 1]),
        voltage=trajectory.u_applied[k].copy(),
        metadata=metadata,
    )


def true_midpoint_rates(trajectory, data: GPData) -> np.ndarray:
    """The simulator's true (dtheta, dalpha) at each sample's interval midpoint, (n, 2): what the filtered rates estimate."""
    k = np.rint(data.t / data.metadata["settings"]["sample_period"] - 0.5).astype(int)
    return 0.5 * (trajectory.x[k, 2:4] + trajectory.x[k + 1, 2:4])


def train_gp_model(data: GPData, *, inducing: int = 100, seed: int = 0, restarts: int = 0):
    """Fit the two GPs of eq. (13) on ``data`` (scikit-learn hyperparameters, k-means inducing points).

    ``restarts``: extra starts of the marginal-likelihood fit (0 made the shipped model; 4 finds a
    better optimum for the 200-point set, docs/gp.md). Recorded in the model's header when not 0.
    """
    from furuta_controllers.gp.learned import fit_learned_model

    metadata = {**data.metadata, "inducing": inducing, **({"restarts": restarts} if restarts else {})}
    return fit_learned_model(data.inputs(), data.ddtheta, data.voltage, inducing=inducing, seed=seed, restarts=restarts, metadata=metadata)


def build_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    """The options of ``furuta-bench gp-train`` (and ``python -m furuta_bench.studies.gp_data``)."""
    if parser is None:
        parser = argparse.ArgumentParser(prog="python -m furuta_bench.studies.gp_data", description=__doc__.splitlines()[0])
    parser.add_argument("--plant", default="qube")
    parser.add_argument("--points", type=int, default=800, help="in-band samples to record (seed 004: 200 to 800)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--inducing", type=int, default=100, help="inducing points of the sparse (FITC) GP")
    parser.add_argument("--restarts", type=int, default=0, help="extra starts of the hyperparameter fit (the shipped model: 0)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="true-plant overrides, e.g. mp=0.03")
    parser.add_argument("--out", required=True, type=pathlib.Path)
    return parser


def command(args: argparse.Namespace) -> int:
    """Collect the data, fit the GP models, write gp_data.npz and gp_model.npz; ConfigError on bad input."""
    from furuta_bench.core.set_arguments import parse_set_arguments

    overrides = parse_set_arguments(args.set)
    restarts = getattr(args, "restarts", 0)
    if isinstance(restarts, bool) or not isinstance(restarts, int) or restarts < 0:
        raise ConfigError(f"--restarts: expected a whole number >= 0, got {restarts!r}")
    if any("." in key for key in overrides):  # a section (prior., sensor., ctrl., ...): not a true-plant parameter
        raise ConfigError("--set: gp-train takes true-plant parameters only (e.g. mp=0.03)")
    excitation = ExcitationSettings(points=args.points)
    if isinstance(args.inducing, bool) or not isinstance(args.inducing, int) or not 1 <= args.inducing <= excitation.points:
        raise ConfigError(f"--inducing: expected a whole number in [1, {excitation.points}] (at most --points), got {args.inducing!r}")
    if pathlib.Path(args.out).exists() and not pathlib.Path(args.out).is_dir():
        raise ConfigError(f"--out {args.out}: exists and is not a folder")
    data = collect_gp_data(args.plant, excitation, seed=args.seed, overrides=overrides)
    if "extended_from" in data.metadata:
        used = data.metadata["settings"]["max_duration"]
        print(f"the band held too few samples in {data.metadata['extended_from']:g} s: the experiment ran up to {used:g} s", file=sys.stderr)
    started = time.perf_counter()
    model = train_gp_model(data, inducing=args.inducing, seed=args.seed, restarts=restarts)
    fit_seconds = time.perf_counter() - started
    model.metadata["command"] = (
        f"furuta-bench gp-train --plant {args.plant} --points {args.points} --seed {args.seed} --inducing {args.inducing}"
        + (f" --restarts {restarts}" if restarts else "")
        + "".join(f" --set {item}" for item in args.set)
    )
    out = pathlib.Path(args.out)
    data.save(out / "gp_data.npz")
    model.save(out / "gp_model.npz")
    print(f"{data.points} points in {data.metadata['experiment_duration']:.1f} s of experiment; fit {fit_seconds:.1f} s")
    print(f"wrote {out / 'gp_model.npz'} and {out / 'gp_data.npz'}")
    return 0


def main(argv=None) -> int:
    """``python -m furuta_bench.studies.gp_data --plant qube --points 800 --seed 0 --out DIR [--set KEY=VALUE]``."""
    args = build_parser().parse_args(argv)
    try:
        return command(args)
    except ConfigError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
