"""Offscreen video of a flight: replay recorded states in MuJoCo's renderer, encode H.264.

One replay path for both inputs: a :class:`Recording` (one row per control period: time,
CoM position, attitude quaternion, reference position, applied rotor forces, wind force) is
made from a fresh simulation's :class:`~quad_vtol.sim.table.Trajectory` or from an MCAP run
log, and frames are drawn at t_k = t_0 + k / fps, independent of the control rate: the
vehicle is posed from the row held at t_k (no re-simulation, only ``mj_kinematics``).

The GL context is created here, explicitly, from ``MUJOCO_GL`` (``egl`` when unset), so the
backend does not depend on which backend ``import mujoco`` picked earlier in the process.
EGL works on a GPU and, through Mesa's llvmpipe, on a CPU-only machine. Frames are encoded
with PyAV (FFmpeg's libx264: H.264, yuv420p, MP4 with the index at the front, so browsers
play it) in a second thread while the next frame renders.

Frames: world z up; body FLU at the centre of mass; quaternions (w, x, y, z).

The package, one module each: :mod:`.gl` (backend, context), :mod:`.options`
(:class:`VideoOptions`), :mod:`.recording` (:class:`Recording`, :class:`FramePlan`),
:mod:`.scene` (decorations, :class:`FrameRenderer`, :func:`render_frames`), :mod:`.sources`
(:func:`load_source`: simulate or replay) and :mod:`.video` (:class:`VideoWriter`,
:func:`render_video`). Every name is re-exported here (``from quad_vtol.viz import render``).
"""

from .gl import (  # noqa: I001 - first: the guarded ``import mujoco``
    BACKENDS,
    FIXES,
    RenderError,
    gl_backend,
    make_gl_context,
)
from .options import (
    MAX_FPS,
    MAX_SIDE_PX,
    QUALITIES,
    SPLIT,
    VideoOptions,
)
from .recording import (
    FramePlan,
    Recording,
    TIME_TOL_S,
)
from .scene import (
    ARROW_RADIUS_M,
    EXTRA_GEOMS,
    FrameRenderer,
    MIN_DRAWN_FORCE_N,
    REFERENCE_RADIUS_M,
    RGBA_PULL,
    RGBA_PUSH,
    RGBA_REFERENCE,
    RGBA_TRAIL,
    RGBA_WIND,
    THRUST_ARROW_MAX_M,
    THRUST_ARROW_M_PER_N,
    TRAIL_MAX_SEGMENTS,
    TRAIL_SPACING_S,
    TRAIL_WIDTH_PX,
    WIND_ARROW_M_PER_N,
    add_connector,
    add_force_arrow,
    add_sphere,
    add_trail,
    add_wind_arrow,
    camera_names,
    check_camera,
    overlay_text,
    render_frames,
    trail_rows,
)
from quad_vtol.paths import INTERRUPTED_INFIX, interrupted_path

from .sources import (
    Source,
    load_source,
    replay_log,
    simulate,
)
from .video import (
    MP4_OUTPUT,
    RenderInterruptedError,
    H264_ENCODERS,
    QUEUE_FRAMES,
    VideoStats,
    VideoWriter,
    h264_encoder,
    render_video,
    write_png,
)

__all__ = [
    "ARROW_RADIUS_M",
    "BACKENDS",
    "EXTRA_GEOMS",
    "FIXES",
    "H264_ENCODERS",
    "INTERRUPTED_INFIX",
    "MAX_FPS",
    "MAX_SIDE_PX",
    "MIN_DRAWN_FORCE_N",
    "MP4_OUTPUT",
    "QUALITIES",
    "QUEUE_FRAMES",
    "REFERENCE_RADIUS_M",
    "RGBA_PULL",
    "RGBA_PUSH",
    "RGBA_REFERENCE",
    "RGBA_TRAIL",
    "RGBA_WIND",
    "SPLIT",
    "THRUST_ARROW_MAX_M",
    "THRUST_ARROW_M_PER_N",
    "TIME_TOL_S",
    "TRAIL_MAX_SEGMENTS",
    "TRAIL_SPACING_S",
    "TRAIL_WIDTH_PX",
    "WIND_ARROW_M_PER_N",
    "FramePlan",
    "FrameRenderer",
    "Recording",
    "RenderError",
    "RenderInterruptedError",
    "Source",
    "VideoOptions",
    "VideoStats",
    "VideoWriter",
    "add_connector",
    "add_force_arrow",
    "add_sphere",
    "add_trail",
    "add_wind_arrow",
    "camera_names",
    "check_camera",
    "gl_backend",
    "h264_encoder",
    "interrupted_path",
    "load_source",
    "make_gl_context",
    "overlay_text",
    "render_frames",
    "render_video",
    "replay_log",
    "simulate",
    "trail_rows",
    "write_png",
]
