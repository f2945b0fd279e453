"""A PNG of a run's main signals (matplotlib, Agg backend: no display needed).

The channels come from the run's device (``trajectory.metadata["columns"]``): the tracked
channel with its reference, the balanced channel from upright (or, for a device without one,
the tracked channel's rate), and the voltage of every input. The title says whether the
scenario's criteria were met; the voltage axis stays at the amplifier's range even when a
controller commands far outside it (the largest command is then written on the plot).
"""

from __future__ import annotations

import os
import pathlib

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.io import write_atomic

__all__ = ["PLOT_INSTALL_HINT", "plot_run"]

PLOT_INSTALL_HINT = 'plots need matplotlib: pip install "furuta-bench[viz]"'


def _verdict(trajectory, scenario) -> str:
    if scenario is None:
        return str(trajectory.status)
    from furuta_bench.sim.metrics import success

    ok, reasons = success(trajectory, scenario.success, scenario.tracked_limit, scenario)
    return "criteria met" if ok else "criteria NOT met: " + "; ".join(reasons)[:110]


def plot_run(trajectory, path: str | os.PathLike, *, title: str = "", scenario=None) -> pathlib.Path:
    """Tracked channel with its reference, balanced channel, and voltage(s) against time."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise ConfigError(PLOT_INSTALL_HINT) from None
    import numpy as np

    from furuta_bench.devices import get_device

    device = get_device(trajectory.metadata.get("device", "qube"))
    t, x = trajectory.t, trajectory.x
    figure, axes = plt.subplots(3, 1, sharex=True, figsize=(9, 7), constrained_layout=True)
    top = device.tracked_index if device.tracked is not None else 0
    channel = device.state[top]
    scale, unit = (np.degrees, "deg") if channel.angle else ((lambda v: v), channel.unit)
    axes[0].plot(t, scale(x[:, top]), color="black", label=channel.name)
    if device.tracked is not None:
        axes[0].plot(t, scale(trajectory.reference), color="tab:red", linestyle="--", label="reference")
    axes[0].set_ylabel(f"{channel.name} ({unit})")
    if device.balanced is not None:
        from furuta_bench.devices.furuta.conventions import wrap_to_pi

        index = device.balanced_index
        values = wrap_to_pi(x[:, index]) if device.state[index].angle else x[:, index]
        axes[1].plot(t, np.degrees(values) if device.state[index].angle else values, color="black", label=device.balanced)
        axes[1].set_ylabel(f"{device.balanced} from upright ({'deg' if device.state[index].angle else device.state[index].unit})")
    else:
        rate = device.state[top + device.n_state // 2]
        axes[1].plot(t, x[:, top + device.n_state // 2], color="black", label=rate.name)
        axes[1].set_ylabel(f"{rate.name} ({rate.unit})")
    u_applied = np.atleast_2d(trajectory.u_applied.T).T if trajectory.u_applied.ndim == 1 else trajectory.u_applied
    u_cmd = np.atleast_2d(trajectory.u_cmd.T).T if trajectory.u_cmd.ndim == 1 else trajectory.u_cmd
    for i, name in enumerate(device.inputs):
        suffix = f" {name}" if device.n_inputs > 1 else ""
        axes[2].step(t[:-1], u_applied[:, i], where="post", label="applied" + suffix)
        axes[2].step(t[:-1], u_cmd[:, i], where="post", alpha=0.5, label="commanded" + suffix)
    limit = float(np.nanmax(np.abs(u_applied))) if u_applied.size and np.isfinite(u_applied).any() else 1.0
    if scenario is not None:
        limit = max(limit, scenario.voltage_limit())
    commanded = np.abs(u_cmd[np.isfinite(u_cmd)])
    if commanded.size and commanded.max() > 1.2 * limit:
        axes[2].text(0.01, 0.92, f"commanded up to {commanded.max():.3g} V (off the axis)", transform=axes[2].transAxes, fontsize=8, color="tab:blue")
    axes[2].set_ylim(-1.2 * limit, 1.2 * limit)
    axes[2].set_ylabel("voltage (V)")
    axes[2].set_xlabel("time (s)")
    for event in trajectory.events:
        for ax in axes:
            ax.axvline(event.time, color="tab:orange", linewidth=0.8)
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    name = f"{trajectory.metadata.get('scenario_id')} / {trajectory.metadata.get('controller')}"
    axes[0].set_title(title or f"{name}: {trajectory.status}, {_verdict(trajectory, scenario)}", fontsize=9)

    def write(temp: pathlib.Path) -> None:
        figure.savefig(temp, format="png", dpi=100)

    try:
        pathlib.Path(path).parent.mkdir(parents=True, exist_ok=True)
        return write_atomic(path, write)
    finally:
        plt.close(figure)
