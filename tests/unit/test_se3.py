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


def test_the_transpose_undoes_the_rotation():
    """R orthonormal: R^T R = I (transpose_times), for attitudes whose matrices are not
    symmetric (a transpose that swapped its indices would give R R = I only for those)."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        rot = mat(rng.uniform(-1.2, 1.2, 3).tolist())
        np.testing.assert_allclose(frames.transpose_times(rot, rot), np.eye(3), atol=1e-15)
        assert not np.allclose(np.array(rot) @ np.array(rot), np.eye(3), atol=1e-3)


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
    assert out.internals["e_R_x"] > 0.0


def _rotation(phi: float, theta: float, psi: float) -> np.ndarray:
    """Rz(psi) Ry(theta) Rx(phi) from the elementary rotations, body -> world."""
    def rx(a): return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)],
                                [0, math.sin(a), math.cos(a)]])
    def ry(a): return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0],
                                [-math.sin(a), 0, math.cos(a)]])
    def rz(a): return np.array([[math.cos(a), -math.sin(a), 0],
                                [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    return rz(psi) @ ry(theta) @ rx(phi)


def _lee_by_hand(ctrl, obs, ref, attitude_d=None):
    """Lee, Leok & McClamroch (2010) eq. 11-16, z up with thrust along +b3 (module docstring),
    in numpy matrices: F_d = -k_x e_x - k_v e_v + m g e3 + m x_d''; f = F_d . R e3 (attitude
    reference: the vertical demand F_d,z / (R e3)_z at R_d from the reference angles); R_d =
    [b2d x b3d, b2d, b3d] with b3d = F_d/|F_d|, b2d = b3d x b1c/|.|, b1c = (c psi_d, s psi_d, 0);
    e_R = vee(R_d^T R - R^T R_d)/2; Omega from the Euler rates (ZYX); M = -k_R e_R -
    k_Omega Omega + Omega x J Omega."""
    g = ctrl.gains
    kx, kv, kr, kw = (np.array(v, dtype=float) for v in (g.kx, g.kv, g.kr, g.komega))
    phi, theta, psi = obs.euler
    rot = _rotation(phi, theta, psi)
    e_x = np.subtract(obs.position, ref.position)
    e_v = np.subtract(obs.velocity, ref.velocity)
    f_d = -kx * e_x - kv * e_v + MASS * G * np.array([0.0, 0.0, 1.0]) + MASS * np.array(
        ref.acceleration)
    if attitude_d is None:
        b3d = f_d / np.linalg.norm(f_d)
        b1c = np.array([math.cos(ref.psi), math.sin(ref.psi), 0.0])
        b2d = np.cross(b3d, b1c) / np.linalg.norm(np.cross(b3d, b1c))
        rot_d = np.column_stack([np.cross(b2d, b3d), b2d, b3d])
        thrust = f_d @ rot[:, 2]
    else:
        rot_d = _rotation(*attitude_d)
        thrust = f_d[2] / rot[2, 2]
    skew = rot_d.T @ rot - rot.T @ rot_d
    e_r = 0.5 * np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
    euler_rates = np.array(obs.euler_rate)
    to_body = np.array([[1.0, 0.0, -math.sin(theta)],
                        [0.0, math.cos(phi), math.sin(phi) * math.cos(theta)],
                        [0.0, -math.sin(phi), math.cos(phi) * math.cos(theta)]])
    omega = to_body @ euler_rates
    j = np.array(INERTIA)
    return thrust, -kr * e_r - kw * omega + np.cross(omega, j * omega)


@pytest.mark.parametrize("max_tilt", [0.3, 0.6])
def test_max_tilt_limits_the_desired_force_by_hand(max_tilt):
    """Level, 10 m behind the reference along x: F_d = -k_x e_x + m g e3 = (240, 0, m g) N
    (k_x = m 4^2 = 24) would tilt atan(240 / 14.7) = 1.51 rad. max_tilt scales the horizontal
    part to tan(max_tilt) m g, so R_d is pitched by exactly max_tilt towards +x (theta_d > 0: R_y e3
    = (sin theta, 0, cos theta)) and f = F_d . e3 = m g. 10 m above it instead: F_z = m g -
    240 < 0 is floored at 0.2 m g (limit_tilt's MIN_VERTICAL_ACCEL), and f is that floor."""
    ctrl = make(max_tilt=max_tilt)
    behind = Observation(position=(-10.0, 0.0, 1.0), velocity=(0.0, 0.0, 0.0),
                         euler=(0.0, 0.0, 0.0), euler_rate=(0.0, 0.0, 0.0))
    _, ref = at()
    out, _ = ctrl.step(0.0, Se3State(), behind, ref)
    assert out.thrust == pytest.approx(MASS * G, rel=1e-14)
    assert out.attitude_d == pytest.approx((0.0, max_tilt, 0.0), abs=1e-13)
    above = Observation(position=(0.0, 0.0, 11.0), velocity=(0.0, 0.0, 0.0),
                        euler=(0.0, 0.0, 0.0), euler_rate=(0.0, 0.0, 0.0))
    out, _ = ctrl.step(0.0, Se3State(), above, ref)
    assert out.thrust == pytest.approx(0.2 * MASS * G, rel=1e-14)
    unlimited, _ = make().step(0.0, Se3State(), above, ref)
    assert unlimited.thrust == pytest.approx(MASS * G - 240.0, rel=1e-14)   # the law unprotected


@pytest.mark.parametrize("seed", range(6))
def test_the_whole_law_off_the_reference_equals_lee_by_hand(seed):
    """Away from every equilibrium (position and velocity errors, a feed-forward
    acceleration, yawed reference, tilted and spinning about no principal axis, so that
    Omega x J Omega is not zero): thrust and moment are Lee's, computed independently."""
    rng = np.random.default_rng(seed)
    ctrl = make(kx=(4.0, 5.0, 6.0), kv=(2.0, 2.5, 3.0), kr=(0.8, 0.9, 0.5),
                komega=(0.1, 0.12, 0.08))
    obs = Observation(position=tuple(rng.uniform(-0.5, 0.5, 3)),
                      velocity=tuple(rng.uniform(-1.0, 1.0, 3)),
                      euler=tuple(rng.uniform(-0.6, 0.6, 3)),
                      euler_rate=tuple(rng.uniform(-3.0, 3.0, 3)))
    ref = ReferenceSample(position=tuple(rng.uniform(-0.5, 0.5, 3)),
                          velocity=tuple(rng.uniform(-0.5, 0.5, 3)),
                          acceleration=tuple(rng.uniform(-2.0, 2.0, 3)),
                          psi=float(rng.uniform(-3.0, 3.0)))
    out, _ = ctrl.step(0.0, Se3State(), obs, ref)
    thrust, torque = _lee_by_hand(ctrl, obs, ref)
    assert out.thrust == pytest.approx(thrust, rel=1e-12)
    np.testing.assert_allclose(out.torque, torque, rtol=1e-10, atol=1e-13)
    omega = np.array(frames.body_rates(*obs.euler[:2], *obs.euler_rate))
    assert np.linalg.norm(np.cross(omega, np.array(INERTIA) * omega)) > 1e-3   # it matters

    attitude = tuple(rng.uniform(-0.4, 0.4, 3))          # Case 1: an attitude reference
    out, _ = ctrl.step(0.0, Se3State(), obs, ref._replace(attitude=attitude))
    thrust, torque = _lee_by_hand(ctrl, obs, ref, attitude_d=attitude)
    assert out.thrust == pytest.approx(thrust, rel=1e-12)
    np.testing.assert_allclose(out.torque, torque, rtol=1e-10, atol=1e-13)


def test_large_angle_recovery_without_flipping():
    """From rest at 2.6 rad of roll (J Omega' = M - Omega x J Omega, R' = R hat Omega) the
    motion stays about x, where Lee's error function is Psi = 1/2 tr(I - R_d^T R) =
    1 - cos(phi) and e_R = sin(phi) e1, so V = 1/2 Omega.J Omega + k_R,x Psi has
    V' = omega (-k_R sin phi - k_Omega omega) + k_R sin phi omega = -k_Omega omega^2 <= 0:
    V never grows (whatever the damping), so Psi < V(0) / k_R,x = 1 - cos 2.6 < 2 and the
    body never passes through inversion (Psi = 2); it converges."""
    ctrl = make()
    j = np.array(INERTIA)
    rot, w = rotation_matrix(np.array([2.6, 0.0, 0.0])), np.zeros(3)
    rot_d = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    h = 1e-4
    energy_prev = math.inf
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
        energy = 0.5 * float(w @ (j * w)) + ctrl.gains.kr[0] * psi
        assert energy <= energy_prev + 1e-9 and psi < 2.0
        energy_prev = energy
    assert psi < 1e-6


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


#: docs/controllers.md: the linearised lateral loop at hover (x'' = g theta, I theta'' = tau_a,
#: rotors lagging tau_a' = (tau - tau_a) / T) with the default gains, and with the
#: pole-placement gains that were tried and measured (a position pair at 3.2 rad/s, zeta
#: 0.95, an attitude pair at 12.6 rad/s, zeta 0.7, the fifth pole at 9.6 rad/s).
LAG = 0.03
PLACED = {"kx": (6.1665, 6.1665, 15.0), "kv": (4.9880, 4.9880, 9.0),
          "kr": (8.5536, 8.5536, 2.1), "komega": (1.1346, 1.1346, 1.04)}


def _lateral_poles(ctrl: Se3Controller, lag: float) -> np.ndarray:
    """Closed-loop poles of the pitch / x channel, with the controller linearised by central
    differences of its own step() at hover (tau_y as a function of x, v_x, theta, q)."""
    def torque(x=0.0, vx=0.0, theta=0.0, q=0.0):
        obs = Observation(position=(x, 0.0, 1.0), velocity=(vx, 0.0, 0.0),
                          euler=(0.0, theta, 0.0), euler_rate=(0.0, q, 0.0))
        ref = ReferenceSample(position=(0.0, 0.0, 1.0), velocity=(0.0, 0.0, 0.0),
                              acceleration=(0.0, 0.0, 0.0), psi=0.0)
        return ctrl.step(0.0, Se3State(), obs, ref)[0].torque[1]
    eps = 1e-6
    k = {name: (torque(**{name: eps}) - torque(**{name: -eps})) / (2 * eps)
         for name in ("x", "vx", "theta", "q")}
    # x = theta g / s^2; (T s + 1) I s^2 theta = k_theta theta + k_q s theta + k_x x + k_vx s x
    # times s^2 / theta: I T s^5 + I s^4 - k_q s^3 - k_theta s^2 - g k_vx s - g k_x = 0
    i_y = INERTIA[1]
    return np.roots([i_y * lag, i_y, -k["q"], -k["theta"], -G * k["vx"], -G * k["x"]])


def _modes(poles: np.ndarray) -> list[tuple[float, float]]:
    """(|s|, zeta) of each pole (pairs once), slowest first."""
    return sorted((float(abs(p)), float(-p.real / abs(p))) for p in poles if p.imag >= 0.0)


@pytest.mark.parametrize(("lag", "expected"), [
    (0.0, [(2.59, 1.0), (8.00, 0.293), (24.7, 1.0)]),
    (LAG, [(2.59, 1.0), (8.22, 0.333), (28.0, 0.452)])])
def test_the_default_lateral_loop_has_the_documented_poles(lag, expected):
    """docs/controllers.md's coupled poles of the default x/y gains (designed one loop at a
    time), on ideal and on 30 ms rotors, from the code's own linearisation: the 4x
    separation leaves a zeta 0.29 pair at 8 rad/s."""
    for (omega, zeta), (want_omega, want_zeta) in zip(_modes(_lateral_poles(make(), lag)),
                                                      expected, strict=True):
        assert omega == pytest.approx(want_omega, rel=5e-3)
        assert zeta == pytest.approx(want_zeta, rel=5e-3)


def test_the_tried_pole_placement_gains_place_their_poles():
    """The gains docs/controllers.md reports trying: with the 30 ms lag their poles are the
    designed pairs and the fifth where the lag puts it (1/T - 2 (zeta_1 omega_1 +
    zeta_2 omega_2) = 9.6 rad/s), to their 5 figures' rounding."""
    modes = _modes(_lateral_poles(make(**PLACED), LAG))
    want = sorted([(3.2, 0.95), (12.6, 0.7), (1.0 / LAG - 2.0 * (3.2 * 0.95 + 12.6 * 0.7), 1.0)])
    for (omega, zeta), (want_omega, want_zeta) in zip(modes, want, strict=True):
        assert omega == pytest.approx(want_omega, rel=2e-3)
        assert zeta == pytest.approx(want_zeta, rel=2e-3)


@pytest.mark.parametrize(("mass", "inertia"), [
    (MASS, INERTIA), (0.027, (2.3951e-5, 2.3951e-5, 3.2347e-5))], ids=["table1", "crazyflie2"])
def test_the_default_gains_match_the_backstepping_loop_on_any_vehicle(mass, inertia):
    """Unset gains come from se3.design_rule at the design model: one loop at a time, the
    translational error dynamics m e'' + k_v e' + k_x e = 0 are the sliding kinds'
    backstepping loop, eq. 10 with xi_2 = e' + k1 e: e'' + (k1 + k2) e' + (1 + k1 k2) e = 0,
    (s + 4)^2 for Table II's k1 = 5, k2 = 3 (the scenario's defaults), per unit of mass on
    the Table I vehicle and on the 55x lighter Crazyflie alike; the attitude loop
    J s^2 + k_Omega s + k_R is critically damped at 16 rad/s (4x) on roll and pitch and
    4 rad/s on yaw. A gain the scenario sets is kept as given, the others still derived."""
    defaults = ControllerParams()
    ctrl = Se3Controller.from_params(
        ControllerParams(kind="se3"), mass=mass, inertia=inertia,
        translational_drag=(0.0, 0.0, 0.0), angular_damping=(0.0, 0.0, 0.0), gravity=G)
    g = ctrl.gains
    for axis in range(3):
        k1, k2 = defaults.k1[axis], defaults.k2[axis]
        backstepping = np.roots([1.0, k1 + k2, 1.0 + k1 * k2])
        translational = np.roots([mass, g.kv[axis], g.kx[axis]])
        assert np.sort_complex(translational) == pytest.approx(np.sort_complex(backstepping),
                                                               abs=1e-6)
        assert backstepping == pytest.approx([-4.0, -4.0], abs=1e-6)
        rotational = np.roots([inertia[axis], g.komega[axis], g.kr[axis]])
        assert rotational == pytest.approx([-(16.0, 16.0, 4.0)[axis]] * 2, abs=1e-6)
    given = Se3Controller.from_params(
        ControllerParams(kind="se3", kx=7.0), mass=mass, inertia=inertia,
        translational_drag=(0.0, 0.0, 0.0), angular_damping=(0.0, 0.0, 0.0), gravity=G)
    assert given.gains.kx == (7.0, 7.0, 7.0) and given.gains.kv == g.kv
    assert given.gains.kr == g.kr and given.gains.komega == g.komega
