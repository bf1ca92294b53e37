"""Desired trajectories (world frame, m, m/s, m/s^2, rad), all relative to an origin.

The origin is the vehicle's start position, so Table III's (0, 0, 0) at t = 0 is where the
vehicle stands. Each reference is a callable t -> ReferenceSample. The smooth ones (circle,
lemniscate, minimum snap) and user functions live in :mod:`quad_vtol.sim.trajectories`.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from quad_vtol.control.controller import Axes, ReferenceSample, axes
from quad_vtol.scenario.params import ReferenceParams
from quad_vtol.sim.trajectories import Circle, Lemniscate, MinimumSnap, RampedAngle, UserReference

_ZERO = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class VtolProfile:
    """Table III: z_d = v t up to h, hold h for T_h, descend at v, then hold the ground.

    The numbers come from the scenario (``[reference]``, whose defaults are Table III's).
    With v = 0.1 m/s, h = 1 m, T_h = 10 s: climb 0 < t <= 10, hover 10 < t <= 20, land
    20 < t <= 30 (z_d = 3 - 0.1 t) and z_d = 0 after 30 s. x_d = y_d = 0, psi_d = 0.
    The corners make z_d'' a Dirac impulse, which is dropped (z_d'' = 0 everywhere).
    """

    origin: Axes
    climb_rate: float
    height: float
    hover_duration: float
    psi: float

    def __call__(self, t: float) -> ReferenceSample:
        t_climb = self.height / self.climb_rate
        t_descend = t_climb + self.hover_duration
        t_ground = t_descend + t_climb
        if t <= t_climb:
            z, vz = self.climb_rate * t, self.climb_rate
        elif t <= t_descend:
            z, vz = self.height, 0.0
        elif t <= t_ground:
            z, vz = self.height - self.climb_rate * (t - t_descend), -self.climb_rate
        else:
            z, vz = 0.0, 0.0
        x0, y0, z0 = self.origin
        return ReferenceSample(position=(x0, y0, z0 + max(z, 0.0)), velocity=(0.0, 0.0, vz),
                               acceleration=_ZERO, psi=self.psi)


@dataclass(frozen=True)
class Hover:
    """Hold a point (relative to the origin) at yaw psi."""

    origin: Axes
    position: Axes
    psi: float = 0.0

    def __call__(self, t: float) -> ReferenceSample:
        position = tuple(o + p for o, p in zip(self.origin, self.position, strict=True))
        return ReferenceSample(position=position, velocity=_ZERO, acceleration=_ZERO,
                               psi=self.psi)


@dataclass(frozen=True)
class Waypoints:
    """Piecewise waypoints (x, y, z, psi) in time: held (step) or ramped (linear)."""

    origin: Axes
    times: tuple[float, ...]
    rows: tuple[tuple[float, float, float, float], ...]
    interpolation: str = "step"

    def __call__(self, t: float) -> ReferenceSample:
        i = bisect.bisect_right(self.times, t) - 1
        i = min(max(i, 0), len(self.times) - 1)
        row, rate = self.rows[i], (0.0, 0.0, 0.0, 0.0)
        if self.interpolation == "linear" and i + 1 < len(self.times):
            span = self.times[i + 1] - self.times[i]
            rate = tuple((b - a) / span for a, b in zip(row, self.rows[i + 1], strict=True))
            row = tuple(a + v * (t - self.times[i]) for a, v in zip(row, rate, strict=True))
        position = tuple(o + p for o, p in zip(self.origin, row[:3], strict=True))
        return ReferenceSample(position=position, velocity=rate[:3], acceleration=_ZERO,
                               psi=row[3])


@dataclass(frozen=True)
class AttitudeHold:
    """Case 1: constant desired attitude (phi, theta, psi) while holding the start altitude."""

    origin: Axes
    attitude: Axes

    def __call__(self, t: float) -> ReferenceSample:
        return ReferenceSample(position=self.origin, velocity=_ZERO, acceleration=_ZERO,
                               psi=self.attitude[2], attitude=self.attitude)


Reference = (VtolProfile | Hover | Waypoints | AttitudeHold | Circle | Lemniscate | MinimumSnap
             | UserReference)

#: Lap time of a lemniscate given no reference.period, s; speed of a circle given neither
#: reference.speed nor reference.period, m/s.
LEMNISCATE_PERIOD = 10.0
CIRCLE_SPEED = 1.0


def make_reference(params: ReferenceParams, origin: np.ndarray) -> Reference:
    """The reference named by ``params.kind``, anchored at ``origin``.

    Args:
        params: the scenario's [reference] table.
        origin: the vehicle's start position (world, m), shape (3,).

    Returns:
        A callable t (s) -> ReferenceSample.

    Raises:
        ScenarioError: for a python reference that cannot be loaded or fails at t = 0.
    """
    origin = axes(origin)
    if params.kind == "vtol":
        return VtolProfile(origin, float(params.climb_rate), float(params.hover_height),
                           float(params.hover_duration), float(params.psi))
    if params.kind == "hover":
        return Hover(origin, axes(params.position), float(params.psi))
    rows = tuple(tuple(row) for row in np.asarray(params.waypoints, dtype=float).tolist())
    if params.kind == "waypoints":
        return Waypoints(origin, tuple(float(t) for t in params.times), rows,
                         params.interpolation)
    if params.kind == "polynomial":
        return MinimumSnap.through(origin, params.times, rows)
    if params.kind == "circle":
        return _circle(params, origin)
    if params.kind == "lemniscate":
        period = LEMNISCATE_PERIOD if params.period is None else params.period
        center = (0.0, 0.0) if params.center is None else params.center
        return Lemniscate(origin, center, params.size, params.height,
                          _angle(params, 2 * math.pi / period), params.yaw, params.psi)
    if params.kind == "python":
        return UserReference.load(origin, params.path)
    return AttitudeHold(origin, axes(params.attitude))


def _angle(params: ReferenceParams, rate: float) -> RampedAngle:
    """theta(t) at ``rate`` rad/s (|rate|; the sign from reference.direction) after the ramp."""
    return RampedAngle(rate if params.direction == "ccw" else -rate, params.ramp_time)


def _circle(params: ReferenceParams, origin: tuple[float, float, float]) -> Circle:
    """The circle of ``params``: its centre (default: (-radius, 0), through the start) and the
    angle of its start, the circle's point nearest the vehicle's start."""
    radius = params.radius
    center = (-radius, 0.0) if params.center is None else params.center
    speed = CIRCLE_SPEED if params.speed is None else params.speed
    rate = speed / radius if params.period is None else 2 * math.pi / params.period
    phase = math.atan2(-center[1], -center[0])
    return Circle(origin, center, radius, params.height, _angle(params, rate), phase,
                  params.yaw, params.psi)
