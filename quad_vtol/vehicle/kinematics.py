"""Attitude conversions: unit quaternions (w, x, y, z), ZYX Euler angles, body rates.

R = Rz(psi) Ry(theta) Rx(phi) maps body (FLU) to world (z up); its third column is eq. 16's
(c phi s theta c psi + s phi s psi, c phi s theta s psi - s phi c psi, c phi c theta).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from quad_vtol.control.elementwise import Value, ops


def quat_to_euler(w: Value, x: Value, y: Value, z: Value) -> tuple[Value, Value, Value]:
    """(phi, theta, psi) in rad from a unit quaternion (w, x, y, z), body -> world.

    Elementwise: floats, or arrays of several quaternions' components."""
    xp = ops(w)
    phi = xp.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = xp.arcsin(xp.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    psi = xp.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return phi, theta, psi


def euler_to_quat(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of R = Rz(psi) Ry(theta) Rx(phi), angles in rad."""
    hr, hp, hy = 0.5 * phi, 0.5 * theta, 0.5 * psi
    cr, sr, cp, sp, cy, sy = (math.cos(hr), math.sin(hr), math.cos(hp), math.sin(hp),
                              math.cos(hy), math.sin(hy))
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def euler_rates(phi: Value, theta: Value, p: Value, q: Value, r: Value
                ) -> tuple[Value, Value, Value]:
    """(phi', theta', psi') in rad/s from body rates (p, q, r) in rad/s at roll phi and
    pitch theta (ZYX kinematics). Elementwise, like :func:`quat_to_euler`."""
    xp = ops(phi)
    sphi, cphi = xp.sin(phi), xp.cos(phi)
    ctheta = xp.cos(theta)
    a = q * sphi + r * cphi
    return p + a * xp.tan(theta), q * cphi - r * sphi, a / ctheta


def body_rates(phi: float, theta: float, dphi: float, dtheta: float, dpsi: float
               ) -> tuple[float, float, float]:
    """Inverse of :func:`euler_rates`: (p, q, r) in rad/s from the Euler rates (rad/s)."""
    sphi, cphi = math.sin(phi), math.cos(phi)
    stheta, ctheta = math.sin(theta), math.cos(theta)
    return (dphi - dpsi * stheta, dtheta * cphi + dpsi * sphi * ctheta,
            -dtheta * sphi + dpsi * cphi * ctheta)


def rotation_matrix(euler: np.ndarray) -> np.ndarray:
    """R = Rz(psi) Ry(theta) Rx(phi), body -> world."""
    phi, theta, psi = (float(a) for a in euler)
    cf, sf, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                              math.cos(psi), math.sin(psi))
    return np.array([
        [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
        [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
        [-st, ct * sf, ct * cf],
    ])


def tilt(phi: Value, theta: Value) -> Value:
    """Angle between body z and world z, rad: arccos(c phi c theta). Elementwise."""
    xp = ops(phi)
    return xp.arccos(xp.clip(xp.cos(phi) * xp.cos(theta), -1.0, 1.0))


def rotate(quat_wxyz: Sequence[Value], v: Sequence[Value]) -> tuple[Value, Value, Value]:
    """v rotated by the unit quaternion (w, x, y, z): body -> world for the body's attitude.
    Elementwise (arithmetic only).

    v' = v + 2 w (u x v) + 2 u x (u x v) with u = (x, y, z).
    """
    w, x, y, z = quat_wxyz
    vx, vy, vz = v
    cx, cy, cz = y * vz - z * vy, z * vx - x * vz, x * vy - y * vx          # u x v
    ddx, ddy, ddz = y * cz - z * cy, z * cx - x * cz, x * cy - y * cx      # u x (u x v)
    return (vx + 2.0 * (w * cx + ddx), vy + 2.0 * (w * cy + ddy), vz + 2.0 * (w * cz + ddz))
