"""``furuta-bench reproduce``: each seed paper's headline numbers, side by side (issue 15).

One row per headline number: the paper's value (table / figure / equation), then the paper's
experiment run three ways -

- ``paper_model``: on the paper's own model (:mod:`furuta_bench.devices.furuta.paper_models`,
  ``simulator = analytic:seedNNN``), with the paper's parameters as the controller's prior;
- ``mujoco_paper_params``: on the MuJoCo plant with the paper's parameters (plant and prior);
- ``mujoco_cited``: on our cited MuJoCo plant (``src/furuta_bench/models/README.md``), the paper's controller
  settings where they carry over -

the setup differences that remain, the experiments that test an explanation, and a verdict
from :data:`VERDICTS`. The tolerance of each row is read from the committed
``reproduction_tolerances*.toml``; each entry records the commit that set it (``set_in_commit``)
and when (``timing``, :data:`TOLERANCE_TIMINGS`). None of the current entries was committed
before its numbers: seeds 000-002 and 003 part B were set in 6052e42, seed 003 part A and 004 in
4cffa57, after the values they judge were in docs/ or in the commit that measured and reported
them. The rule for every new row: commit its tolerance (and its reason) in its own commit before
the measuring code (``timing = "before_code"``).

The rule for explanations: an experiment may explain a difference only by changing what the
paper leaves unstated or states inconsistently, and it must name it. Every :class:`Experiment`
declares ``changes`` (the setting or quantity it changes), ``paper_states`` (whether the paper
states it) and ``citation`` (where the paper states it, or leaves it unstated or inconsistent);
:func:`judge` refuses a row with an undeclared experiment (ConfigError). An experiment that
changes a stated setting or the quantity itself (a stated horizon, weight or damping, an angle
read after the stated end) is a diagnostic whatever it shows: it never explains, and its row
keeps ``differs_unexplained`` (or ``not_reproducible_as_written`` by rule 4). :func:`judge` decides:

1. ``mujoco_cited`` within tolerance: ``reproduced`` (boolean claims and identities) or
   ``reproduced_within_tolerance``;
2. else an explaining experiment within tolerance: ``differs_explained`` (the experiment is not a
   diagnostic, has ``paper_states`` False, changed what the paper leaves open, and the number moved
   to the paper's); a ``paper_states`` True experiment counts as a diagnostic whatever its flag;
3. else a boolean claim false in every column: ``contradicted``;
4. else the paper's own model outside tolerance too: ``not_reproducible_as_written`` (the
   paper's stated setup does not give its number, so there is nothing to match on MuJoCo);
5. else ``differs_unexplained``.

Seeds 003 (part A, NXT) and 004 (GP) add rows through a hook: a module
``furuta_bench.studies.reproduce_seed003`` / ``reproduce_seed004`` with ``rows_seed003(seed)`` /
``rows_seed004(seed)`` returning :class:`Row` objects (``paper_id`` its seed, ``key`` an entry of
a ``reproduction_tolerances_seedNNN.toml`` it ships next to this module); without the module
their rows are ``not_attempted`` with the reason.

Writes ``reproduce.json`` (``rows``), the Markdown report (``docs/reproduction.md`` is this
report: ``furuta-bench reproduce --out DIR --markdown docs/reproduction.md``) and figures next to
the Markdown (``figures/``). Deterministic: same ``--seed``, same JSON and Markdown.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import pathlib
import time
import tomllib
from collections.abc import Callable, Sequence

import numpy as np
import scipy.linalg

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices.furuta.conventions import wrap_to_pi
from furuta_bench.devices.furuta.dynamics import UPRIGHT, FurutaDynamics, discretize_zoh
from furuta_bench.devices.furuta.paper_models import (
    SEED000_PAPER,
    SEED001_PAPER,
    euler_discretisation,
    seed001_printed_model,
    seed002_input_scale,
    seed002_upright_model,
)
from furuta_bench.devices.furuta.params import QUBE_SERVO2, SRV02_ROTPEN, FurutaParams
from furuta_bench.sim.metrics import episode_metrics, settling_time
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import Scenario, get_scenario

# Contestant modules (furuta_controllers) are imported where they are used, so that building
# the command line loads none of them.

__all__ = [
    "PAPERS",
    "TOLERANCE_FILE",
    "VERDICTS",
    "Column",
    "Experiment",
    "Row",
    "build_parser",
    "command",
    "judge",
    "load_tolerances",
    "main",
    "plot_figures",
    "reproduce",
    "write_outputs",
]

PAPERS = ("000", "001", "002", "003", "004")
VERDICTS = (
    "reproduced",
    "reproduced_within_tolerance",
    "differs_explained",
    "differs_unexplained",
    "contradicted",
    "not_reproducible_as_written",
    "not_attempted",
)
TOLERANCE_FILE = pathlib.Path(__file__).with_name("reproduction_tolerances.toml")
TOLERANCE_KINDS = ("relative", "absolute", "log10", "at_most", "boolean")
TOLERANCE_TIMINGS = ("after_values", "with_values", "before_code")
"""When a tolerance was set (its entry's ``timing``): after the values it judges were in an earlier commit
(``values_known_in`` says where), in the commit of the code that measures it and of the report with its values
(git cannot show it came first), or in its own commit before the measuring code (the rule for every new row)."""
ROW_FIELDS = (
    "paper_id",
    "quantity",
    "source",
    "paper",
    "paper_model",
    "mujoco_paper_params",
    "mujoco_cited",
    "tolerance",
    "differences",
    "experiments",
    "verdict",
)


# --- rows -----------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Column:
    """One measured cell: a number (or a yes/no), None when the run gave none, and how to read it."""

    value: float | bool | None
    text: str
    failed: bool = False
    """The run behind the cell did not get as far as the quantity (lost the pendulum, tripped)."""

    def as_dict(self) -> dict:
        return {"value": self.value, "text": self.text, "failed": self.failed}


NOT_RUN = Column(None, "not run")


@dataclasses.dataclass(frozen=True)
class Experiment:
    """One setting changed to test an explanation, and where the number went.

    Every experiment declares what it changes (``changes``), whether the paper states that setting or
    quantity (``paper_states``) and where (``citation``); :func:`judge` refuses a row with an experiment
    that does not, and counts as an explanation only an experiment that changes what the paper leaves
    unstated or states inconsistently (module docstring, rule 2).
    """

    name: str
    plant: str
    value: float | bool | None
    text: str
    within_tolerance: bool = False
    diagnostic: bool = False
    """A measurement of a cause (a lever, a prediction error) rather than a variant of the row's number; also every
    experiment with ``paper_states`` (set by :func:`judge`)."""
    changes: str = ""
    """The setting or quantity the experiment changes (a horizon, a weight, a damping, the time a quantity is read)."""
    paper_states: bool | None = None
    """True: the paper states this setting or quantity, so the experiment can only be a diagnostic; False: the paper
    leaves it unstated or states it inconsistently, so the experiment may explain; None: undeclared (refused)."""
    citation: str = ""
    """Where the paper states it, or where it leaves it unstated or states it inconsistently (section, table, figure, equation)."""
    explains: bool = False
    """Set by :func:`judge`: not a diagnostic, ``paper_states`` False and within the row's tolerance."""

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class Row:
    """A headline number of a seed paper; ``key`` names its tolerance in the tolerance file."""

    paper_id: str
    key: str
    quantity: str
    source: str
    paper: Column
    paper_model: Column = NOT_RUN
    mujoco_paper_params: Column = NOT_RUN
    mujoco_cited: Column = NOT_RUN
    tolerance: dict = dataclasses.field(default_factory=dict)
    differences: tuple[str, ...] = ()
    experiments: tuple[Experiment, ...] = ()
    verdict: str = "not_attempted"

    def as_dict(self) -> dict:
        return {
            "paper_id": self.paper_id,
            "quantity": self.quantity,
            "source": self.source,
            "paper": self.paper.as_dict(),
            "paper_model": self.paper_model.as_dict(),
            "mujoco_paper_params": self.mujoco_paper_params.as_dict(),
            "mujoco_cited": self.mujoco_cited.as_dict(),
            "tolerance": dict(self.tolerance),
            "differences": list(self.differences),
            "experiments": [e.as_dict() for e in self.experiments],
            "verdict": self.verdict,
        }


def load_tolerances(path: pathlib.Path | None = None) -> dict[str, dict]:
    """``key -> {"kind", "value", "reason"}``; a bad entry is a ConfigError.

    Without ``path``: :data:`TOLERANCE_FILE` and every ``reproduction_tolerances_*.toml`` next to
    it (the hooked seeds' modules ship their rows' tolerances there); a key given twice is an error.
    """
    if path is None:
        tolerances: dict[str, dict] = {}
        for file in (TOLERANCE_FILE, *sorted(TOLERANCE_FILE.parent.glob("reproduction_tolerances_*.toml"))):
            entries = load_tolerances(file)
            twice = sorted(set(entries) & set(tolerances))
            if twice:
                raise ConfigError(f"tolerance file {file}: {', '.join(twice)} already given")
            tolerances.update(entries)
        return tolerances
    try:
        data = tomllib.loads(pathlib.Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError) as error:
        raise ConfigError(f"tolerance file {path}: {error}") from None
    tolerances = {}
    for key, entry in data.items():
        if not isinstance(entry, dict) or entry.get("kind") not in TOLERANCE_KINDS:
            raise ConfigError(f"tolerance file {path}: [{key}] kind: expected one of {', '.join(TOLERANCE_KINDS)}")
        value = entry.get("value", 0.0)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0.0:
            raise ConfigError(f"tolerance file {path}: [{key}] value: expected a number >= 0, got {value!r}")
        if not isinstance(entry.get("reason"), str) or not entry["reason"]:
            raise ConfigError(f"tolerance file {path}: [{key}] reason: expected a one-line reason")
        commit = entry.get("set_in_commit")
        if not isinstance(commit, str) or not 7 <= len(commit) <= 40 or any(c not in "0123456789abcdef" for c in commit):
            raise ConfigError(f"tolerance file {path}: [{key}] set_in_commit: expected the abbreviated hash of the commit that set it")
        if entry.get("timing") not in TOLERANCE_TIMINGS:
            raise ConfigError(f"tolerance file {path}: [{key}] timing: expected one of {', '.join(TOLERANCE_TIMINGS)}")
        known = entry.get("values_known_in", "")
        if entry["timing"] == "after_values" and (not isinstance(known, str) or not known):
            raise ConfigError(f"tolerance file {path}: [{key}] values_known_in: expected the commit and file where the values were before")
        tolerances[key] = {
            "kind": entry["kind"],
            "value": float(value),
            "reason": entry["reason"],
            "set_in_commit": commit,
            "timing": entry["timing"],
            "values_known_in": known,
        }
    return tolerances


def timing_text(tolerance: dict) -> str:
    """When the tolerance was set, against the numbers it judges (from its entry: ``set_in_commit``, ``timing``)."""
    commit, timing = tolerance["set_in_commit"], tolerance["timing"]
    if timing == "after_values":
        return f"set in {commit}, after the values were known ({tolerance['values_known_in']})"
    if timing == "with_values":
        return f"set in {commit}, the commit of the code that measures it and of the report with its values"
    return f"set in {commit}, its own commit before the measuring code"


def within(tolerance: dict, paper, value) -> bool:
    """Whether ``value`` matches the paper's value under ``tolerance`` (None never does)."""
    if value is None or paper is None:
        return False
    kind, width = tolerance["kind"], tolerance["value"]
    if kind == "boolean":
        return bool(value) == bool(paper)
    value, paper = float(value), float(paper)
    if not math.isfinite(value):
        return False
    if kind == "relative":
        return abs(value - paper) <= width * abs(paper)
    if kind == "absolute":
        return abs(value - paper) <= width
    if kind == "log10":
        return value > 0.0 and abs(math.log10(value) - math.log10(paper)) <= width
    if kind == "at_most":
        return value <= paper + width
    raise ConfigError(f"tolerance kind {kind!r}: expected one of {', '.join(TOLERANCE_KINDS)}")


def judge(row: Row, tolerances: dict[str, dict]) -> Row:
    """The row with its tolerance attached, every experiment checked against it, and its verdict (module docstring)."""
    if row.key not in tolerances:
        raise ConfigError(f"reproduce: row {row.key!r} has no entry in {TOLERANCE_FILE.name}")
    tolerance = tolerances[row.key]
    paper = row.paper.value
    for e in row.experiments:
        texts = (e.changes, e.citation)
        if not all(isinstance(t, str) and t.strip() for t in texts) or not isinstance(e.paper_states, bool):
            raise ConfigError(
                f"reproduce: row {row.key!r}, experiment {e.name!r}: declare what it changes (changes), whether the paper "
                "states it (paper_states) and where (citation)"
            )
    experiments = []
    for e in row.experiments:
        moved = within(tolerance, paper, e.value)
        diagnostic = e.diagnostic or e.paper_states  # a stated setting or quantity changed: never an explanation
        experiments.append(dataclasses.replace(e, within_tolerance=moved, diagnostic=diagnostic, explains=moved and not diagnostic))
    experiments = tuple(experiments)
    columns = (row.paper_model, row.mujoco_paper_params, row.mujoco_cited)
    if within(tolerance, paper, row.mujoco_cited.value):
        exact = tolerance["kind"] == "boolean" or (tolerance["kind"] == "at_most" and tolerance["value"] < 1e-6 and paper == 0)
        verdict = "reproduced" if exact else "reproduced_within_tolerance"
    elif any(e.explains for e in experiments):
        verdict = "differs_explained"
    elif tolerance["kind"] == "boolean" and all(c.value is not None and bool(c.value) != bool(paper) for c in columns):
        verdict = "contradicted"
    elif row.paper_model.value is not None and not within(tolerance, paper, row.paper_model.value) or row.paper_model.failed:
        verdict = "not_reproducible_as_written"
    else:
        verdict = "differs_unexplained"
    return dataclasses.replace(
        row,
        tolerance=dict(tolerance),
        experiments=experiments,
        verdict=verdict,
    )


# --- helpers --------------------------------------------------------------------------------------


def _overrides(params: FurutaParams, base: FurutaParams) -> dict[str, float]:
    """The fields of ``params`` that differ from ``base`` (a paper's parameter table as scenario settings)."""
    names = [f.name for f in dataclasses.fields(params) if f.name != "device"]
    return {n: getattr(params, n) for n in names if getattr(params, n) != getattr(base, n)}


def _three_plants(scenario: Scenario, variant: str, paper: FurutaParams, base: FurutaParams) -> dict[str, Scenario]:
    """The paper's experiment on its own model, on MuJoCo with its parameters, and on our cited MuJoCo plant."""
    true_params = _overrides(paper, base)
    prior = {f"prior.{k}": v for k, v in true_params.items()}
    return {
        "paper_model": scenario.with_settings({"simulator": f"analytic:{variant}", **prior}),
        "mujoco_paper_params": scenario.with_settings({**true_params, **prior}),
        "mujoco_cited": scenario,
    }


def _fmt(value: float | None, unit: str = "", digits: int = 3) -> str:
    if value is None:
        return "none"
    return f"{value:.{digits}g}{(' ' + unit) if unit else ''}"


def _balanced(trajectory, limit_deg: float = 30.0) -> bool:
    return str(trajectory.status.value) == "completed" and float(np.degrees(np.abs(wrap_to_pi(trajectory.x[:, 1]))).max()) < limit_deg


# --- seed 001: Table 1, simulation rows -----------------------------------------------------------

SEED001_CASES = {
    # name: (controller, paper's SIM weights q1, q2, r; paper's EXP weights; Table 1 SIM pendulum, arm)
    "plain": ("lifted_mpc", (1000.0, 5.0, 1.0), (1000.0, 300.0, 1.0), 1.6, 2.3),
    "integral": ("lifted_mpc_integral", (1000.0, 5.0, 1.0), (1.0e4, 3000.0, 100.0), 1.6, 2.3),
    "compensated": ("lifted_mpc_compensated", (1.0e4, 3000.0, 100.0), (1.0e4, 3000.0, 100.0), 1.6, 1.6),
}
SEED001_BANDS = {"pendulum": 2.0, "arm": 1.0}  # deg: ours; the paper states none


def _design_gains(context, variant: str, design: str, settings):
    """``(K_w, K_x)`` of seed 001's lifted MPC on another design model (``euler``, ``printed``)."""
    from furuta_controllers.mpc.lifted import lifted_gains

    T = context.control_period
    if design == "euler":
        A_c, B_c = FurutaDynamics(context.prior).linearize(UPRIGHT, 0.0)
        A, B = euler_discretisation(A_c, B_c, T)
    elif design == "printed":
        A, B = discretize_zoh(*seed001_printed_model(context.prior), T)
    else:
        raise ConfigError(f"reproduce: unknown design model {design!r}")
    C = np.eye(2, 4)
    if variant == "integral":
        A = np.block([[A, B], [np.zeros((1, 4)), np.ones((1, 1))]])
        B = np.vstack([B, np.ones((1, 1))])
        C = np.hstack([C, np.zeros((2, 1))])
    return lifted_gains(A, B, C, settings)


def _lifted_factory(variant: str, design: str = "zoh"):
    """Seed 001's lifted MPC (``furuta_controllers.mpc.lifted``), its gains from another design model when asked."""
    from furuta_bench.core.options import settings_from_options
    from furuta_controllers.mpc.lifted import LiftedMPC, LiftedMPCSettings

    def factory(context):
        settings = settings_from_options(LiftedMPCSettings(), context.options, f"lifted_mpc ({variant})")
        controller = LiftedMPC(context, settings, variant)
        if design != "zoh":
            controller.K_w, controller.K_x = _design_gains(context, variant, design, settings)
        return controller

    return factory


def _seed001_run(scenario: Scenario, variant: str, weights, design: str = "zoh", seed: int = 0):
    q1, q2, r = weights
    trajectory = run(scenario, _lifted_factory(variant, design), seed, controller_options={"q1": q1, "q2": q2, "r": r})
    alpha = np.degrees(wrap_to_pi(trajectory.x[:, 1]))
    theta = np.degrees(trajectory.x[:, 0])
    return trajectory, alpha, theta


def _seed001_cells(trajectory, alpha, theta, bands=SEED001_BANDS) -> dict[str, Column]:
    if not _balanced(trajectory, 45.0):
        text = f"did not balance (max |alpha| {np.abs(alpha).max():.0f} deg, max |V| {np.abs(trajectory.u_applied).max():.2f})"
        return {"pendulum": Column(None, text, True), "arm": Column(None, text, True)}
    cells = {}
    for name, signal in (("pendulum", alpha), ("arm", theta)):
        value = settling_time(trajectory.t, signal, 0.0, bands[name])
        cells[name] = Column(value, _fmt(value, "s") if value is not None else f"never inside {bands[name]} deg")
    return cells


def rows_seed001(seed: int = 0, figures: dict | None = None) -> list[Row]:
    base = get_scenario("qube/seed001-v1")
    plants = _three_plants(base, "seed001", SEED001_PAPER, QUBE_SERVO2)
    rows = []
    traces = {}
    for case, (controller, sim_weights, exp_weights, paper_pendulum, paper_arm) in SEED001_CASES.items():
        cells = {}
        for column, scenario in plants.items():
            trajectory, alpha, theta = _seed001_run(scenario, case, sim_weights, seed=seed)
            cells[column] = _seed001_cells(trajectory, alpha, theta)
            if column == "mujoco_cited":
                cited_run = (trajectory, alpha, theta)
            if case == "plain":
                traces[column] = (trajectory.t, alpha, theta)
        experiments: dict[str, list[Experiment]] = {"pendulum": [], "arm": []}

        def add(name: str, plant: str, result, changes: str, paper_states: bool, citation: str, experiments=experiments) -> None:
            for signal, column in _seed001_cells(*result).items():
                experiments[signal].append(
                    Experiment(name, plant, column.value, column.text, changes=changes, paper_states=paper_states, citation=citation)
                )

        if case == "compensated":
            euler_citation = (
                "sec. 3, case (c): 'Using the Euler approximation', printed as x_{k+1} = A tau x + H tau v (without the identity: "
                "stated inconsistently)"
            )
        else:
            euler_citation = "sec. 3, eq. (6) and sec. 4.1 a-b: the discretisation of eq. (5) for the MPC is not stated"
        for plant in ("paper_model", "mujoco_cited"):
            scenario = plants[plant]
            add(
                "design model: the printed A/B of eq. (5) (rows 3-4 swapped), ZOH",
                plant,
                _seed001_run(scenario, case, sim_weights, "printed", seed),
                "the design model: the printed A, B of eq. (5) instead of eq. (4) linearised",
                False,
                "sec. 2, eq. (4) against the printed A, B of eq. (5): rows 3-4 swapped (stated inconsistently)",
            )
            add(
                "design model: Euler x+ = (I + A T) x + B T u instead of ZOH",
                plant,
                _seed001_run(scenario, case, sim_weights, "euler", seed),
                "the discretisation of the design model (Euler instead of ZOH)",
                False,
                euler_citation,
            )
            if exp_weights != sim_weights:  # case (c) states the same weights for both
                add(
                    f"the paper's EXP weights q1 = {exp_weights[0]:g}, q2 = {exp_weights[1]:g}, R = {exp_weights[2]:g} I",
                    plant,
                    _seed001_run(scenario, case, exp_weights, seed=seed),
                    "the weights q1, q2, R (the paper's experiment weights instead of its simulation weights)",
                    True,
                    "sec. 4.1 a-b: the SIM weights q1 = 1000, q2 = 5, R = I are stated for Table 1's SIM rows",
                )
            add(
                "Quanser's 50 rad/s filtered velocities instead of true rates",
                plant,
                _seed001_run(scenario.with_settings({"sensor.velocity": "filtered"}), case, sim_weights, seed=seed),
                "the velocity measurement (filtered encoder differences instead of true rates)",
                False,
                "sec. 4.1: how the simulation measures the velocities is not stated",
            )
            for angle in (5.0, 20.0):
                add(
                    f"initial angle {angle:g} deg instead of 10 deg",
                    plant,
                    _seed001_run(_initial(scenario, angle), case, sim_weights, seed=seed),
                    "the initial pendulum angle",
                    False,
                    "sec. 4.1, Fig. 3-12: the simulations' initial condition is not stated",
                )
        # Settling band: post-processing of the cited run (no new run).
        trajectory, alpha, theta = cited_run
        for band in (0.5, 0.1):
            for signal, column in _seed001_cells(trajectory, alpha, theta, {"pendulum": band, "arm": band}).items():
                experiments[signal].append(
                    Experiment(
                        f"settling band {band:g} deg instead of 2 deg / 1 deg",
                        "mujoco_cited",
                        column.value,
                        column.text,
                        changes="the settling band of the settling time",
                        paper_states=False,
                        citation="Table 1 and sec. 4.1: the settling band is not stated",
                    )
                )
        # The old explanation (b_p = 0.05 makes the pendulum slow), on our cited plant.
        damped = plants["mujoco_cited"].with_settings({"Dp": SEED001_PAPER.Dp, "prior.Dp": SEED001_PAPER.Dp})
        add(
            "the paper's b_p = 0.05 on our cited plant (plant and prior)",
            "mujoco_cited",
            _seed001_run(damped, case, sim_weights, seed=seed),
            "the pendulum damping b_p (the paper's stated value on our cited plant)",
            True,
            "sec. 4, parameter list: b_p = 0.05 N m s/rad",
        )
        undamped = base.with_settings(
            {
                "simulator": "analytic:workbook",
                **{k: v for k, v in _overrides(SEED001_PAPER, QUBE_SERVO2).items() if k != "Dp"},
                **{f"prior.{k}": v for k, v in _overrides(SEED001_PAPER, QUBE_SERVO2).items() if k != "Dp"},
            }
        )
        add(
            "the paper's model with our b_p = 6e-5 instead of 0.05 (plant and prior)",
            "paper_model",
            _seed001_run(undamped, case, sim_weights, seed=seed),
            "the pendulum damping b_p of the paper's model (ours instead of the stated 0.05)",
            True,
            "sec. 4, parameter list: b_p = 0.05 N m s/rad",
        )

        weights_text = f"q1 = {sim_weights[0]:g}, q2 = {sim_weights[1]:g}, R = {sim_weights[2]:g} I (the paper's SIM weights for case {case})"
        common = (
            "the paper states neither its initial condition nor its settling band: ours start at rest 10 deg from "
            "upright, bands 2 deg (pendulum) and 1 deg (arm)",
            f"{weights_text}, T = 0.02 s, N = 50; y = [theta, alpha] with q1 on theta",
            "design model: the prior linearised at upright, ZOH at T (the paper: eq. (5), Euler in its case (c))",
            "our cited QUBE has b_p = 6e-5 and b_r = 3e-4 (seed 002 Table III), a cable spring, hub and rotor; seed "
            "001: b_p = 0.05, b_r = 0.0015, none of those",
        )
        if case == "integral":
            common += ("eq. (18) implemented as the increment form (model augmented with u_{k-1}; R then weights du)",)
        if case == "compensated":
            common += ("d estimated by least squares from the full A_c including damping, with x_{k-1} (eq. (13)-(16) read literally need x_k)",)
        for signal, paper_value, source in (
            ("pendulum", paper_pendulum, "Table 1, settling time for the pendulum (SIM)"),
            ("arm", paper_arm, "Table 1, settling time for the rotary arm (SIM)"),
        ):
            rows.append(
                Row(
                    paper_id="001",
                    key=f"001.{signal}_settling_{case}",
                    quantity=f"{signal} settling time, {controller} ({case})",
                    source=source,
                    paper=Column(paper_value, f"{paper_value} s"),
                    paper_model=cells["paper_model"][signal],
                    mujoco_paper_params=cells["mujoco_paper_params"][signal],
                    mujoco_cited=cells["mujoco_cited"][signal],
                    differences=common,
                    experiments=tuple(experiments[signal]),
                )
            )
    if figures is not None:
        figures["seed001"] = traces
    return rows


def _initial(scenario: Scenario, alpha_deg: float) -> Scenario:
    """The scenario from rest at ``alpha_deg`` from upright."""
    return dataclasses.replace(scenario, initial_state=(0.0, math.radians(alpha_deg), 0.0, 0.0))


# --- seed 000: TV-MPC Cases A and B ---------------------------------------------------------------


def _tvmpc(scenario: Scenario, case: str, options: dict | None = None, seed: int = 0):
    from furuta_bench.execution.controller_specs import resolve_controller

    trajectory = run(scenario, resolve_controller(f"tvmpc_case_{case}").factory, seed, controller_options=options or {})
    t, x = trajectory.t, trajectory.x
    cond = trajectory.internals["omega_condition"]
    rate_reference = np.gradient(trajectory.reference, t)
    completed = str(trajectory.status.value) == "completed"
    return {
        "trajectory": trajectory,
        "completed": completed,
        "status": str(trajectory.status.value),
        "condition": float(np.nanmedian(cond)) if np.isfinite(cond).any() else None,
        "theta_error": float(np.abs(x[:, 0] - trajectory.reference).max()) if completed else None,
        "rate_error": float(np.abs(x[:, 2] - rate_reference).max()) if completed else None,
        "final_angle": float(np.degrees(x[-1, 0])) if completed else None,
        "end": float(t[-1]),
    }


def _cells000(result: dict, quantity: str, unit: str, digits: int = 3) -> Column:
    value = result[quantity]
    if quantity == "completed":
        return Column(value, "completed" if value else f"{result['status']} at {result['end']:.1f} s")
    if value is None:
        return Column(None, f"{result['status']} at {result['end']:.1f} s", True)
    return Column(value, _fmt(value, unit, digits))


def rows_seed000(seed: int = 0, figures: dict | None = None) -> list[Row]:
    rows = []
    for case in ("a", "b"):
        base = get_scenario(f"srv02/tvmpc-case-{case}-v1")
        plants = _three_plants(base, "seed000", SEED000_PAPER, SRV02_ROTPEN)
        results = {column: _tvmpc(scenario, case, seed=seed) for column, scenario in plants.items()}
        if figures is not None:
            figures[f"seed000_case_{case}"] = results["mujoco_cited"]["trajectory"]
        differences = (
            "all states measured (encoder angles, true rates; the paper's Assumption 3.2), h = 10 ms",
            "we decompose our exact EOM (src/furuta_controllers/tvmpc/sdc.py), not eq. (1)-(6), which carry extraction typos",
            "our cited SRV02: Table 2 with [38]'s motor and gears, B_eq = 0.015 on the arm; the paper's eq. (1) uses "
            "Lp/2 = 0.1685 m for the centre of mass, Table 2 0.156 m",
        )
        if case == "a":
            stated = results["paper_model"]
            differences += (
                (
                    f"the paper's own model (analytic:seed000) at the stated T_p = 2 s is close to our plant "
                    f"(median cond {_fmt(stated['condition'])}, max arm-angle error {_fmt(stated['theta_error'], 'rad')}, "
                    f"{stated['status']}): the remaining gap to the paper is not our plant"
                ),
            )
            # A shorter horizon changes a setting Table 3 states (T_p = 2 s): a diagnostic of where the
            # number comes from, never an explanation of the difference (value None: judge() does not count it).
            horizon = []
            for tp in (0.5,):
                for plant in ("paper_model", "mujoco_cited"):
                    r = _tvmpc(plants[plant], "a", {"prediction_horizon": tp}, seed)
                    horizon.append((tp, plant, r))

            def diagnostic(tp: float, plant: str, text: str) -> Experiment:
                return Experiment(
                    f"prediction horizon T_p = {tp:g} s instead of the stated 2 s (changes a stated setting: not an explanation)",
                    plant,
                    None,
                    text,
                    diagnostic=True,
                    changes="the prediction horizon T_p",
                    paper_states=True,
                    citation="sec. V-A, Table 3: T_p = 2 s",
                )

            rows.append(
                Row(
                    paper_id="000",
                    key="000.case_a_condition",
                    quantity="Case A: condition number of the Hessian Omega (median over the run)",
                    source="sec. V-A, text after Fig. 8 (Table 3 settings)",
                    paper=Column(2.82e13, "2.82e13"),
                    paper_model=_cells000(results["paper_model"], "condition", ""),
                    mujoco_paper_params=_cells000(results["mujoco_paper_params"], "condition", ""),
                    mujoco_cited=_cells000(results["mujoco_cited"], "condition", ""),
                    differences=differences,
                    experiments=tuple(diagnostic(tp, plant, f"median cond {_fmt(r['condition'])} ({r['status']})") for tp, plant, r in horizon),
                )
            )
            rows.append(
                Row(
                    paper_id="000",
                    key="000.case_a_tracks",
                    quantity="Case A tracks the cubic to t_f without diverging",
                    source="sec. V-A, Fig. 6",
                    paper=Column(True, "yes (0.046 rad error)"),
                    paper_model=_cells000(results["paper_model"], "completed", ""),
                    mujoco_paper_params=_cells000(results["mujoco_paper_params"], "completed", ""),
                    mujoco_cited=_cells000(results["mujoco_cited"], "completed", ""),
                    differences=differences,
                )
            )
            rows.append(
                Row(
                    paper_id="000",
                    key="000.case_a_theta_error",
                    quantity="Case A: max arm-angle error",
                    source="sec. V-A, text after Table 3",
                    paper=Column(0.046, "0.046 rad"),
                    paper_model=_cells000(results["paper_model"], "theta_error", "rad"),
                    mujoco_paper_params=_cells000(results["mujoco_paper_params"], "theta_error", "rad"),
                    mujoco_cited=_cells000(results["mujoco_cited"], "theta_error", "rad"),
                    differences=differences,
                    experiments=tuple(
                        diagnostic(tp, plant, f"max arm-angle error {_fmt(r['theta_error'], 'rad')} ({r['status']})") for tp, plant, r in horizon
                    ),
                )
            )
        else:
            exact = {
                plant: _tvmpc(plants[plant].with_settings({"sensor.arm_counts": 0, "sensor.pendulum_counts": 0}), "b", seed=seed)
                for plant in ("mujoco_cited",)
            }
            low_damping = _tvmpc(base.with_settings({"Dr": SEED000_PAPER.Dp, "prior.Dr": SEED000_PAPER.Dp}), "b", seed=seed)
            longer = _tvmpc(_extended(base, 2.0), "b", seed=seed)
            for key, quantity, source, paper, unit in (
                ("000.case_b_condition", "condition", "sec. V-B, text after Table 4", Column(12.45, "12.45"), ""),
                ("000.case_b_theta_error", "theta_error", "sec. V-B ('within 0.10 rad')", Column(0.10, "<= 0.10 rad"), "rad"),
                ("000.case_b_rate_error", "rate_error", "sec. V-B ('within 0.10 rad/sec')", Column(0.10, "<= 0.10 rad/s"), "rad/s"),
                ("000.case_b_final_angle", "final_angle", "sec. V-B ('+20 deg perfectly attained')", Column(20.0, "+20 deg at t_f = 12 s"), "deg"),
            ):
                experiments = (
                    Experiment(
                        "exact angles (no encoder quantisation)",
                        "mujoco_cited",
                        exact["mujoco_cited"][quantity],
                        _fmt(exact["mujoco_cited"][quantity], unit),
                        changes="the angle measurement (exact instead of 4096-count encoders)",
                        paper_states=False,
                        citation=(
                            "sec. III, Assumption 3.2 ('all the states are measurable'): how the controller sees them, and any "
                            "quantisation, is not stated"
                        ),
                    ),
                    Experiment(
                        "arm damping B_r = 0.0024 (Table 2's coefficient) instead of B_eq = 0.015, plant and prior",
                        "mujoco_cited",
                        low_damping[quantity],
                        _fmt(low_damping[quantity], unit),
                        changes="the arm damping (Table 2's value instead of our cited B_eq)",
                        paper_states=True,
                        citation="Table 2: 'Viscous damping coefficient 0.0024 N.m.s/rad'",
                    ),
                    Experiment(
                        "2 s more at the final reference (t_f + 2 s)",
                        "mujoco_cited",
                        longer[quantity],
                        _fmt(longer[quantity], unit),
                        changes="the quantity: the run (and the angle) read 2 s after the stated t_f",
                        paper_states=True,
                        citation="sec. V-B, Table 4: t_f = 12 s, theta_ref(t_f) = 20 deg",
                    ),
                )
                label = {
                    "condition": "condition number of Omega (median over the run)",
                    "theta_error": "max arm-angle error",
                    "rate_error": "max arm-rate error",
                    "final_angle": "arm angle at t_f",
                }[quantity]
                rows.append(
                    Row(
                        paper_id="000",
                        key=key,
                        quantity=f"Case B: {label}",
                        source=source,
                        paper=paper,
                        paper_model=_cells000(results["paper_model"], quantity, unit),
                        mujoco_paper_params=_cells000(results["mujoco_paper_params"], quantity, unit),
                        mujoco_cited=_cells000(results["mujoco_cited"], quantity, unit),
                        differences=differences,
                        experiments=experiments,
                    )
                )
    return rows


def _extended(scenario: Scenario, extra: float) -> Scenario:
    return dataclasses.replace(scenario, duration=scenario.duration + extra)


# --- seed 002: LQR, feed-forward and MPC ----------------------------------------------------------

SEED002_Q = np.diag([10.0, 0.1, 1e-3, 1e-3])  # sec. VI-A
SEED002_R = 1e-2
SEED002_PERIOD = 0.01


def seed002_lqr_design() -> tuple[np.ndarray, float]:
    """``(K, G)`` of seed 002 sec. VI on its Table III model (ZOH at 10 ms, DARE, G from the closed-loop DC gain)."""
    A, B = discretize_zoh(*seed002_upright_model(), SEED002_PERIOD)
    P = scipy.linalg.solve_discrete_are(A, B, SEED002_Q, np.array([[SEED002_R]]))
    K = np.linalg.solve(SEED002_R + B.T @ P @ B, B.T @ P @ A)
    closed = np.linalg.solve(np.eye(4) - A + B @ K, B)  # (I - A + B K)^-1 B
    G = 1.0 / float(closed[0, 0])
    return K.ravel(), G


class Seed002LQR:
    """Seed 002's LQR with feed-forward, ``u = -K x + G r`` in its input units, sent as ``scale * u`` (volts per unit)."""

    def __init__(self, context, scale: float) -> None:
        self.K, self.G = seed002_lqr_design()
        self.scale, self._reference = scale, context.reference

    def reset(self) -> None:
        pass

    def step(self, y, t: float) -> float:
        x = np.array([float(y[0]), float(wrap_to_pi(y[1])), float(y[2]), float(y[3])])
        return self.scale * float(-self.K @ x + self.G * float(self._reference(t)))


def _seed002_factory(scale: float):
    def factory(context):
        return Seed002LQR(context, scale)

    return factory


def rows_seed002(seed: int = 0, figures: dict | None = None) -> list[Row]:
    from furuta_bench.execution.controller_specs import resolve_controller

    rows = []
    scale = seed002_input_scale(QUBE_SERVO2)
    _, B_paper = seed002_upright_model()
    _, B_volts = FurutaDynamics(QUBE_SERVO2).linearize(UPRIGHT, 0.0)
    ideal = {"sensor.velocity": "ideal", "sensor.arm_counts": 0, "sensor.pendulum_counts": 0}
    step = get_scenario("qube/step-v1")
    # The paper's model with the paper's LQR: exact states (its Fig. 19 is a linear simulation) and no input clip,
    # so that the largest |u| the design asks for shows; the |u| <= 1 of sec. VIII is an experiment.
    paper_model = step.with_settings({"simulator": "analytic:seed002", "actuator.voltage_limit": 1000.0, **ideal})

    def rise(scenario, factory, options=None):
        trajectory = run(scenario, factory, seed, controller_options=options or {})
        metrics = episode_metrics(trajectory, scenario)
        balanced = _balanced(trajectory)
        return trajectory, (metrics["rise_time_tracked"] if balanced else None), balanced

    def balanced_text(trajectory, ok: bool, value, unit: str = "input") -> str:
        peak = float(np.abs(trajectory.u_cmd).max())
        if ok and value is not None:
            return f"{value:.3g} s (max |{unit}| commanded {peak:.2f})"
        return f"did not balance ({trajectory.status.value}; max |{unit}| commanded {peak:.1f})"

    paper_run, paper_rise, paper_ok = rise(paper_model, _seed002_factory(1.0))
    clipped_run, clipped_rise, clipped_ok = rise(paper_model.with_settings({"actuator.voltage_limit": 1.0}), _seed002_factory(1.0))
    scaled_run, scaled_rise, scaled_ok = rise(step.with_settings(ideal), _seed002_factory(scale))
    cited_run, cited_rise, _ = rise(step, resolve_controller("lqr").factory)
    if figures is not None:
        figures["seed002_step"] = {
            "paper model (Table III, paper LQR)": paper_run,
            f"MuJoCo, paper LQR, V = {scale:.1f} u": scaled_run,
            "MuJoCo, project lqr": cited_run,
        }

    balance = get_scenario("qube/balance-v1").with_settings(ideal)
    literal = run(balance, _seed002_factory(1.0), seed)
    scaled = run(balance, _seed002_factory(scale), seed)
    rows.append(
        Row(
            paper_id="002",
            key="002.input_scale",
            quantity="the paper's LQR (Table III, Q = diag(10, 0.1, 1e-3, 1e-3), R = 1e-2) balances the QUBE from 10 deg with its u read as volts",
            source="sec. II-C (input V_m), Table III, sec. VI-A",
            paper=Column(True, "yes (its input is V_m)"),
            paper_model=Column(
                None, f"Table III: B3, B4 = {B_paper[2, 0]:.0f}, {B_paper[3, 0]:.0f} per u; ours {B_volts[2, 0]:.1f}, {B_volts[3, 0]:.1f} per V"
            ),
            mujoco_cited=Column(
                _balanced(literal), ("balances" if _balanced(literal) else f"does not balance ({literal.status.value})") + " with V = u"
            ),
            differences=(
                (
                    f"Table III's B is {B_paper[2, 0] / B_volts[2, 0]:.1f} (B3) and "
                    f"{B_paper[3, 0] / B_volts[3, 0]:.1f} (B4) times our QUBE's B in rad/s^2 per volt; "
                    "its A agrees in sign everywhere and within 4 % on the gravity term A42. Documented mapping: V = "
                    f"{scale:.1f} u (least squares over B3, B4), "
                    "so |u| <= 1 would be +-42 V, beyond the 10 V amplifier; R = 1e-2 per u^2 is 5.7e-6 per V^2"
                ),
                "the paper's k_e, dead zone (0.0024) and |u| <= 1 are in the same units and are not carried over unscaled",
            ),
            experiments=(
                Experiment(
                    f"the same LQR sent as V = {scale:.1f} u",
                    "mujoco_cited",
                    _balanced(scaled),
                    "balances" if _balanced(scaled) else f"does not balance ({scaled.status.value})",
                    changes=f"the input's unit: V = {scale:.1f} u (fitted from the same B ratio the row reports) instead of u = V_m",
                    paper_states=True,
                    citation=(
                        "sec. II-A: the torque 'as a function of the input voltage u'; sec. VIII: 'the actual voltage input is clipped "
                        "as magnitude 1'"
                    ),
                ),
            ),
        )
    )
    rows.append(
        Row(
            paper_id="002",
            key="002.step_rise_time",
            quantity="pi/4 arm step: rise time (LQR)",
            source="sec. IX-A, Fig. 31 ('approximately 6 seconds')",
            paper=Column(6.0, "~6 s, inputs well inside |u| <= 1"),
            paper_model=Column(paper_rise, balanced_text(paper_run, paper_ok, paper_rise, "u"), not paper_ok),
            mujoco_paper_params=Column(
                scaled_rise, balanced_text(scaled_run, scaled_ok, scaled_rise, "V") + f", the paper's LQR as V = {scale:.1f} u", not scaled_ok
            ),
            mujoco_cited=Column(
                cited_rise, _fmt(cited_rise, "s") + " (project lqr, Q = diag(5, 20, 0.1, 0.1), R = 1 V^-2, encoders, filtered velocities)"
            ),
            differences=(
                "the paper's step is on hardware (Fig. 31 is not in the seed text); the paper-model and paper-LQR columns use exact states",
                "qube/step-v1: step at 1 s; the MuJoCo amplifier clips at 10 V",
            ),
            experiments=(
                Experiment(
                    "the paper's model with its |u| <= 1 enforced (amplifier clip)",
                    "paper_model",
                    clipped_rise,
                    balanced_text(clipped_run, clipped_ok, clipped_rise, "u"),
                    changes="the input limit of the paper-model run (the stated |u| <= 1 instead of none)",
                    paper_states=True,
                    citation="sec. VIII, constraint 1: |u(t)| <= 1",
                ),
            ),
        )
    )
    _, G = seed002_lqr_design()
    rows.append(
        Row(
            paper_id="002",
            key="002.feedforward_gain",
            quantity="feed-forward gain G = 1 / dcgain of the closed loop",
            source="sec. VI-B",
            paper=Column(0.242, "0.242"),
            paper_model=Column(abs(G), f"{G:.3f} (Table III, ZOH 10 ms, Q = diag(10, 0.1, 1e-3, 1e-3), R = 1e-2; |G| compared)"),
            mujoco_cited=Column(None, "not applicable (our LQR's G is in volts, for our weights)"),
            differences=("the paper does not say which model (continuous, discrete) or which output row its dcgain used",),
            experiments=(
                Experiment(
                    f"G in volts (divided by the input scale {scale:.1f})",
                    "paper_model",
                    abs(G) / scale,
                    f"{G / scale:.4f}",
                    changes=f"the unit of G (per volt, V = {scale:.1f} u, instead of per u)",
                    paper_states=True,
                    citation="sec. II-A: u is the input voltage; sec. VI-B: G = 0.242 from dcgain",
                ),
            ),
        )
    )
    exact = step.with_settings({"sensor.arm_counts": 0, "sensor.pendulum_counts": 0, "sensor.velocity": "ideal"})
    mpc = run(exact, resolve_controller("mpc").factory, seed, controller_options={"preview": False})
    lqr = run(exact, resolve_controller("lqr").factory, seed)
    difference = float(np.abs(mpc.x - lqr.x).max())
    rows.append(
        Row(
            paper_id="002",
            key="002.lqr_equals_mpc",
            quantity="max |x_MPC - x_LQR| on the pi/4 step, no constraint active",
            source="sec. IX-A ('near identically')",
            paper=Column(0.0, "identical (no number)"),
            mujoco_cited=Column(difference, f"{difference:.1e}"),
            differences=(
                "our weights (Q = diag(5, 20, 0.1, 0.1), R = 1 V^-2), exact sensors, reference held over the horizon",
                "a theoretical identity: DARE terminal cost and inactive constraints",
            ),
        )
    )
    ramp = get_scenario("qube/ramp-v1")
    ramp_lqr = run(ramp, resolve_controller("lqr").factory, seed)
    ramp_mpc = run(ramp, resolve_controller("mpc").factory, seed)
    holds = bool(np.abs(ramp_mpc.x[:, 0]).max() <= ramp.tracked_limit * 1.02 and np.abs(ramp_lqr.x[:, 0]).max() > ramp.tracked_limit)
    rows.append(
        Row(
            paper_id="002",
            key="002.ramp_holds_limit",
            quantity="ramp into |arm| <= pi/2: the MPC holds the limit, the LQR does not",
            source="sec. IX, Fig. 29",
            paper=Column(True, "yes"),
            mujoco_cited=Column(
                holds,
                f"MPC max |theta| {np.abs(ramp_mpc.x[:, 0]).max():.3f} rad ({ramp_mpc.status.value}); LQR "
                f"{np.abs(ramp_lqr.x[:, 0]).max():.3f} rad ({ramp_lqr.status.value})",
            ),
            differences=(
                "our reference is clipped to 0.98 of the limit (a minimal target selection); the paper used none and "
                "shows a 'conflicting behaviour' we do not",
                "our weights, volts",
            ),
        )
    )
    # Swing-up law (sec. VII): V = (Rm r_h m_r / km) sat(k_e (E_r - E) sgn(...)); the largest |V| the printed law can give.
    p = QUBE_SERVO2
    E_r = p.mp * p.g * p.Lp
    hub_radius = 0.0111  # r_h, the QUBE's module attachment hub, m [Q2] (src/furuta_bench/models/README.md)
    largest = (p.Rm * hub_radius * p.mr / p.km) * 0.15 * E_r  # |E_r - E| <= E_r from hanging at rest
    rows.append(
        Row(
            paper_id="002",
            key="002.swingup_gain",
            quantity="energy swing-up with k_e = 0.15: largest voltage the printed law gives on the QUBE",
            source="sec. VII, eq. (2) and the V_m mapping",
            paper=Column(True, "swings up (hardware)"),
            paper_model=Column(bool(largest >= 1.0), f"{largest * 1e3:.2f} mV at most (E_r = m_p g L_p = {E_r:.4f} J)"),
            mujoco_cited=Column(None, "not run: the project's swingup_lqr uses its own law (mu = 400, accel limit 16 m/s^2)"),
            differences=("the paper's u, E and k_e units are not stated; in SI the law is three orders of magnitude too weak",),
            experiments=(
                Experiment(
                    f"the same law with u in the paper's input units (x {scale:.1f} V)",
                    "paper_model",
                    bool(largest * scale >= 1.0),
                    f"{largest * scale * 1e3:.1f} mV at most",
                    changes=f"the unit of the swing-up law's output (x {scale:.1f} V per unit)",
                    paper_states=False,
                    citation="sec. VII, eq. (2) and the V_m mapping: the units of E, E_r and k_e are not stated",
                ),
            ),
        )
    )
    return rows


# --- seed 003 part B: inertia disk, ILC, the pendulum LQR gain ------------------------------------

SEED003_LQR = np.array([-1.0, 34.2418, -1.2254, 3.0770])


def _seed003_gain(overrides: dict) -> np.ndarray:
    A, B = FurutaDynamics(QUBE_SERVO2.replace(overrides), "workbook").linearize()
    P = scipy.linalg.solve_continuous_are(A, B, np.eye(4), np.eye(1))
    return (B.T @ P).ravel()


def _gain_error(K: np.ndarray) -> float:
    """Largest per-entry relative difference to the seed's gain."""
    return float(np.max(np.abs(K - SEED003_LQR) / np.abs(SEED003_LQR)))


def _lag(t: np.ndarray, angle: np.ndarray, reference: np.ndarray, longest: float = 5.0) -> float:
    """The delay ``d`` that best matches ``angle(t)`` to ``reference(t - d)`` (least squares over a grid of the sample time)."""
    dt = float(t[1] - t[0])
    best, best_error = 0.0, math.inf
    for k in range(int(longest / dt) + 1):
        error = float(np.mean((angle[k:] - reference[: len(reference) - k]) ** 2))
        if error < best_error:
            best, best_error = k * dt, error
    return best


def rows_seed003_part_b(seed: int = 0, figures: dict | None = None) -> list[Row]:
    """Seed 003 part B and III rows (part A, the NXT, comes from the hook)."""
    from furuta_bench.execution.registry import load_controller
    from furuta_bench.studies.ilc_trials import ILCSettings, ilc_trials

    rows = []
    stated = {"K_cable": 0.0, "J_hub": 0.0, "Dr": 0.0, "Dp": 0.0}
    K_stated, K_no_emf, K_cited = _seed003_gain(stated), _seed003_gain({**stated, "Jm": 0.0, "km": 1e-12}), _seed003_gain({})
    rows.append(
        Row(
            paper_id="003",
            key="003.lqr_gain",
            quantity="pendulum LQR gain K (Q = I, R = 1, continuous ARE): largest relative entry error",
            source="part B, LQR section (K = [-1, 34.2418, -1.2254, 3.0770])",
            paper=Column(0.0, "[-1, 34.2418, -1.2254, 3.0770]"),
            paper_model=Column(
                _gain_error(K_stated), f"{np.round(K_stated, 4).tolist()} (Fig. 7/9 parameters, workbook model, no cable/hub/damping)"
            ),
            mujoco_cited=Column(_gain_error(K_cited), f"{np.round(K_cited, 4).tolist()} (our cited QUBE: cable, hub, damping on)"),
            differences=("a computed gain on the linearised model: no simulation involved",),
            experiments=(
                Experiment(
                    "no back-EMF damping and no rotor inertia (km -> 0 in the damping, Jm = 0)",
                    "paper_model",
                    _gain_error(K_no_emf),
                    f"{np.round(K_no_emf, 4).tolist()}",
                    changes="the design model: no back-EMF damping term, no rotor inertia",
                    paper_states=False,
                    citation=(
                        "part B, eq. (12)-(18) and the printed K: the text adds the back-EMF term and eq. (16) has J_r = M_r L_r^2 / 12 "
                        "only, but the printed gain is that of the model without back-EMF (stated inconsistently)"
                    ),
                ),
            ),
        )
    )
    square = get_scenario("qube_disk/disk-square-v1")
    make_disk_mpc_seed003 = load_controller("disk_mpc_seed003")
    trajectory = run(square, make_disk_mpc_seed003, seed)
    lag = _lag(trajectory.t, trajectory.x[:, 0], trajectory.reference)
    weak = run(square, make_disk_mpc_seed003, seed, controller_options={"q_angle": 1e-3})
    lag_weak = _lag(weak.t, weak.x[:, 0], weak.reference)
    rows.append(
        Row(
            paper_id="003",
            key="003.disk_mpc_lag",
            quantity="disk MPC on the 60 deg, 4 s square wave: delay of the angle behind the reference",
            source="part B, constrained MPC (N = 5, T_s = 0.1 s, +-10 V): 'a delay of 4 s'",
            paper=Column(4.0, "4 s"),
            mujoco_cited=Column(lag, f"{lag:.2f} s (disk_mpc_seed003, best-fit shift)"),
            differences=(
                "the seed's 3-state model is not printed; ours is the disk's first-order motor model with the seed's N, T_s, R, Q = I on the angles",
                "4 s is exactly one level (half the period): a half-period offset in the seed's plot would show as a "
                "4 s delay (our reading, not tested: the seed has no figure data)",
            ),
            experiments=(
                Experiment(
                    "angle weight q_angle = 1e-3 instead of 100",
                    "mujoco_cited",
                    lag_weak,
                    f"{lag_weak:.2f} s",
                    changes="the MPC's angle weight",
                    paper_states=False,
                    citation=(
                        "part B, constrained MPC: Q 'has been provided the value in the form of matrix (5*5) ... by iterative "
                        "methodology' (its values are not stated)"
                    ),
                ),
            ),
        )
    )
    result = ilc_trials(get_scenario("qube_disk/ilc-v1"), ILCSettings(trials=100), seed)
    summary = result.summary()
    largest_input = float(max(summary["max_abs_inputs"]))
    rows.append(
        Row(
            paper_id="003",
            key="003.ilc_monotone",
            quantity="norm-optimal ILC, 100 trials: ||e_k|| never increases",
            source="part III, convergence figure",
            paper=Column(True, "monotone"),
            mujoco_cited=Column(
                summary["increases"] == 0,
                f"{summary['increases']} increases; ||e_1|| = {summary['error_norms'][0]:.3g}, ||e_100|| = {summary['error_norms'][-1]:.3g} rad",
            ),
            differences=(
                "the seed's sample time and N are not stated: ours 10 ms, N = 400, r = 1 - cos(2 pi t / 4 s), Q = I, "
                "R = 0.01 I, the prior's lifted model",
            ),
        )
    )
    rows.append(
        Row(
            paper_id="003",
            key="003.ilc_input_bound",
            quantity="norm-optimal ILC: largest |u| over the trials",
            source="part III ('within +-0.051')",
            paper=Column(0.051, "0.051"),
            mujoco_cited=Column(largest_input, f"{largest_input:.4f} V"),
            differences=(
                (
                    "the seed's 0.051 has no unit; its model (A with 10500, -9.88; B = -1.17647) is used as x(t+1) = A x + B u with no sample time: "
                    "its input unit and horizon are unknown, so the bound is not comparable with volts (not tested)"
                ),
                "ours: the MuJoCo disk in volts, 4 s raised cosine of 1 rad",
            ),
        )
    )
    return rows


# --- hooks for the rows other modules provide ---------------------------------------------------


def _seed003_part_a_rows(seed: int) -> list[Row]:
    from furuta_bench.studies.reproduce_seed003 import rows_seed003

    return rows_seed003(seed)


def _seed004_rows(seed: int) -> list[Row]:
    from furuta_bench.studies.reproduce_seed004 import rows_seed004

    return rows_seed004(seed)


HOOKS = {
    "003": ("furuta_bench.studies.reproduce_seed003", _seed003_part_a_rows, "part A (the NXT two-wheeled robot: cascade PID + Kalman, MPC)"),
    "004": ("furuta_bench.studies.reproduce_seed004", _seed004_rows, "the GP model-based controller (training-size and rho studies, Fig. 3-4)"),
}


def hook_rows(paper_id: str, seed: int = 0) -> list[Row]:
    """The rows a seed's own module provides, or one ``not_attempted`` row saying why there are none."""
    module_name, rows_of, what = HOOKS[paper_id]
    try:
        rows = list(rows_of(seed))
    except ModuleNotFoundError as error:
        if error.name != module_name:
            raise
        return [
            Row(
                paper_id=paper_id,
                key=f"{paper_id}.hook",
                quantity=what,
                source="-",
                paper=Column(None, "see the seed"),
                differences=(f"not_attempted: {module_name} is not importable (its issue has not landed)",),
            )
        ]
    for row in rows:
        if not isinstance(row, Row) or row.paper_id != paper_id:
            raise ConfigError(f"reproduce: {module_name} must return Row objects of paper {paper_id}")
    return rows


# --- the study ------------------------------------------------------------------------------------

BUILDERS: dict[str, Callable[..., list[Row]]] = {"000": rows_seed000, "001": rows_seed001, "002": rows_seed002, "003": rows_seed003_part_b}


def reproduce(papers: Sequence[str] = PAPERS, seed: int = 0, figures: dict | None = None) -> list[Row]:
    """Every row of the requested papers, judged against the committed tolerances."""
    tolerances = load_tolerances()
    rows: list[Row] = []
    for paper in papers:
        if paper not in PAPERS:
            raise ConfigError(f"--paper: expected one of {', '.join(PAPERS)}, got {paper!r}")
        built = BUILDERS[paper](seed, figures) if paper in BUILDERS else []
        if paper in HOOKS:
            built += hook_rows(paper, seed)
        for row in built:
            # A row without a tolerance entry is one that was not attempted (a hook's placeholder).
            rows.append(row if row.verdict == "not_attempted" and row.key not in tolerances else judge(row, tolerances))
    return rows


def plot_figures(figures: dict, folder: pathlib.Path) -> list[pathlib.Path]:
    """Draw every collected figure of the reproduction into ``folder`` (PNG); the paths written, in order."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    if "seed001" in figures:
        fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
        for column, (t, alpha, theta) in figures["seed001"].items():
            axes[0].plot(t, alpha, label=column)
            axes[1].plot(t, theta, label=column)
        axes[0].set_ylabel("pendulum alpha (deg)")
        axes[1].set_ylabel("arm theta (deg)")
        axes[1].set_xlabel("time (s)")
        axes[0].legend(fontsize=8)
        fig.suptitle("Seed 001 Table 1, plain lifted MPC (q1 = 1000, q2 = 5, R = I) from 10 deg")
        paths.append(folder / "seed001_table1.png")
        fig.savefig(paths[-1], dpi=80)
        plt.close(fig)
    if "seed002_step" in figures:
        fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
        for label, trajectory in figures["seed002_step"].items():
            ax.plot(trajectory.t, trajectory.x[:, 0], label=label)
        ax.plot(trajectory.t, trajectory.reference, "k--", label="reference")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("arm theta (rad)")
        ax.legend(fontsize=8)
        fig.suptitle("Seed 002 Fig. 31: pi/4 step, the paper's LQR on its Table III model and on MuJoCo")
        paths.append(folder / "seed002_step.png")
        fig.savefig(paths[-1], dpi=80)
        plt.close(fig)
    for case in ("a", "b"):
        trajectory = figures.get(f"seed000_case_{case}")
        if trajectory is None:
            continue
        t, x, internals = trajectory.t, trajectory.x, trajectory.internals
        fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True, constrained_layout=True)
        axes[0].plot(t, np.degrees(x[:, 0]), "k", label="theta")
        axes[0].plot(t, np.degrees(trajectory.reference), "r--", label="theta_ref")
        axes[0].set_ylabel("arm (deg)")
        axes[0].legend(fontsize=8)
        axes[1].step(t[:-1], trajectory.u_applied, "k", where="post")
        axes[1].set_ylabel("V")
        measured = np.isfinite(internals["omega_condition"])
        axes[2].semilogy(t[:-1][measured], internals["omega_condition"][measured], "k.-", markersize=3)
        axes[2].set_ylabel("cond(Omega)")
        axes[2].set_xlabel("time (s)")
        fig.suptitle(f"Seed 000 Case {case.upper()} on the cited MuJoCo SRV02 ({trajectory.status.value})")
        paths.append(folder / f"seed000_case_{case}.png")
        fig.savefig(paths[-1], dpi=80)
        plt.close(fig)
    return paths


def _experiment_mark(e: dict) -> str:
    """What an experiment is under the rule for explanations, and where its number landed."""
    landed = "" if e["value"] is None else ("; within tolerance" if e["within_tolerance"] else "; outside tolerance")
    if e["paper_states"]:
        return f"diagnostic: changes {e['changes']}, which the paper states ({e['citation']}){landed}"
    if e["diagnostic"]:
        return f"diagnostic: {e['changes']}{landed}"
    verdict = "explains: moves into tolerance" if e["explains"] else "outside tolerance"
    return f"{verdict}; changes {e['changes']}, which the paper leaves open ({e['citation']})"


def _cell(column: dict) -> str:
    return column["text"].replace("|", "\\|")


def markdown(rows: Sequence[Row], figure_names: Sequence[str] = ()) -> str:
    """The report (``docs/reproduction.md``)."""
    lines = [
        "# Reproducing the seed papers",
        "",
        (
            "Generated by `furuta-bench reproduce --out DIR --markdown docs/reproduction.md` "
            "(`src/furuta_bench/studies/reproduce.py`); do not edit by hand."
        ),
        "",
        (
            "**The rule for explanations.** An experiment may explain a difference only by changing what the paper leaves "
            "unstated or states inconsistently, and it names that setting and where the paper leaves it open (its citation: "
            "section, table, figure or equation). An experiment that changes a setting the paper states (a horizon, a weight, "
            "a damping value) or the quantity itself (an angle read after the stated end) is a **diagnostic**, whatever it "
            "shows: it never explains, and its row keeps `differs_unexplained` (or `not_reproducible_as_written` where the "
            "paper's own model misses too). Every experiment below says what it changes, whether the paper states it, and where; "
            "the verdict function refuses a row with an experiment that does not."
        ),
        "",
        (
            "**Tolerances** (`src/furuta_bench/studies/reproduction_tolerances*.toml`) were **not** committed before the "
            "numbers. Every current entry was set after the values it judges were known: in 6052e42 (seeds 000-002, seed 003 "
            "part B) or 4cffa57 (seed 003 part A, seed 004), after those values were in docs/ in an earlier commit, or in the "
            "commit that measured the row and reported its values, so git cannot show the tolerance came first. Each row's "
            "tolerance column names its commit and which of the two it is. The rule for every new row: commit the tolerance "
            "(and its reason) in its own commit before the measuring code."
        ),
        "",
        (
            "Columns: **paper model** = the paper's experiment on the paper's own model "
            "(`--set simulator=analytic:seedNNN`, `src/furuta_bench/devices/furuta/paper_models.py`) with its parameters as the "
            "controller's prior; **MuJoCo, paper params** = the MuJoCo plant with the paper's parameter table; "
            "**MuJoCo, cited** = our cited plant (`src/furuta_bench/models/README.md`)."
        ),
        "",
        (
            "Verdicts: `reproduced` (a yes/no claim or identity holds on our cited plant), `reproduced_within_tolerance`, "
            "`differs_explained` (an experiment listed under the row, run by this command, changes only what the paper leaves "
            "unstated or states inconsistently and moves the number into the tolerance), `differs_unexplained`, `contradicted` "
            "(a yes/no claim false in every column), `not_reproducible_as_written` (the paper's own stated setup does not give "
            "its number here), `not_attempted`."
        ),
        "",
        (
            "Solve times are machine-dependent and not part of this deterministic report: "
            "`pytest benchmarks/test_mpc_speed.py benchmarks/test_tvmpc_speed.py` measures them."
        ),
        "",
    ]
    titles = {
        "000": "Seed 000: TV-MPC with Laguerre functions (SRV02)",
        "001": "Seed 001: lifted MPC for the QUBE-Servo 2 (Table 1)",
        "002": "Seed 002: identification, LQR and constrained MPC (QUBE)",
        "003": "Seed 003: QUBE pendulum LQR, inertia disk MPC and ILC (part B, III); NXT (part A)",
        "004": "Seed 004: GP model-based control",
    }
    for paper in PAPERS:
        selected = [r for r in rows if r.paper_id == paper]
        if not selected:
            continue
        lines += [
            f"## {titles[paper]}",
            "",
            "| quantity | source | paper | paper model | MuJoCo, paper params | MuJoCo, cited | tolerance | verdict |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for row in selected:
            d = row.as_dict()
            tol = d["tolerance"]
            tol_text = ("yes/no" if tol["kind"] == "boolean" else f"{tol['kind']} {tol['value']:g}") if tol else "-"
            if tol:
                when = {"after_values": "set after the values", "with_values": "set with the values", "before_code": "set before the code"}
                tol_text += f" ({when[tol['timing']]}, {tol['set_in_commit']})"
            quantity, source = (text.replace("|", "\\|") for text in (d["quantity"], d["source"]))
            lines.append(
                f"| {quantity} | {source} | {_cell(d['paper'])} | {_cell(d['paper_model'])} | {_cell(d['mujoco_paper_params'])} | "
                f"{_cell(d['mujoco_cited'])} | {tol_text} | **{d['verdict']}** |"
            )
        lines.append("")
        for row in selected:
            d = row.as_dict()
            lines.append(f"**{d['quantity']}** ({d['verdict']})")
            lines.append("")
            if d["tolerance"]:
                lines.append(f"- tolerance: {d['tolerance']['reason']} ({timing_text(d['tolerance'])})")
            for difference in d["differences"]:
                lines.append(f"- difference: {difference}")
            for e in d["experiments"]:
                lines.append(f"- experiment ({e['plant']}): {e['name']}: {e['text']} ({_experiment_mark(e)})")
            lines.append("")
        for name in figure_names:
            if name.startswith(f"seed{paper}"):
                lines += [f"![{name}](figures/{name})", ""]
    return "\n".join(lines).rstrip() + "\n"


def write_outputs(
    rows: Sequence[Row], out_dir: pathlib.Path, markdown_path: pathlib.Path | None = None, figures: dict | None = None
) -> list[pathlib.Path]:
    """``reproduce.json``, the Markdown (default ``out_dir/reproduce.md``) and its ``figures/`` folder."""
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    markdown_path = pathlib.Path(markdown_path) if markdown_path else out_dir / "reproduce.md"
    markdown_path.parent.mkdir(parents=True, exist_ok=True)
    figure_paths = plot_figures(figures, markdown_path.parent / "figures") if figures else []
    json_path = out_dir / "reproduce.json"
    json_path.write_text(json.dumps({"rows": [r.as_dict() for r in rows]}, indent=1, allow_nan=False) + "\n")
    markdown_path.write_text(markdown(rows, [p.name for p in figure_paths]))
    return [json_path, markdown_path, *figure_paths]


def build_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    """The arguments of ``furuta-bench reproduce``."""
    parser = parser or argparse.ArgumentParser(prog="furuta-bench reproduce", description=__doc__.split("\n\n")[0])
    parser.add_argument("--paper", action="append", default=None, help="seed paper 000, 001, 002, 003 or 004 (repeatable; default: all)")
    parser.add_argument("--out", type=pathlib.Path, required=True, help="output directory (reproduce.json, reproduce.md, figures/)")
    parser.add_argument(
        "--markdown", type=pathlib.Path, default=None, help="write the Markdown here instead (e.g. docs/reproduction.md; figures/ next to it)"
    )
    parser.add_argument("--seed", type=int, default=0, help="random seed of the episodes")
    parser.add_argument("--no-plot", action="store_true", help="skip the figures")
    return parser


def command(args: argparse.Namespace) -> int:
    """Run the study; a ConfigError propagates (the caller prints one line, exit 2)."""
    papers = tuple(args.paper) if args.paper else PAPERS
    for paper in papers:
        if paper not in PAPERS:
            raise ConfigError(f"--paper: expected one of {', '.join(PAPERS)}, got {paper!r}")
    if isinstance(args.seed, bool) or args.seed < 0:
        raise ConfigError(f"--seed: expected a whole number >= 0, got {args.seed!r}")
    if pathlib.Path(args.out).exists() and not pathlib.Path(args.out).is_dir():  # checked before the study, not after it
        raise ConfigError(f"--out {args.out}: exists and is not a folder")
    if args.markdown is not None and pathlib.Path(args.markdown).is_dir():
        raise ConfigError(f"--markdown {args.markdown}: is a folder; expected the path of a Markdown file (e.g. docs/reproduction.md)")
    started = time.perf_counter()
    figures: dict | None = None if args.no_plot else {}
    rows = reproduce(papers, args.seed, figures)
    for path in write_outputs(rows, args.out, args.markdown, figures):
        print(path)
    counts = {v: sum(r.verdict == v for r in rows) for v in VERDICTS}
    print(", ".join(f"{n} {v}" for v, n in counts.items() if n) + f" ({len(rows)} rows, {time.perf_counter() - started:.0f} s)")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``furuta-bench reproduce ...``: 0 when it ran, 2 on bad input (one line on stderr)."""
    import sys

    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:
        return int(exit_.code or 0)
    try:
        return command(args)
    except ConfigError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    from furuta_bench.studies.reproduce import main as _main  # the package's module: hooked rows use this module's Row

    raise SystemExit(_main())
