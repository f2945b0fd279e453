"""furuta-bench: MuJoCo plants, analytic models and a benchmark harness for balance systems.

The Python API in a few names (imported on first use, so ``import furuta_bench`` stays light:
it never imports ``furuta_controllers``, the judge does not depend on the contestants, nor
``rerun`` or MuJoCo's renderer)::

    import furuta_bench as fb

    scenario = fb.get_scenario("qube/step-v1").with_settings({"mp": 0.0264})
    trajectory = fb.run(scenario, fb.load_controller("lqr"), seed=0, controller_name="lqr")
    metrics = fb.episode_metrics(trajectory, scenario)
    fb.plot_run(trajectory, "step.png", scenario=scenario)
    trajectory.save("out/my-step")

- :func:`run` (``furuta_bench.sim.runner``): one episode -> :class:`Trajectory`.
- :func:`get_scenario`, :func:`builtin_scenarios`, :func:`load_scenario_file`, :class:`Scenario`.
- :func:`episode_metrics`, :func:`success` (``furuta_bench.sim.metrics``).
- :func:`plot_run` (PNG, needs the ``viz`` extra), :class:`Trajectory` (``save``/``load``).
- :func:`load_controller` (registered names), :func:`resolve_controller` (also ``file.py[:NAME]``, ``module:NAME``).
- :func:`get_device`, :func:`all_devices`, :class:`Device`; :class:`Status`, :class:`Event`.
- :func:`check_controller`: the conformance check of your own controller.

Importing the package pins the numeric environment (:mod:`furuta_bench.core.numeric_env`): one OpenBLAS
kernel and thread, numpy's baseline loops. Import it before numpy, or results record that the pin
could not apply in this process (``docs/determinism.md``).
"""

from furuta_bench.core import numeric_env as _numeric_env

_numeric_env.apply_to_environ()  # before anything below loads numpy: OpenBLAS and numpy read it when they load

from furuta_bench.outputs.gl import import_mujoco_for_physics  # noqa: E402

import_mujoco_for_physics()  # a MUJOCO_GL that cannot load here must not break physics (only acts when MUJOCO_GL is set)

from furuta_bench.core.errors import ConfigError  # noqa: E402
from furuta_bench.devices.furuta.params import QUBE_SERVO2, SRV02_ROTPEN, FurutaParams, params_for  # noqa: E402

__version__ = "0.2.0"

import importlib  # noqa: E402


def _runner():
    return importlib.import_module("furuta_bench.sim.runner")


def _scenarios():
    return importlib.import_module("furuta_bench.sim.scenarios")


def _metrics():
    return importlib.import_module("furuta_bench.sim.metrics")


def _plots():
    return importlib.import_module("furuta_bench.outputs.plots")


def _trajectory():
    return importlib.import_module("furuta_bench.sim.trajectory")


def _registry():
    return importlib.import_module("furuta_bench.execution.registry")


def _controller_specs():
    return importlib.import_module("furuta_bench.execution.controller_specs")


def _devices():
    return importlib.import_module("furuta_bench.devices")


def _events():
    return importlib.import_module("furuta_bench.core.events")


def _testing():
    return importlib.import_module("furuta_bench.testing")


_LAZY = {
    "run": _runner,
    "get_scenario": _scenarios,
    "builtin_scenarios": _scenarios,
    "load_scenario_file": _scenarios,
    "Scenario": _scenarios,
    "episode_metrics": _metrics,
    "success": _metrics,
    "plot_run": _plots,
    "Trajectory": _trajectory,
    "load_controller": _registry,
    "resolve_controller": _controller_specs,
    "get_device": _devices,
    "all_devices": _devices,
    "Device": _devices,
    "Status": _events,
    "Event": _events,
    "check_controller": _testing,
}

__all__ = ["ConfigError", "FurutaParams", "QUBE_SERVO2", "SRV02_ROTPEN", "params_for", "__version__", *_LAZY]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'furuta_bench' has no attribute {name!r}")
    value = getattr(module(), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
