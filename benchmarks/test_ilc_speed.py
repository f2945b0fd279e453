"""One ILC trial update (N = 400, the lifted model of qube_disk/ilc-v1) and the learner's fit.

The update is one (N x N) matrix-vector product with the precomputed learning matrix
``L = (R + G' Q G)^-1 G' Q`` (norm-optimal) or ``gamma G'`` (gradient); the fit is the Cholesky
factorisation of ``R + G' Q G`` and the solve for ``L``, done once per study.

Run:  pytest benchmarks/test_ilc_speed.py --benchmark-json=benchmarks/results/<machine>/ilc.json
"""

import numpy as np
import pytest

from furuta_bench.devices.qube_disk.params import QUBE_DISK
from furuta_controllers.disk.ilc import disk_lifted_model, make_learner

N = 400
PERIOD = 0.01


@pytest.fixture(scope="module")
def lifted():
    G = disk_lifted_model(QUBE_DISK, PERIOD, N)
    t = np.arange(1, N + 1) * PERIOD
    return G, 1.0 - np.cos(2.0 * np.pi * t / 4.0)


@pytest.mark.benchmark(group="ILC trial update, N = 400")
@pytest.mark.parametrize("update", ["norm-optimal", "gradient"])
def test_ilc_update(benchmark, lifted, update):
    G, r = lifted
    learner = make_learner(update).fit(G)
    u = np.zeros(N)
    e = r - G @ u
    u_next = benchmark(learner.update, u, e)
    assert np.linalg.norm(r - G @ u_next) < np.linalg.norm(e)


@pytest.mark.benchmark(group="ILC fit, N = 400")
def test_norm_optimal_fit(benchmark, lifted):
    G, _ = lifted
    learner = benchmark(lambda: make_learner("norm-optimal").fit(G))
    assert learner.learning_matrix_.shape == (N, N)
