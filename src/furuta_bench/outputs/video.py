"""MP4 videos of a saved trajectory, rendered off-screen and encoded in-process with PyAV.

:func:`render_video` starts ``python -m furuta_bench.outputs.video`` in a child process with the
``MUJOCO_GL`` backend that :mod:`furuta_bench.outputs.gl` found, so the parent (which has
imported mujoco for physics) never needs GL. The child replays the trajectory's states
(``qpos`` from ``x``, ``mj_kinematics``, ``mujoco.Renderer``) at the video's frame rate and
writes H.264 through PyAV (no system ffmpeg needed). The file appears atomically.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import subprocess
import sys

from furuta_bench.core.errors import ConfigError
from furuta_bench.outputs.gl import choose_backend

__all__ = ["VIDEO_INSTALL_HINT", "render_video", "main"]

VIDEO_INSTALL_HINT = 'videos need PyAV and PyOpenGL: pip install "furuta-bench[viz]"'


def render_video(
    trajectory_dir: str | os.PathLike,
    out_path: str | os.PathLike,
    *,
    camera: str = "front",
    fps: int = 30,
    width: int = 640,
    height: int = 480,
    timeout: float = 600.0,
) -> pathlib.Path:
    """Render ``trajectory_dir`` (a saved Trajectory) to ``out_path``; returns the path.

    Raises:
        RenderingUnavailable: no EGL/OSMesa (the message names the Debian packages).
        ConfigError: the renderer failed (its last error line is in the message).
    """
    backend = choose_backend()
    env = dict(os.environ, MUJOCO_GL=backend)
    if backend == "egl":
        env.setdefault("PYOPENGL_PLATFORM", "egl")
    # -P: do not put the working directory on sys.path, so the child imports the installed
    # package even when started from a source checkout.
    command = [
        sys.executable,
        "-P",
        "-m",
        "furuta_bench.outputs.video",
        str(trajectory_dir),
        str(out_path),
        "--camera",
        camera,
        "--fps",
        str(fps),
        "--width",
        str(width),
        "--height",
        str(height),
    ]
    result = subprocess.run(command, env=env, capture_output=True, text=True, timeout=timeout)
    if result.returncode != 0:
        lines = [line for line in result.stderr.strip().splitlines() if line.strip()]
        raise ConfigError(f"video rendering failed ({backend}): {lines[-1] if lines else 'no message'}")
    return pathlib.Path(out_path)


def _frames(trajectory, model, *, camera: str | None, fps: int, width: int, height: int):
    """Yield RGB frames (height, width, 3) at ``fps`` from the trajectory's state samples.

    The state goes into MuJoCo through the device's codec; ``camera`` None means the device's camera.
    """
    import mujoco
    import numpy as np

    from furuta_bench.devices import get_device

    device = get_device(trajectory.metadata.get("device", trajectory.metadata["scenario"]["plant"]))
    codec = device.mujoco_state.bind(model)
    camera = camera or device.camera
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
        camera = -1  # the free camera when the model has no such camera
    data = mujoco.MjData(model)
    duration = float(trajectory.t[-1])
    n_frames = int(duration * fps) + 1
    period = trajectory.control_period
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        for i in range(n_frames):
            k = min(int(round(i / fps / period)), len(trajectory.t) - 1)
            codec.write(data, trajectory.x[k])
            data.time = float(trajectory.t[k])
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)  # camera poses (mj_kinematics does not move them)
            renderer.update_scene(data, camera=camera)
            yield np.asarray(renderer.render())


def _encode(frames, temp: pathlib.Path, *, fps: int, width: int, height: int) -> int:
    try:
        import av
    except ImportError:
        raise ConfigError(VIDEO_INSTALL_HINT) from None
    count = 0
    with av.open(str(temp), mode="w", format="mp4") as container:
        stream = container.add_stream("libx264", rate=fps)
        stream.width, stream.height, stream.pix_fmt = width, height, "yuv420p"
        stream.options = {"crf": "23", "preset": "veryfast"}
        for frame in frames:
            for packet in stream.encode(av.VideoFrame.from_ndarray(frame, format="rgb24")):
                container.mux(packet)
            count += 1
        for packet in stream.encode():
            container.mux(packet)
    return count


def main(argv=None) -> int:
    """Child-process entry point (``MUJOCO_GL`` is already set by the parent)."""
    parser = argparse.ArgumentParser(prog="python -m furuta_bench.outputs.video")
    parser.add_argument("trajectory_dir", type=pathlib.Path)
    parser.add_argument("out_path", type=pathlib.Path)
    parser.add_argument("--camera", default=None, help="MJCF camera (default: the device's)")
    parser.add_argument("--fps", type=int, default=30)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    args = parser.parse_args(argv)
    if args.width % 2 or args.height % 2:
        raise SystemExit("width and height must be even (H.264 with yuv420p)")

    from furuta_bench.core.io import write_atomic
    from furuta_bench.devices import get_device
    from furuta_bench.devices.mjcf import load_model
    from furuta_bench.sim.trajectory import Trajectory

    trajectory = Trajectory.load(args.trajectory_dir)
    plant = trajectory.metadata["scenario"]["plant"]
    params = get_device(plant).params.replace(dict(trajectory.metadata["true_params"]))
    model, _ = load_model(plant, params)
    frames = _frames(trajectory, model, camera=args.camera, fps=args.fps, width=args.width, height=args.height)
    write_atomic(args.out_path, lambda temp: _encode(frames, temp, fps=args.fps, width=args.width, height=args.height))
    return 0


if __name__ == "__main__":
    sys.exit(main())
