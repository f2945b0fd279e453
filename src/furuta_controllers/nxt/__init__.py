"""Controllers of the Lego NXT two-wheeled balancing robot (NXTway-GS; seed 003 part A).

Every controller here returns ``np.ndarray`` of shape (2,): the left and right motor voltages.
They read the NXT's measurement ``[theta_m_l, theta_m_r, gyro]`` (encoder angles relative to
the body, gyro pitch rate) and estimate the state with :class:`~furuta_controllers.nxt.estimator.NXTKalman`
(or the NXTway-GS firmware's own gyro integration, ``ctrl.estimator=document``). They build
their model from the prior parameter record (:mod:`~furuta_controllers.nxt.model`), never from
the judge's device modules.

- :mod:`~furuta_controllers.nxt.servo_lqr` (``nxt_servo_lqr``): the document's servo LQR on
  ``[theta, psi, dtheta, dpsi, integral of the theta error]`` (Yamamoto 2009 sec. 4.2).
- :mod:`~furuta_controllers.nxt.mpc` (``nxt_mpc``): constrained MPC on the same model with the
  voltage limit (seed 003 part A sec. D), DAQP by default.
- :mod:`~furuta_controllers.nxt.cascade_pid` (``nxt_cascade_pid``, ``nxt_single_pid``): seed
  003's Ziegler-Nichols pitch PID (ultimate-gain experiment in code), alone (it balances and
  drives away, as the seed reports) and inside an outer wheel-angle loop.
"""
