"""Outer loop: backstepping position control (eq. 6-10) and thrust/attitude commands (eq. 16-19).

All functions act on the three axes at once (arrays whose last axis is x, y, z) and broadcast
over leading batch dimensions. Frames: positions, velocities and accelerations in the world
frame (z up), m, m/s, m/s^2.
"""

from __future__ import annotations

import numpy as np

E_Z = np.array([0.0, 0.0, 1.0])


def tracking_errors(position: np.ndarray, velocity: np.ndarray, position_d: np.ndarray,
                    velocity_d: np.ndarray, k1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 6-7: xi_1 = p - p_d (m) and xi_2 = d(xi_1)/dt + k1 xi_1 (m/s)."""
    xi1 = position - position_d
    xi2 = (velocity - velocity_d) + k1 * xi1
    return xi1, xi2


def virtual_control(velocity: np.ndarray, acceleration_d: np.ndarray, xi1: np.ndarray,
                    xi2: np.ndarray, k1: np.ndarray, k2: np.ndarray,
                    drag_per_mass: np.ndarray, gravity: float) -> np.ndarray:
    """Eq. 10 on each axis: U = (K/m) v + g e_z + a_d - (k1 + k2) xi_2 + (k1^2 - 1) xi_1.

    U = R e_z T/m (m/s^2) is the acceleration the thrust must produce (eq. 16-17); the
    gravity term appears on z only (eq. 5).
    """
    return (drag_per_mass * velocity + gravity * E_Z + acceleration_d
            - (k1 + k2) * xi2 + (k1 * k1 - 1.0) * xi1)


def lyapunov_rate(xi1: np.ndarray, xi2: np.ndarray, k1: np.ndarray, k2: np.ndarray
                  ) -> np.ndarray:
    """Eq. 15: dV_2/dt = -k1 xi_1^2 - k2 xi_2^2 under eq. 10 (per axis, m^2/s)."""
    return -k1 * xi1 * xi1 - k2 * xi2 * xi2


def lyapunov(xi1: np.ndarray, xi2: np.ndarray) -> np.ndarray:
    """Eq. 11 + 13: V_2 = xi_1^2 / 2 + xi_2^2 / 2 (per axis)."""
    return 0.5 * (xi1 * xi1 + xi2 * xi2)


def thrust_and_attitude(u: np.ndarray, psi_d: np.ndarray | float, mass: float
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 17-19 for any desired yaw (PAPER_NOTES erratum 1).

    From eq. 16, (U_x s psi - U_y c psi) = s phi T/m and (U_x c psi + U_y s psi) = c phi s theta
    T/m, so

        T       = m |U|                                        (eq. 17, N)
        phi_d   = arcsin((U_x s psi_d - U_y c psi_d) / |U|)    (eq. 18 corrected, rad)
        theta_d = atan2(U_x c psi_d + U_y s psi_d, U_z)        (eq. 19, rad)

    With psi_d = 0 this is phi_d = -arcsin(U_y/|U|), theta_d = atan2(U_x, U_z); the printed
    eq. 18 has R_13 (the x channel) where R_23 belongs.
    """
    ux, uy, uz = u[..., 0], u[..., 1], u[..., 2]
    norm = np.sqrt(ux * ux + uy * uy + uz * uz)
    s, c = np.sin(psi_d), np.cos(psi_d)
    ratio = (ux * s - uy * c) / np.maximum(norm, 1e-12)
    phi_d = np.arcsin(np.minimum(np.maximum(ratio, -1.0), 1.0))  # |ratio| <= 1 up to rounding
    theta_d = np.arctan2(ux * c + uy * s, uz)
    return mass * norm, phi_d, theta_d


def altitude_thrust(u_z: np.ndarray | float, phi: np.ndarray | float,
                    theta: np.ndarray | float, mass: float) -> np.ndarray | float:
    """Thrust that gives vertical acceleration U_z at the current attitude (R_33 = c phi c theta,
    eq. 16), for the altitude-only loop of Case 1 (PAPER_NOTES 10), N."""
    return mass * u_z / (np.cos(phi) * np.cos(theta))
