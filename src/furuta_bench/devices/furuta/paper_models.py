"""The seed papers' own plant models, as analytic variants of the Furuta devices (issue 15).

``--set simulator=analytic:VARIANT`` runs a scenario on the model a paper states, so that a
paper's experiment can run (a) on the paper's model, (b) on MuJoCo with the paper's
parameters, (c) on our cited MuJoCo plant, and the differences between the columns can be
attributed to the model, the plant or the implementation.

A paper variant carries its paper's parameter table: it ignores the scenario's true-plant
parameter overrides (apply a paper's *named* parameter sets to the MuJoCo plant with
``scenario.with_settings(...)`` and :data:`SEED001_PAPER` etc. instead). The amplifier clip
stays the scenario's (``actuator.voltage_limit``). Every variant is continuous time and is
integrated by the analytic plant's fixed-step RK4 at the physics step (1 ms), like MuJoCo:

``seed000`` (SRV02 + ROTPEN)
    Seed 000 eq. (1)-(2): the workbook EOM (pendulum inertia dropped from the arm's inertia
    and the Coriolis terms) with Table 2's numbers; eq. (1) writes the pendulum's centre of
    mass at ``Lp / 2`` (xi_2..xi_7), so ``lp = 0.337 / 2`` here where Table 2 lists 0.156;
    the motor, gears and ``B_r`` that Table 2 omits are [38]'s (our SRV02 preset); Table 2's
    one viscous damping coefficient 0.0024 N m s / rad is the pendulum's ``B_p``.
``seed001`` (QUBE)
    Seed 001 eq. (2)-(3) with the section 4 table: ``J_r = 5.7198e-5`` as the whole arm
    inertia about the motor axis (no hub, rotor or cable), ``J_p = 3.3282e-5`` about the
    centre of mass (it is ``m_p L_p^2 / 12``; eq. (3)'s ``d = J_p + m_p L^2`` needs that),
    ``b_p = 0.05``, ``b_r = 0.0015``. The paper's Euler discretisation ("A1 = A tau") belongs
    to its *controller's* design model, not to the plant it simulates; the reproduce study
    tests it as a design option (:func:`euler_discretisation`).
``seed001_printed`` (QUBE)
    The linear model of seed 001 eq. (5) *as printed*: its A and B have rows 3 and 4 swapped
    against eq. (4) (row 3 holds the pendulum's coefficients), ``f = A x + B u``.
``seed002`` (QUBE)
    Seed 002 Table III (final structured OE model, hanging, its state [arm, pendulum, rates]
    = ours), moved to upright by the sign rules of its sec. II-C (A34, A42, A43 and B4
    change sign), ``f = A x + B u``. Its input ``u`` is *not volts*: B is
    :func:`seed002_input_scale` ~ 42 times our QUBE's B in rad/s^2 per volt. The variant
    takes the command in the paper's units (so ``actuator.voltage_limit = 1`` is its
    ``|u| <= 1``); a controller in volts on MuJoCo must multiply by the scale.

The linear variants add joint torques (disturbances) through the inverse of the paper
parameters' mass matrix at upright, so a torque means the same as on the nonlinear models.
"""

from __future__ import annotations

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices.furuta.dynamics import UPRIGHT, FurutaAnalyticModel, FurutaDynamics
from furuta_bench.devices.furuta.params import QUBE_SERVO2, SRV02_ROTPEN, FurutaParams

__all__ = [
    "PAPER_VARIANTS",
    "SEED000_PAPER",
    "SEED001_PAPER",
    "SEED002_TABLE_III",
    "LinearModel",
    "euler_discretisation",
    "paper_model",
    "paper_params",
    "seed001_model",
    "seed001_printed_model",
    "seed002_input_scale",
    "seed002_upright_model",
]

# Seed 000 Table 2 (+ eq. (1)'s Lp / 2); the rest of the SRV02 preset is [38] (src/furuta_bench/models/README.md).
SEED000_PAPER: FurutaParams = SRV02_ROTPEN.replace({"lp": 0.337 / 2.0, "Dp": 0.0024})

# Seed 001 sec. 4. lr = 0 and J_hub = Jm = 0: J_r is the arm's whole inertia about the motor axis.
SEED001_PAPER: FurutaParams = QUBE_SERVO2.replace(
    {
        "Lp": 0.129,
        "lp": 0.129 / 2.0,
        "Lr": 0.085,
        "mp": 0.024,
        "mr": 0.095,
        "Jp": 3.3282e-5,
        "Jr": 5.7198e-5,
        "lr": 0.0,
        "J_hub": 0.0,
        "Jm": 0.0,
        "K_cable": 0.0,
        "kt": 0.042,
        "km": 0.042,
        "Rm": 8.4,
        "Dp": 0.05,
        "Dr": 0.0015,
    }
)

# Seed 002 Table III, final A_s (rows 3-4) and B_s, hanging, u in the paper's input units.
SEED002_TABLE_III = {
    "A3": (-8.824, 117.6, -4.878, 1.696),
    "A4": (0.0, -244.2, 2.743, -0.9829),
    "B": (2017.0, -1938.0),
}

PAPER_VARIANTS: dict[str, tuple[str, ...]] = {
    "qube": ("seed001", "seed001_printed", "seed002"),
    "srv02": ("seed000",),
}


def paper_params(variant: str) -> FurutaParams:
    """The parameter table behind a paper variant (the linear ones: the physical set they map torques with)."""
    if variant == "seed000":
        return SEED000_PAPER
    if variant in ("seed001", "seed001_printed"):
        return SEED001_PAPER
    if variant == "seed002":
        return QUBE_SERVO2  # Table III has no physical parameters; the QUBE preset is fitted to it
    raise ConfigError(f"simulator: unknown paper model {variant!r}; expected one of: seed000, seed001, seed001_printed, seed002")


def _seed001_coefficients(p: FurutaParams) -> tuple[float, float, float, float, float]:
    """``a, b, c, d, e`` of seed 001 eq. (3) (L = lp, r = Lr)."""
    a = p.Jr + p.mp * p.Lr**2
    b = p.mp * p.lp**2
    c = p.mp * p.lp * p.Lr
    d = p.Jp + p.mp * p.lp**2
    e = p.mp * p.g * p.lp
    return a, b, c, d, e


def seed001_model(p: FurutaParams = SEED001_PAPER) -> tuple[np.ndarray, np.ndarray]:
    """Continuous ``(A, B)`` of seed 001 eq. (4) solved for the accelerations (rows as eq. (4) implies)."""
    a, _, c, d, e = _seed001_coefficients(p)
    det = a * d - c * c
    damping = p.Dr + p.kt * p.km / p.Rm
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    A[2] = [0.0, e * c / det, -d * damping / det, -p.Dp * c / det]
    A[3] = [0.0, e * a / det, -c * damping / det, -p.Dp * a / det]
    B = np.array([[0.0], [0.0], [d * p.kt / p.Rm / det], [c * p.kt / p.Rm / det]])
    return A, B


def seed001_printed_model(p: FurutaParams = SEED001_PAPER) -> tuple[np.ndarray, np.ndarray]:
    """Seed 001 eq. (5) as printed: rows 3 and 4 of A and B swapped against eq. (4)."""
    A, B = seed001_model(p)
    return A[[0, 1, 3, 2]], B[[0, 1, 3, 2]]


def seed002_upright_model() -> tuple[np.ndarray, np.ndarray]:
    """Table III moved to upright (seed 002 sec. II-C: A34, A42, A43, B4 change sign); u in paper units."""
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    A[2] = SEED002_TABLE_III["A3"]
    A[3] = SEED002_TABLE_III["A4"]
    B = np.array([[0.0], [0.0], [SEED002_TABLE_III["B"][0]], [SEED002_TABLE_III["B"][1]]])
    A[2, 3], A[3, 1], A[3, 2], B[3, 0] = -A[2, 3], -A[3, 1], -A[3, 2], -B[3, 0]
    return A, B


def seed002_input_scale(params: FurutaParams = QUBE_SERVO2) -> float:
    """Volts per seed 002 input unit: least-squares ratio of Table III's B (upright) to ``params``' B in V.

    About 42 for the QUBE preset (B3: 2017 / 47.4, B4: 1938 / 46.9).
    """
    _, B_paper = seed002_upright_model()
    _, B_volts = FurutaDynamics(params).linearize(UPRIGHT, 0.0)
    b_p, b_v = B_paper[2:, 0], B_volts[2:, 0]
    return float(b_p @ b_v / (b_v @ b_v))


def euler_discretisation(A: np.ndarray, B: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Forward Euler ``x+ = (I + A T) x + B T u`` (seed 001 eq. (17); it prints ``A1 = A tau``, read as I + A tau)."""
    return np.eye(A.shape[0]) + A * period, B * period


class LinearModel:
    """``xdot = A x + B u + [0; M^-1 tau]`` about upright; the angles are used as they come (no wrapping)."""

    def __init__(self, A: np.ndarray, B: np.ndarray, params: FurutaParams) -> None:
        self.A, self.B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
        self._torque_map = np.linalg.inv(FurutaDynamics(params, "workbook").mass_matrix(0.0))

    def f(self, x: np.ndarray, u: np.ndarray, generalized_forces: np.ndarray) -> np.ndarray:
        xdot = self.A @ x + self.B @ np.asarray(u, dtype=float)
        xdot[2:] += self._torque_map @ generalized_forces
        return xdot


def paper_model(variant: str):
    """The analytic model of a paper variant (see the module docstring); the scenario's parameters are not used."""
    if variant in ("seed000", "seed001"):
        return FurutaAnalyticModel(paper_params(variant), "workbook")  # the workbook EOM (seed 000 eq. (1), seed 001 eq. (2))
    if variant == "seed001_printed":
        return LinearModel(*seed001_printed_model(), SEED001_PAPER)
    if variant == "seed002":
        return LinearModel(*seed002_upright_model(), QUBE_SERVO2)
    paper_params(variant)  # raises the ConfigError naming the variants
    raise AssertionError(variant)
