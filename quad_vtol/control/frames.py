"""Rotations for the baseline controllers, elementwise on floats or arrays.

Frames: world z up, body FLU (x forward, y left, z up, thrust along +body z). A rotation
matrix is a tuple of three rows of three values, ``R[i][j]``, each a Python float (one run)
or an (n,) array (a batch, one entry per member), so the laws that use them give the same
bits on either (:mod:`quad_vtol.control.elementwise`). Only elementwise arithmetic and
:func:`~quad_vtol.control.elementwise.ops` functions are used.

R = Rz(psi) Ry(theta) Rx(phi) maps body to world, as in
:mod:`quad_vtol.vehicle.kinematics`; its columns are the body axes (b1, b2, b3) in world
coordinates.
"""

from __future__ import annotations

from quad_vtol.control.elementwise import Value, ops

Vec = tuple[Value, Value, Value]
Mat = tuple[Vec, Vec, Vec]


def euler_matrix(phi: Value, theta: Value, psi: Value) -> Mat:
    """R = Rz(psi) Ry(theta) Rx(phi), body -> world, from ZYX Euler angles (rad)."""
    xp = ops(phi)
    cf, sf, ct, st = xp.cos(phi), xp.sin(phi), xp.cos(theta), xp.sin(theta)
    cp, sp = xp.cos(psi), xp.sin(psi)
    return ((cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf),
            (sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf),
            (-st, ct * sf, ct * cf))


def matrix_euler(rot: Mat) -> Vec:
    """ZYX Euler angles (phi, theta, psi) in rad of a rotation matrix (inverse of
    :func:`euler_matrix` for |theta| < pi/2)."""
    xp = ops(rot[2][2])
    return (xp.arctan2(rot[2][1], rot[2][2]), xp.arcsin(xp.clip(-rot[2][0], -1.0, 1.0)),
            xp.arctan2(rot[1][0], rot[0][0]))


def body_rates(phi: Value, theta: Value, dphi: Value, dtheta: Value, dpsi: Value) -> Vec:
    """Body rates (p, q, r) in rad/s (FLU) from ZYX Euler rates (rad/s) at roll phi and pitch
    theta: the elementwise twin of :func:`quad_vtol.vehicle.kinematics.body_rates`."""
    xp = ops(phi)
    sphi, cphi = xp.sin(phi), xp.cos(phi)
    stheta, ctheta = xp.sin(theta), xp.cos(theta)
    return (dphi - dpsi * stheta, dtheta * cphi + dpsi * sphi * ctheta,
            -dtheta * sphi + dpsi * cphi * ctheta)


def column(rot: Mat, j: int) -> Vec:
    """Column j of ``rot`` (for R body -> world: body axis j in world coordinates)."""
    return rot[0][j], rot[1][j], rot[2][j]


def dot(a: Vec, b: Vec) -> Value:
    """a . b."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vec, b: Vec) -> Vec:
    """a x b."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def scale(a: Vec, k: Value) -> Vec:
    """k a."""
    return a[0] * k, a[1] * k, a[2] * k


def normalized(a: Vec) -> Vec:
    """a / |a| (a must not be zero)."""
    norm = ops(a[0]).sqrt(dot(a, a))
    return a[0] / norm, a[1] / norm, a[2] / norm


def transpose_times(a: Mat, b: Mat) -> Mat:
    """A^T B."""
    return tuple(tuple(a[0][i] * b[0][j] + a[1][i] * b[1][j] + a[2][i] * b[2][j]
                       for j in range(3)) for i in range(3))  # type: ignore[return-value]


def vee_antisymmetric(m: Mat) -> Vec:
    """vee(M - M^T) for any 3x3 M: (m32 - m23, m13 - m31, m21 - m12), the inverse of the hat
    map applied to the antisymmetric part times two."""
    return m[2][1] - m[1][2], m[0][2] - m[2][0], m[1][0] - m[0][1]


def attitude_from_thrust_axis(b3: Vec, psi: Value) -> Mat:
    """The desired rotation R_d = [b1d, b2d, b3d] (body -> world) whose body z is the unit
    vector ``b3`` and whose heading is ``psi`` (rad).

    Lee, Leok & McClamroch (2010), sec. III: b1c = (cos psi, sin psi, 0),
    b2d = b3d x b1c / |b3d x b1c|, b1d = b2d x b3d. Defined unless b3 is horizontal along
    b1c. b2d is normal to b1c, so R_d's ZYX yaw is psi only when b3 tilts normal to b1c
    (PX4's ``ControlMath::bodyzToAttitude`` builds b1d from y_C = (-sin psi, cos psi, 0)
    instead, which keeps the ZYX yaw psi exactly); the tilt is b3's either way.
    """
    xp = ops(b3[0])
    b1c = (xp.cos(psi), xp.sin(psi), 0.0 * b3[2])
    b2 = normalized(cross(b3, b1c))
    b1 = cross(b2, b3)
    return ((b1[0], b2[0], b3[0]), (b1[1], b2[1], b3[1]), (b1[2], b2[2], b3[2]))
