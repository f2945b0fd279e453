"""``gp_mpc``: seed 004's GP-based EIC controller, inverse-dynamics inner loop + MPC planner;
``eic``: the same structure on the scenario's prior (physical) model, the paper's baseline.

Each control step (eqs. 14, 15, 24)::

    W* = argmin J(W)                                          the planner (planner.py)
    v  = w*(0) - k_d (dalpha - alpha_hat2*(0)) - k_p (alpha - alpha_hat1*(0))     (15)
    V  = v + mu_alpha(theta, dtheta, alpha, dalpha, v)       (14), clipped to the voltage limit

``k_p``, ``k_d`` and ``epsilon`` are not given in the paper. We place the inner loop's error
poles (eq. 17, ``A = [[0, 1], [-k_p, -k_d]]``) as a double pole at ``-bandwidth``:
``k_p = bandwidth^2``, ``k_d = 2 bandwidth`` (``epsilon`` folded in). The planner re-chooses
``alpha_hat(0)`` every step and assumes ``alpha = alpha_hat`` (the singular-perturbation
argument of eq. 10), so the inner loop must be fast: on ``qube/sinusoid-v1`` with the 800-point
model, RMS arm error 0.69 rad at 12 rad/s, 0.18 rad at 20 rad/s, and at 28 rad/s the loop
saturates and the arm trips (the 20 ms period and the 50 rad/s velocity filter limit it).
Default 20 rad/s; docs/gp.md has the numbers and commands.

The learned model is an explicit artifact (``learned.LearnedModel``, an ``.npz``): the option
``ctrl.model=PATH`` names it; without it the model shipped with the package, trained on the
nominal QUBE by ``python -m furuta_bench.studies.gp_data --plant qube --points 800 --seed 0``,
is used. The controller never trains: the factory only builds the posterior (exact or FITC)
from the stored data and hyperparameters. A model of another plant or format: ConfigError.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Literal

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import InputFile, option
from furuta_bench.devices.furuta.dynamics import FurutaDynamics
from furuta_bench.interfaces import ControllerContext, Supports, controller
from furuta_controllers._model import FURUTA
from furuta_controllers.gp.learned import LearnedModel
from furuta_controllers.gp.planner import GPPlanner, PlannerSettings
from furuta_controllers.gp.prior import PriorModel

__all__ = ["GPMPC", "EICSettings", "GPMPCSettings", "default_model_path", "eic", "gp_mpc"]

_TWO_PI = 2.0 * math.pi


@dataclasses.dataclass(frozen=True)
class EICSettings:
    """``ctrl.*`` options of ``eic`` (and the shared ones of ``gp_mpc``); seed 004 sec. IV values."""

    horizon: int = option(27, "planner horizon H, steps (seed 004: 27)", low=1, high=200)
    dt: float = option(0.02, "planner step, s (seed 004: 20 ms)", low=0.0, low_exclusive=True)
    bandwidth: float = option(20.0, "inner-loop double pole, rad/s: k_p = bandwidth^2, k_d = 2 bandwidth", low=0.0, low_exclusive=True)
    q1_theta: float = option(1000.0, "Q1 = Qe weight of the arm-angle error, 1/rad^2", low=0.0)
    q1_dtheta: float = option(100.0, "Q1 = Qe weight of the arm-rate error, s^2/rad^2", low=0.0)
    q2_alpha: float = option(100.0, "Q2 weight of the planned pendulum angle, 1/rad^2", low=0.0)
    q2_dalpha: float = option(100.0, "Q2 weight of the planned pendulum rate, s^2/rad^2", low=0.0)
    r: float = option(10.0, "R weight of the planned pendulum acceleration w", low=0.0, low_exclusive=True)
    max_iterations: int = option(1, "Gauss-Newton iteration cap per step (1: one warm-started step per period)", low=1, high=100)

    def planner(self) -> PlannerSettings:
        """The planner's settings (rho = 0 for eic, whose model has no variance)."""
        return PlannerSettings(
            dt=self.dt,
            horizon=self.horizon,
            q1_theta=self.q1_theta,
            q1_dtheta=self.q1_dtheta,
            q2_alpha=self.q2_alpha,
            q2_dalpha=self.q2_dalpha,
            r=self.r,
            rho=getattr(self, "rho", 0.0),
            kp=self.bandwidth**2,
            kd=2.0 * self.bandwidth,
            max_iterations=self.max_iterations,
        )


@dataclasses.dataclass(frozen=True)
class GPMPCSettings(EICSettings):
    """``ctrl.*`` options of ``gp_mpc``: those of ``eic`` plus the model, the posterior and rho."""

    model: InputFile | None = option(None, "learned model file (.npz from furuta-bench gp-train; its bytes enter the run key); none: the shipped one")
    gp: Literal["exact", "fitc"] = option("fitc", "posterior: exact (eq. 26) or fitc (sparse, the model's k-means inducing points)")
    rho: float = option(1.0, "weight of the inverse-dynamics variance Sigma_d (eq. 23; seed 004 table: 1)", low=0.0)


def default_model_path(plant: str) -> pathlib.Path:
    """The model shipped for ``plant`` (``src/furuta_controllers/gp/models/<plant>.npz``)."""
    return pathlib.Path(__file__).with_name("models") / f"{plant}.npz"


class GPMPC:
    """Inverse-dynamics inner loop (14)-(15) around the planner (24); needs measured velocities.

    ``gp_theta`` and ``gp_alpha`` are the two models of eq. (13): GP posteriors for ``gp_mpc``,
    the prior's physics (``prior.PriorModel``) for ``eic``.
    """

    def __init__(self, context: ControllerContext, gp_theta, gp_alpha, settings: EICSettings) -> None:
        if not context.measured_velocities:
            raise ConfigError("gp_mpc/eic: needs measured velocities (sensor.velocity = filtered or ideal)")
        self.context, self.settings = context, settings
        self.gp_theta, self.gp_alpha = gp_theta, gp_alpha
        self.planner = GPPlanner(self.gp_theta, self.gp_alpha, settings.planner())
        self._kp, self._kd = settings.bandwidth**2, 2.0 * settings.bandwidth
        self._offsets = np.arange(settings.horizon + 2) * settings.dt
        self._period = context.control_period
        self._limit = context.voltage_limit
        self._reference = context.reference
        self.reset()

    def reset(self) -> None:
        self.planner.reset()
        self._log = {
            "sigma_d": 0.0,
            "alpha_hat": 0.0,
            "w_hat": 0.0,
            "v": 0.0,
            "planner_status": 0.0,
            "planner_iterations": 0.0,
            "planner_cost": 0.0,
            "inner_fault": 0.0,
        }

    def references(self, t: float) -> np.ndarray:
        """``(theta_d, dtheta_d)`` at the planner's H + 2 stage times; the rate by a central difference (one call)."""
        times = t + self._offsets
        h = 1e-4
        r = np.asarray(self._reference(np.concatenate([times, times + h, times - h])), dtype=float).reshape(3, -1)
        return np.column_stack([r[0], (r[1] - r[2]) / (2.0 * h)])

    def step(self, y, t: float) -> float:
        theta, dtheta, dalpha = float(y[0]), float(y[2]), float(y[3])
        alpha = (float(y[1]) + math.pi) % _TWO_PI - math.pi
        inner = (theta, dtheta, alpha, dalpha)
        plan = self.planner.solve((theta, dtheta), self.references(t), inner, self._period)
        # the planner evaluated gp_alpha at this step's inner-loop input (eqs. 14, 15) for Sigma_d
        v = plan.v
        u = v + plan.mu_d
        log = self._log
        log["inner_fault"] = 0.0
        if not math.isfinite(u):  # a non-finite model output: 0 V, recorded (the judge sees a number)
            u, log["inner_fault"] = 0.0, 1.0
        log["sigma_d"], log["alpha_hat"], log["w_hat"], log["v"] = plan.sigma_d, float(plan.alpha0[0]), float(plan.w[0]), v
        log["planner_status"], log["planner_iterations"], log["planner_cost"] = float(plan.status), float(plan.iterations), plan.cost
        return min(max(u, -self._limit), self._limit)

    def internals(self) -> dict[str, float]:
        return dict(self._log)


# the QUBE only: its data experiment and shipped model are the QUBE's (seed 004)
@controller("gp_mpc", settings=GPMPCSettings, supports=Supports(devices=("qube",)))
def gp_mpc(context: ControllerContext, settings: GPMPCSettings) -> GPMPC:
    """Seed 004's GP inverse dynamics + MPC planner on a learned model (ctrl.model=PATH, ctrl.gp, ctrl.rho, ...)."""
    path = settings.model if settings.model is not None else default_model_path(context.plant)
    gp_theta, gp_alpha = LearnedModel.load(path, plant=context.plant).posterior(settings.gp)
    return GPMPC(context, gp_theta, gp_alpha, settings)


@controller("eic", settings=EICSettings, supports=FURUTA)
def eic(context: ControllerContext, settings: EICSettings) -> GPMPC:
    """Seed 004's baseline: the same EIC inner loop + planner on the scenario's prior (physical) model."""
    dynamics = FurutaDynamics(context.prior)
    return GPMPC(context, PriorModel(dynamics, "theta"), PriorModel(dynamics, "alpha"), settings)
