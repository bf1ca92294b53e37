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
"""

from __future__ import annotations

import importlib
import itertools
import math
import os
import queue
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from quad_vtol.errors import QuadVtolError


class RenderError(QuadVtolError):
    """A video cannot be made: bad option, missing OpenGL backend, unwritable output."""


# ----------------------------------------------------------------------------- OpenGL backend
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


# ``import mujoco`` itself loads the MUJOCO_GL backend and fails on a bad value or a missing
# library (e.g. MUJOCO_GL=osmesa without libOSMesa): turn that into a one-line fix.
try:
    import mujoco
except Exception as _exc:
    raise RenderError(f"cannot load MuJoCo with MUJOCO_GL={gl_backend()} "
                      f"({_first_line(_exc)}): {FIXES[gl_backend()]}") from _exc

from quad_vtol.log.schemas import (  # noqa: E402 - after the guarded mujoco import
    CONTROL_TOPIC,
    DISTURBANCE_TOPIC,
    REFERENCE_TOPIC,
    SCENARIO_METADATA_NAME,
    STATE_TOPIC,
    TF_TOPIC,
)
from quad_vtol.sim.table import Trajectory  # noqa: E402
from quad_vtol.vehicle.model import Handles  # noqa: E402

# ----------------------------------------------------------------------------- options
#: Pseudo-camera: the chase camera (left) and the side view (right) in one frame.
SPLIT = "split"
#: ``--quality`` levels: MSAA, shadows, floor reflection. 'fast' keeps the model's MSAA but
#: drops shadows and reflection (each roughly halves llvmpipe's frame rate).
QUALITIES = ("draft", "fast", "full")
#: Largest frame side accepted (px); the offscreen buffer is sized to the frame.
MAX_SIDE_PX = 8192
MAX_FPS = 240


@dataclass(frozen=True)
class VideoOptions:
    """What to render.

    Attributes:
        width, height: frame size, px (even: yuv420p halves chroma in both directions).
        fps: frames per (simulated) second; the video plays in real time.
        camera: a camera of the model ('chase', 'side') or 'split'.
        duration: seconds of flight to show from the first row (None: all recorded).
        quality: one of :data:`QUALITIES`.
        crf: x264 constant rate factor (0 lossless .. 51; 23 is x264's default).
    """

    width: int = 640
    height: int = 480
    fps: int = 30
    camera: str = "chase"
    duration: float | None = None
    quality: str = "fast"
    crf: int = 23

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            value = getattr(self, name)
            if not (isinstance(value, int) and 16 <= value <= MAX_SIDE_PX and value % 2 == 0):
                raise RenderError(f"--{name}: expected an even number of pixels in "
                                  f"16..{MAX_SIDE_PX}, found {value}")
        if not (isinstance(self.fps, int) and 1 <= self.fps <= MAX_FPS):
            raise RenderError(f"--fps: expected a whole number in 1..{MAX_FPS}, found {self.fps}")
        if self.duration is not None and not (math.isfinite(self.duration)
                                              and self.duration > 0):
            raise RenderError(f"--duration: expected a positive number of seconds, "
                              f"found {self.duration}")
        if self.quality not in QUALITIES:
            raise RenderError(f"--quality: expected one of {', '.join(QUALITIES)}, "
                              f"found {self.quality!r}")
        if not 0 <= self.crf <= 51:
            raise RenderError(f"crf: expected 0..51, found {self.crf}")


# ----------------------------------------------------------------------------- recording
@dataclass(frozen=True)
class Recording:
    """The rows a video shows, one per control period, in time order.

    Attributes:
        time_s: (n,) simulation time, s.
        position_m: (n, 3) CoM position, world frame, m.
        quat_wxyz: (n, 4) attitude, body (FLU) to world, (w, x, y, z).
        reference_m: (n, 3) reference position, world frame, m.
        rotor_force_n: (n, 4) applied rotor forces f1..f4 (after limits and lag), N, along
            body z at the thrust sites.
        wind_force_n: (n, 3) disturbance force on the body, world frame, N.
    """

    time_s: np.ndarray
    position_m: np.ndarray
    quat_wxyz: np.ndarray
    reference_m: np.ndarray
    rotor_force_n: np.ndarray
    wind_force_n: np.ndarray

    @classmethod
    def from_trajectory(cls, traj: Trajectory) -> Recording:
        """The recorded rows of a run (``Flight.run().trajectory``)."""
        n = traj.n
        if n == 0:
            raise RenderError("the run recorded no control period: nothing to render")
        col = traj.column
        return cls(
            time_s=traj.time.copy(),
            position_m=np.column_stack([col("state", k) for k in ("x", "y", "z")]),
            quat_wxyz=traj.block("quat").copy(),
            reference_m=np.column_stack([col("reference", k) for k in ("x", "y", "z")]),
            rotor_force_n=np.column_stack([col("control", f"f{i}_applied") for i in range(1, 5)]),
            wind_force_n=np.column_stack([col("disturbance", k) for k in ("fx", "fy", "fz")]),
        )

    @classmethod
    def from_log(cls, topics: dict[str, dict[str, np.ndarray]], source: str = "") -> Recording:
        """The rows of a run log (``read_log(path).topics``), on /quad/state's time stamps.

        Each other topic is matched by ``log_time_ns`` (the row held at that time), so a log
        cut short mid-batch still replays; the attitude comes from /tf.
        """
        state = topics[STATE_TOPIC]
        stamps = state["log_time_ns"]
        if len(stamps) == 0:
            raise RenderError(f"{source}: the log has no {STATE_TOPIC} message: nothing to render")

        def held(topic: str, names: Sequence[str]) -> np.ndarray:
            rows = topics[topic]
            if len(rows["log_time_ns"]) == 0:
                raise RenderError(f"{source}: the log has no {topic} message")
            idx = _held_rows(rows["log_time_ns"], stamps)
            return np.column_stack([rows[name][idx] for name in names])

        return cls(
            time_s=state["t"].copy(),
            position_m=np.column_stack([state[k] for k in ("x", "y", "z")]),
            quat_wxyz=held(TF_TOPIC, ("qw", "qx", "qy", "qz")),
            reference_m=held(REFERENCE_TOPIC, ("x", "y", "z")),
            rotor_force_n=held(CONTROL_TOPIC, [f"f{i}_applied" for i in range(1, 5)]),
            wind_force_n=held(DISTURBANCE_TOPIC, ("fx", "fy", "fz")),
        )

    @property
    def span_s(self) -> float:
        """Time the rows cover, s: first to last row plus one row period (a 30 s run at
        1 kHz records t = 0 .. 29.999 s and covers 30 s)."""
        n = len(self.time_s)
        period = (self.time_s[-1] - self.time_s[0]) / (n - 1) if n > 1 else 0.0
        return float(self.time_s[-1] - self.time_s[0] + period)


def _held_rows(times: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Index of the last row with ``times <= at`` (zero-order hold; row 0 before the start)."""
    return np.clip(np.searchsorted(times, at, side="right") - 1, 0, len(times) - 1)


#: Frame times are compared with recorded times to this tolerance, s (summed 1 ms steps
#: drift by ~1e-11 s over a run).
TIME_TOL_S = 1e-9


@dataclass(frozen=True)
class FramePlan:
    """Which rows each frame shows: frame k is at t_0 + k / fps.

    Attributes:
        time_s: (n_frames,) frame times, s.
        rows: (n_frames,) the row held at each frame time.
        rotor_force_n: (n_frames, 4) mean applied rotor force over the rows since the
            previous frame, N (the rotors of the paper's Case 2 chatter at the control rate;
            the mean is the force that moves the vehicle over a frame).
    """

    time_s: np.ndarray
    rows: np.ndarray
    rotor_force_n: np.ndarray

    @classmethod
    def make(cls, rec: Recording, fps: int, duration: float | None = None) -> FramePlan:
        """``round(duration * fps)`` frames, duration clamped to what was recorded."""
        span = rec.span_s if duration is None else min(duration, rec.span_s)
        n_frames = max(1, round(span * fps + TIME_TOL_S))
        t = rec.time_s[0] + np.arange(n_frames) / fps
        rows = _held_rows(rec.time_s, t + TIME_TOL_S)
        sums = np.vstack([np.zeros(4), np.cumsum(rec.rotor_force_n, axis=0)])
        start = np.concatenate([[-1], rows[:-1]]) + 1
        mean = (sums[rows + 1] - sums[start]) / (rows + 1 - start)[:, None]
        return cls(time_s=t, rows=rows, rotor_force_n=mean)

    @property
    def n(self) -> int:
        return len(self.rows)


# ----------------------------------------------------------------------------- OpenGL
def make_gl_context(width: int, height: int) -> Any:
    """Create and make current an offscreen GL context of the :func:`gl_backend`."""
    name = gl_backend()
    try:
        context = importlib.import_module(BACKENDS[name]).GLContext(width, height)
        context.make_current()
    except Exception as exc:  # ImportError, OSError, RuntimeError, EGL/GLFW errors alike
        raise RenderError(f"no OpenGL context with MUJOCO_GL={name} ({_first_line(exc)}): "
                          f"{FIXES[name]}") from exc
    return context


# ----------------------------------------------------------------------------- scene
#: Thrust arrow length per newton of mean applied rotor force, m/N (hover 3.7 N -> 0.19 m).
THRUST_ARROW_M_PER_N = 0.05
#: Longest thrust arrow drawn, m (20 N); longer forces are drawn at this length.
THRUST_ARROW_MAX_M = 1.0
#: Wind arrow length per newton, m/N; it ends at the CoM, pointing along the force.
WIND_ARROW_M_PER_N = 0.4
#: Forces below this are not drawn, N.
MIN_DRAWN_FORCE_N = 1e-3
ARROW_RADIUS_M = 0.012
REFERENCE_RADIUS_M = 0.045
#: Trail: one point per this many seconds of flight, at most this many segments (the newest).
TRAIL_SPACING_S = 0.1
TRAIL_MAX_SEGMENTS = 600
TRAIL_WIDTH_PX = 3.0

RGBA_PUSH = (1.0, 0.45, 0.1, 1.0)      # rotor force along +body z
RGBA_PULL = (0.75, 0.2, 0.9, 1.0)      # rotor force along -body z (ideal two-sided rotors)
RGBA_WIND = (0.1, 0.85, 0.85, 1.0)
RGBA_REFERENCE = (0.15, 0.8, 0.25, 0.55)
RGBA_TRAIL = (1.0, 0.6, 0.0, 1.0)
#: Extra geoms beyond the model's (arrows, marker, trail).
EXTRA_GEOMS = TRAIL_MAX_SEGMENTS + 32

_IDENTITY = np.eye(3).ravel()


def _add(scene: mujoco.MjvScene) -> mujoco.MjvGeom:
    if scene.ngeom >= scene.maxgeom:
        raise RenderError(f"the scene holds at most {scene.maxgeom} geoms")
    geom = scene.geoms[scene.ngeom]
    scene.ngeom += 1
    return geom


def add_connector(scene: mujoco.MjvScene, kind: int, width: float, a: np.ndarray,
                  b: np.ndarray, rgba: Sequence[float]) -> None:
    """A line (width in px), arrow or capsule (width = radius, m) from a to b (world, m)."""
    geom = _add(scene)
    mujoco.mjv_initGeom(geom, kind, np.zeros(3), np.zeros(3), _IDENTITY, np.asarray(rgba))
    mujoco.mjv_connector(geom, kind, width, a, b)
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR


def add_sphere(scene: mujoco.MjvScene, pos: np.ndarray, radius: float,
               rgba: Sequence[float]) -> None:
    """A sphere at pos (world, m)."""
    geom = _add(scene)
    mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_SPHERE, np.full(3, radius), pos,
                        _IDENTITY, np.asarray(rgba))
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR


def add_force_arrow(scene: mujoco.MjvScene, origin: np.ndarray, axis: np.ndarray,
                    force_n: float) -> None:
    """A thrust arrow from a site along ``axis`` (unit, world) scaled by ``force_n`` (N)."""
    if abs(force_n) < MIN_DRAWN_FORCE_N:
        return
    length = min(abs(force_n) * THRUST_ARROW_M_PER_N, THRUST_ARROW_MAX_M)
    tip = origin + math.copysign(length, force_n) * axis
    add_connector(scene, mujoco.mjtGeom.mjGEOM_ARROW, ARROW_RADIUS_M, origin, tip,
                  RGBA_PUSH if force_n > 0 else RGBA_PULL)


def add_wind_arrow(scene: mujoco.MjvScene, com: np.ndarray, force_n: np.ndarray) -> None:
    """An arrow ending at the CoM along the wind force (world, N), drawn while it acts."""
    magnitude = float(np.linalg.norm(force_n))
    if magnitude < MIN_DRAWN_FORCE_N:
        return
    tail = com - force_n * WIND_ARROW_M_PER_N
    add_connector(scene, mujoco.mjtGeom.mjGEOM_ARROW, 1.5 * ARROW_RADIUS_M, tail, com,
                  RGBA_WIND)


def add_trail(scene: mujoco.MjvScene, points: np.ndarray) -> None:
    """The flown path as line segments through ``points`` (k, 3), world, m."""
    for a, b in itertools.pairwise(points):
        add_connector(scene, mujoco.mjtGeom.mjGEOM_LINE, TRAIL_WIDTH_PX, a, b, RGBA_TRAIL)


def overlay_text(t: float, position: np.ndarray, reference: np.ndarray,
                 wind_n: np.ndarray) -> tuple[str, str]:
    """Labels and values of the overlay: time, z, z_d, tracking error |p - p_d|, wind."""
    labels = ["t", "z", "z_d", "|e|"]
    values = [f"{t:6.2f} s", f"{position[2]:6.3f} m", f"{reference[2]:6.3f} m",
              f"{np.linalg.norm(position - reference):6.3f} m"]
    wind = float(np.linalg.norm(wind_n))
    if wind >= MIN_DRAWN_FORCE_N:
        labels.append("wind")
        values.append(f"{wind:6.2f} N")
    return "\n".join(labels), "\n".join(values)


def _font_scale(height: int) -> int:
    if height < 720:
        return mujoco.mjtFontScale.mjFONTSCALE_100
    return (mujoco.mjtFontScale.mjFONTSCALE_150 if height < 1080
            else mujoco.mjtFontScale.mjFONTSCALE_200)


def camera_names(model: mujoco.MjModel) -> list[str]:
    """The camera choices: the model's named cameras, then 'split' if it has chase and side."""
    names = [model.camera(i).name for i in range(model.ncam) if model.camera(i).name]
    return names + ([SPLIT] if {"chase", "side"} <= set(names) else [])


def check_camera(model: mujoco.MjModel, camera: str) -> None:
    """Raise :class:`RenderError` naming the valid cameras if ``camera`` is not one."""
    valid = camera_names(model)
    if camera not in valid:
        raise RenderError(f"--camera: no camera {camera!r}; valid cameras: {', '.join(valid)}")


class FrameRenderer:
    """Poses a model from recorded rows and renders frames offscreen (owns the GL context).

    The model's offscreen buffer is resized to the frame (so any size up to
    :data:`MAX_SIDE_PX` works) and its MSAA set by ``options.quality``; pass a model this
    renderer may change.
    """

    def __init__(self, model: mujoco.MjModel, handles: Handles, options: VideoOptions) -> None:
        check_camera(model, options.camera)
        self.model, self.handles, self.options = model, handles, options
        w, h = options.width, options.height
        model.vis.global_.offwidth, model.vis.global_.offheight = w, h
        if options.quality == "draft":
            model.vis.quality.offsamples = 0
        self.data = mujoco.MjData(model)
        self._gl = make_gl_context(w, h)
        try:
            self._context = mujoco.MjrContext(model, _font_scale(h))
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        except Exception as exc:
            self._gl.free()
            backend = gl_backend()
            raise RenderError(f"cannot create a {w}x{h} offscreen buffer with MUJOCO_GL={backend} "
                              f"({_first_line(exc)}): {FIXES[backend]}") from exc
        self.scene = mujoco.MjvScene(model, maxgeom=model.ngeom + EXTRA_GEOMS)
        full = options.quality == "full"
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = full
        self.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = full
        self._option = mujoco.MjvOption()
        names = ["chase", "side"] if options.camera == SPLIT else [options.camera]
        self._views = [(self._camera(name), rect) for name, rect
                       in zip(names, _viewports(w, h, len(names)), strict=True)]
        self._full = mujoco.MjrRect(0, 0, w, h)
        self._pixels = np.empty((h, w, 3), dtype=np.uint8)

    def _camera(self, name: str) -> mujoco.MjvCamera:
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        camera.fixedcamid = self.model.camera(name).id
        return camera

    def pose(self, position_m: np.ndarray, quat_wxyz: np.ndarray) -> None:
        """Place the vehicle (CoM in world, attitude) and update kinematics and cameras."""
        adr = self.handles.qpos_adr
        self.data.qpos[adr:adr + 3] = position_m
        self.data.qpos[adr + 3:adr + 7] = quat_wxyz
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def draw(self, rec: Recording, plan: FramePlan, k: int, trail: np.ndarray) -> np.ndarray:
        """Frame k of ``plan`` as a new (height, width, 3) uint8 RGB array, top row first."""
        row = plan.rows[k]
        position = rec.position_m[row]
        self.pose(position, rec.quat_wxyz[row])
        first_camera, _ = self._views[0]
        mujoco.mjv_updateScene(self.model, self.data, self._option, None, first_camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self.scene)
        self._decorate(rec, plan, k, trail)
        for camera, rect in self._views:
            if camera is not first_camera:
                mujoco.mjv_updateCamera(self.model, self.data, camera, self.scene)
            mujoco.mjr_render(rect, self.scene, self._context)
        labels, values = overlay_text(plan.time_s[k], position, rec.reference_m[row],
                                      rec.wind_force_n[row])
        mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_NORMAL, mujoco.mjtGridPos.mjGRID_TOPLEFT,
                           self._full, labels, values, self._context)
        mujoco.mjr_readPixels(self._pixels, None, self._full, self._context)
        return self._pixels[::-1].copy()  # OpenGL's first row is the bottom one

    def _decorate(self, rec: Recording, plan: FramePlan, k: int, trail: np.ndarray) -> None:
        row = plan.rows[k]
        add_trail(self.scene, np.vstack([trail, rec.position_m[row]]))
        add_sphere(self.scene, rec.reference_m[row], REFERENCE_RADIUS_M, RGBA_REFERENCE)
        for site, force in zip(self.handles.sites, plan.rotor_force_n[k], strict=True):
            axis = self.data.site_xmat[site].reshape(3, 3)[:, 2]
            add_force_arrow(self.scene, self.data.site_xpos[site], axis, float(force))
        add_wind_arrow(self.scene, self.data.xipos[self.handles.body], rec.wind_force_n[row])

    def close(self) -> None:
        """Free the MuJoCo render context and the GL context."""
        if self._gl is not None:
            self._gl.make_current()
            self._context.free()
            self._gl.free()
            self._gl = None

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _viewports(width: int, height: int, n: int) -> list[mujoco.MjrRect]:
    """n side-by-side viewports filling the frame."""
    edges = [round(i * width / n) for i in range(n + 1)]
    return [mujoco.MjrRect(a, 0, b - a, height) for a, b in itertools.pairwise(edges)]


def trail_rows(rec: Recording) -> np.ndarray:
    """Rows held at t_0 + j * TRAIL_SPACING_S: the points of the drawn path."""
    n = int(rec.span_s / TRAIL_SPACING_S + TIME_TOL_S)
    return _held_rows(rec.time_s, rec.time_s[0] + np.arange(n) * TRAIL_SPACING_S + TIME_TOL_S)


def render_frames(model: mujoco.MjModel, handles: Handles, rec: Recording,
                  options: VideoOptions) -> Iterator[np.ndarray]:
    """Frames of the video, each a (height, width, 3) uint8 RGB array (top row first).

    Raises :class:`RenderError` on the first ``next()`` for a bad camera or a missing GL.
    """
    plan = FramePlan.make(rec, options.fps, options.duration)
    points = trail_rows(rec)
    point_times = rec.time_s[points]
    with FrameRenderer(model, handles, options) as renderer:
        for k in range(plan.n):
            shown = points[point_times <= plan.time_s[k] + TIME_TOL_S][-TRAIL_MAX_SEGMENTS:]
            yield renderer.draw(rec, plan, k, rec.position_m[shown])


# ----------------------------------------------------------------------------- encoding
#: H.264 encoders tried in this order (PyAV's wheels ship libx264).
H264_ENCODERS = ("libx264", "libopenh264")
#: Frames waiting for the encoder thread (bounds memory: 8 x 0.9 MB at 640x480).
QUEUE_FRAMES = 8


def h264_encoder() -> str:
    """The first H.264 encoder of :data:`H264_ENCODERS` that this FFmpeg build has."""
    import av

    for name in H264_ENCODERS:
        try:
            av.codec.Codec(name, "w")
        except Exception:  # av.codec.codec.UnknownCodecError
            continue
        return name
    raise RenderError(f"this PyAV build has no H.264 encoder (tried {', '.join(H264_ENCODERS)}): "
                      "pip install --force-reinstall av (PyPI wheels ship libx264)")


class VideoWriter:
    """H.264 MP4 (yuv420p) writer that encodes in a background thread.

    ``write`` hands a frame over and returns at once (blocking only when
    :data:`QUEUE_FRAMES` wait); ``close`` flushes, finishes the file and re-raises an
    encoder error.
    """

    def __init__(self, path: str | os.PathLike[str], width: int, height: int, fps: int,
                 crf: int = 23, preset: str = "veryfast") -> None:
        import av

        self.path = Path(path)
        codec = h264_encoder()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._container = av.open(str(self.path), mode="w", format="mp4",
                                      options={"movflags": "+faststart"})
        except (OSError, av.error.FFmpegError) as exc:
            raise RenderError(f"--out: cannot write {str(self.path)!r}: {exc}") from exc
        stream = self._container.add_stream(codec, rate=Fraction(fps))
        stream.width, stream.height, stream.pix_fmt = width, height, "yuv420p"
        if codec == "libx264":
            stream.options = {"preset": preset, "crf": str(crf)}
        self._stream = stream
        self._queue: queue.Queue[np.ndarray | None] = queue.Queue(maxsize=QUEUE_FRAMES)
        self._error: BaseException | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._encode, name="video-encoder", daemon=True)
        self._thread.start()

    def _encode(self) -> None:
        import av

        try:
            while (frame := self._queue.get()) is not None:
                video_frame = av.VideoFrame.from_ndarray(frame, format="rgb24")
                self._container.mux(self._stream.encode(video_frame))
            self._container.mux(self._stream.encode(None))
        except BaseException as exc:  # re-raised by write() or close()
            self._error = exc
            while self._queue.get() is not None:  # let the producer finish
                pass

    def _raise_error(self) -> None:
        if self._error is not None:
            error, self._error = self._error, None
            raise RenderError(f"encoding {str(self.path)!r} failed: {error}") from error

    def write(self, frame: np.ndarray) -> None:
        """Queue one (height, width, 3) uint8 RGB frame."""
        self._raise_error()
        self._queue.put(frame)

    def close(self) -> None:
        """Flush the encoder and finish the file (once; later calls do nothing)."""
        if self._closed:
            return
        self._closed = True
        self._queue.put(None)
        self._thread.join()
        self._container.close()
        self._raise_error()

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_png(path: str | os.PathLike[str], frame: np.ndarray) -> None:
    """One RGB frame as a PNG (FFmpeg's encoder, through PyAV)."""
    import av

    with av.open(str(path), mode="w", format="image2") as container:
        stream = container.add_stream("png")
        stream.width, stream.height, stream.pix_fmt = frame.shape[1], frame.shape[0], "rgb24"
        container.mux(stream.encode(av.VideoFrame.from_ndarray(frame, format="rgb24")))
        container.mux(stream.encode(None))


# ----------------------------------------------------------------------------- sources
@dataclass
class Source:
    """What to replay: the model it flew in, its handles and the recorded rows.

    ``name`` is the scenario's name; ``status`` the run's status (completed, diverged, ...)
    for a fresh simulation, or the log's summary status ('unfinished' if it has none).
    """

    model: mujoco.MjModel
    handles: Handles
    recording: Recording
    name: str
    status: str


def simulate(path: str | os.PathLike[str], overrides: Sequence[str] = (),
             duration: float | None = None, progress: Callable[[float], None] | None = None,
             camera: str | None = None) -> Source:
    """Fly a scenario file (no log) and return its recording (``camera`` checked first)."""
    from quad_vtol.scenario.params import load_scenario
    from quad_vtol.sim.flight import Flight

    scenario = load_scenario(path, overrides)
    runner = Flight.mujoco(scenario)
    if camera is not None:
        check_camera(runner.plant.model, camera)
    result = runner.run(progress=progress, duration=duration)
    return Source(runner.plant.model, runner.plant.handles,
                  Recording.from_trajectory(result.trajectory),
                  scenario.name, result.status)


def replay_log(path: str | os.PathLike[str], camera: str | None = None) -> Source:
    """A run log's recording and the model it was flown in (rebuilt from its scenario)."""
    import tomllib

    from quad_vtol.log import read_log
    from quad_vtol.scenario.params import scenario_from_dict
    from quad_vtol.vehicle.model import build

    log = read_log(path)
    toml = log.metadata.get(SCENARIO_METADATA_NAME, {}).get("toml")
    if toml is None:
        raise RenderError(f"{str(path)!r}: no '{SCENARIO_METADATA_NAME}' metadata record with "
                          "the scenario TOML: cannot rebuild the model it was flown in")
    try:
        scenario = scenario_from_dict(tomllib.loads(toml), source=f"{path} (metadata)")
    except tomllib.TOMLDecodeError as exc:
        raise RenderError(f"{str(path)!r}: the scenario metadata is not TOML: {exc}") from exc
    model, _, handles = build(scenario.vehicle, scenario.sim)
    if camera is not None:
        check_camera(model, camera)
    status = (log.summary or {}).get("status", "unfinished")
    return Source(model, handles, Recording.from_log(log.topics, str(path)), scenario.name,
                  status)


def load_source(path: str | os.PathLike[str], overrides: Sequence[str] = (),
                duration: float | None = None,
                progress: Callable[[float], None] | None = None,
                camera: str | None = None) -> Source:
    """A scenario (``.toml``: simulated for ``duration`` s) or a run log (anything else).

    ``camera``, if given, is checked against the model before any simulation.
    """
    if Path(path).suffix.lower() == ".toml":
        return simulate(path, overrides, duration, progress, camera)
    if overrides:
        raise RenderError("--set applies to a scenario file, not to a run log")
    return replay_log(path, camera)


@dataclass(frozen=True)
class VideoStats:
    """What :func:`render_video` wrote: frames, video duration (s), frame size, encoder."""

    path: Path
    frames: int
    duration_s: float
    width: int
    height: int
    codec: str


def render_video(source: Source, out: str | os.PathLike[str], options: VideoOptions,
                 progress: Callable[[int], None] | None = None) -> VideoStats:
    """Render ``source`` into an H.264 MP4 at ``out``; ``progress(frames_done)`` per frame.

    Rendering runs in the calling thread (it owns the GL context), encoding in another.
    """
    frames = render_frames(source.model, source.handles, source.recording, options)
    first = next(frames)  # camera and GL errors surface before the output file is created
    count = 0
    with VideoWriter(out, options.width, options.height, options.fps, options.crf) as writer:
        for frame in _chain(first, frames):
            writer.write(frame)
            count += 1
            if progress is not None:
                progress(count)
    return VideoStats(Path(out), count, count / options.fps, options.width, options.height,
                      h264_encoder())


def _chain(first: np.ndarray, rest: Iterator[np.ndarray]) -> Iterator[np.ndarray]:
    yield first
    yield from rest
