"""The OpenGL backend of the video: chosen from ``MUJOCO_GL`` (``egl`` when unset), the context
created here, explicitly, so the backend does not depend on which one ``import mujoco`` picked
earlier in the process. EGL works on a GPU and, through Mesa's llvmpipe, on a CPU-only machine.

``import mujoco`` itself loads the backend; this module imports it under a guard, so a bad
``MUJOCO_GL`` or a missing library is one line with the fix (:class:`RenderError`).
"""

from __future__ import annotations

import contextlib
import gc
import importlib
import os
import sys
import traceback
import warnings
from collections.abc import Iterator
from typing import Any

from quad_vtol.errors import QuadVtolError


class RenderError(QuadVtolError):
    """A video cannot be made: bad option, missing OpenGL backend, unwritable output."""


#: MUJOCO_GL value -> the mujoco module holding its GLContext.
BACKENDS = {"egl": "mujoco.egl", "osmesa": "mujoco.osmesa", "glfw": "mujoco.glfw",
            "glx": "mujoco.glfw", "cgl": "mujoco.cgl"}
FIXES = {
    "egl": "install EGL and OpenGL (Debian/Ubuntu: apt-get install libegl1 libgl1; on a GPU the "
           "vendor's driver), or render with OSMesa: apt-get install libosmesa6 and set "
           "MUJOCO_GL=osmesa",
    "osmesa": "install OSMesa (Debian/Ubuntu: apt-get install libosmesa6), or set MUJOCO_GL=egl",
    "glfw": "GLFW needs a display; for offscreen video set MUJOCO_GL=egl",
    "glx": "GLX needs a display; for offscreen video set MUJOCO_GL=egl",
    "cgl": "set MUJOCO_GL=glfw or leave MUJOCO_GL unset",
}


def gl_backend() -> str:
    """The OpenGL backend to use: ``MUJOCO_GL`` if set, else 'egl'."""
    name = os.environ.get("MUJOCO_GL", "").strip().lower() or "egl"
    if name not in BACKENDS:
        raise RenderError(f"MUJOCO_GL={name!r} cannot render offscreen video: "
                          f"use one of {', '.join(BACKENDS)} (unset means egl)")
    return name


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


@contextlib.contextmanager
def _glfw_errors() -> Iterator[list[str]]:
    """Collect the errors the ``glfw`` package reports as warnings (``GLFWError``: printed
    as two lines each from site-packages before any message of ours) into the list given;
    any other warning is shown as it would have been."""
    errors: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.filterwarnings("always", module="glfw")   # the others as the filters say
        try:
            yield errors
        finally:
            for w in caught:
                if type(w.message).__name__ == "GLFWError":
                    errors.append(str(w.message))
    for w in caught:                  # the rest shown, or raised, as they would have been
        if type(w.message).__name__ != "GLFWError":
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


# ``import mujoco`` itself loads the MUJOCO_GL backend and fails on a bad value or a missing
# library (e.g. MUJOCO_GL=osmesa without libOSMesa): turn that into a one-line fix.
try:
    with _glfw_errors():
        import mujoco  # noqa: F401 - loads the MUJOCO_GL backend
except Exception as _exc:
    raise RenderError(f"cannot load MuJoCo with MUJOCO_GL={gl_backend()} "
                      f"({_first_line(_exc)}): {FIXES[gl_backend()]}") from _exc



def make_gl_context(width: int, height: int) -> Any:
    """Create and make current an offscreen GL context of the :func:`gl_backend`."""
    name = gl_backend()
    try:
        with _glfw_errors() as glfw_errors:
            context = importlib.import_module(BACKENDS[name]).GLContext(width, height)
            context.make_current()
    except Exception as exc:  # ImportError, OSError, RuntimeError, EGL/GLFW errors alike
        _let_go_of_half_made_context(exc)
        raise RenderError(f"no OpenGL context with MUJOCO_GL={name} ({_first_line(exc)}): "
                          f"{FIXES[name]}") from exc
    if glfw_errors:           # GLFW warned and went on: no window, so no context either
        with contextlib.suppress(Exception):
            context.free()
        raise RenderError(f"no OpenGL context with MUJOCO_GL={name} "
                          f"({glfw_errors[0].strip().splitlines()[0]}): {FIXES[name]}")
    return context


def _let_go_of_half_made_context(exc: BaseException) -> None:
    """A backend's ``GLContext`` whose ``__init__`` failed still has its ``__del__`` run, which
    fails on what ``__init__`` never set (mujoco's osmesa: ``no attribute '_context'``) and
    would print a traceback after the one-line error. Free it here, from the failed frames,
    with that complaint swallowed."""
    hook = sys.unraisablehook
    sys.unraisablehook = lambda unraisable: None
    try:
        traceback.clear_frames(exc.__traceback__)
        gc.collect()
    finally:
        sys.unraisablehook = hook
