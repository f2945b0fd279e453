"""rerun recordings (``.rrd``) written in one go with ``send_columns`` (one call per series).

rerun-sdk is an optional dependency (``pip install "furuta-bench[viz]"``, pinned exactly:
files load only one minor version back). Per-call logging costs ~100 us in Python, so series
are sent as whole columns after the run, never from inside a loop over time steps.

Two recordings are made here: the fidelity report's overlays (:func:`write_timeseries_recording`)
and a closed-loop run (:func:`write_run_recording`): states, reference, commanded and applied
voltage, estimated state and other controller internals as time series, and the bodies' 3D
poses (replayed through MuJoCo) so the pendulum moves in the viewer.
"""

from __future__ import annotations

import os
import pathlib
import shutil
import sys
from collections.abc import Callable, Sequence

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.io import write_atomic
from furuta_bench.core.series import Series

__all__ = [
    "RERUN_INSTALL_HINT",
    "Series",
    "require_rerun",
    "write_recording",
    "write_timeseries_recording",
    "run_series",
    "write_run_recording",
]

RERUN_INSTALL_HINT = 'rerun recordings need rerun-sdk: pip install "furuta-bench[viz]"  (or pass --no-rerun)'


def _moving_bodies(model) -> tuple[str, ...]:
    """Every named body but the world: each gets its own moving frame in the recording."""
    import mujoco

    names = (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(1, model.nbody))
    return tuple(name for name in names if name)


def require_rerun():
    """Import rerun or raise ConfigError with the install command."""
    try:
        import rerun
    except ImportError:
        raise ConfigError(RERUN_INSTALL_HINT) from None
    return rerun


def write_recording(path: str | os.PathLike, *, application_id: str, recording_id: str, blueprint, log: Callable) -> pathlib.Path:
    """Open a file sink, call ``log(rr, recording)``, close it; the file appears atomically.

    Every stream opened here is closed and released, so a suite writing thousands of
    recordings in one process keeps its memory (issue 16, item 21). With rerun-sdk 0.41,
    ``RecordingStream.save(path, default_blueprint=...)`` leaks about 0.9 MB and two threads per
    recording (measured: 245 threads after 120 recordings): the blueprint's in-memory stream
    and its memory sink keep each other alive, and a dropped recording stays registered until
    ``flush_and_cleanup_orphaned_recordings`` runs (as ``rr.init`` does). So the blueprint
    stream is built here and disconnected once the file sink holds its contents, the recording
    is neither the global nor the thread default, and the orphans are swept afterwards.
    """
    rr = require_rerun()
    import rerun_bindings

    def write(temp: pathlib.Path) -> None:
        recording = rr.RecordingStream(application_id, recording_id=recording_id, make_default=False, make_thread_default=False)
        try:
            if blueprint is None:  # the viewer's default layout
                rerun_bindings.save(path=str(temp), default_blueprint=None, recording=recording.to_native(), write_footer=True)
            else:
                blueprint_stream = _blueprint_stream(rr, rerun_bindings, application_id, blueprint)
                try:
                    storage = blueprint_stream.memory_recording().storage
                    rerun_bindings.save(path=str(temp), default_blueprint=storage, recording=recording.to_native(), write_footer=True)
                finally:
                    blueprint_stream.disconnect()  # the file sink has copied the blueprint; this breaks the cycle
            log(rr, recording)
            recording.flush()
        finally:
            recording.disconnect()
            del recording
            rerun_bindings.flush_and_cleanup_orphaned_recordings()

    return write_atomic(path, write)


def _blueprint_stream(rr, rerun_bindings, application_id: str, blueprint):
    """A blueprint stream holding ``blueprint`` (what rerun's ``create_in_memory_blueprint`` builds, kept to close it)."""
    stream = rr.RecordingStream._from_native(
        rerun_bindings.new_blueprint(application_id=application_id, make_default=False, make_thread_default=False, default_enabled=True)
    )
    stream.set_time("blueprint", sequence=0)
    blueprint.to_blueprint()._log_to_stream(stream)
    return stream


def _send_series(rr, recording, series: Sequence[Series]) -> None:
    for s in series:
        recording.log(s.path, rr.SeriesLines(colors=[list(s.color)], names=[s.name]), static=True)
        recording.send_columns(
            s.path,
            indexes=[rr.TimeColumn("time", duration=np.asarray(s.times, dtype=float))],
            columns=rr.Scalars.columns(scalars=np.asarray(s.values, dtype=float)),
        )


def write_timeseries_recording(
    path: str | os.PathLike,
    *,
    application_id: str,
    recording_id: str,
    series: Sequence[Series],
    views: Sequence[tuple[str, str]],
) -> pathlib.Path:
    """An ``.rrd`` of scalar series on a ``time`` (duration) timeline, one panel per ``(title, origin)``."""
    require_rerun()
    import rerun.blueprint as rrb

    blueprint = rrb.Blueprint(rrb.Vertical(*(rrb.TimeSeriesView(origin=origin, name=title) for title, origin in views)), collapse_panels=True)
    return write_recording(
        path,
        application_id=application_id,
        recording_id=recording_id,
        blueprint=blueprint,
        log=lambda rr, recording: _send_series(rr, recording, series),
    )


def run_series(trajectory) -> tuple[list[Series], list[tuple[str, str]]]:
    """Time series and panels of a closed-loop run, with the device's channel names."""
    from furuta_bench.devices import get_device
    from furuta_bench.devices.furuta.conventions import wrap_to_pi

    device = get_device(trajectory.metadata.get("device", trajectory.metadata["scenario"]["plant"]))
    t, x = trajectory.t, trajectory.x
    tu = t[:-1]
    black, blue, red, green, grey = (30, 30, 30), (31, 119, 180), (214, 39, 40), (44, 160, 44), (150, 150, 150)
    n_pos = device.n_state // 2
    labels = device.measurement_labels
    series: list[Series] = []
    views: list[tuple[str, str]] = []
    for i, channel in enumerate(device.state[:n_pos]):
        wrap = channel.angle and channel.name == device.balanced
        values = wrap_to_pi(x[:, i]) if wrap else x[:, i]
        origin = f"/signals/{channel.name}"
        series.append(Series(f"{origin}/true", t, values, channel.name + (" (wrapped)" if wrap else ""), black))
        if channel.name in labels:
            measured = trajectory.y[:, labels.index(channel.name)]
            series.append(Series(f"{origin}/measured", tu, wrap_to_pi(measured) if wrap else measured, f"{channel.name} measured", grey))
        if channel.name == device.tracked:
            series.append(Series(f"{origin}/reference", t, trajectory.reference, f"{channel.name}_ref", red))
        views.append((f"{channel.name} ({channel.unit})" + (" from upright" if wrap else ""), origin))
    for i, channel in enumerate(device.state[n_pos:], start=n_pos):
        series.append(Series(f"/signals/rates/{channel.name}", t, x[:, i], channel.name, blue if i % 2 else black))
    views.append(("rates", "/signals/rates"))
    commanded = trajectory.u_cmd.reshape(len(tu), -1)
    applied = trajectory.u_applied.reshape(len(tu), -1)
    for j, name in enumerate(device.inputs):
        suffix = f" {name}" if device.n_inputs > 1 else ""
        series.append(Series(f"/signals/voltage/commanded_{name}", tu, commanded[:, j], "commanded" + suffix, blue))
        series.append(Series(f"/signals/voltage/applied_{name}", tu, applied[:, j], "applied" + suffix, black))
    series.append(Series("/signals/compute_us", tu, trajectory.compute_time * 1e6, "controller compute (us)", green))
    positions = set(device.state_names[:n_pos])
    for name, values in trajectory.internals.items():
        if name.startswith("x_hat."):
            state = name.removeprefix("x_hat.")
            group = state if state in positions else "rates"
            series.append(Series(f"/signals/{group}/estimate_{state}", tu, values, f"{state} estimate", green))
        else:
            series.append(Series(f"/signals/internals/{name}", tu, values, name, blue))
    views += [
        ("voltage (V)", "/signals/voltage"),
        ("controller internals", "/signals/internals"),
        ("controller compute time (us) *machine-dependent", "/signals/compute_us"),
    ]
    return series, views


def _geometry(rr, recording, model) -> None:
    """Static shapes of the world and of each moving body, in their own frames."""
    import mujoco

    for g in range(model.ngeom):
        body = model.geom_bodyid[g]
        body_name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body) or "world"
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
        if name == "floor":
            continue
        kind = model.geom_type[g]
        size = model.geom_size[g]
        mat = model.geom_matid[g]
        rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g]
        color = [int(255 * c) for c in rgba]
        w, qx, qy, qz = model.geom_quat[g]
        entity = f"world/{body_name if body_name in _moving_bodies(model) else 'base'}/{name}"
        recording.log(entity, rr.Transform3D(translation=model.geom_pos[g], quaternion=rr.Quaternion(xyzw=[qx, qy, qz, w])), static=True)
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            shape = rr.Boxes3D(half_sizes=[size], colors=[color], fill_mode="solid")
        elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            shape = rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]], colors=[color])
        elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
            shape = rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[color], fill_mode="solid")
        else:
            continue
        recording.log(entity, shape, static=True)


def _body_poses(trajectory, model, max_rate: float = 100.0) -> tuple[np.ndarray, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """Replay the states through MuJoCo: world positions and xyzw quaternions of each body."""
    import mujoco

    data = mujoco.MjData(model)
    stride = max(1, int(round(1.0 / (max_rate * max(trajectory.control_period, 1e-9)))))
    index = np.arange(0, len(trajectory.t), stride)
    from furuta_bench.devices import get_device

    codec = get_device(trajectory.metadata.get("device", trajectory.metadata["scenario"]["plant"])).mujoco_state.bind(model)
    bodies = _moving_bodies(model)
    ids = {b: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in bodies}
    poses = {b: (np.zeros((len(index), 3)), np.zeros((len(index), 4))) for b in bodies}
    for row, k in enumerate(index):
        codec.write(data, trajectory.x[k])
        mujoco.mj_kinematics(model, data)
        for body, body_id in ids.items():
            poses[body][0][row] = data.xpos[body_id]
            poses[body][1][row] = data.xquat[body_id][[1, 2, 3, 0]]  # wxyz -> xyzw
    return trajectory.t[index], poses


def write_run_recording(path: str | os.PathLike, trajectory, model, *, recording_id: str) -> pathlib.Path:
    """The ``.rrd`` of a closed-loop run: time series plus the moving 3D model."""
    require_rerun()
    import rerun.blueprint as rrb

    series, views = run_series(trajectory)
    blueprint = rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/world", name="plant"),
            rrb.Vertical(*(rrb.TimeSeriesView(origin=origin, name=title) for title, origin in views)),
            column_shares=[1, 1],
        ),
        collapse_panels=True,
    )
    times, poses = _body_poses(trajectory, model)

    def log(rr, recording) -> None:
        recording.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        _geometry(rr, recording, model)
        for body, (positions, quaternions) in poses.items():
            recording.send_columns(
                f"world/{body}",
                indexes=[rr.TimeColumn("time", duration=times)],
                columns=rr.Transform3D.columns(translation=positions, quaternion=quaternions),
            )
        _send_series(rr, recording, series)

    return write_recording(path, application_id="furuta_bench", recording_id=recording_id, blueprint=blueprint, log=log)


def rerun_command() -> str:
    """How to start the rerun viewer from here: ``rerun`` if on PATH, else the venv's own."""
    beside_python = pathlib.Path(sys.executable).parent / "rerun"
    if shutil.which("rerun") or not beside_python.exists():
        return "rerun"
    return str(beside_python)
