"""One frame: the vehicle posed from a recorded row, the decorations (reference, flown path,
thrust and wind arrows, overlay) added to MuJoCo's scene, rendered offscreen, read back.

Frames: world z up; body FLU at the centre of mass; quaternions (w, x, y, z).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Sequence

import mujoco
import numpy as np

from quad_vtol.vehicle.model import Handles

from .gl import FIXES, RenderError, _first_line, gl_backend, make_gl_context
from .options import SPLIT, VideoOptions
from .recording import TIME_TOL_S, FramePlan, Recording, _held_rows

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
