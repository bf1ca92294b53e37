"""Outer loop: backstepping position control (eq. 6-10) and thrust/attitude commands (eq. 16-19).

All functions are elementwise: each argument is one axis's value as a Python float (a single
run) or a numpy array (several axes or runs at once), see :mod:`.elementwise`. Frames:
positions, velocities and accelerations in the world frame (z up), m, m/s, m/s^2.
"""

from __future__ import annotations

import math

from quad_vtol.control.elementwise import Value, ops


def tracking_errors(position: Value, velocity: Value, position_d: Value, velocity_d: Value,
                    k1: Value) -> tuple[Value, Value]:
    """Eq. 6-7: xi_1 = p - p_d (m) and xi_2 = d(xi_1)/dt + k1 xi_1 (m/s)."""
    xi1 = position - position_d
    xi2 = (velocity - velocity_d) + k1 * xi1
    return xi1, xi2


def virtual_control(velocity: Value, acceleration_d: Value, xi1: Value, xi2: Value,
                    k1: Value, k2: Value, drag_per_mass: Value, gravity_up: Value) -> Value:
    """Eq. 10 on one axis: U = (K/m) v + g e_z + a_d - (k1 + k2) xi_2 + (k1^2 - 1) xi_1.

    U = R e_z T/m (m/s^2) is the acceleration the thrust must produce (eq. 16-17).
    ``gravity_up`` is this axis's component of g e_z: g on z, 0 on x and y (eq. 5).
    """
    return (drag_per_mass * velocity + gravity_up + acceleration_d
            - (k1 + k2) * xi2 + (k1 * k1 - 1.0) * xi1)


def lyapunov_rate(xi1: Value, xi2: Value, k1: Value, k2: Value) -> Value:
    """Eq. 15: dV_2/dt = -k1 xi_1^2 - k2 xi_2^2 under eq. 10 (per axis, m^2/s)."""
    return -k1 * xi1 * xi1 - k2 * xi2 * xi2


def lyapunov(xi1: Value, xi2: Value) -> Value:
    """Eq. 11 + 13: V_2 = xi_1^2 / 2 + xi_2^2 / 2 (per axis)."""
    return 0.5 * (xi1 * xi1 + xi2 * xi2)


def thrust_and_attitude(ux: Value, uy: Value, uz: Value, psi_d: Value, mass: Value
                        ) -> tuple[Value, Value, Value]:
    """Eq. 17-19 for any desired yaw (PAPER_NOTES erratum 1).

    From eq. 16, (U_x s psi - U_y c psi) = s phi T/m and (U_x c psi + U_y s psi) = c phi s theta
    T/m, so

        T       = m |U|                                        (eq. 17, N)
        phi_d   = arcsin((U_x s psi_d - U_y c psi_d) / |U|)    (eq. 18 corrected, rad)
        theta_d = atan2(U_x c psi_d + U_y s psi_d, U_z)        (eq. 19, rad)

    With psi_d = 0 this is phi_d = -arcsin(U_y/|U|), theta_d = atan2(U_x, U_z); the printed
    eq. 18 has R_13 (the x channel) where R_23 belongs.

    (U_x, U_y, U_z) = (ux, uy, uz), m/s^2.
    """
    xp = ops(ux)
    norm = xp.sqrt(ux * ux + uy * uy + uz * uz)
    s, c = xp.sin(psi_d), xp.cos(psi_d)
    ratio = (ux * s - uy * c) / xp.clip(norm, 1e-12, math.inf)
    phi_d = xp.arcsin(xp.clip(ratio, -1.0, 1.0))  # |ratio| <= 1 up to rounding
    theta_d = xp.arctan2(ux * c + uy * s, uz)
    return mass * norm, phi_d, theta_d


def altitude_thrust(u_z: Value, phi: Value, theta: Value, mass: Value) -> Value:
    """Thrust that gives vertical acceleration U_z at the current attitude (R_33 = c phi c theta,
    eq. 16), for the altitude-only loop of Case 1 (PAPER_NOTES 10), N."""
    xp = ops(phi)
    return mass * u_z / (xp.cos(phi) * xp.cos(theta))
