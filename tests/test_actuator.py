"""The motor law on the arm: QUBE tau = kt (V - km w) / Rm; SRV02 tau = eta_g Kg eta_m kt (V - Kg km w) / Rm."""

import itertools

import mujoco
import numpy as np
import pytest

from furuta_bench.devices.mjcf import ModelOptions, load_model


def datasheet_torque(p, voltage, dtheta):
    v = min(max(voltage, -p.V_max), p.V_max)
    return p.eta_g * p.Kg * p.eta_m * p.kt * (v - p.Kg * p.km * dtheta) / p.Rm


@pytest.mark.parametrize("overrides", [{}, {"V_max": 5.0, "kt": 0.03}], ids=["preset", "changed"])
def test_actuator_follows_datasheet_law(plant_name, overrides):
    model, p = load_model(plant_name, overrides=overrides)
    data = mujoco.MjData(model)
    for voltage, dtheta in itertools.product([-14.0, -10.0, -3.3, 0.0, 0.7, 6.0, 10.0, 12.5], [-25.0, -4.0, 0.0, 1.5, 30.0]):
        data.ctrl[0] = voltage
        data.qvel[:] = [dtheta, 0.0]
        mujoco.mj_forward(model, data)
        expected = datasheet_torque(p, voltage, dtheta)
        assert data.qfrc_actuator[0] == pytest.approx(expected, rel=1e-12, abs=1e-15)
        assert data.qfrc_actuator[1] == 0.0


def test_inductance_option_settles_to_the_same_law(plant_name):
    model, p = load_model(plant_name, options=ModelOptions(motor_inductance=True))
    assert model.na == 1
    assert model.opt.timestep <= p.electrical_time_constant / 4
    data = mujoco.MjData(model)
    data.ctrl[0] = 4.0
    model.dof_armature[0] = 1e6  # lock the arm so back-EMF stays zero while the current settles
    for _ in range(int(30 * p.electrical_time_constant / model.opt.timestep)):
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    assert data.qfrc_actuator[0] == pytest.approx(datasheet_torque(p, 4.0, 0.0), rel=1e-6)


def test_rotor_inertia_is_reflected_through_the_gearbox(plant_name):
    model, p = load_model(plant_name)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    upright_m11 = p.J_arm + p.mp * p.Lr**2 + p.Jp_axial
    assert M[0, 0] == pytest.approx(upright_m11, rel=1e-12)
    # the rotor's share, measured on the compiled model: doubling Jm adds Kg^2 Jm at the arm (the gear squared)
    heavier, _ = load_model(plant_name, overrides={"Jm": 2.0 * p.Jm})
    heavier_data = mujoco.MjData(heavier)
    mujoco.mj_forward(heavier, heavier_data)
    M_heavier = np.zeros((heavier.nv, heavier.nv))
    mujoco.mj_fullM(heavier, heavier_data, M_heavier)
    assert M_heavier[0, 0] - M[0, 0] == pytest.approx(p.Kg**2 * p.Jm, rel=1e-9)
