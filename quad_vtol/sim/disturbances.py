"""External disturbances: each is a callable t -> (force_world (N), torque_body (N m)),
each a tuple of three floats.

They reach MuJoCo only through ``xfrc_applied`` (written by the runner, which rotates the
body-frame torque into the world frame). A new disturbance is one small class with
``__call__(t) -> (force, torque)`` added to :func:`make_disturbances`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace

import numpy as np

from quad_vtol.control.controller import Axes, axes
from quad_vtol.control.elementwise import stack_axes, take
from quad_vtol.scenario.params import DisturbanceParams

_ZERO = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class PaperTorque:
    """Table I: d(t) = 0.05 sin(20 t) + 0.05 cos(10 t) + 0.02 N m on each body axis, times
    ``scale`` per axis (roll, pitch, yaw)."""

    scale: Axes

    def __call__(self, t: float) -> tuple[Axes, Axes]:
        d = 0.05 * math.sin(20.0 * t) + 0.05 * math.cos(10.0 * t) + 0.02
        sx, sy, sz = self.scale
        return _ZERO, (d * sx, d * sy, d * sz)


@dataclass(frozen=True)
class SquareGusts:
    """Case 2's wind 'square signals': force F (world, N) during [t_i, t_i + duration)."""

    force: Axes
    times: tuple[float, ...]
    duration: float

    def __call__(self, t: float) -> tuple[Axes, Axes]:
        for start in self.times:
            if start <= t < start + self.duration:
                return self.force, _ZERO
        return _ZERO, _ZERO


@dataclass(frozen=True)
class ConstantWind:
    """A steady world-frame force, N."""

    force: Axes

    def __call__(self, t: float) -> tuple[Axes, Axes]:
        return self.force, _ZERO


@dataclass(frozen=True)
class Combined:
    """Sum of several disturbances."""

    parts: tuple

    def __call__(self, t: float) -> tuple[Axes, Axes]:
        if len(self.parts) == 1:
            return self.parts[0](t)
        fx = fy = fz = tx = ty = tz = 0.0
        for part in self.parts:
            (a, b, c), (d, e, f) = part(t)
            fx, fy, fz, tx, ty, tz = fx + a, fy + b, fz + c, tx + d, ty + e, tz + f
        return (fx, fy, fz), (tx, ty, tz)


def make_disturbances(params: DisturbanceParams) -> Combined:
    """The scenario's disturbances as one callable."""
    parts: list = []
    if params.torque.kind == "paper":
        parts.append(PaperTorque(axes(params.torque.scale)))
    wind = params.wind
    wind_force = tuple(wind.scale * f for f in axes(wind.force))
    if wind.kind == "gusts":
        parts.append(SquareGusts(wind_force, tuple(wind.gust_times), wind.gust_duration))
    elif wind.kind == "constant":
        parts.append(ConstantWind(wind_force))
    return Combined(tuple(parts))


def stack_disturbances(members: Sequence[Combined]) -> Combined | None:
    """One disturbance for a stack of runs: the members' parts with their per-axis numbers
    as arrays (one entry per member) where members differ. Every class's arithmetic is
    elementwise, so it gives each member exactly its own values. None where the members
    differ in anything else (the kinds of disturbance, gust times or durations). Fields
    annotated ``Axes`` are the per-axis numbers."""
    first = members[0]
    if any(len(m.parts) != len(first.parts) or any(type(a) is not type(b) for a, b in
                                                  zip(m.parts, first.parts, strict=True))
           for m in members):
        return None
    parts = []
    for k, part in enumerate(first.parts):
        values = {}
        for f in fields(part):
            column = [getattr(m.parts[k], f.name) for m in members]
            if all(v == column[0] for v in column):
                values[f.name] = column[0]
            elif f.type == "Axes":           # a per-axis value, stacked axis by axis
                values[f.name] = stack_axes(column)
            else:
                return None
        parts.append(replace(part, **values))
    return Combined(tuple(parts))


def take_disturbance(stacked: Combined, keep: np.ndarray) -> Combined:
    """The stacked disturbance restricted to the members ``keep``."""
    return Combined(tuple(replace(p, **{f.name: take(getattr(p, f.name), keep)
                                        for f in fields(p)}) for p in stacked.parts))
