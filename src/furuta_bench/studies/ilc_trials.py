"""Iterative learning control trials on the MuJoCo disk (seed 003 part III; issue 11).

Repeated trials of one reference from one initial state: each trial is one episode of the
scenario through :func:`furuta_bench.sim.runner.run`, the input a pure feed-forward played back
sample by sample; between trials the contestants' learner (:mod:`furuta_controllers.disk.ilc`)
updates it from the measured error::

    e_k = r - y_k  (samples 1..N),     u_{k+1} = u_k + L e_k

``L`` is built once from the lifted model ``G`` of the *prior* (``--set prior.X`` makes it
wrong on purpose). The trial's reference is ``r(t) = amplitude (1 - cos(2 pi t / period))``
(seed 003: ``r = 1 - cos(2 pi t / T)``). A scenario of ``N + 1`` control ticks gives ``N``
tracked samples: the sensor reads the angle at the start of each tick, so the last tick's
reading is ``y(N)``; the input of that tick is 0 and reaches no tracked sample.

Reported per trial: ``||e_k||_2`` of the measured error (rad; what the learner sees), the same
norm of the true error ``r - theta`` (rad; what the disk did: with sensor noise the two part,
as ILC learns the noise) and ``max |u_k|`` (V). :func:`main` is the command
``furuta-bench ilc`` (writes ``ilc.json``, ``ilc.png`` and, with rerun-sdk, ``ilc.rrd``).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import pathlib
import sys
from collections.abc import Sequence

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.events import Status
from furuta_bench.core.set_arguments import parse_set_arguments
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import Scenario, get_scenario
from furuta_bench.sim.settings import controller_settings

# The contestants' learner (furuta_controllers.disk.ilc) is imported where it is used, so that
# building the command line (furuta_bench.commands.cli calls build_parser) loads no contestant module.

__all__ = ["ILCSettings", "ILCResult", "FeedForward", "trial_samples", "raised_cosine", "ilc_trials", "write_outputs", "build_parser", "main"]


@dataclasses.dataclass(frozen=True)
class ILCSettings:
    """The learning loop (the plant, sensor and period are the scenario's)."""

    trials: int = 100
    update: str = "norm-optimal"
    """``norm-optimal`` or ``gradient`` (checked against :data:`furuta_controllers.disk.ilc.UPDATES`)."""
    q: float = 1.0
    """Q = q I, the error weight of the norm-optimal update."""
    r: float = 0.01
    """R = r I, the input-change weight (seed 003's course script: 0.01)."""
    amplitude: float = 1.0
    """Of the raised-cosine reference, rad."""
    period: float = 4.0
    """Of the raised-cosine reference, s (one period over the trial: back to rest at the end)."""
    samples: int | None = None
    """Tracked samples N; None: all the scenario offers (its ticks minus one)."""

    def __post_init__(self) -> None:
        if isinstance(self.trials, bool) or not isinstance(self.trials, int) or not 1 <= self.trials <= 10_000:
            raise ConfigError(f"ilc: trials: expected a whole number in [1, 10000], got {self.trials!r}")
        from furuta_controllers.disk.ilc import UPDATES

        if self.update not in UPDATES:
            raise ConfigError(f"ilc: update: expected one of {', '.join(UPDATES)}, got {self.update!r}")
        for name in ("q", "r", "amplitude", "period"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(f"ilc: {name}: expected a finite number, got {value!r}")
        if not self.period > 0.0:
            raise ConfigError(f"ilc: period: must be > 0 s, got {self.period!r}")
        if self.samples is not None and (isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples < 1):
            raise ConfigError(f"ilc: samples: expected a whole number >= 1, got {self.samples!r}")


def raised_cosine(amplitude: float, period: float):
    """``r(t) = amplitude (1 - cos(2 pi t / period))`` (seed 003 sec. III-B)."""

    def reference(t):
        return amplitude * (1.0 - np.cos(2.0 * math.pi * np.asarray(t, dtype=float) / period))

    return reference


def trial_samples(scenario: Scenario, settings: ILCSettings) -> int:
    """N: the tracked samples of one trial; ConfigError when the reference is longer than the trial."""
    ticks = int(round(scenario.duration / scenario.control_period))
    available = ticks - 1
    if available < 1:
        raise ConfigError(f"ilc: scenario {scenario.id} has {ticks} tick(s); a trial needs at least 2")
    N = available if settings.samples is None else settings.samples
    if N > available:
        raise ConfigError(
            f"ilc: the reference ({N} samples, {N * scenario.control_period:g} s) is longer than the trial of "
            f"{scenario.id} ({available} samples, {available * scenario.control_period:g} s)"
        )
    return N


class FeedForward:
    """Plays ``u(0..N-1)`` at ticks 0..N-1 (0 V afterwards) and records the measured angle."""

    def __init__(self, context, inputs: np.ndarray) -> None:
        self._inputs, self._period = np.asarray(inputs, dtype=float), context.control_period
        self.angles: list[float] = []

    def reset(self) -> None:
        self.angles = []

    def step(self, y, t: float) -> float:
        self.angles.append(float(y[0]))
        k = int(round(t / self._period))
        return float(self._inputs[k]) if k < len(self._inputs) else 0.0


@dataclasses.dataclass
class ILCResult:
    """Per trial: the error norm and the largest input; the first and last trial in full."""

    scenario: str
    settings: ILCSettings
    period: float
    times: np.ndarray
    """(N,) sample times 1..N of the tracked samples, s."""
    reference: np.ndarray
    error_norms: list[float]
    """``||r - y_k||_2`` of the measured angle, rad."""
    true_error_norms: list[float]
    """``||r - theta_k||_2`` of the true angle, rad."""
    max_abs_inputs: list[float]
    contraction: float
    """``||I - G L||_2`` of the prior model: < 1 means monotone convergence on a plant equal to it."""
    first: dict[str, np.ndarray]
    last: dict[str, np.ndarray]
    trials: list[dict[str, np.ndarray]]
    """Every trial's ``u``, ``y``, ``e`` (for the recording)."""

    def summary(self) -> dict:
        norms = np.asarray(self.error_norms)
        increases = int(np.sum(np.diff(norms) > 1e-9 * norms[:-1])) if len(norms) > 1 else 0
        return {
            "scenario": self.scenario,
            "settings": dataclasses.asdict(self.settings),
            "samples": len(self.times),
            "period": self.period,
            "error_norms": [float(v) for v in self.error_norms],
            "true_error_norms": [float(v) for v in self.true_error_norms],
            "max_abs_inputs": [float(v) for v in self.max_abs_inputs],
            "final_ratio": float(norms[-1] / norms[0]) if norms[0] > 0 else None,
            "increases": increases,
            "monotone": increases == 0,
            "contraction": self.contraction,
        }


def ilc_trials(scenario: Scenario, settings: ILCSettings | None = None, seed: int = 0) -> ILCResult:
    """Run ``settings.trials`` trials of ``scenario`` (trial ``k`` uses seed ``seed + k``; default settings: 100 NOILC trials)."""
    from furuta_controllers.disk.ilc import disk_lifted_model, make_learner

    settings = ILCSettings() if settings is None else settings
    prior = scenario.prior_params()
    if scenario.device.n_inputs != 1 or scenario.device.tracked is None or not all(hasattr(prior, n) for n in ("K", "tau")):
        raise ConfigError(f"ilc: the lifted model is the disk's K / (s (tau s + 1)); plant {scenario.plant} has none (use qube_disk)")
    T = scenario.control_period
    N = trial_samples(scenario, settings)
    times = np.arange(1, N + 1) * T
    r = raised_cosine(settings.amplitude, settings.period)(times)
    G = disk_lifted_model(prior, T, N)
    learner = make_learner(settings.update, q=settings.q, r=settings.r).fit(G)
    tracked = scenario.device.tracked_index
    u = np.zeros(N)
    norms, true_norms, peaks, trials = [], [], [], []
    for k in range(settings.trials):
        holder: list[FeedForward] = []

        def factory(context, inputs=u):
            controller = FeedForward(context, inputs)
            holder.append(controller)
            return controller

        trajectory = run(scenario, factory, seed + k, controller_name=f"ilc-{settings.update}")
        if trajectory.status != Status.COMPLETED:
            detail = trajectory.events[-1].detail if trajectory.events else ""
            raise ConfigError(f"ilc: trial {k} ended early ({trajectory.status}: {detail})")
        y = np.asarray(trajectory.y[1 : N + 1, tracked], dtype=float)
        e = r - y
        norms.append(float(np.linalg.norm(e)))
        true_norms.append(float(np.linalg.norm(r - trajectory.x[1 : N + 1, tracked])))
        peaks.append(float(np.max(np.abs(trajectory.u_applied[:N]))))
        trials.append({"u": u.copy(), "y": y, "e": e})
        u = learner.update(u, e)
    return ILCResult(
        scenario=scenario.id,
        settings=settings,
        period=T,
        times=times,
        reference=r,
        error_norms=norms,
        true_error_norms=true_norms,
        max_abs_inputs=peaks,
        contraction=learner.contraction(),
        first=trials[0],
        last=trials[-1],
        trials=trials,
    )


def plot_result(result: ILCResult, path: pathlib.Path) -> pathlib.Path:
    """``||e_k||`` against k (log scale) and the first and last trial's tracking."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from furuta_bench.core.io import write_atomic

    figure, (norms, tracking) = plt.subplots(2, 1, figsize=(8, 7))
    k = np.arange(1, len(result.error_norms) + 1)
    norms.semilogy(k, result.error_norms, "o-", markersize=3, label="measured error")
    norms.semilogy(k, result.true_error_norms, "-", label="true error")
    norms.legend()
    norms.set_xlabel("trial k")
    norms.set_ylabel("||e_k||_2 (rad)")
    norms.set_title(f"{result.scenario}: {result.settings.update} ILC")
    norms.grid(True, which="both", alpha=0.3)
    tracking.plot(result.times, result.reference, "k--", label="reference")
    tracking.plot(result.times, result.first["y"], label="trial 1")
    tracking.plot(result.times, result.last["y"], label=f"trial {len(result.error_norms)}")
    tracking.set_xlabel("t (s)")
    tracking.set_ylabel("disk angle (rad)")
    tracking.legend()
    tracking.grid(True, alpha=0.3)
    figure.tight_layout()
    write_atomic(path, lambda temp: figure.savefig(temp, format="png", dpi=110))
    plt.close(figure)
    return path


def record_result(result: ILCResult, path: pathlib.Path) -> pathlib.Path:
    """A rerun recording: every trial on its own timeline ``trial_NNN``, and ``||e_k||`` on ``trial``."""
    from furuta_bench.outputs.recording import require_rerun, write_recording

    require_rerun()

    def log(rr, recording) -> None:
        for k, trial in enumerate(result.trials):
            timeline = rr.TimeColumn(f"trial_{k + 1:03d}", duration=result.times)
            for name in ("y", "e", "u"):
                recording.send_columns(f"trial/{name}", indexes=[timeline], columns=rr.Scalars.columns(scalars=trial[name]))
            recording.send_columns("trial/reference", indexes=[timeline], columns=rr.Scalars.columns(scalars=result.reference))
        recording.send_columns(
            "error_norm",
            indexes=[rr.TimeColumn("trial", sequence=np.arange(1, len(result.error_norms) + 1))],
            columns=rr.Scalars.columns(scalars=np.asarray(result.error_norms)),
        )

    return write_recording(path, application_id="furuta-bench-ilc", recording_id=result.scenario, blueprint=None, log=log)


def write_outputs(result: ILCResult, out_dir: pathlib.Path, *, plot: bool = True, rerun: bool = True) -> list[pathlib.Path]:
    """``ilc.json`` always; ``ilc.png`` (matplotlib) and ``ilc.rrd`` (rerun-sdk) when asked and installed."""
    from furuta_bench.core.io import ensure_output_dir, write_json_atomic

    out_dir = ensure_output_dir(out_dir)
    written = [write_json_atomic(out_dir / "ilc.json", result.summary())]
    if plot:
        written.append(plot_result(result, out_dir / "ilc.png"))
    if rerun:
        written.append(record_result(result, out_dir / "ilc.rrd"))
    return written


def build_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    """The arguments of ``furuta-bench ilc`` (on ``parser``, e.g. a CLI sub-command's)."""
    parser = parser or argparse.ArgumentParser(prog="furuta-bench ilc", description=__doc__.split("\n\n")[0])
    parser.add_argument("--plant", required=True, help="device name (qube_disk)")
    parser.add_argument("--scenario", required=True, help="scenario name of that plant (ilc-v1) or PATH.toml:NAME")
    parser.add_argument("--trials", type=int, default=ILCSettings.trials)
    parser.add_argument("--update", default=ILCSettings.update, help="norm-optimal (default) or gradient")
    parser.add_argument("--q", type=float, default=ILCSettings.q, help="Q = q I (norm-optimal)")
    parser.add_argument("--r", type=float, default=ILCSettings.r, help="R = r I (norm-optimal)")
    parser.add_argument("--samples", type=int, default=None, help="tracked samples N (default: the scenario's ticks minus one)")
    parser.add_argument("--amplitude", type=float, default=ILCSettings.amplitude, help="reference amplitude, rad")
    parser.add_argument("--period", type=float, default=ILCSettings.period, help="reference period, s")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scenario settings: KEY (true plant), prior.KEY, sensor.X")
    parser.add_argument("--out", type=pathlib.Path, required=True, help="output directory")
    parser.add_argument("--no-plot", action="store_true")
    parser.add_argument("--no-rerun", action="store_true")
    return parser


def command(args: argparse.Namespace) -> int:
    """Run the study for parsed arguments; ConfigError propagates (the caller prints it, exit 2)."""
    from furuta_bench.devices import get_device

    get_device(args.plant)  # "unknown plant 'x'; expected one of: ..."
    name = args.scenario if ".toml:" in args.scenario or "/" in args.scenario else f"{args.plant}/{args.scenario}"
    scenario = get_scenario(name)
    if scenario.plant != args.plant:
        raise ConfigError(f"--scenario {args.scenario}: a {scenario.plant} scenario, not {args.plant}")
    values = parse_set_arguments(args.set)
    if controller_settings(values):
        raise ConfigError(
            f"--set ctrl.{sorted(controller_settings(values))[0]}: ilc takes its learning settings as flags (--trials, --q, --r, ...), not ctrl. keys"
        )
    scenario = scenario.with_settings(values)
    settings = ILCSettings(
        trials=args.trials, update=args.update, q=args.q, r=args.r, amplitude=args.amplitude, period=args.period, samples=args.samples
    )
    if isinstance(args.seed, bool) or args.seed < 0:
        raise ConfigError(f"--seed: expected a whole number >= 0, got {args.seed!r}")
    result = ilc_trials(scenario, settings, args.seed)
    for path in write_outputs(result, args.out, plot=not args.no_plot, rerun=not args.no_rerun):
        print(path)
    summary = result.summary()
    print(
        f"{scenario.id}: {settings.update} ILC, {settings.trials} trials: ||e_1|| = {summary['error_norms'][0]:.4g} rad, "
        f"||e_{settings.trials}|| = {summary['error_norms'][-1]:.4g} rad (ratio {summary['final_ratio']:.3g}), "
        f"{summary['increases']} increase(s)"
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``furuta-bench ilc ...``: 0 when it ran, 2 on bad input (one line on stderr)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as error:
        return int(error.code or 0)
    try:
        return command(args)
    except ConfigError as error:
        print(f"furuta-bench ilc: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
