"""The parts of the vehicle that must never touch the ground: a ground strike.

The landing gear (legs and feet) is made to stand on the ground; the rest of the airframe is
not. A run has struck the ground when any of these parts reaches below the ground plane
z = 0 (the scene's floor, world frame):

- each rotor disc ``rotor1`` .. ``rotor4`` (a cylinder: the propeller's swept disc; visual
  only in MuJoCo, so nothing else would stop it passing through the floor);
- each arm ``arm1`` .. ``arm4`` (a capsule from the hull to a rotor; visual only too);
- the hull's collision box ``hull_collision`` (with contacts on, MuJoCo's floor holds it at
  the plane: a hull resting on the ground, a crash).

The lowest point of a part, in closed form from the body's attitude (no sampling). With r3 the
third row of the body -> world rotation R (the world-z components of the body axes) and the
body frame's origin at height z:

- a cylinder of centre c, unit axis a, radius rho and half height eta (body frame): its points
  are c + s a + u, |s| <= eta, u perpendicular to a, |u| <= rho, at height
  z + r3.c + s (r3.a) + r3.u. The minimum over s is -eta |r3.a|; over u it is -rho times the
  length of r3's part perpendicular to a, sqrt(|r3|^2 - (r3.a)^2) = sqrt(1 - (r3.a)^2)
  (a row of a rotation matrix has unit length). So the lowest height is
  ``z + r3.c - rho sqrt(1 - n^2) - eta |n|`` with n = r3.a.
- a capsule of end points p0, p1 and radius r: ``z + min(r3.p0, r3.p1) - r`` (a segment's
  lowest point is an end, and the sphere swept along it reaches r lower);
- a box of centre c, unit axes g_i and half sizes h_i: ``z + r3.c - sum_i h_i |r3.g_i|``
  (each axis at the end that points down).

Elementwise: ``z`` and r3 are floats for one run or (m,) arrays for a batch's members, with the
same bits either way (arithmetic, abs and sqrt only, in one order).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from quad_vtol.control.elementwise import Value, ops
from quad_vtol.errors import ModelError

if TYPE_CHECKING:   # the loop's screen needs no MuJoCo (tests/unit/test_layers.py)
    import mujoco

Vec3 = tuple[float, float, float]

#: The rotor discs', arms' and hull collision box's geoms (quad_vtol.vehicle.model builds
#: them for every preset).
DISCS = ("rotor1", "rotor2", "rotor3", "rotor4")
ARMS = ("arm1", "arm2", "arm3", "arm4")
HULL = "hull_collision"


@dataclass(frozen=True)
class Disc:
    """A cylinder in the body frame (FLU, m): centre, unit axis, radius and half height."""

    name: str
    centre: Vec3
    axis: Vec3
    radius: float
    half_height: float


@dataclass(frozen=True)
class Capsule:
    """A capsule in the body frame (FLU, m): its segment's end points and its radius."""

    name: str
    ends: tuple[Vec3, Vec3]
    radius: float


@dataclass(frozen=True)
class Box:
    """A box in the body frame (FLU, m): centre, unit axes (rows) and half sizes."""

    name: str
    centre: Vec3
    axes: tuple[Vec3, Vec3, Vec3]
    half: Vec3


@dataclass(frozen=True)
class Airframe:
    """The parts of one vehicle that strike the ground, from its compiled MJCF.

    Attributes:
        discs: the rotor discs.
        arms: the arms.
        hull: the hull's collision box.
        reach: m; no point of any part is farther than this from the body frame's origin, so
            a body origin higher than ``reach`` above the ground cannot have struck it.
    """

    discs: tuple[Disc, ...]
    arms: tuple[Capsule, ...]
    hull: Box

    @cached_property
    def reach(self) -> float:
        """A bound on every part's distance from the body origin, m (triangle inequality)."""
        disc = max(math.hypot(*d.centre) + d.radius + d.half_height for d in self.discs)
        arm = max(max(math.hypot(*e) for e in a.ends) + a.radius for a in self.arms)
        return max(disc, arm, math.hypot(*self.hull.centre) + math.hypot(*self.hull.half))

    @classmethod
    def of(cls, model: mujoco.MjModel) -> Airframe:
        """The parts named :data:`DISCS`, :data:`ARMS` and :data:`HULL` of a compiled model
        (their geoms' poses in the frame of the vehicle's body, which each must belong to)."""
        import mujoco

        from quad_vtol.vehicle.model import BODY

        body = model.body(BODY).id

        def geom(name: str, kind: mujoco.mjtGeom, what: str
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            try:
                g = model.geom(name)
            except KeyError:
                raise ModelError(f"the MJCF has no geom named '{name}' ({what}, a part the "
                                 "ground-strike check needs)") from None
            if g.type[0] != kind:
                raise ModelError(f"geom '{name}' is not a {kind.name[7:].lower()} ({what})")
            if g.bodyid[0] != body:
                raise ModelError(f"geom '{name}' ({what}) is not on body '{BODY}'")
            rot = np.empty(9)
            mujoco.mju_quat2Mat(rot, g.quat)
            return np.array(g.pos, dtype=float), rot.reshape(3, 3), np.array(g.size)

        discs = []
        for name in DISCS:
            centre, rot, size = geom(name, mujoco.mjtGeom.mjGEOM_CYLINDER, "a rotor disc")
            discs.append(Disc(name, _vec(centre), _vec(rot[:, 2]), float(size[0]),
                              float(size[1])))
        arms = []
        for name in ARMS:
            centre, rot, size = geom(name, mujoco.mjtGeom.mjGEOM_CAPSULE, "an arm")
            half = size[1] * rot[:, 2]          # the segment runs along the geom's z axis
            arms.append(Capsule(name, (_vec(centre - half), _vec(centre + half)),
                                float(size[0])))
        centre, rot, size = geom(HULL, mujoco.mjtGeom.mjGEOM_BOX, "the hull's collision box")
        hull = Box(HULL, _vec(centre), (_vec(rot[:, 0]), _vec(rot[:, 1]), _vec(rot[:, 2])),
                   _vec(size))
        return cls(tuple(discs), tuple(arms), hull)

    def lowest(self, z: Value, r3: Sequence[Value]) -> list[tuple[str, Value]]:
        """(part name, height of its lowest point, m) for every part, elementwise.

        Args:
            z: world height of the body frame's origin (the free joint's qpos z), m.
            r3: (R31, R32, R33), the third row of the body -> world rotation.
        """
        xp = ops(z)
        out: list[tuple[str, Value]] = []
        for d in self.discs:
            n = _dot(r3, d.axis)
            out.append((d.name, z + _dot(r3, d.centre)
                        - d.radius * xp.sqrt(xp.maximum(1.0 - n * n, 0.0))
                        - d.half_height * abs(n)))
        for a in self.arms:
            out.append((a.name, z + xp.minimum(_dot(r3, a.ends[0]), _dot(r3, a.ends[1]))
                        - a.radius))
        b = self.hull
        drop = (b.half[0] * abs(_dot(r3, b.axes[0])) + b.half[1] * abs(_dot(r3, b.axes[1]))
                + b.half[2] * abs(_dot(r3, b.axes[2])))
        out.append((b.name, z + _dot(r3, b.centre) - drop))
        return out

    def lowest_part(self, z: float, quat: Sequence[float]) -> tuple[str, float]:
        """(name, height m) of the part reaching lowest for one body pose: the body origin at
        height ``z`` (m) and attitude ``quat`` (w, x, y, z), floats."""
        return min(self.lowest(z, body_z_row(*quat)), key=lambda part: part[1])

    def struck(self, z: Value, quat: Sequence[Value]) -> Value:
        """Whether some part is below the ground (True/False, or a (m,) bool array).

        Args:
            z: world height of the body frame's origin, m.
            quat: the attitude (w, x, y, z), body -> world.

        Only members whose body origin is within :attr:`reach` of the ground are worked out,
        their rotation row included (the rest cannot have struck it: one comparison each);
        NaN heights count as not struck (the non-finite check names those)."""
        reach = self.reach
        if not isinstance(z, np.ndarray):
            return z < reach and self.lowest_part(z, quat)[1] < 0.0
        near = z < reach
        if not near.any():
            return near
        idx = np.nonzero(near)[0]
        r3 = body_z_row(*(c[idx] for c in quat))
        heights = self.lowest(z[idx], r3)
        low = heights[0][1]
        for _, h in heights[1:]:
            low = np.minimum(low, h)
        near[idx] = low < 0.0
        return near


def body_z_row(qw: Value, qx: Value, qy: Value, qz: Value) -> tuple[Value, Value, Value]:
    """(R31, R32, R33) of the unit quaternion (w, x, y, z) (body -> world), elementwise: the
    world-z components of the body's x, y and z axes."""
    return (2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy))


def _dot(r3: Sequence[Value], v: Vec3) -> Value:
    return r3[0] * v[0] + r3[1] * v[1] + r3[2] * v[2]


def _vec(a: np.ndarray) -> Vec3:
    return (float(a[0]), float(a[1]), float(a[2]))


__all__ = ["ARMS", "DISCS", "HULL", "Airframe", "Box", "Capsule", "Disc", "body_z_row"]
