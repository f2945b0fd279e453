"""One source of truth: the MJCF files encode exactly the preset parameters, and overrides go through MjSpec."""

import math
import re

import mujoco
import numpy as np
import pytest

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices import get_device
from furuta_bench.devices.furuta.params import QUBE_SERVO2, SRV02_ROTPEN, params_for
from furuta_bench.devices.mjcf import load_model, model_path


def encoded_parameters(model: mujoco.MjModel) -> dict[str, float]:
    """Read the physical parameters back from a compiled model (independently of mjcf.apply_params)."""
    arm, hub, pendulum = (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in ("arm", "hub", "pendulum"))
    arm_joint, pend_joint = (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in ("arm", "pendulum"))
    motor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "motor")
    resistance, k = model.actuator_gainprm[motor][:2]
    gear = model.actuator_gear[motor][0]
    return {
        "mr": model.body_mass[arm],
        "lr": model.body_ipos[arm][0],
        "Jr": model.body_inertia[arm][2],
        "J_hub": model.body_inertia[hub][2],
        "Lr": model.body_pos[pendulum][0],
        "mp": model.body_mass[pendulum],
        "lp": model.body_ipos[pendulum][2],
        "Jp": model.body_inertia[pendulum][0],
        "Jp_axial": model.body_inertia[pendulum][2],
        "Dr": model.dof_damping[model.jnt_dofadr[arm_joint]],
        "K_cable": model.jnt_stiffness[arm_joint],
        "Dp": model.dof_damping[model.jnt_dofadr[pend_joint]],
        "arm_friction": model.dof_frictionloss[model.jnt_dofadr[arm_joint]],
        "Kg": gear,
        "Jm": model.actuator_armature[motor],
        "V_max": model.actuator_ctrlrange[motor][1],
        "g": -model.opt.gravity[2],
        # dcmotor law gear K (V - K gear w) / R, compared through its two coefficients:
        "motor_gain": gear * k / resistance,
        "motor_damping": gear**2 * k * k / resistance,
    }


def expected_parameters(p) -> dict[str, float]:
    names = ("mr", "lr", "Jr", "J_hub", "Lr", "mp", "lp", "Jp", "Jp_axial", "Dr", "K_cable", "Dp", "arm_friction", "Kg", "Jm", "V_max", "g")
    values = {name: getattr(p, name) for name in names}
    values["motor_gain"] = p.motor_gain
    values["motor_damping"] = p.motor_damping
    return values


def assert_same(encoded, expected):
    for name, value in expected.items():
        assert encoded[name] == pytest.approx(value, rel=1e-12, abs=1e-15), name


def test_raw_mjcf_file_encodes_the_preset(plant_name):
    """The XML as another tool loads it (no MjSpec edits) equals the dataclass."""
    model = mujoco.MjModel.from_xml_path(str(model_path(plant_name)))
    assert_same(encoded_parameters(model), expected_parameters(params_for(plant_name)))
    assert model.actuator_ctrlrange[0][0] == -params_for(plant_name).V_max


def test_mjcf_contract(plant_name):
    model = mujoco.MjModel.from_xml_path(str(model_path(plant_name)))
    assert (model.nq, model.nv, model.nu) == (2, 2, 1)
    for kind, name in [
        (mujoco.mjtObj.mjOBJ_JOINT, "arm"),
        (mujoco.mjtObj.mjOBJ_JOINT, "pendulum"),
        (mujoco.mjtObj.mjOBJ_ACTUATOR, "motor"),
        (mujoco.mjtObj.mjOBJ_CAMERA, "front"),
        (mujoco.mjtObj.mjOBJ_CAMERA, "side"),
        (mujoco.mjtObj.mjOBJ_KEY, "upright"),
        (mujoco.mjtObj.mjOBJ_KEY, "hanging"),
    ]:
        assert mujoco.mj_name2id(model, kind, name) >= 0, name
    assert np.array_equal(model.jnt_axis[0], [0, 0, 1])
    hanging = model.key_qpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "hanging")]
    assert hanging[1] == pytest.approx(math.pi)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 and model.opt.timestep == 1e-3


@pytest.mark.parametrize(
    "overrides",
    [
        {"mp": 0.026},
        {"Dr": 1.5e-3, "Dp": 5e-4},
        {"K_cable": 2e-3},
        {"V_max": 5.0},
        {"Rm": 9.0, "km": 0.05},
        {"Lr": 0.1, "lp": 0.07},
        {"arm_friction": 1e-3},
    ],
)
def test_overrides_take_effect_in_the_compiled_model(plant_name, overrides):
    model, used = load_model(plant_name, overrides=overrides)
    for name, value in overrides.items():
        assert getattr(used, name) == value
    assert_same(encoded_parameters(model), expected_parameters(used))
    # and the untouched preset object is unchanged
    assert all(getattr(params_for(plant_name), k) != v for k, v in overrides.items())


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"mp": -0.1}, "FurutaParams.mp: expected a real number in [0.0001, 100], got -0.1"),
        ({"Rm": 0.0}, "FurutaParams.Rm: expected a real number in [0.01, 1000], got 0"),
        ({"Dr": -1e-3}, "FurutaParams.Dr: expected a real number in [0, 100], got -0.001"),
        ({"eta_g": 1.5}, "FurutaParams.eta_g: expected a real number in (0, 1], got 1.5"),
        ({"mp": 1e30}, "FurutaParams.mp: expected a real number in [0.0001, 100], got 1e+30"),
        ({"mp": 1e-320}, "FurutaParams.mp: expected a real number in [0.0001, 100], got 1e-320"),
        ({"mp": float("nan")}, "FurutaParams.mp: expected a real number in [0.0001, 100], got nan"),
        ({"mp": "heavy"}, "FurutaParams.mp: expected a real number"),
        ({"lp": 1.0}, "FurutaParams.lp: the centre of mass"),
        ({"mass": 1.0}, "unknown parameter 'mass'"),
        ({"J_arm": 1.0}, "a derived quantity"),
    ],
)
def test_bad_overrides_are_rejected_with_the_parameter_named(overrides, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        load_model("qube", overrides=overrides)


def test_unknown_plant_is_a_clear_error():
    with pytest.raises(ConfigError, match="unknown plant 'furuta'; expected one of: .*qube.*srv02"):
        load_model("furuta")


def test_presets_are_registered_and_frozen():
    assert get_device("qube").params is QUBE_SERVO2 and get_device("srv02").params is SRV02_ROTPEN
    with pytest.raises(AttributeError):
        QUBE_SERVO2.mp = 1.0  # type: ignore[misc]
