"""The attitude kinematics of vehicle/kinematics.py against MuJoCo's own functions and the
rotation's defining relations: R = Rz(psi) Ry(theta) Rx(phi) (ZYX, body -> world), its
quaternion, the Euler angles back from it, v rotated by it, and the Euler-rate map
R^T dR/dt = [omega]x with omega the body rates."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from quad_vtol.vehicle.kinematics import (
    body_rates,
    euler_rates,
    euler_to_quat,
    quat_to_euler,
    rotate,
    rotation_matrix,
    tilt,
)

RNG = np.random.default_rng(11)
#: Random ZYX angles away from the pitch singularity: (phi, theta, psi), rad.
ANGLES = np.column_stack([RNG.uniform(-3.1, 3.1, 200), RNG.uniform(-1.5, 1.5, 200),
                          RNG.uniform(-3.1, 3.1, 200)])


def _hat(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("euler", ANGLES[:40].tolist())
def test_rotation_matrix_is_rz_ry_rx(euler):
    phi, theta, psi = euler
    expected = _rz(psi) @ _ry(theta) @ _rx(phi)
    np.testing.assert_allclose(rotation_matrix(np.array(euler)), expected, atol=1e-15)


def test_quaternion_is_mujocos_and_gives_the_same_matrix():
    """euler_to_quat equals mju_euler2Quat of the extrinsic X, Y, Z sequence (= intrinsic
    z, y', x'': Rz Ry Rx), and mju_quat2Mat of it is rotation_matrix."""
    for euler in ANGLES:
        q = np.array(euler_to_quat(*euler))
        ours = np.zeros(4)
        mujoco.mju_euler2Quat(ours, euler, "XYZ")
        np.testing.assert_allclose(q, ours, atol=1e-15)
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, q)
        np.testing.assert_allclose(mat.reshape(3, 3), rotation_matrix(euler), atol=2e-15)
        assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-15)


def test_euler_angles_come_back_from_the_quaternion():
    """quat_to_euler inverts euler_to_quat for |theta| < pi/2 (and -q is the same attitude);
    on arrays it gives every column's floats' bits."""
    qs = np.array([euler_to_quat(*e) for e in ANGLES])
    back = np.array([quat_to_euler(*q) for q in qs])
    np.testing.assert_allclose(back, ANGLES, atol=1e-12)
    np.testing.assert_allclose(np.array([quat_to_euler(*-q) for q in qs]), ANGLES, atol=1e-12)
    arrays = np.array(quat_to_euler(*qs.T)).T
    assert np.array_equal(arrays, back)


def test_rotate_is_mujocos_and_the_matrix_product():
    for euler in ANGLES[:60]:
        q = euler_to_quat(*euler)
        v = RNG.normal(size=3)
        out = np.zeros(3)
        mujoco.mju_rotVecQuat(out, v, np.array(q))
        np.testing.assert_allclose(rotate(q, v), out, atol=1e-14)
        np.testing.assert_allclose(rotate(q, v), rotation_matrix(euler) @ v, atol=1e-14)


def test_body_rates_are_r_transpose_r_dot_and_euler_rates_invert_them():
    """For euler(t) = e + t e', R(t)^T R'(t) = [omega]x at t = 0 (central difference,
    dt = 1e-6: error ~ dt^2); body_rates gives that omega, euler_rates maps it back."""
    dt = 1e-6
    for euler in ANGLES[:60]:
        rate = RNG.normal(size=3)
        r_dot = (rotation_matrix(euler + dt * rate) - rotation_matrix(euler - dt * rate)) / (
            2 * dt)
        omega_hat = rotation_matrix(euler).T @ r_dot
        omega = np.array(body_rates(euler[0], euler[1], *rate))
        np.testing.assert_allclose(_hat(omega), omega_hat, atol=1e-8)
        back = euler_rates(euler[0], euler[1], *omega)
        np.testing.assert_allclose(back, rate, rtol=1e-10, atol=1e-10)


def test_tilt_is_the_angle_of_body_z_from_world_z():
    for euler in ANGLES[:40]:
        z_body = rotation_matrix(euler)[:, 2]
        assert tilt(euler[0], euler[1]) == pytest.approx(
            math.acos(min(1.0, z_body[2])), abs=1e-7)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_pitch_at_90_degrees_from_a_slightly_long_quaternion_is_finite(sign):
    """An integrator's quaternion is unit only to rounding. At theta = +-90 deg,
    (w, 0, +-y, 0) with w = y = sqrt(1/2) (1 + 1e-15) has 2 (w y - z x) = +-(1 + 2e-15): the
    arcsin argument is clipped to [-1, 1], giving +-pi/2, not NaN."""
    c = math.sqrt(0.5) * (1.0 + 1e-15)
    assert 2.0 * c * c > 1.0                         # the premise: the argument is past 1
    _, theta, _ = quat_to_euler(c, 0.0, sign * c, 0.0)
    assert theta == pytest.approx(sign * math.pi / 2, abs=1e-12)
