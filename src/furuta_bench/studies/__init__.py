"""studies: experiments that drive the judge's runner and call the contestants' public estimators.

The layer above both the judge (``furuta_bench``) and the contestants (``furuta_controllers``),
and the only part of ``furuta_bench`` allowed to import ``furuta_controllers``; the judge below
it never imports this package, and the contestants never import it or the runner
(``tests/test_layering.py`` checks both, lazy imports included).

- ``experiments``: open-loop identification experiments played through the runner (seed 002
  sec. IV-A, IV-G).
- ``identification``: the whole identification study of one plant behind ``furuta-bench
  identify`` (seed 002 Algorithm 1), with ground truth from the simulated plant.
- ``ilc_trials``: repeated ILC trials on the QUBE inertia disk (seed 003 part B; ``furuta-bench ilc``).
- ``gp_data``: seed 004's data experiment (eq. 25) and GP fit (``furuta-bench gp-train``).
- ``reproduce``: each paper's headline numbers beside ours (``furuta-bench reproduce``).
- ``robustness``: robustness scores per controller over perturbation sweeps (``furuta-bench robustness``).

This ``__init__`` imports nothing, so ``import furuta_bench.studies`` stays free of the
contestants until a study module is imported.
"""
