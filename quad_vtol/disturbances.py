"""External disturbances: each is a callable t -> (force_world (N), torque_body (N m)).

They reach MuJoCo only through ``xfrc_applied`` (written by the runner, which rotates the
body-frame torque into the world frame). A new disturbance is one small class with
``__call__(t) -> (force, torque)`` added to :func:`make_disturbances`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quad_vtol.params import DisturbanceParams

_ZERO = np.zeros(3)


@dataclass(frozen=True)
class PaperTorque:
    """Table I: d(t) = 0.05 sin(20 t) + 0.05 cos(10 t) + 0.02 N m on each body axis, times
    ``scale`` per axis (roll, pitch, yaw)."""

    scale: np.ndarray

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        d = 0.05 * math.sin(20.0 * t) + 0.05 * math.cos(10.0 * t) + 0.02
        return _ZERO, d * self.scale


@dataclass(frozen=True)
class SquareGusts:
    """Case 2's wind 'square signals': force F (world, N) during [t_i, t_i + duration)."""

    force: np.ndarray
    times: tuple[float, ...]
    duration: float

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        for start in self.times:
            if start <= t < start + self.duration:
                return self.force, _ZERO
        return _ZERO, _ZERO


@dataclass(frozen=True)
class ConstantWind:
    """A steady world-frame force, N."""

    force: np.ndarray

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return self.force, _ZERO


@dataclass(frozen=True)
class Combined:
    """Sum of several disturbances."""

    parts: tuple

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        if len(self.parts) == 1:
            return self.parts[0](t)
        force, torque = _ZERO, _ZERO
        for part in self.parts:
            f, tau = part(t)
            force, torque = force + f, torque + tau
        return force, torque


def make_disturbances(params: DisturbanceParams) -> Combined:
    """The scenario's disturbances as one callable."""
    parts: list = []
    if params.torque.kind == "paper":
        parts.append(PaperTorque(np.asarray(params.torque.scale, dtype=float)))
    wind = params.wind
    wind_force = wind.scale * np.asarray(wind.force, dtype=float)
    if wind.kind == "gusts":
        parts.append(SquareGusts(wind_force, tuple(wind.gust_times), wind.gust_duration))
    elif wind.kind == "constant":
        parts.append(ConstantWind(wind_force))
    return Combined(tuple(parts))
