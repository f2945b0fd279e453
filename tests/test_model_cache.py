"""The per-process cache of compiled MJCF models (furuta_bench.devices.mjcf.compiled_model / load_model):
bit-identical to a fresh compile, every override still takes effect, and no caller can change
another's model."""

import shutil

import mujoco
import numpy as np
import pytest

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices import get_device, mjcf
from furuta_bench.devices.mjcf import ModelOptions, clear_model_cache, compiled_model, load_model


def model_bytes(model: mujoco.MjModel) -> bytes:
    """The whole compiled model as MuJoCo's binary format (every array, every option)."""
    buffer = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    return buffer.tobytes()


def fresh_compile(plant: str, params, options: ModelOptions = ModelOptions()) -> mujoco.MjModel:
    spec = mjcf.load_spec(plant)
    get_device(plant).apply_params(spec, params, options)
    return spec.compile()


@pytest.fixture(autouse=True)
def empty_cache():
    clear_model_cache()
    yield
    clear_model_cache()


@pytest.mark.parametrize("plant", ["qube", "srv02", "qube_disk", "nxt"])
def test_a_cached_model_is_bit_identical_to_a_fresh_compile(plant):
    params = get_device(plant).params
    first, _ = load_model(plant)
    second, _ = load_model(plant)
    assert first is not second  # each caller its own copy
    assert model_bytes(first) == model_bytes(second) == model_bytes(fresh_compile(plant, params))


@pytest.mark.parametrize(
    "overrides",
    [{"mp": 0.0264}, {"Dr": 0.0012}, {"Dp": 0.0}, {"K_cable": 0.0}, {"Rm": 9.0}, {"kt": 0.05}, {"arm_friction": 0.001}, {"Jp": 4.0e-5}],
)
def test_every_override_takes_effect_after_the_nominal_model_is_cached(overrides):
    nominal, params = load_model("qube")
    changed, used = load_model("qube", overrides=overrides)
    for name, value in overrides.items():
        assert getattr(used, name) == value
    assert model_bytes(changed) != model_bytes(nominal)
    assert model_bytes(changed) == model_bytes(fresh_compile("qube", params.replace(overrides)))
    assert model_bytes(load_model("qube")[0]) == model_bytes(nominal)  # the nominal entry is untouched


def test_options_are_part_of_the_key():
    rk4, _ = load_model("qube")
    euler, _ = load_model("qube", options=ModelOptions(integrator="Euler"))
    fine, _ = load_model("qube", options=ModelOptions(timestep=5e-4))
    assert euler.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER and rk4.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert fine.opt.timestep == 5e-4 and rk4.opt.timestep == 1e-3


def test_a_caller_that_edits_its_model_changes_no_one_elses():
    mine, params = load_model("qube")
    mine.body_mass[:] = 1.0
    mine.opt.timestep = 0.005
    again, _ = load_model("qube")
    assert model_bytes(again) == model_bytes(fresh_compile("qube", params))
    assert compiled_model("qube", params).opt.timestep == 1e-3


def test_keys_tell_apart_values_that_compare_equal():
    params = get_device("qube").params
    positive = compiled_model("qube", params.replace({"Dp": 0.0}))
    assert compiled_model("qube", params.replace({"Dp": 0.0})) is positive
    assert compiled_model("qube", params.replace({"Dp": -0.0})) is not positive  # -0.0 == 0.0, but another value
    assert mjcf._exact(0.0) != mjcf._exact(-0.0)
    assert mjcf._exact(1.0) != mjcf._exact(1) and mjcf._exact(np.float64(0.25)) == mjcf._exact(0.25)
    assert mjcf._exact(np.array([1.0, 2.0])) != mjcf._exact(np.array([1.0, 2.5]))


def test_an_edited_model_file_compiles_anew(tmp_path, monkeypatch):
    original = mjcf.model_path("qube")
    shutil.copytree(original.parent, tmp_path / "models")  # the model includes common/*.xml
    copy = tmp_path / "models" / original.name
    monkeypatch.setattr(mjcf, "model_path", lambda plant: copy)
    before, _ = load_model("qube")
    text = copy.read_text(encoding="utf-8")
    assert 'name="arm"' in text
    copy.write_text(text.replace("<compiler", "<!-- edited -->\n<compiler", 1), encoding="utf-8")  # a new size and mtime
    after, _ = load_model("qube")
    assert compiled_model("qube", get_device("qube").params) is not None
    assert len(mjcf._MODELS) == 2  # the edited file is another key
    assert model_bytes(after) == model_bytes(before)  # (the comment changes nothing physical)


def test_a_replaced_writer_compiles_anew_and_a_rejected_spec_is_an_error_every_time(monkeypatch):
    import dataclasses

    import furuta_bench.devices

    nominal, _ = load_model("qube")
    original = furuta_bench.devices.get_device

    def broken(spec, params, options):
        spec.body("pendulum").mass = -1.0  # MuJoCo's compiler refuses a negative mass

    monkeypatch.setattr(furuta_bench.devices, "get_device", lambda name: dataclasses.replace(original(name), apply_params=broken))
    for _ in range(2):
        with pytest.raises(ConfigError, match="MuJoCo rejected"):
            load_model("qube")
    assert len(mjcf._MODELS) == 1  # only the nominal model: failures are not cached
    monkeypatch.undo()
    assert model_bytes(load_model("qube")[0]) == model_bytes(nominal)


def test_the_cache_is_bounded():
    params = get_device("qube").params
    for i in range(mjcf._CACHE_SIZE + 5):
        compiled_model("qube", params.replace({"mp": 0.020 + 1e-5 * i}))
    assert len(mjcf._MODELS) == mjcf._CACHE_SIZE


def test_an_episode_on_a_cached_model_is_bit_identical():
    from furuta_bench.execution.controller_specs import resolve_controller
    from furuta_bench.sim.runner import run
    from furuta_bench.sim.scenarios import get_scenario

    scenario = get_scenario("qube/balance-v1").with_settings({"duration": 1.0, "mp": 0.0262})
    factory = resolve_controller("lqr").factory
    cold = run(scenario, factory, 3, controller_name="lqr")
    warm = run(scenario, factory, 3, controller_name="lqr")
    clear_model_cache()
    recompiled = run(scenario, factory, 3, controller_name="lqr")
    for name in ("x", "y", "u_cmd", "u_applied"):
        assert getattr(cold, name).tobytes() == getattr(warm, name).tobytes() == getattr(recompiled, name).tobytes()


@pytest.mark.parametrize("plant", ["qube", "srv02", "qube_disk", "nxt"])
def test_a_model_without_textures_simulates_bit_identically(plant):
    full, _ = load_model(plant)
    physics, _ = load_model(plant, options=ModelOptions(visual=False))
    assert full.ntex > 0 and physics.ntex == 0 and physics.ntexdata == 0 and physics.nmat == full.nmat
    voltages = np.random.default_rng(5).uniform(-10.0, 10.0, size=200)
    runs = []
    for model in (full, physics):
        data = mujoco.MjData(model)
        data.qpos[:] = 0.1
        states = []
        for voltage in voltages:
            data.ctrl[:] = voltage
            mujoco.mj_step(model, data, nstep=10)
            states.append(np.concatenate([data.qpos, data.qvel, data.act]))
        runs.append(np.array(states).tobytes())
    assert runs[0] == runs[1]


def test_model_options_are_checked():
    with pytest.raises(ConfigError, match="visual"):
        ModelOptions(visual="no")
    with pytest.raises(ConfigError, match="motor_inductance"):
        ModelOptions(motor_inductance=1)
