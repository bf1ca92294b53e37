"""What flows between the plant, the reference and a controller, for one run or a batch.

Every value is per axis: a tuple of three Python floats in a single run, or a numpy array
of shape ``(3, n)`` for a batch of n runs (the member axis is always the last one). The laws
of :mod:`quad_vtol.control` are elementwise, so they take either.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from quad_vtol.control.elementwise import Value

#: Three per-axis values, (x, y, z) or (phi, theta, psi): a tuple of floats in a single run,
#: or a (3, n) array (a row per axis, a column per member) in a batch of n runs.
Axes = tuple[Value, Value, Value] | np.ndarray


def axes(values: object) -> tuple[float, float, float]:
    """Three per-axis Python floats from any length-3 sequence or array."""
    x, y, z = np.asarray(values, dtype=float).tolist()
    return x, y, z


class Observation(NamedTuple):
    """What the controller sees (world frame, ZYX Euler angles).

    position: m; velocity: m/s; euler: (phi, theta, psi), rad; euler_rate: d(euler)/dt, rad/s.
    """

    position: Axes
    velocity: Axes
    euler: Axes
    euler_rate: Axes


class ReferenceSample(NamedTuple):
    """Desired motion at one instant, world frame: m, m/s, m/s^2, rad (shared by a batch).

    ``attitude`` is set only by attitude references (Case 1): then the position loop runs
    on z alone and (phi_d, theta_d, psi_d) come from here.
    """

    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    acceleration: tuple[float, float, float]
    psi: float
    attitude: tuple[float, float, float] | None = None


class ControlOutput(NamedTuple):
    """One control period's command, common to every controller, and its named internals.

    wrench: (T, tau_1, tau_2, tau_3), the input of the eq. 4 mixer (N, N m, body frame);
    attitude_d: the desired angles the attitude loop tracks, rad; internals: the
    controller's own values for the log, by name (floats, or (n,) arrays in a batch).
    """

    wrench: tuple[Value, Value, Value, Value]
    attitude_d: Axes
    internals: Mapping[str, Value]

    @property
    def thrust(self) -> Value:
        """Collective thrust T, N."""
        return self.wrench[0]

    @property
    def torque(self) -> tuple[Value, Value, Value]:
        """(tau_1, tau_2, tau_3), body frame, N m."""
        return self.wrench[1], self.wrench[2], self.wrench[3]


def reference_axes(ref_axes: tuple[float, float, float], like: Axes) -> Axes:
    """A reference's per-axis floats in the layout of ``like``: the tuple itself for a
    single run, a (3, 1) array (broadcast over the members) for a batch."""
    if isinstance(like, np.ndarray):
        return np.array(ref_axes, dtype=float).reshape(3, 1)
    return ref_axes
