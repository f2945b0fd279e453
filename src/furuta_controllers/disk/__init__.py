"""Controllers for the QUBE-Servo 2 inertia disk (seed 003 part B) and its norm-optimal ILC (part III).

The prior model is the device's :class:`~furuta_bench.devices.qube_disk.params.DiskParams`,
read only through its public properties ``K`` and ``tau`` (seed 003 eq. (8),
``theta / V = K / (s (tau s + 1))``); the measurement is ``y = [disk angle, disk rate]``.

- ``pid``: Ziegler-Nichols PID from the ultimate gain at the control period (``disk_pid``).
- ``lqr``: LQR with an integral state (``disk_lqr``).
- ``mpc``: constrained MPC on the project's QP backends with a Kalman filter (``disk_mpc``,
  ``disk_mpc_seed003``).
- ``ilc``: the lifted trial-domain model and the norm-optimal / gradient ILC updates.
"""
