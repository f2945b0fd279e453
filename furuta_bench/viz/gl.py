"""Headless OpenGL for MuJoCo's off-screen renderer: pick EGL or OSMesa before importing mujoco.

MuJoCo reads ``MUJOCO_GL`` once, when ``mujoco`` is imported, and a missing library makes
``import mujoco`` itself fail with an unhelpful AttributeError. So the libraries are checked
here with ctypes (no import of mujoco), and rendering runs in a child process started with the
chosen ``MUJOCO_GL``; physics-only use never needs a GL library.
"""

from __future__ import annotations

import ctypes.util
import glob
import os

from furuta_bench.errors import ConfigError

__all__ = ["APT_PACKAGES", "RenderingUnavailable", "missing_gl_message", "choose_backend"]

APT_PACKAGES = {"egl": "libegl1 libopengl0 libgl1-mesa-dri", "osmesa": "libosmesa6"}
_DRI_GLOBS = ("/usr/lib/*/dri/swrast_dri.so", "/usr/lib/dri/swrast_dri.so", "/usr/lib64/dri/swrast_dri.so")


class RenderingUnavailable(ConfigError):
    """No headless OpenGL backend works here; the message says what to install."""


def _egl_problem() -> str | None:
    if not ctypes.util.find_library("EGL"):
        return "libEGL (Debian: libegl1)"
    if not (ctypes.util.find_library("OpenGL") or ctypes.util.find_library("GL")):
        return "libOpenGL or libGL (Debian: libopengl0)"
    if not any(glob.glob(pattern) for pattern in _DRI_GLOBS):
        return "Mesa's software driver swrast_dri.so (Debian: libgl1-mesa-dri)"
    return None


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


def choose_backend() -> str:
    """``egl`` or ``osmesa`` (a ``MUJOCO_GL`` already set by the user wins); RenderingUnavailable if neither."""
    requested = os.environ.get("MUJOCO_GL")
    if requested:
        return requested
    egl, osmesa = _egl_problem(), _osmesa_problem()
    if egl is None:
        return "egl"
    if osmesa is None:
        return "osmesa"
    raise RenderingUnavailable(missing_gl_message(egl, osmesa))
