"""A PNG of a run's main signals (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

import os
import pathlib

from furuta_bench.errors import ConfigError
from furuta_bench.io import write_atomic

__all__ = ["PLOT_INSTALL_HINT", "plot_run"]

PLOT_INSTALL_HINT = 'plots need matplotlib: pip install "furuta-bench[viz]"'


def plot_run(trajectory, path: str | os.PathLike, *, title: str = "") -> pathlib.Path:
    """Arm angle with its reference, pendulum angle, and voltage against time."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise ConfigError(PLOT_INSTALL_HINT) from None
    import numpy as np

    from furuta_bench.conventions import wrap_to_pi

    t, x = trajectory.t, trajectory.x
    figure, axes = plt.subplots(3, 1, sharex=True, figsize=(9, 7), constrained_layout=True)
    axes[0].plot(t, np.degrees(x[:, 0]), color="black", label="theta")
    axes[0].plot(t, np.degrees(trajectory.reference), color="tab:red", linestyle="--", label="reference")
    axes[0].set_ylabel("arm angle (deg)")
    axes[1].plot(t, np.degrees(wrap_to_pi(x[:, 1])), color="black", label="alpha")
    axes[1].set_ylabel("pendulum from upright (deg)")
    axes[2].step(t[:-1], trajectory.u_applied, where="post", color="black", label="applied")
    axes[2].step(t[:-1], trajectory.u_cmd, where="post", color="tab:blue", alpha=0.6, label="commanded")
    axes[2].set_ylabel("voltage (V)")
    axes[2].set_xlabel("time (s)")
    for event in trajectory.events:
        for ax in axes:
            ax.axvline(event.time, color="tab:orange", linewidth=0.8)
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[0].set_title(title or f"{trajectory.metadata.get('scenario_id')} / {trajectory.metadata.get('controller')}: {trajectory.status}")

    def write(temp: pathlib.Path) -> None:
        figure.savefig(temp, format="png", dpi=100)

    try:
        return write_atomic(path, write)
    finally:
        plt.close(figure)
