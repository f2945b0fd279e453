"""The whole identification study of one plant: experiments, fit, validation, ground truth, closed loop.

Used by ``furuta-bench identify`` (seed 002 Algorithm 1). It records the experiments through
the judge's runner (``studies.experiments``) and hands only the recorded voltages and angles
to the contestants' public estimators (``furuta_controllers.sysid``), which never see the
plant. Ground truth is known here (the simulated plant's analytic linearisation), so the
report can give what no hardware paper can: entry and pole errors of the identified model.

The study takes tens of seconds (the prediction-error comparison most of it), so
``identification_study`` reports each stage through an optional ``progress`` callback.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import check_declared_fields, option
from furuta_bench.devices.furuta.conventions import wrap_to_pi
from furuta_bench.devices.furuta.dynamics import HANGING, UPRIGHT, FurutaDynamics, discretize_zoh
from furuta_bench.interfaces import ControllerContext
from furuta_bench.sim.metrics import episode_metrics
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import LIMITS, builtin_scenarios, get_scenario
from furuta_bench.studies.experiments import chirp, coloured_prbs, prbs, record_open_loop, square_wave
from furuta_controllers.lqr import LQRSettings, design_lqr
from furuta_controllers.mpc.constrained import ConstrainedMPC
from furuta_controllers.sysid.deadzone import DeadZoneCalibration
from furuta_controllers.sysid.greybox import GreyBoxFit
from furuta_controllers.sysid.identify import StructuredIdentifier, residual_correlations, vaf
from furuta_controllers.sysid.structured import refine_prediction_error, simulate

__all__ = [
    "IdentificationSettings",
    "ModelLQR",
    "STAGES",
    "identification_study",
    "plot_validation",
    "markdown_report",
    "markdown_sections",
    "experiment_summary",
]

STAGES = ("experiment", "identification", "validation", "prediction-error comparison", "closed loops", "calibration")
"""The stages ``identification_study`` announces through ``progress``, in order (the
prediction-error comparison only when ``compare_prediction_error`` is set)."""

CALIBRATION_ARM_FRICTION = {"qube": 1e-3, "srv02": 0.02}
"""Dry friction on the arm (N m) of the plant the dead zone is calibrated on (the default plants
have none): about a fifth of a volt of breakaway on either plant."""

PREDICTION_ERROR_SAMPLES = 600
"""The prediction-error model is fitted on the first 6 s only: its Python predictor loop inside
a least-squares fit is the slow part of the study."""


@dataclasses.dataclass(frozen=True)
class IdentificationSettings:
    """The study's experiment (``furuta-bench identify --amplitude --duration --seed``), each field declared with its range.

    ``validation_amplitude``: the QUBE's cable spring is so weak that 0.5 V of coloured PRBS already
    drives its arm past the 2 rad trip, hence 0.3 V.
    """

    amplitude: float = option(1.0, "PRBS and validation amplitude, V", low=0.0, high=100.0, low_exclusive=True)
    duration: float = option(30.0, "identification experiment, s", low=1.0, high=LIMITS["duration"][1])
    validation_amplitude: float = option(0.3, "square waves and coloured PRBS of validation, V", low=0.0, high=100.0, low_exclusive=True)
    validation_duration: float = option(15.0, "each validation experiment, s", low=1.0, high=LIMITS["duration"][1])
    period: float = option(0.01, "sample period of the experiments, s", low=LIMITS["control_period"][0], high=LIMITS["control_period"][1])
    block_rows: int = option(15, "block rows of the subspace method's Hankel matrices", low=2, high=1000)
    seed: int = option(0, "seed of the excitation and the sensor noise", low=0, high=2**63 - 1)
    compare_prediction_error: bool = option(True, "also fit the prediction-error model with a noise model (seed 002 Fig. 12); the slow part")

    def __post_init__(self) -> None:
        check_declared_fields(self, "identify: ")


class ModelLQR:
    """LQR (same weights as ``lqr``) designed from a given continuous upright model ``(A, B)``."""

    def __init__(self, context: ControllerContext, A: np.ndarray, B: np.ndarray) -> None:
        A_d, B_d = discretize_zoh(A, B, context.control_period)
        design = design_lqr(A_d, B_d, LQRSettings(), context.control_period)
        self._k, self._g, self._reference = design.K, design.G, context.reference

    def reset(self) -> None:
        pass

    def step(self, y, t: float) -> float:
        x = np.array([float(y[0]), float(wrap_to_pi(float(y[1]))), float(y[2]), float(y[3])])
        return float(self._g * self._reference(t) - self._k @ x)


def _relative_errors(identified: np.ndarray, true: np.ndarray) -> dict[str, float]:
    nonzero = np.abs(true) > 1e-9 * np.abs(true).max()
    return {
        "max_rel_entry_error": float((np.abs(identified - true)[nonzero] / np.abs(true[nonzero])).max()),
        "max_abs_error_zero_entries": float(np.abs(identified - true)[~nonzero].max()) if (~nonzero).any() else 0.0,
    }


def _pole_errors(identified: np.ndarray, true: np.ndarray) -> dict[str, object]:
    p_id = np.sort_complex(np.linalg.eigvals(identified))
    p_true = np.sort_complex(np.linalg.eigvals(true))
    scale = np.maximum(np.abs(p_true), 1e-6)
    return {
        "identified": [[float(p.real), float(p.imag)] for p in p_id],
        "true": [[float(p.real), float(p.imag)] for p in p_true],
        "max_rel_error": float((np.abs(p_id - p_true) / scale)[np.abs(p_true) > 1e-6].max()),
    }


def _validate(model: StructuredIdentifier, recorded: dict[str, tuple[np.ndarray, np.ndarray]], period: float):
    """Free-run VAF and residual whiteness of ``model`` on each recorded validation experiment
    (seed 002 sec. IV-E); returns ``(table, curves)``, the curves for :func:`plot_validation`."""
    table, curves = {}, {}
    for name, (u_v, y_v) in recorded.items():
        y_hat = model.predict(u_v, np.concatenate([y_v[0], [0.0, 0.0]]))
        correlations = residual_correlations(y_v - y_hat, u_v)
        curves[name] = (np.arange(len(u_v)) * period, y_v, y_hat, correlations)
        band = correlations["band"]
        table[name] = {
            "vaf_percent": [float(v) for v in vaf(y_v, y_hat)],
            "vaf_percent_prediction_error_model": None,
            "residual_autocorrelation_outside_99_band": [float(np.mean(np.abs(c[1:]) > band)) for c in correlations["autocorrelation"]],
            "input_cross_correlation_outside_99_band": [float(np.mean(np.abs(c) > band)) for c in correlations["cross_correlation"]],
        }
    return table, curves


def _closed_loops(plant: str, identified: tuple[np.ndarray, np.ndarray], true: tuple[np.ndarray, np.ndarray], seed: int) -> dict:
    """LQR and the constrained MPC designed from the identified and from the true upright model,
    run on the plant's balance, step (and ramp, where the plant has one) scenarios."""
    designs = {
        "lqr": lambda A, B: lambda context: ModelLQR(context, A, B),
        "mpc": lambda A, B: lambda context: ConstrainedMPC(context, model=(A, B)),
    }
    ramp = f"{plant}/ramp-v1"
    cases = [(f"{plant}/balance-v1", "lqr"), (f"{plant}/step-v1", "lqr"), (f"{plant}/step-v1", "mpc")]
    if ramp in builtin_scenarios():
        cases.append((ramp, "mpc"))
    closed_loop = {}
    for scenario_id, design in cases:
        scenario = get_scenario(scenario_id)
        for label, (A, B) in (("identified", identified), ("true", true)):
            trajectory = run(scenario, designs[design](A, B), seed, controller_name=f"{design}_{label}")
            m = episode_metrics(trajectory, scenario)
            closed_loop[f"{scenario_id} {design} from {label} model"] = {
                key: m[key] for key in ("success", "status", "rms_tracked_error", "max_abs_balanced", "max_abs_tracked", "settling_time_tracked")
            }
    return closed_loop


def identification_study(
    plant: str,
    settings: IdentificationSettings = IdentificationSettings(),
    *,
    progress: Callable[[str], None] | None = None,
) -> dict:
    """Run everything and return a JSON-ready report (the identified matrices included).

    ``progress``, when given, is called with one short line as each of :data:`STAGES` starts
    (the CLI prints them to stderr) and once at the end; it does not change the results.
    """
    s = settings
    if plant not in CALIBRATION_ARM_FRICTION:
        known = ", ".join(sorted(CALIBRATION_ARM_FRICTION))
        raise ConfigError(f"identification study: plant {plant!r} has no dead-zone calibration friction; expected one of {known}")
    started = time.perf_counter()

    def announce(stage: str, detail: str) -> None:
        if progress is not None:
            progress(f"identify {plant}: {stage}: {detail} ({time.perf_counter() - started:.1f} s)")

    base = get_scenario(f"{plant}/balance-v1")
    rng = np.random.default_rng(s.seed)
    n = int(round(s.duration / s.period))
    announce("experiment", f"{s.duration:g} s PRBS +-{s.amplitude:g} V from hanging")
    u, y, _ = record_open_loop(plant, prbs(n, s.amplitude, rng), period=s.period, seed=s.seed)
    announce("identification", f"PO-MOESP ({s.block_rows} block rows) and output-error refinement")
    model = StructuredIdentifier(s.period, block_rows=s.block_rows).fit(u, y)
    fit_time = time.perf_counter() - started

    n_val = int(round(s.validation_duration / s.period))
    validation_inputs = {
        "square_8_rad_s": square_wave(n_val, s.validation_amplitude, 8.0, s.period),
        "square_4_rad_s": square_wave(n_val, s.validation_amplitude, 4.0, s.period),
        "coloured_prbs": coloured_prbs(n_val, s.validation_amplitude, 20.0, s.period, rng),
        "chirp_0.5_to_5_Hz": chirp(n_val, s.validation_amplitude, 0.5, 5.0, s.period),
    }
    announce("validation", f"{len(validation_inputs)} experiments of {s.validation_duration:g} s at {s.validation_amplitude:g} V")
    recorded = {name: record_open_loop(plant, inputs, period=s.period, seed=s.seed)[:2] for name, inputs in validation_inputs.items()}
    validation, curves = _validate(model, recorded, s.period)

    if s.compare_prediction_error:
        # the prediction-error alternative with a noise model (seed 002 Fig. 12), from the same start
        announce("prediction-error comparison", f"fit with a noise model on the first {PREDICTION_ERROR_SAMPLES} samples (the slow part)")
        A_pe, B_pe, _, _ = refine_prediction_error(
            model.transformed_["A"], model.transformed_["B"], u[:PREDICTION_ERROR_SAMPLES], y[:PREDICTION_ERROR_SAMPLES], s.period
        )
        for name, (u_v, y_v) in recorded.items():
            y_pe = simulate(A_pe, B_pe, u_v, s.period, np.concatenate([y_v[0], [0.0, 0.0]]))
            validation[name]["vaf_percent_prediction_error_model"] = [float(v) for v in vaf(y_v, y_pe)]

    true = FurutaDynamics(base.true_params())
    A_h, B_h = true.linearize(HANGING)
    A_u, B_u = true.linearize(UPRIGHT)
    ground_truth = {
        "hanging_A": _relative_errors(model.A_hanging_, A_h),
        "hanging_B": _relative_errors(model.B_hanging_, B_h),
        "upright_A": _relative_errors(model.A_upright_, A_u),
        "upright_B": _relative_errors(model.B_upright_, B_u),
        "hanging_poles": _pole_errors(model.A_hanging_, A_h),
        "upright_poles": _pole_errors(model.A_upright_, A_u),
    }

    announce("closed loops", "LQR and MPC from the identified and the true model")
    closed_loop = _closed_loops(plant, (model.A_upright_, model.B_upright_), (A_u, B_u), s.seed)

    # dead-zone calibration on the plant with dry friction (the default plant has none), and a
    # grey-box fit of the hard-to-measure physical parameters from the PRBS data
    friction = CALIBRATION_ARM_FRICTION[plant]
    announce("calibration", f"dead zone with {friction:g} N m arm friction, grey-box fit of the physical parameters")
    with_friction = base.true_params().replace({"arm_friction": friction})
    calibration = DeadZoneCalibration(counts_per_rev=base.sensor.arm_counts).fit(
        lambda v: record_open_loop(plant, v, period=s.period, seed=s.seed, settings={"arm_friction": friction})[:2]
    )
    grey = GreyBoxFit(base.prior_params(), s.period).fit(u, y)
    true_params = base.true_params()
    total_time = time.perf_counter() - started
    if progress is not None:
        progress(f"identify {plant}: done in {total_time:.1f} s")
    return {
        "plant": plant,
        "settings": dataclasses.asdict(s),
        "identified": {
            "A_hanging": model.A_hanging_.tolist(),
            "B_hanging": model.B_hanging_.ravel().tolist(),
            "A_upright": model.A_upright_.tolist(),
            "B_upright": model.B_upright_.ravel().tolist(),
            "subspace_singular_values": model.singular_values_[:8].tolist(),
            "refinement_cost": model.refinement_cost_,
        },
        "identification_data": {
            "samples": len(u),
            "max_abs_tracked": float(np.abs(y[:, 0]).max()),
            "max_abs_alpha_from_hanging": float(np.abs(y[:, 1]).max()),
        },
        "validation": validation,
        "ground_truth": ground_truth,
        "closed_loop": closed_loop,
        "dead_zone": {
            "arm_friction_N_m": friction,
            "true_dead_zone_V": with_friction.dead_zone_voltage,
            "estimated_dead_zone_V": calibration.dead_zone_,
            "step_V": calibration.step,
        },
        "grey_box": {
            "fitted": grey.values_,
            "true": {name: float(getattr(true_params, name)) for name in grey.values_},
            "arm_damping_fitted": grey.arm_damping_,
            "arm_damping_true": float(true_params.Dr + true_params.motor_damping),
            "km_tied_to_kt": grey.tie_km_to_kt,
        },
        "fit_time_s": fit_time,
        "total_time_s": total_time,
        "_curves": curves,  # for plot_validation; not written to JSON
    }


def plot_validation(report: dict, path) -> None:
    """Measured against simulated outputs and the residual correlations with their 99 % band
    (seed 002 Fig. 9-11), one row per validation experiment."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from furuta_bench.core.io import write_atomic

    curves = report["_curves"]
    figure, axes = plt.subplots(len(curves), 3, figsize=(14, 3.0 * len(curves)), constrained_layout=True, squeeze=False)
    for row, (name, (t, y, y_hat, c)) in enumerate(curves.items()):
        axes[row, 0].plot(t, y[:, 0], color="0.6", label="measured arm")
        axes[row, 0].plot(t, y_hat[:, 0], color="tab:blue", linewidth=0.9, label="model arm")
        axes[row, 0].plot(t, y[:, 1], color="0.3", label="measured pendulum")
        axes[row, 0].plot(t, y_hat[:, 1], color="tab:red", linewidth=0.9, label="model pendulum")
        axes[row, 0].set_title(f"{name}: outputs (rad)")
        lags = np.arange(c["autocorrelation"].shape[1])
        for i, colour in enumerate(("tab:blue", "tab:red")):
            axes[row, 1].plot(lags[1:], c["autocorrelation"][i, 1:], color=colour)
            axes[row, 2].plot(lags, c["cross_correlation"][i], color=colour)
        for ax, title in ((axes[row, 1], "residual autocorrelation"), (axes[row, 2], "input / residual cross-correlation")):
            ax.axhspan(-c["band"], c["band"], color="tab:green", alpha=0.2)
            ax.set_title(f"{title} (99 % band green)")
        axes[row, 0].legend(fontsize=7)
    write_atomic(path, lambda temp: figure.savefig(temp, format="png", dpi=80))
    plt.close(figure)


def markdown_report(report: dict) -> str:
    """The study as Markdown (what ``furuta-bench identify`` prints and writes to report.md): a title, the
    experiment with the run times, and :func:`markdown_sections`. ``report`` may be the study's dict or its JSON."""
    return "\n".join(
        [
            f"# Identification of the {report['plant']} plant (seed 002 Algorithm 1)",
            "",
            f"{experiment_summary(report)}; fit {report['fit_time_s']:.2f} s, whole study {report['total_time_s']:.2f} s.",
            "",
            markdown_sections(report),
        ]
    )


def experiment_summary(report: dict) -> str:
    """One clause describing the identification experiment (no machine-dependent number)."""
    return (
        f"PRBS +-{report['settings']['amplitude']} V about hanging, {report['identification_data']['samples']} samples at "
        f"{report['settings']['period'] * 1e3:g} ms, encoder-quantised angles"
    )


def markdown_sections(report: dict, level: int = 2) -> str:
    """The study's results as Markdown sections headed at ``level`` (ground truth, validation, closed loops,
    dead zone, grey box): every number of the report except the run times, so a doc can embed it."""
    g = report["ground_truth"]
    heading = "#" * level
    lines = [
        f"{heading} Identified model against the true plant's linearisation",
        "",
        "| model | max rel. error of A entries | of B entries | max rel. pole error |",
        "|---|---|---|---|",
        f"| hanging | {g['hanging_A']['max_rel_entry_error']:.2%} | {g['hanging_B']['max_rel_entry_error']:.2%} | "
        f"{g['hanging_poles']['max_rel_error']:.2%} |",
        f"| upright (flipped) | {g['upright_A']['max_rel_entry_error']:.2%} | "
        f"{g['upright_B']['max_rel_entry_error']:.2%} | {g['upright_poles']['max_rel_error']:.2%} |",
        "",
        "| upright poles, identified | true |",
        "|---|---|",
    ]
    for p_id, p_true in zip(g["upright_poles"]["identified"], g["upright_poles"]["true"]):
        lines.append(f"| {p_id[0]:.3f} {p_id[1]:+.3f}j | {p_true[0]:.3f} {p_true[1]:+.3f}j |")
    lines += [
        "",
        f"{heading} Validation on independent data (free-run simulation)",
        "",
        "| experiment | VAF arm (%) | VAF pendulum (%) | same, prediction-error model (%) | residual autocorrelation "
        "outside 99 % band (arm, pendulum) | input cross-correlation outside band |",
        "|---|---|---|---|---|---|",
    ]
    for name, v in report["validation"].items():
        pe = v["vaf_percent_prediction_error_model"]
        pe_text = "-" if pe is None else f"{pe[0]:.2f}, {pe[1]:.2f}"
        lines.append(
            f"| {name} | {v['vaf_percent'][0]:.2f} | {v['vaf_percent'][1]:.2f} | {pe_text} | "
            f"{v['residual_autocorrelation_outside_99_band'][0]:.0%}, {v['residual_autocorrelation_outside_99_band'][1]:.0%} | "
            f"{v['input_cross_correlation_outside_99_band'][0]:.0%}, {v['input_cross_correlation_outside_99_band'][1]:.0%} |"
        )
    lines += [
        "",
        f"{heading} Closing the loop",
        "",
        "| episode | success | RMS theta error (rad) | max abs alpha (rad) | max abs theta (rad) | arm settling (s) |",
        "|---|---|---|---|---|---|",
    ]
    for name, m in report["closed_loop"].items():
        settle = "-" if m["settling_time_tracked"] is None else f"{m['settling_time_tracked']:.2f}"
        errors = f"{m['rms_tracked_error']:.3f} | {m['max_abs_balanced']:.3f} | {m['max_abs_tracked']:.3f}"
        lines.append(f"| {name} | {m['success']} | {errors} | {settle} |")
    dz, gb = report["dead_zone"], report["grey_box"]
    lines += [
        "",
        f"{heading} Dead-zone calibration (seed 002 sec. III-B)",
        "",
        f"Plant with {dz['arm_friction_N_m']:g} N m of dry friction on the arm: true dead zone {dz['true_dead_zone_V']:.3f} V, "
        f"square-wave calibration {dz['estimated_dead_zone_V']:.3f} V (steps of {dz['step_V']:g} V).",
        "",
        f"{heading} Grey-box fit (km tied to kt)" if gb["km_tied_to_kt"] else f"{heading} Grey-box fit",
        "",
        "| parameter | fitted | true |",
        "|---|---|---|",
        *(f"| {name} | {gb['fitted'][name]:.4g} | {gb['true'][name]:.4g} |" for name in gb["fitted"]),
        f"| total arm damping Dr + eta Kg^2 kt km / Rm | {gb['arm_damping_fitted']:.4g} | {gb['arm_damping_true']:.4g} |",
    ]
    return "\n".join(lines)
