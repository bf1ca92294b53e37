"""Lee's geometric controller (control/se3.py) in the z-up / FLU frames, by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quad_vtol.control import frames
from quad_vtol.control.se3 import Se3Controller, Se3State, attitude_errors, moment
from quad_vtol.control.signals import Observation, ReferenceSample
from quad_vtol.scenario.params import ControllerParams
from quad_vtol.vehicle.kinematics import rotation_matrix

MASS, INERTIA, G = 1.5, (0.075, 0.075, 0.13), 9.81


def make(**keys: object) -> Se3Controller:
    return Se3Controller.from_params(
        ControllerParams(kind="se3", **keys), mass=MASS, inertia=INERTIA,
        translational_drag=(0.01, 0.01, 0.01), angular_damping=(0.004, 0.004, 0.012),
        gravity=G)


def at(euler=(0.0, 0.0, 0.0), position=(0.0, 0.0, 1.0), rates=(0.0, 0.0, 0.0),
       psi=0.0, accel=(0.0, 0.0, 0.0)) -> tuple[Observation, ReferenceSample]:
    obs = Observation(position=position, velocity=(0.0, 0.0, 0.0), euler=euler,
                      euler_rate=rates)
    ref = ReferenceSample(position=position, velocity=(0.0, 0.0, 0.0), acceleration=accel,
                          psi=psi)
    return obs, ref


def mat(euler) -> frames.Mat:
    return frames.euler_matrix(*euler)


def test_euler_matrix_is_the_kinematics_one():
    rng = np.random.default_rng(2)
    for _ in range(20):
        e = rng.uniform(-1.2, 1.2, 3)
        assert np.array(mat(e.tolist())) == pytest.approx(rotation_matrix(e), abs=1e-15)
        assert frames.matrix_euler(mat(e.tolist())) == pytest.approx(tuple(e), abs=1e-12)


@pytest.mark.parametrize("a", [0.3, -1.0, 2.5])
def test_attitude_error_of_a_known_pair_by_hand(a):
    """R = R_d Rx(a): R_d^T R - R^T R_d = Rx(a) - Rx(a)^T = 2 sin a hat(e1), so
    e_R = (sin a, 0, 0) in the body frame, whatever R_d (here yawed 0.7, pitched 0.2)."""
    rot_d = rotation_matrix(np.array([0.0, 0.2, 0.7]))
    rx = rotation_matrix(np.array([a, 0.0, 0.0]))
    rot = rot_d @ rx
    as_tuple = tuple(tuple(row) for row in rot.tolist())
    e_r, e_w = attitude_errors(as_tuple, tuple(tuple(r) for r in rot_d.tolist()),
                               (0.1, 0.2, 0.3))
    assert e_r == pytest.approx((math.sin(a), 0.0, 0.0), abs=1e-14)
    assert e_w == (0.1, 0.2, 0.3)                      # Omega_d = 0


def test_attitude_error_vanishes_when_r_equals_r_d():
    rng = np.random.default_rng(4)
    for _ in range(20):
        r = mat(rng.uniform(-3, 3, 3).tolist())
        e_r, _ = attitude_errors(r, r, (0.0, 0.0, 0.0))
        assert e_r == (0.0, 0.0, 0.0)


def test_hover_is_an_exact_equilibrium():
    ctrl = make()
    obs, ref = at()
    out, state = ctrl.step(0.0, ctrl.initial_state(obs, ref), obs, ref)
    assert out.thrust == MASS * G
    assert out.torque == (0.0, 0.0, 0.0)
    assert state == Se3State()
    assert out.attitude_d == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("theta", [0.1, 0.4, -0.6])
def test_tilted_hover_thrust_is_mg_over_cos(theta):
    """Hovering tilted by theta while the reference accelerates at g tan(theta) along x:
    F_d = m g (tan theta, 0, 1) lies along the body z axis, so f = |F_d| = m g / cos theta,
    R_d = R (no attitude error, no torque)."""
    ctrl = make()
    obs, ref = at(euler=(0.0, theta, 0.0), accel=(G * math.tan(theta), 0.0, 0.0))
    out, _ = ctrl.step(0.0, Se3State(), obs, ref)
    assert out.thrust == pytest.approx(MASS * G / math.cos(theta), rel=1e-13)
    assert out.torque == pytest.approx((0.0, 0.0, 0.0), abs=1e-13)
    assert out.attitude_d == pytest.approx((0.0, theta, 0.0), abs=1e-13)


def test_thrust_is_the_projection_on_the_body_axis():
    """On the reference but tilted: F_d = m g e3, f = F_d . R e3 = m g c phi c theta, and
    the moment turns the body back (negative e_R times k_R)."""
    ctrl = make()
    phi, theta = 0.3, -0.2
    obs, ref = at(euler=(phi, theta, 0.0))
    out, _ = ctrl.step(0.0, Se3State(), obs, ref)
    assert out.thrust == pytest.approx(MASS * G * math.cos(phi) * math.cos(theta), rel=1e-13)
    assert out.torque[0] < 0.0 and out.torque[1] > 0.0
    assert out.internals["eR_x"] > 0.0


def test_large_angle_recovery_without_flipping():
    """Lee's attitude error function Psi = 1/2 tr(I - R_d^T R) is non-increasing under the
    moment law from rest at 2.6 rad of roll (J Omega' = M - Omega x J Omega, R' = R hat
    Omega): the error only shrinks, so the body never flips through inversion."""
    ctrl = make()
    j = np.array(INERTIA)
    rot, w = rotation_matrix(np.array([2.6, 0.0, 0.0])), np.zeros(3)
    rot_d = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    h = 1e-4
    psi_prev = math.inf
    for _ in range(30000):
        as_tuple = tuple(tuple(r) for r in rot.tolist())
        e_r, e_w = attitude_errors(as_tuple, rot_d, tuple(w.tolist()))
        m = np.array(moment(e_r, e_w, tuple(w.tolist()), ctrl.gains.kr, ctrl.gains.komega,
                            INERTIA))
        w = w + h * (m - np.cross(w, j * w)) / j
        wx, wy, wz = w
        hat = np.array([[0.0, -wz, wy], [wz, 0.0, -wx], [-wy, wx, 0.0]])
        rot = rot @ (np.eye(3) + hat * h + hat @ hat * h * h / 2)
        u, _, vt = np.linalg.svd(rot)
        rot = u @ vt
        psi = 0.5 * (3.0 - np.trace(rot))
        assert psi <= psi_prev + 1e-9
        psi_prev = psi
    assert psi_prev < 1e-6


def test_batched_equals_floats_bit_for_bit_and_take():
    rng = np.random.default_rng(9)
    n = 5
    members = [Se3Controller.from_params(
        ControllerParams(kind="se3", kx=float(rng.uniform(5, 20)),
                         kr=tuple(rng.uniform(2, 12, 3).tolist())),
        mass=float(rng.uniform(1.2, 1.8)), inertia=(0.075, 0.075, 0.13),
        translational_drag=(0.01, 0.01, 0.01), angular_damping=(0.004, 0.004, 0.012),
        gravity=9.81) for _ in range(n)]
    stacked = Se3Controller.stacked(members)
    fields = {name: rng.normal(scale=s, size=(3, n)) for name, s in
              (("position", 1.0), ("velocity", 1.0), ("euler", 0.4), ("euler_rate", 0.5))}
    obs = Observation(**fields)
    ref = ReferenceSample(position=(0.1, -0.2, 1.0), velocity=(0.0, 0.0, 0.1),
                          acceleration=(0.1, 0.0, 0.0), psi=0.2)
    out, _ = stacked.step(1.0, stacked.initial_state(obs, ref), obs, ref)
    for i, member in enumerate(members):
        single = Observation(**{k: tuple(v[:, i].tolist()) for k, v in fields.items()})
        out_i, _ = member.step(1.0, member.initial_state(single, ref), single, ref)
        assert all(isinstance(v, float) for v in out_i.wrench)
        assert [float(w[i]) for w in out.wrench] == list(out_i.wrench)
        assert [float(a[i]) for a in out.attitude_d] == list(out_i.attitude_d)
        assert {k: float(v[i]) for k, v in out.internals.items()} == out_i.internals
    keep = np.array([0, 3])
    sub = stacked.take(keep)
    assert sub.gains.kr[:, 1].tolist() == list(members[3].gains.kr)
    assert sub.model.mass.tolist() == [members[0].model.mass, members[3].model.mass]
