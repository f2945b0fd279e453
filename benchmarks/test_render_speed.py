"""Off-screen rendering speed at 640x480 with the models' default scene (llvmpipe on a CPU).

Run:  pytest benchmarks/test_render_speed.py
Target: >= 60 frames/s (a 10 s, 30 fps video renders in under 5 s).
"""

import pytest


@pytest.mark.parametrize("plant", ["qube", "srv02"])
def test_render_frame_640x480(benchmark, rendering_backend, plant):
    import mujoco

    from furuta_bench.devices.mjcf import load_model

    model, _ = load_model(plant)
    data = mujoco.MjData(model)
    with mujoco.Renderer(model, height=480, width=640) as renderer:
        state = {"k": 0}

        def frame():
            state["k"] += 1
            data.qpos[:] = [0.01 * state["k"], 0.02 * state["k"]]
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)
            renderer.update_scene(data, camera="front")
            return renderer.render()

        image = benchmark.pedantic(frame, rounds=200, warmup_rounds=5)
    assert image.shape == (480, 640, 3) and image.std() > 10
