"""Attitude conversions: unit quaternions (w, x, y, z), ZYX Euler angles, body rates.

R = Rz(psi) Ry(theta) Rx(phi) maps body (FLU) to world (z up); its third column is eq. 16's
(c phi s theta c psi + s phi s psi, c phi s theta s psi - s phi c psi, c phi c theta).
"""

from __future__ import annotations

import math

import numpy as np


def quat_wxyz_to_euler(q: np.ndarray) -> np.ndarray:
    """(phi, theta, psi) in rad from a unit quaternion (w, x, y, z), body -> world."""
    w, x, y, z = (float(v) for v in q)
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.array([phi, theta, psi])


def euler_to_quat_wxyz(euler: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of R = Rz(psi) Ry(theta) Rx(phi)."""
    hr, hp, hy = (0.5 * float(a) for a in euler)
    cr, sr, cp, sp, cy, sy = (math.cos(hr), math.sin(hr), math.cos(hp), math.sin(hp),
                              math.cos(hy), math.sin(hy))
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


def body_rates_to_euler_rates(euler: np.ndarray, omega_body: np.ndarray) -> np.ndarray:
    """(phi', theta', psi') in rad/s from body rates (p, q, r) in rad/s (ZYX kinematics)."""
    phi, theta = float(euler[0]), float(euler[1])
    p, q, r = (float(v) for v in omega_body)
    sphi, cphi = math.sin(phi), math.cos(phi)
    ctheta = math.cos(theta)
    a = q * sphi + r * cphi
    return np.array([p + a * math.tan(theta), q * cphi - r * sphi, a / ctheta])


def euler_rates_to_body_rates(euler: np.ndarray, euler_rate: np.ndarray) -> np.ndarray:
    """Inverse of :func:`body_rates_to_euler_rates`: (p, q, r) in rad/s."""
    phi, theta = float(euler[0]), float(euler[1])
    dphi, dtheta, dpsi = (float(v) for v in euler_rate)
    sphi, cphi = math.sin(phi), math.cos(phi)
    stheta, ctheta = math.sin(theta), math.cos(theta)
    return np.array([dphi - dpsi * stheta, dtheta * cphi + dpsi * sphi * ctheta,
                     -dtheta * sphi + dpsi * cphi * ctheta])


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


def tilt(euler: np.ndarray) -> float:
    """Angle between body z and world z, rad: arccos(c phi c theta)."""
    return math.acos(max(-1.0, min(1.0, math.cos(euler[0]) * math.cos(euler[1]))))
