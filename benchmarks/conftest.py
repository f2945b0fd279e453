"""Benchmark setup: one BLAS thread (small-matrix work stalls on a busy second core), and the
headless GL backend chosen before mujoco is imported (MuJoCo reads MUJOCO_GL at import)."""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from furuta_bench.viz.gl import RenderingUnavailable, choose_backend  # noqa: E402  (no mujoco import)

try:
    os.environ.setdefault("MUJOCO_GL", choose_backend())
    GL_PROBLEM = None
except RenderingUnavailable as error:
    GL_PROBLEM = str(error)
