"""The robustness benchmark: a RealAIGym-style score per controller (issue 13; docs/robustness.md).

Six criteria, each a set of episodes of one scenario in which one thing differs from nominal
while the controller keeps its nominal prior (``KEY`` settings change the true plant only):

* ``model``: one plant parameter at a time (RealAIGym ``get_par_list``): masses, lengths,
  inertias and motor constants at 0.75-1.25 x nominal; damping and cable stiffness from zero to
  5 x (damping) or 2 x (cable) nominal; the arm dead zone 0-0.5 V (``arm_friction`` in N m);
* ``velocity_noise``: Gaussian noise on the measured velocities, sigma 0-0.5 rad/s, 10 repetitions
  per level (seeds 0-9);
* ``voltage_noise``: Gaussian noise on the command, sigma 0-1 V, 10 repetitions per level;
* ``actuator_response``: ``V_k = V_{k-1} + k (u_k - V_{k-1})``, k 0.1-2.0;
* ``delay``: 0-4 whole control periods (0-40 ms at 10 ms; no sub-period delay);
* ``perturbations``: 50 episodes of random torque pulses, 3 per joint, >= 1 s apart.

Success is the scenario's own success criteria. Score of a criterion = the fraction of its
episodes that succeed; for the two noise criteria a level succeeds when more than half of its
repetitions do, and the score is the fraction of successful levels. Overall = the mean of the
six scores (three decimals). Secondary: CVaR_0.5 of the RMS tracking error over all the
controller's episodes (mean of the worse half) and the failure rate (fraction of episodes that
fail). Episodes run through :mod:`furuta_bench.execution.sweeps` (resumable, any executor).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import math
import pathlib
import sys
import time
from collections.abc import Mapping, Sequence

import numpy as np

from furuta_bench.core.caps import COUNT_CAPS
from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import check_declared_fields, option
from furuta_bench.sim.scenarios import LIMITS

__all__ = [
    "CRITERIA",
    "StudyPlan",
    "Variation",
    "variations",
    "study_episodes",
    "scores",
    "run_robustness",
    "build_parser",
    "command",
]

CRITERIA = ("model", "velocity_noise", "voltage_noise", "actuator_response", "delay", "perturbations")
NOISE_CRITERIA = ("velocity_noise", "voltage_noise")
SCALED = ("mp", "lp", "Jp", "mr", "Jr", "Rm", "kt", "km")
"""Furuta parameters varied over 0.75-1.25 x nominal (pendulum mass, length to COM, inertia; arm mass, inertia; motor)."""
FROM_ZERO = {"Dr": 5.0, "Dp": 5.0, "K_cable": 2.0}
"""Parameters varied from 0 to this multiple of nominal (skipped on a device where nominal is 0)."""
DEAD_ZONE_V = (0.0, 0.5)
"""The arm's dead zone, V: ``arm_friction`` (Coulomb friction, N m) = dead zone x ``motor_gain``
(``eta_g Kg eta_m kt / Rm``, N m/V), so 0.5 V is 0.0025 N m on the QUBE."""
QUICK_PARAMETERS = ("mp", "Jp", "Rm", "kt", "Dr", "arm_friction")


@dataclasses.dataclass(frozen=True)
class StudyPlan:
    """How many levels and repetitions (RealAIGym v2: 21 levels, 10 repetitions, 50 perturbation episodes)."""

    levels: int = option(21, "levels of each perturbation, from none to the criterion's largest", low=2, high=COUNT_CAPS["levels"])
    repetitions: int = option(10, "episodes per level of a noisy criterion (different seeds)", low=1, high=COUNT_CAPS["repetitions"])
    perturbation_episodes: int = option(50, "episodes of the random-pulse criterion", low=1, high=COUNT_CAPS["perturbation episodes"])
    delay_periods: int = option(4, "largest actuator delay of the delay criterion, control periods", low=0, high=LIMITS["delay_periods"][1])
    duration: float | None = option(
        None, "override of the scenario's duration, s (none: the scenario's)", low=LIMITS["duration"][0], high=LIMITS["duration"][1]
    )
    parameters: tuple[str, ...] | None = None
    """Model parameters to vary (None: every one the device has)."""
    criteria: tuple[str, ...] = CRITERIA

    def __post_init__(self) -> None:
        check_declared_fields(self, "robustness: ")
        unknown = [c for c in self.criteria if c not in CRITERIA]
        if unknown or not self.criteria:
            raise ConfigError(f"--criterion {unknown[0] if unknown else ''!s}: expected one of {', '.join(CRITERIA)}")

    @classmethod
    def quick(cls, criteria: Sequence[str] = CRITERIA) -> StudyPlan:
        """About a minute for two controllers on 2 cores: 3 levels, 2 repetitions, 3 perturbation episodes, 3 s episodes."""
        return cls(
            levels=3, repetitions=2, perturbation_episodes=3, delay_periods=4, duration=3.0, parameters=QUICK_PARAMETERS, criteria=tuple(criteria)
        )


@dataclasses.dataclass(frozen=True)
class Variation:
    """One episode of a criterion: what is varied, its value, and how it is applied."""

    criterion: str
    quantity: str
    value: float
    seed: int = 0
    settings: Mapping[str, object] = dataclasses.field(default_factory=dict)
    velocity_noise_std: float = 0.0
    voltage_noise_std: float = 0.0
    actuator_response: float = 1.0
    pulses: tuple = ()
    """Torque pulses (kind, time, duration, magnitude) added to the scenario's disturbances."""


def _levels(low: float, high: float, count: int) -> list[float]:
    return [float(v) for v in np.linspace(low, high, count)]


def model_parameters(device, plan: StudyPlan) -> list[tuple[str, list[float]]]:
    """(parameter, values) of the model criterion for ``device`` (nominal from its preset)."""
    params = device.params
    fields = {f.name for f in dataclasses.fields(params)}
    out: list[tuple[str, list[float]]] = []
    wanted = plan.parameters
    if wanted is not None:
        bad = [p for p in wanted if p not in fields]
        if bad:
            raise ConfigError(f"robustness: parameter {bad[0]!r} is not a {device.name} parameter")
    for name in SCALED:
        if name in fields and (wanted is None or name in wanted):
            nominal = float(getattr(params, name))
            out.append((name, _levels(0.75 * nominal, 1.25 * nominal, plan.levels)))
    for name, factor in FROM_ZERO.items():
        if name in fields and (wanted is None or name in wanted) and float(getattr(params, name)) > 0.0:
            out.append((name, _levels(0.0, factor * float(getattr(params, name)), plan.levels)))
    if "arm_friction" in fields and (wanted is None or "arm_friction" in wanted):
        gain = float(params.motor_gain)
        out.append(("arm_friction", _levels(DEAD_ZONE_V[0] * gain, DEAD_ZONE_V[1] * gain, plan.levels)))
    return out


def torque_pulses(device, scenario, repetition: int) -> tuple:
    """Random torque pulses of perturbation episode ``repetition`` (its own seed): on each torque
    channel 3 pulses (1 if the episode is shorter than 6 s), one in the first half of each of
    equal windows between 1 s (0.5 s) and 2 s (1 s) before the end, so >= 1 s apart on 10 s;
    duration 20-50 ms on the pendulum, 20-60 ms on the arm; size 30-100 % of the pendulum's
    gravity torque mp g lp or of the arm's stall torque, random sign (up to ~6 rad/s of
    pendulum rate on the QUBE: a spread from easy to unrecoverable)."""
    p = scenario.true_params()
    scales = {
        "pendulum_torque": (p.mp * p.g * p.lp, (0.02, 0.05)),
        "arm_torque": (p.motor_gain * scenario.voltage_limit(), (0.02, 0.06)),
    }
    rng = np.random.default_rng([repetition, 0x9E7])
    duration = scenario.duration
    count, start, end = (3, 1.0, duration - 2.0) if duration >= 6.0 else (1, 0.5, duration - 1.0)
    width = (end - start) / count
    pulses = []
    for channel in device.disturbances:
        if channel.kind not in scales:
            continue
        scale, (d_low, d_high) = scales[channel.kind]
        for i in range(count):
            time_ = start + i * width + rng.uniform(0.0, 0.5 * width)
            magnitude = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 1.0) * scale)
            pulses.append((channel.kind, round(float(time_), 6), round(float(rng.uniform(d_low, d_high)), 6), magnitude))
    return tuple(pulses)


def variations(scenario, plan: StudyPlan) -> dict[str, list[Variation]]:
    """Every criterion's episodes for ``scenario`` (a Furuta device: qube, srv02)."""
    device = scenario.device
    kinds = set(device.disturbance_kinds())
    if not {"arm_torque", "pendulum_torque"} <= kinds or not hasattr(device.params, "mp"):
        raise ConfigError(f"robustness: no criteria for device {device.name!r} yet (the Furuta plants: qube, srv02)")
    out: dict[str, list[Variation]] = {}
    for criterion in plan.criteria:
        items: list[Variation] = []
        if criterion == "model":
            for name, values in model_parameters(device, plan):
                items += [Variation(criterion, name, v, settings={name: v}) for v in values]
        elif criterion == "velocity_noise":
            items = [
                Variation(criterion, "sigma_rad_s", v, seed=r, velocity_noise_std=v)
                for v in _levels(0.0, 0.5, plan.levels)
                for r in range(plan.repetitions)
            ]
        elif criterion == "voltage_noise":
            items = [
                Variation(criterion, "sigma_V", v, seed=r, voltage_noise_std=v)
                for v in _levels(0.0, 1.0, plan.levels)
                for r in range(plan.repetitions)
            ]
        elif criterion == "actuator_response":
            items = [Variation(criterion, "k_resp", v, actuator_response=v) for v in _levels(0.1, 2.0, plan.levels)]
        elif criterion == "delay":
            step = max(1, plan.delay_periods // (plan.levels - 1)) if plan.levels <= plan.delay_periods else 1
            items = [
                Variation(criterion, "delay_s", d * scenario.control_period, settings={"actuator.delay_periods": d})
                for d in range(0, plan.delay_periods + 1, step)
            ]
        elif criterion == "perturbations":
            items = [
                Variation(criterion, "episode", float(r), seed=r, pulses=torque_pulses(device, scenario, r))
                for r in range(plan.perturbation_episodes)
            ]
        out[criterion] = items
    return out


def _episode(scenario, spec, variation: Variation):
    from furuta_bench.execution.suite import input_digests
    from furuta_bench.execution.sweeps.work import SignalPerturbation, SweepEpisode
    from furuta_bench.sim.scenarios import Disturbance

    perturbed = scenario.with_settings(dict(variation.settings))
    if variation.pulses:
        extra = tuple(Disturbance(kind, t, d, m) for kind, t, d, m in variation.pulses)
        perturbed = dataclasses.replace(perturbed, disturbances=perturbed.disturbances + extra)
    perturbation = SignalPerturbation(variation.velocity_noise_std, variation.voltage_noise_std, variation.actuator_response)
    return SweepEpisode(
        perturbed,
        spec.name,
        variation.seed,
        {},
        dict(variation.settings),
        spec.source_sha256,
        input_digests(spec, perturbed, {}),
        perturbation=perturbation,
    )


def study_episodes(scenario, controllers: Sequence[str], plan: StudyPlan):
    """``(plan variations, [(controller, criterion, variation, episode)], unique episodes)``.

    The same episode can serve two criteria (noise level 0 of both noise criteria is the nominal
    episode with seeds 0..9): it runs once and counts in both.
    """
    from furuta_bench.execution.declarations import learn_controller
    from furuta_bench.execution.suite import prepare_episode

    if plan.duration is not None:
        scenario = scenario.with_settings({"duration": plan.duration})
    plan_variations = variations(scenario, plan)
    rows, unique = [], {}
    for name in dict.fromkeys(controllers):
        spec = learn_controller(name, [(scenario, {})])
        tasks = spec.supports.tasks
        if scenario.task not in tasks:
            raise ConfigError(
                f"robustness: controller {spec.name} declares the task(s) {', '.join(tasks)}; {scenario.id} is a {scenario.task} scenario "
                "(give --scenario one of its tasks: balance-v1 for balance, swingup-v1 for swingup)"
            )
        prepare_episode(scenario, spec, 0)  # a device it does not declare, or a controller that cannot be built here: a ConfigError now
        for criterion, items in plan_variations.items():
            for variation in items:
                episode = _episode(scenario, spec, variation)
                unique.setdefault(episode.key, episode)
                rows.append((spec.name, criterion, variation, episode))
    return plan_variations, rows, list(unique.values())


def _cvar(values: Sequence[float], alpha: float = 0.5) -> float | None:
    """Mean of the worst ``1 - alpha`` fraction (at least one value), None without values."""
    finite = sorted((v for v in values if v is not None and math.isfinite(v)), reverse=True)
    if not finite:
        return None
    count = max(1, math.ceil((1.0 - alpha) * len(finite)))
    return float(np.mean(finite[:count]))


def level_episodes(rows: Sequence[tuple]) -> dict[str, dict[str, list[list]]]:
    """Per controller and criterion, ``[quantity, value, episode key]`` for every episode of the study,
    in the plan's order: which episode served which level, so a page never has to guess it."""
    out: dict[str, dict[str, list[list]]] = {}
    for controller, criterion, variation, episode in rows:
        out.setdefault(controller, {}).setdefault(criterion, []).append([variation.quantity, variation.value, episode.key])
    return out


def scores(rows: Sequence[tuple], results: Mapping[str, Mapping]) -> dict[str, dict]:
    """Per controller: the six criterion scores, ``overall``, ``cvar_0.5_rms_tracked_error``, ``failure_rate``, episode counts."""
    board: dict[str, dict] = {}
    for controller in dict.fromkeys(r[0] for r in rows):
        mine = [r for r in rows if r[0] == controller]
        entry: dict[str, object] = {"controller": controller}
        criterion_scores = {}
        counts = {}
        for criterion in dict.fromkeys(r[1] for r in mine):
            items = [(v, bool(results[e.key].get("success"))) for _, c, v, e in mine if c == criterion]
            counts[criterion] = len(items)
            if criterion in NOISE_CRITERIA:
                by_level: dict[float, list[bool]] = {}
                for v, ok in items:
                    by_level.setdefault(v.value, []).append(ok)
                passed = [sum(oks) > len(oks) / 2 for oks in by_level.values()]
                criterion_scores[criterion] = sum(passed) / len(passed)
            else:
                criterion_scores[criterion] = sum(ok for _, ok in items) / len(items)
        entry.update(criterion_scores)
        entry["overall"] = round(float(np.mean(list(criterion_scores.values()))), 3)
        outcomes = [results[e.key] for _, _, _, e in mine]
        entry["cvar_0.5_rms_tracked_error"] = _cvar([o.get("rms_tracked_error") for o in outcomes])
        entry["failure_rate"] = 1.0 - sum(bool(o.get("success")) for o in outcomes) / len(outcomes)
        entry["episodes"] = counts
        entry["worker_crashes"] = sum(o.get("status") == "worker_crash" for o in outcomes)
        entry["worker_timeouts"] = sum(o.get("status") == "worker_timeout" for o in outcomes)
        if entry["worker_timeouts"]:
            entry["machine_dependent"] = True  # a timeout measures this machine: the score is no board entry until rerun
        board[controller] = entry
    return board


COLUMNS = (
    ("controller", "Controller", "{}"),
    *((c, f"{c.replace('_', ' ').title()} [%]", "{:.1%}") for c in CRITERIA),
    ("overall", "Overall robustness score", "{:.3f}"),
    ("cvar_0.5_rms_tracked_error", "CVaR0.5 RMS tracked err (rad)", "{:.4f}"),
    ("failure_rate", "Failure rate", "{:.1%}"),
)


def _cell(value, fmt: str) -> str:
    if value is None:
        return "-"
    text = fmt.format(value)
    return text[:-1] if fmt == "{:.1%}" else text  # percentages without the sign (the header has it)


def leaderboard_rows(board: Mapping[str, Mapping]) -> list[Mapping]:
    """Controllers sorted by overall score (best first), ties by name."""
    return sorted(board.values(), key=lambda e: (-e["overall"], e["controller"]))


def markdown(board: Mapping[str, Mapping]) -> str:
    columns = [
        c
        for c in COLUMNS
        if c[0] in ("controller", "overall", "cvar_0.5_rms_tracked_error", "failure_rate") or any(c[0] in e for e in board.values())
    ]
    lines = ["| " + " | ".join(title for _, title, _ in columns) + " |", "|" + "---|" * len(columns)]
    for entry in leaderboard_rows(board):
        lines.append("| " + " | ".join(_cell(entry.get(key), fmt) for key, _, fmt in columns) + " |")
    return "\n".join(lines)


def csv_board(board: Mapping[str, Mapping]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    keys = [k for k, _, _ in COLUMNS]
    writer.writerow(keys)
    for entry in leaderboard_rows(board):
        writer.writerow([entry.get(k) for k in keys])
    return buffer.getvalue()


def _plots(out_dir: pathlib.Path, rows, results, board) -> list[pathlib.Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for criterion in dict.fromkeys(r[1] for r in rows):
        mine = [r for r in rows if r[1] == criterion]
        quantities = list(dict.fromkeys(v.quantity for _, _, v, _ in mine))
        fig, axes = plt.subplots(2, len(quantities), figsize=(max(4.0, 2.6 * len(quantities)), 4.6), squeeze=False, sharex="col")
        for j, quantity in enumerate(quantities):
            for controller in dict.fromkeys(r[0] for r in mine):
                points: dict[float, list[Mapping]] = {}
                for c, _, v, e in mine:
                    if c == controller and v.quantity == quantity:
                        points.setdefault(v.value, []).append(results[e.key])
                xs = sorted(points)
                success = [np.mean([bool(o.get("success")) for o in points[x]]) for x in xs]
                cost = [np.nanmean([o.get("rms_tracked_error") if o.get("rms_tracked_error") is not None else np.nan for o in points[x]]) for x in xs]
                axes[0, j].plot(xs, success, marker="o", label=controller)
                axes[1, j].plot(xs, cost, marker="o", label=controller)
            axes[0, j].set_title(quantity, fontsize=9)
            axes[0, j].set_ylim(-0.05, 1.05)
            axes[1, j].set_xlabel(quantity, fontsize=8)
        axes[0, 0].set_ylabel("success fraction")
        axes[1, 0].set_ylabel("RMS tracked err (rad)")
        axes[0, 0].legend(fontsize=7)
        fig.suptitle(f"robustness: {criterion}")
        fig.tight_layout()
        path = out_dir / f"criterion_{criterion}.png"
        fig.savefig(path, dpi=80)
        plt.close(fig)
        paths.append(path)
    for controller, entry in board.items():
        names = [c for c in CRITERIA if c in entry]
        fig, ax = plt.subplots(figsize=(6.0, 3.2))
        ax.bar(range(len(names)), [100.0 * entry[c] for c in names])
        ax.set_xticks(range(len(names)), [c.replace("_", "\n") for c in names], fontsize=8)
        ax.set_ylim(0, 100)
        ax.set_ylabel("success score (%)")
        ax.set_title(f"{controller}: overall {entry['overall']:.3f}")
        fig.tight_layout()
        from furuta_bench.core.io import safe_name

        path = out_dir / f"scores_{safe_name(controller)}.png"
        fig.savefig(path, dpi=80)
        plt.close(fig)
        paths.append(path)
    return paths


def run_robustness(
    scenario,
    controllers: Sequence[str],
    plan: StudyPlan,
    out_dir: pathlib.Path,
    *,
    executor: str = "processes",
    workers: int | None = None,
    address: str | None = None,
    plot: bool = True,
    progress=sys.stderr,
    command_line: str | None = None,
    allow_mixed_env: bool = False,
    break_lock: bool = False,
    episode_time_limit: float | None = None,
) -> dict:
    """Run (or resume) the study and write ``robustness.json/.csv/.md`` (+ plots); returns the JSON data."""
    from furuta_bench.core.io import SCHEMA_VERSION, write_atomic, write_json_atomic
    from furuta_bench.execution.sweeps.engine import run_sweep

    started = time.perf_counter()
    plan_variations, rows, unique = study_episodes(scenario, controllers, plan)
    counts = {c: len(items) for c, items in plan_variations.items()}
    if progress is not None:
        per = ", ".join(f"{c} {n}" for c, n in counts.items())
        print(
            f"robustness {scenario.id}: per controller {sum(counts.values())} episodes ({per}); "
            f"{len(unique)} distinct episodes for {len(dict.fromkeys(controllers))} controller(s)",
            file=progress,
            flush=True,
        )
    sweep = run_sweep(
        unique,
        out_dir,
        name=f"robustness:{scenario.id}",
        executor=executor,
        workers=workers,
        address=address,
        progress=progress,
        allow_mixed_env=allow_mixed_env,
        break_lock=break_lock,
        episode_time_limit=episode_time_limit,
    )
    results = {e["key"]: e for e in sweep.episodes}
    board = scores(rows, results)
    data = {
        "schema_version": SCHEMA_VERSION,
        "scenario": scenario.id,
        "plant": scenario.plant,
        "plan": dataclasses.asdict(plan),
        "episodes_per_criterion": counts,
        "distinct_episodes": len(unique),
        "episodes_run": sweep.ran,
        "episodes_resumed": sweep.resumed,
        "wall_time_s": time.perf_counter() - started,
        "command": command_line,
        "levels": {c: sorted({(v.quantity, v.value) for v in items}) for c, items in plan_variations.items()},
        "level_episodes": level_episodes(rows),
        "controllers": board,
        "leaderboard": [e["controller"] for e in leaderboard_rows(board)],
    }
    out_dir = pathlib.Path(out_dir)
    write_json_atomic(out_dir / "robustness.json", data)
    write_atomic(out_dir / "robustness.csv", lambda temp: temp.write_text(csv_board(board), encoding="utf-8"))
    write_atomic(out_dir / "robustness.md", lambda temp: temp.write_text(markdown(board) + "\n", encoding="utf-8"))
    if plot:
        _plots(out_dir, rows, results, board)
    return data


def build_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    """The arguments of ``furuta-bench robustness`` (on ``parser``, e.g. a CLI sub-command's)."""
    from furuta_bench.execution.arguments import add_executor_arguments

    parser = parser or argparse.ArgumentParser(prog="furuta-bench robustness", description=__doc__.split("\n\n")[0])
    parser.add_argument("--plant", required=True, help="device name (qube, srv02)")
    parser.add_argument("--scenario", default="balance-v1", help="scenario of that plant (default balance-v1; swingup-v1 for swing-up controllers)")
    parser.add_argument("--controller", action="append", required=True, help="controller (repeatable): a name, FILE.py:FACTORY or MODULE:FACTORY")
    parser.add_argument("--criterion", action="append", default=None, help=f"only these criteria (repeatable): {', '.join(CRITERIA)}")
    parser.add_argument("--quick", action="store_true", help="3 levels, 2 repetitions, 3 perturbation episodes, 3 s episodes (about a minute)")
    parser.add_argument("--levels", type=int, default=None, help="levels per criterion (default 21)")
    parser.add_argument("--repetitions", type=int, default=None, help="repetitions per noise level (default 10)")
    parser.add_argument("--perturbation-episodes", type=int, default=None, help="torque-pulse episodes (default 50)")
    parser.add_argument("--no-plot", action="store_true", help="no criterion and score plots")
    add_executor_arguments(parser)
    parser.add_argument("--out", type=pathlib.Path, required=True, help="output directory (resumable)")
    return parser


def command(args: argparse.Namespace) -> int:
    """Run the study for parsed arguments; ConfigError propagates (the caller prints it, exit 2)."""
    from furuta_bench.devices import get_device
    from furuta_bench.sim.scenarios import get_scenario

    get_device(args.plant)
    name = args.scenario if ".toml:" in args.scenario or "/" in args.scenario else f"{args.plant}/{args.scenario}"
    scenario = get_scenario(name)
    if scenario.plant != args.plant:
        raise ConfigError(f"--scenario {args.scenario}: a {scenario.plant} scenario, not {args.plant}")
    criteria = tuple(args.criterion) if args.criterion else CRITERIA
    base = StudyPlan.quick(criteria) if args.quick else StudyPlan(criteria=criteria)
    changes = {
        k: v
        for k, v in (("levels", args.levels), ("repetitions", args.repetitions), ("perturbation_episodes", args.perturbation_episodes))
        if v is not None
    }
    plan = dataclasses.replace(base, **changes)
    line = getattr(args, "command_line", None)
    try:
        data = run_robustness(
            scenario,
            args.controller,
            plan,
            args.out,
            executor=args.executor,
            workers=args.workers,
            address=args.address,
            plot=not args.no_plot,
            command_line=line,
            allow_mixed_env=args.allow_mixed_env,
            break_lock=args.break_lock,
            episode_time_limit=args.episode_time_limit,
        )
    except KeyboardInterrupt:
        print(f"robustness interrupted; run the same command again to resume from {args.out}", file=sys.stderr)
        return 130
    print(markdown(data["controllers"]))
    print(
        f"{data['distinct_episodes']} distinct episodes ({data['episodes_run']} run, {data['episodes_resumed']} resumed) in "
        f"{data['wall_time_s']:.1f} s; results in {pathlib.Path(args.out) / 'robustness.md'}"
    )
    return 0
