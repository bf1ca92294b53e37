"""External disturbances: each is a callable t -> (force_world (N), torque_body (N m)),
each a tuple of three values.

They reach MuJoCo only through ``xfrc_applied`` (written by the plant, which rotates the
body-frame torque into the world frame). A new disturbance is one small frozen dataclass of
numbers with an elementwise ``__call__(t) -> (force, torque)``, added to
:func:`make_disturbances`. Elementwise: its fields are floats for one run, or arrays with the
member axis last for a batch (:func:`stack_disturbances`, through ``dataclasses.fields``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from quad_vtol.control.elementwise import ops
from quad_vtol.control.signals import Axes, axes
from quad_vtol.control.stacking import stack_fields
from quad_vtol.scenario.params import DisturbanceParams
from quad_vtol.vehicle.presets import torque_weight_scale, weight_scale

_ZERO = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class PaperTorque:
    """Table I: d(t) = 0.05 sin(20 t) + 0.05 cos(10 t) + 0.02 N m on each body axis, times
    ``scale`` per axis (roll, pitch, yaw)."""

    scale: Axes

    def __call__(self, t: float) -> tuple[Axes, Axes]:
        xp = ops(t)                          # math for a float t (the loop's), numpy for rows
        d = 0.05 * xp.sin(20.0 * t) + 0.05 * xp.cos(10.0 * t) + 0.02
        sx, sy, sz = self.scale
        return _ZERO, (d * sx, d * sy, d * sz)


@dataclass(frozen=True)
class SquareGusts:
    """Case 2's wind 'square signals': force F (world, N) during [t_i, t_i + duration)."""

    force: Axes
    times: tuple[float, ...]
    duration: float

    def __call__(self, t: float) -> tuple[Axes, Axes]:
        blowing = False
        for start in self.times:
            blowing = blowing | ((start <= t) & (t < start + self.duration))
        if blowing is False:                 # one run, calm: where(False, f, 0) = 0
            return _ZERO, _ZERO
        xp = ops(blowing)
        fx, fy, fz = self.force
        return (xp.where(blowing, fx, 0.0), xp.where(blowing, fy, 0.0),
                xp.where(blowing, fz, 0.0)), _ZERO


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


def make_disturbances(params: DisturbanceParams, vehicle: Any = None) -> Combined:
    """The scenario's force and torque disturbances as one callable (the air-velocity
    kinds are :mod:`quad_vtol.sim.wind`'s). With ``scale_to_weight`` the wind force is in
    units of the vehicle's weight m g and Table I's torque is scaled by its weight moment
    (:func:`quad_vtol.vehicle.presets.weight_scale`, ``torque_weight_scale``)."""
    parts: list = []
    if params.torque.kind == "paper":
        factor = torque_weight_scale(vehicle) if params.torque.scale_to_weight else 1.0
        parts.append(PaperTorque(tuple(factor * s for s in axes(params.torque.scale))))
    wind = params.wind
    factor = weight_scale(vehicle) if wind.scale_to_weight else 1.0
    wind_force = tuple(factor * wind.scale * f for f in axes(wind.force))
    if wind.kind == "gusts":
        parts.append(SquareGusts(wind_force, tuple(wind.gust_times), wind.gust_duration))
    elif wind.kind == "constant":
        parts.append(ConstantWind(wind_force))
    return Combined(tuple(parts))


def force_at(disturbance: Any, t: np.ndarray) -> np.ndarray:
    """The world force (N) of one run's ``disturbance`` at the times ``t`` (s, shape (n,)),
    as (n, 3): the scheduled force alone (gusts, a constant force), without the drag the
    MuJoCo plant adds to what it logs. Evaluated elementwise on the array, so each row holds
    the bits the loop applied at that time."""
    force, _ = disturbance(t)
    return np.stack([np.broadcast_to(np.asarray(f, dtype=float), t.shape) for f in force],
                    axis=1)


def batch_key(disturbance: Combined) -> tuple:
    """What members of one batch must share: the kinds of disturbance and their sizes (the
    number of gusts); every number may differ."""
    return tuple((type(p).__name__, len(getattr(p, "times", ()))) for p in disturbance.parts)


def stack_disturbances(members: Sequence[Combined]) -> Combined:
    """One disturbance for a batch: each part's fields stacked member by member
    (:func:`~quad_vtol.control.stacking.stack_fields`). The members must share
    :func:`batch_key`."""
    if len({batch_key(m) for m in members}) != 1:
        raise ValueError("the disturbances of one batch must share batch_key()")
    parts = zip(*(m.parts for m in members), strict=True)
    return Combined(tuple(stack_fields(list(column)) for column in parts))
