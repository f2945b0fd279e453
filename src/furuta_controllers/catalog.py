"""The built-in controllers for ``furuta-bench list``: each registered name and the module that declares it.

The one entry point ``furuta_controllers = "furuta_controllers.catalog"`` (group
``furuta_bench.controller_modules``) points here. The judge reads :data:`CONTROLLERS` without
importing any controller, and imports only the module of the controller it runs (an MPC never
waits for CasADi or the GP models). The declarations themselves are the ``@controller`` decorators
in those modules (:func:`furuta_bench.interfaces.controller`); ``tests/test_registry.py`` checks
that this table and the decorators agree, name for name.
"""

from __future__ import annotations

__all__ = ["CONTROLLERS"]

CONTROLLERS: dict[str, str] = {
    "zero": "furuta_controllers.baseline",
    "lqr": "furuta_controllers.lqr",
    "lqr_integral": "furuta_controllers.lqr",
    "lqr_kalman": "furuta_controllers.observers",
    "pid": "furuta_controllers.pid",
    "energy_swingup": "furuta_controllers.swingup",
    "swingup_lqr": "furuta_controllers.swingup",
    "lifted_mpc": "furuta_controllers.mpc.lifted",
    "lifted_mpc_integral": "furuta_controllers.mpc.lifted",
    "lifted_mpc_compensated": "furuta_controllers.mpc.lifted",
    "mpc": "furuta_controllers.mpc.constrained",
    "mpc_osqp": "furuta_controllers.mpc.constrained",
    "mpc_osqp_sparse": "furuta_controllers.mpc.constrained",
    "mpc_disturbance": "furuta_controllers.mpc.constrained",
    "tvmpc_case_a": "furuta_controllers.tvmpc.controller",
    "tvmpc_case_b": "furuta_controllers.tvmpc.controller",
    "nmpc": "furuta_controllers.mpc.nonlinear",
    "nmpc_ipopt": "furuta_controllers.mpc.nonlinear",
    "disk_pid": "furuta_controllers.disk.pid",
    "disk_lqr": "furuta_controllers.disk.lqr",
    "disk_mpc": "furuta_controllers.disk.mpc",
    "disk_mpc_seed003": "furuta_controllers.disk.mpc",
    "nxt_servo_lqr": "furuta_controllers.nxt.servo_lqr",
    "nxt_mpc": "furuta_controllers.nxt.mpc",
    "nxt_cascade_pid": "furuta_controllers.nxt.cascade_pid",
    "nxt_single_pid": "furuta_controllers.nxt.cascade_pid",
    "ars_balance": "furuta_controllers.learned",
    "ars_swingup": "furuta_controllers.learned",
    "gp_mpc": "furuta_controllers.gp.controller",
    "eic": "furuta_controllers.gp.controller",
}
"""Registered name -> the module whose ``@controller`` declares it."""
