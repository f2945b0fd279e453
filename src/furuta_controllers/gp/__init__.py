"""Gaussian-process model learning and the GP-based EIC + MPC planner of seed 004 (Chen, Yi, Song).

- ``regression``: one zero-mean GP (ARD squared-exponential + white noise, hyperparameters
  fitted by scikit-learn), with its own vectorised NumPy prediction of mean, variance and
  their input gradients, exact (eq. 26) or sparse (FITC on k-means inducing points).
- ``learned``: the two independent GPs of eq. (13), ``gp_theta`` and ``gp_alpha``, fitted from
  recorded data and saved as one ``.npz`` (never pickle).
- ``horizon``: ``gp_theta`` along the planner's horizon: the sequential mean rollout of eq. (19)
  and the batched variances and gradients of eq. (21) from the same kernel rows.
- ``planner``: the MPC of eqs. (19)-(24) over the reduced model, solved by Gauss-Newton.
- ``controller``: ``gp_mpc``, the inverse-dynamics inner loop (14)-(15) around the planner.
"""
