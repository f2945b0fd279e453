"""Headless OpenGL for MuJoCo's off-screen renderer: pick EGL or OSMesa before importing mujoco.

MuJoCo reads ``MUJOCO_GL`` once, when ``mujoco`` is imported, and a missing library makes
``import mujoco`` itself fail with an unhelpful AttributeError (``MUJOCO_GL=osmesa`` without
libOSMesa: PyOpenGL's ``'NoneType' object has no attribute 'glGetError'``; an unknown value:
RuntimeError), even for physics. So the libraries are checked here with ctypes (no import of
mujoco), :func:`import_mujoco_for_physics` imports mujoco with GL disabled when the requested
backend cannot load, and rendering runs in a child process started with the chosen
``MUJOCO_GL``: physics-only use never needs a GL library, and only a requested video reports
the missing one (:class:`RenderingUnavailable`, one line naming the Debian package).
"""

from __future__ import annotations

import ctypes.util
import functools
import glob
import importlib
import os
import sys

from furuta_bench.core.errors import ConfigError

__all__ = [
    "APT_PACKAGES",
    "RenderingUnavailable",
    "missing_gl_message",
    "requested_backend_problem",
    "choose_backend",
    "import_mujoco_for_physics",
]

APT_PACKAGES = {"egl": "libegl1 libopengl0 libgl1-mesa-dri", "osmesa": "libosmesa6"}
_DISABLED = ("disable", "disabled", "off", "false", "0")
_NOT_PROBED = ("enable", "enabled", "on", "true", "1", "glfw", "glx")  # need a display; MuJoCo handles them
_DRI_GLOBS = ("/usr/lib/*/dri/swrast_dri.so", "/usr/lib/dri/swrast_dri.so", "/usr/lib64/dri/swrast_dri.so")


class RenderingUnavailable(ConfigError):
    """No headless OpenGL backend works here; the message says what to install."""


@functools.lru_cache(maxsize=1)  # each probe runs ldconfig (~60 ms): once per process
def _egl_problem() -> str | None:
    if not ctypes.util.find_library("EGL"):
        return "libEGL (Debian: libegl1)"
    if not (ctypes.util.find_library("OpenGL") or ctypes.util.find_library("GL")):
        return "libOpenGL or libGL (Debian: libopengl0)"
    if not any(glob.glob(pattern) for pattern in _DRI_GLOBS):
        return "Mesa's software driver swrast_dri.so (Debian: libgl1-mesa-dri)"
    return None


@functools.lru_cache(maxsize=1)
def _osmesa_problem() -> str | None:
    return None if ctypes.util.find_library("OSMesa") else "libOSMesa (Debian: libosmesa6)"


def missing_gl_message(egl_problem: str | None = None, osmesa_problem: str | None = None) -> str:
    egl_problem = egl_problem or _egl_problem()
    osmesa_problem = osmesa_problem or _osmesa_problem()
    return (
        f"headless rendering needs EGL or OSMesa: EGL is missing {egl_problem}; OSMesa is missing {osmesa_problem}. "
        f"Install one: apt-get install -y --no-install-recommends {APT_PACKAGES['egl']}   "
        f"(or: apt-get install -y {APT_PACKAGES['osmesa']})"
    )


def requested_backend_problem(value: str) -> str | None:
    """Why ``MUJOCO_GL=value`` cannot load here (what is missing), or None if it can (or is not probed)."""
    backend = value.lower().strip()
    if backend in _DISABLED or backend in _NOT_PROBED or backend == "":
        return None
    if backend == "egl":
        return _egl_problem()
    if backend == "osmesa":
        return _osmesa_problem()
    return "a backend MuJoCo knows (expected egl, osmesa, glfw or glx)"


def choose_backend() -> str:
    """``egl`` or ``osmesa`` (a ``MUJOCO_GL`` already set by the user wins); RenderingUnavailable if neither.

    A ``MUJOCO_GL`` set by the user is checked too: naming a backend whose library is missing,
    an unknown backend, or ``disable`` raises RenderingUnavailable with one line saying what to
    install or to unset it.
    """
    requested = os.environ.get("MUJOCO_GL")
    if requested:
        if requested.lower().strip() in _DISABLED:
            raise RenderingUnavailable(f"MUJOCO_GL={requested} turns rendering off: unset it to render videos")
        problem = requested_backend_problem(requested)
        if problem is None:
            return requested
        backend = requested.lower().strip()
        alternative = next((b for b in ("egl", "osmesa") if b != backend and requested_backend_problem(b) is None), None)
        instead = f"unset MUJOCO_GL to use {alternative}, which works here" if alternative else "unset MUJOCO_GL"
        if backend not in APT_PACKAGES:
            raise RenderingUnavailable(f"MUJOCO_GL={requested} is not {problem}: {instead}")
        raise RenderingUnavailable(
            f"MUJOCO_GL={requested} but this machine lacks {problem}: apt-get install -y {APT_PACKAGES[backend]}, or {instead}"
        )
    egl, osmesa = _egl_problem(), _osmesa_problem()
    if egl is None:
        return "egl"
    if osmesa is None:
        return "osmesa"
    raise RenderingUnavailable(missing_gl_message(egl, osmesa))


def import_mujoco_for_physics() -> None:
    """Import mujoco with GL disabled when ``MUJOCO_GL`` names a backend that cannot load here.

    Call it before anything imports mujoco (from ``src/furuta_bench/__init__.py``). Physics never
    needs GL, so a broken ``MUJOCO_GL`` must not stop ``run`` or ``suite``: mujoco is imported
    with ``MUJOCO_GL=disable`` and the user's value is put back at once, so a requested video
    (rendered in a child process) reports the problem through :func:`choose_backend`. Does
    nothing when ``MUJOCO_GL`` is unset or usable, or when mujoco is already imported.
    """
    requested = os.environ.get("MUJOCO_GL")
    if requested is None or "mujoco" in sys.modules or requested_backend_problem(requested) is None:
        return
    os.environ["MUJOCO_GL"] = "disable"
    try:
        importlib.import_module("mujoco")  # loaded now, without GL; later imports reuse this module
    finally:
        os.environ["MUJOCO_GL"] = requested
