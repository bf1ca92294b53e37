"""Smooth trajectories with analytic feed-forward: circle, lemniscate, minimum snap, user code.

Each is a callable t (s) -> :class:`ReferenceSample` in the world frame (m, m/s, m/s^2,
rad), anchored at an origin (the vehicle's start position), like the references of
:mod:`quad_vtol.sim.references`. Velocity and acceleration are the exact time derivatives of
the position (the controllers' feed-forward), so the vehicle is never asked for a velocity
step. Yaw facing the direction of travel is unwrapped (continuous, it may leave [-pi, pi]):
the controllers wrap the yaw error.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quad_vtol.control.signals import ReferenceSample, axes
from quad_vtol.errors import ScenarioError
from quad_vtol.scenario.params import MAX_MAGNITUDE
from quad_vtol.scenario.user_code import load_object

Vec3 = tuple[float, float, float]

#: Polynomial degree of each minimum-snap segment: the Euler-Lagrange equation of the snap
#: cost, d^8 p / dt^8 = 0, makes every optimal segment a 7th-order polynomial.
SNAP_DEGREE = 7
_POWERS = np.arange(SNAP_DEGREE + 1)


# ----------------------------------------------------------------------------- time scaling
def smoothstep(tau: float) -> tuple[float, float, float, float]:
    """The quintic smoothstep and its antiderivative, at tau in [0, 1] (clamped).

    sigma(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 rises from 0 to 1 with sigma' = sigma'' = 0 at
    both ends.

    Returns:
        (integral_0^tau sigma, sigma, sigma', sigma''), the derivatives with respect to tau.
    """
    u = min(max(tau, 0.0), 1.0)
    return (u**4 * (2.5 - 3.0 * u + u * u), u**3 * (10.0 - 15.0 * u + 6.0 * u * u),
            30.0 * u * u * (1.0 - u) ** 2, 60.0 * u * (1.0 - 3.0 * u + 2.0 * u * u))


@dataclass(frozen=True)
class RampedAngle:
    """theta(t): an angle advancing at ``rate`` rad/s after a smooth start.

    Over the ramp 0 <= t <= T the angular speed is rate * sigma(t / T) (:func:`smoothstep`),
    so theta' = theta'' = theta''' = 0 at t = 0 and every derivative up to the third is
    continuous at T; after it theta = rate T / 2 + rate (t - T). Before 0 it rests at 0;
    with T = 0 it runs at full speed from t = 0 (a velocity step).

    Attributes:
        rate: final angular speed, rad/s (signed: negative runs backwards).
        ramp_time: T, s (0: full speed from t = 0, a velocity step).
    """

    rate: float
    ramp_time: float

    def __call__(self, t: float) -> tuple[float, float, float]:
        """(theta rad, theta' rad/s, theta'' rad/s^2) at time t (s)."""
        if t < 0.0:
            return 0.0, 0.0, 0.0
        T, w = self.ramp_time, self.rate
        if t >= T:
            return w * (0.5 * T + (t - T)), w, 0.0
        integral, sigma, dsigma, _ = smoothstep(t / T)
        return w * T * integral, w * sigma, w * dsigma / T


# ----------------------------------------------------------------------------- closed paths
@dataclass(frozen=True)
class Circle:
    """p(t) = origin + (c_x + R cos theta, c_y + R sin theta, h), theta = theta_0 + theta(t).

    Attributes:
        origin: the start position (world, m).
        center: (c_x, c_y), the centre relative to the start, m.
        radius: R, m.
        height: h, the plane's height above the start, m.
        angle: theta(t) (:class:`RampedAngle`): speed R |rate| after the ramp.
        phase: theta_0, rad (the angle of the start seen from the centre).
        yaw: "fixed" (psi_d = psi) or "tangent" (psi_d = theta +- pi / 2, along the travel).
        psi: the fixed yaw, rad.
    """

    origin: Vec3
    center: tuple[float, float]
    radius: float
    height: float
    angle: RampedAngle
    phase: float = 0.0
    yaw: str = "fixed"
    psi: float = 0.0

    def __call__(self, t: float) -> ReferenceSample:
        theta, w, dw = self.angle(t)
        c, s = math.cos(self.phase + theta), math.sin(self.phase + theta)
        r = self.radius
        x0, y0, z0 = self.origin
        position = (x0 + self.center[0] + r * c, y0 + self.center[1] + r * s, z0 + self.height)
        velocity = (-r * s * w, r * c * w, 0.0)
        acceleration = (-r * (c * w * w + s * dw), r * (c * dw - s * w * w), 0.0)
        psi = self.psi
        if self.yaw == "tangent":
            psi = self.phase + theta + math.copysign(0.5 * math.pi, self.angle.rate)
        return ReferenceSample(position, velocity, acceleration, psi)


@dataclass(frozen=True)
class Lemniscate:
    """Gerono's lemniscate (figure-8): p(t) = origin + (c_x + a sin theta, c_y + b sin 2 theta, h).

    theta(t) (:class:`RampedAngle`) starts at 0, the crossing point (the centre), heading
    along (a, 2 b) (ccw) or its opposite (cw); one lap takes 2 pi / |rate| after the ramp.
    b = a / 2 is Gerono's own curve; other b stretch it along y.

    Attributes:
        origin: the start position (world, m).
        center: (c_x, c_y), the crossing point relative to the start, m.
        size: (a, b), the half-extents along x and y, m.
        height: h, the plane's height above the start, m.
        angle: theta(t).
        yaw: "fixed" (psi_d = psi) or "tangent" (psi_d along the travel, continuous).
        psi: the fixed yaw, rad.
    """

    origin: Vec3
    center: tuple[float, float]
    size: tuple[float, float]
    height: float
    angle: RampedAngle
    yaw: str = "fixed"
    psi: float = 0.0

    def __call__(self, t: float) -> ReferenceSample:
        theta, w, dw = self.angle(t)
        a, b = self.size
        s1, c1, s2, c2 = math.sin(theta), math.cos(theta), math.sin(2 * theta), math.cos(2 * theta)
        x0, y0, z0 = self.origin
        position = (x0 + self.center[0] + a * s1, y0 + self.center[1] + b * s2, z0 + self.height)
        velocity = (a * c1 * w, 2 * b * c2 * w, 0.0)
        acceleration = (a * (c1 * dw - s1 * w * w), 2 * b * (c2 * dw - 2 * s2 * w * w), 0.0)
        psi = self.psi
        if self.yaw == "tangent":
            psi = lemniscate_heading(theta, a, b) + (0.0 if self.angle.rate > 0 else math.pi)
        return ReferenceSample(position, velocity, acceleration, psi)


def lemniscate_heading(theta: float, a: float, b: float) -> float:
    """The direction of the tangent (a cos theta, 2 b cos 2 theta) of Gerono's lemniscate,
    rad, continuous in theta (and 2 pi periodic: the two lobes turn -3 pi / 2 and +3 pi / 2).

    Where cos theta >= 0 the tangent points to +x and atan2 is continuous; elsewhere it is
    measured from -x (``-pi + atan2(-y, -x)``): the two agree where cos theta = 0 (there the
    tangent is (0, -2 b), heading -pi / 2), so no branch cut is ever crossed.

    Args:
        theta: the curve's parameter, rad.
        a, b: the half-extents along x and y, m.
    """
    tx, ty = a * math.cos(theta), 2.0 * b * math.cos(2.0 * theta)
    return math.atan2(ty, tx) if tx >= 0.0 else -math.pi + math.atan2(-ty, -tx)


# ----------------------------------------------------------------------------- minimum snap
def _derivative_row(order: int, s: float) -> np.ndarray:
    """d^order/ds^order of (1, s, ..., s^7) at s: the row that picks that derivative of a
    segment from its coefficients, shape (8,)."""
    k = np.arange(SNAP_DEGREE + 1)
    factor = np.array([math.perm(int(i), order) for i in k], dtype=float)  # k! / (k - n)!
    powers = np.where(k >= order, float(s) ** np.maximum(k - order, 0), 0.0)
    return factor * powers


def minimum_snap_coefficients(times: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Per-segment coefficients of the minimum-snap path through ``points`` at ``times``.

    Minimising the integral of |d^4 p / dt^4|^2 through fixed waypoints (Mellinger & Kumar,
    "Minimum snap trajectory generation and control for quadrotors", ICRA 2011, eq. 4 with
    k_r = 4; Richter, Bry & Roy, "Polynomial trajectory planning for aggressive quadrotor
    flight in dense indoor environments", ISRR 2013 / Springer 2016, Sec. 3: the
    unconstrained QP in closed form) gives 7th-order segments (Euler-Lagrange: p^(8) = 0)
    whose derivatives 1..6 are continuous at the interior waypoints (the free end-point
    conditions of the calculus of variations). With the start and end at rest (velocity,
    acceleration and jerk 0) that is a square linear system of 8 M equations for M segments:
    2 M positions, 3 + 3 end conditions, 6 (M - 1) continuity conditions, solved here with
    numpy for every axis at once. Each segment i is a polynomial in s = (t - t_i) / T_i in
    [0, 1] (T_i = t_i+1 - t_i), which keeps the system well conditioned.

    Args:
        times: waypoint times t_0 < ... < t_M, s, shape (M + 1,).
        points: the waypoints, shape (M + 1, naxes) (x, y, z m and psi rad).

    Returns:
        coefficients c[i, axis, k] of s^k, shape (M, naxes, 8).
    """
    durations = np.diff(times)
    m, n = len(durations), SNAP_DEGREE + 1
    matrix, rhs = np.zeros((n * m, n * m)), np.zeros((n * m, points.shape[1]))
    row = 0

    def put(segment: int, values: np.ndarray) -> None:
        matrix[row, segment * n:(segment + 1) * n] += values

    for i in range(m):  # positions at both ends of each segment
        for s, point in ((0.0, points[i]), (1.0, points[i + 1])):
            put(i, _derivative_row(0, s))
            rhs[row] = point
            row += 1
    for order in (1, 2, 3):  # at rest at the start and the end (scaled by T^order)
        put(0, _derivative_row(order, 0.0))
        row += 1
        put(m - 1, _derivative_row(order, 1.0))
        row += 1
    for i in range(1, m):  # derivatives 1..6 continuous at interior waypoint i
        ratio = durations[i - 1] / durations[i]
        for order in range(1, 2 * 4 - 1):                   # 1..6: 2 k_r - 2 for snap
            put(i - 1, _derivative_row(order, 1.0))
            put(i, -ratio**order * _derivative_row(order, 0.0))
            row += 1
    solution = np.linalg.solve(matrix, rhs)                     # (8 M, naxes)
    return solution.reshape(m, n, -1).transpose(0, 2, 1)


@dataclass(frozen=True, eq=False)
class MinimumSnap:
    """The minimum-snap path through waypoints (x, y, z, psi) at their times, at rest at both
    ends (:func:`minimum_snap_coefficients`); before the first time it holds the first
    waypoint and after the last the last (both at rest, so position to jerk stay continuous).

    Attributes:
        origin: the start position (world, m); the waypoints are relative to it.
        times: t_0 < ... < t_M, s.
        coefficients: c[i, axis, k], shape (M, 4, 8), of the polynomial in s = (t - t_i) / T_i.
    """

    origin: Vec3
    times: tuple[float, ...]
    coefficients: np.ndarray
    #: the coefficients of position, velocity and acceleration (per s^order) in s, shape
    #: (M, 3, 4, 8): one product with (1, s, ..., s^7) per call (``derivative`` checks it)
    feedforward: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        m = len(self.times) - 1
        k = np.arange(SNAP_DEGREE + 1)
        spans = np.diff(np.asarray(self.times, dtype=float))
        table = np.zeros((m, 3, self.coefficients.shape[1], SNAP_DEGREE + 1))
        for order in range(3):
            factor = np.array([math.perm(int(j), order) for j in k[order:]], dtype=float)
            table[:, order, :, :len(k) - order] = (self.coefficients[:, :, order:] * factor
                                                   / spans[:, None, None] ** order)
        object.__setattr__(self, "feedforward", table)

    @classmethod
    def through(cls, origin: Vec3, times: tuple[float, ...],
                rows: tuple[tuple[float, float, float, float], ...]) -> MinimumSnap:
        """The path through ``rows`` (x, y, z m relative to the start, psi rad) at ``times``
        (s, increasing)."""
        coefficients = minimum_snap_coefficients(np.asarray(times, dtype=float),
                                                 np.asarray(rows, dtype=float))
        return cls(origin, tuple(float(t) for t in times), coefficients)

    def derivative(self, t: float, order: int) -> np.ndarray:
        """d^order/dt^order of (x, y, z, psi) at t (s): m/s^order and rad/s^order, shape (4,);
        order 0 is relative to the origin."""
        if order > 0 and not self.times[0] <= t <= self.times[-1]:
            return np.zeros(4)                      # held at rest outside [t_0, t_M]
        i = min(max(bisect.bisect_right(self.times, t) - 1, 0), len(self.times) - 2)
        span = self.times[i + 1] - self.times[i]
        s = min(max((t - self.times[i]) / span, 0.0), 1.0)
        return self.coefficients[i] @ _derivative_row(order, s) / span**order

    def __call__(self, t: float) -> ReferenceSample:
        times = self.times
        i = min(max(bisect.bisect_right(times, t) - 1, 0), len(times) - 2)
        s = min(max((t - times[i]) / (times[i + 1] - times[i]), 0.0), 1.0)
        rows = (self.feedforward[i] @ s ** _POWERS).tolist()
        p, v, a = rows if times[0] <= t <= times[-1] else (rows[0], [0.0] * 4, [0.0] * 4)
        position = tuple(o + d for o, d in zip(self.origin, p[:3], strict=True))
        return ReferenceSample(position, tuple(v[:3]), tuple(a[:3]), p[3])


# ----------------------------------------------------------------------------- user code
@dataclass(frozen=True)
class UserReference:
    """A user function f(t) -> (position (3), velocity (3), acceleration (3), psi): m relative
    to the start, m/s, m/s^2 (world frame), rad; t in s from the start of the run.

    Attributes:
        origin: the start position (world, m).
        function: f.
        path: where f came from (``reference.path``), for the messages.
    """

    origin: Vec3
    function: Callable[[float], Any]
    path: str

    @classmethod
    def load(cls, origin: Vec3, path: str) -> UserReference:
        """The function at ``path`` ("file.py:function" or "package.module:function"), tried
        once at t = 0; ScenarioError naming reference.path (one line) if it cannot be loaded,
        is not callable, raises or returns something else than the four values."""
        function = load_object(path, "reference.path", "function")
        if not callable(function):
            raise ScenarioError("", "reference.path", f"{path}: {type(function).__name__} is "
                                                      "not callable, expected f(t)")
        reference = cls(origin, function, path)
        reference(0.0)
        return reference

    def __call__(self, t: float) -> ReferenceSample:
        try:
            position, velocity, acceleration, psi = self.function(t)
            p, v, a = axes(position), axes(velocity), axes(acceleration)
            psi = float(psi)
        except (Exception, SystemExit) as exc:   # a user's sys.exit too
            raise ScenarioError("", "reference.path", f"{self.path}: f({t:g}) must return "
                                "(position (3), velocity (3), acceleration (3), psi): "
                                f"{type(exc).__name__}: {exc}") from None
        if not all(abs(x) <= MAX_MAGNITUDE for x in (*p, *v, *a, psi)):   # NaN fails too
            raise ScenarioError("", "reference.path", f"{self.path}: f({t:g}) returned a "
                                f"value that is not finite within +-{MAX_MAGNITUDE:g} (as "
                                "every scenario number)")
        position = tuple(o + d for o, d in zip(self.origin, p, strict=True))
        return ReferenceSample(position, v, a, psi)
