"""The PX4 / Crazyflie cascade (control/pid.py) against its equilibria and limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quad_vtol.control import frames
from quad_vtol.control.pid import PidController, PidState, rate_channel, velocity_channel
from quad_vtol.control.signals import Observation, ReferenceSample
from quad_vtol.scenario.params import ControllerParams
from quad_vtol.vehicle import kinematics

MASS, INERTIA, G = 1.5, (0.075, 0.075, 0.13), 9.81


def make(**keys: object) -> PidController:
    return PidController.from_params(
        ControllerParams(kind="pid", **keys), mass=MASS, inertia=INERTIA,
        translational_drag=(0.01, 0.01, 0.01), angular_damping=(0.004, 0.004, 0.012),
        gravity=G)


def hover(position=(0.3, -0.2, 1.0), psi=0.4) -> tuple[Observation, ReferenceSample]:
    obs = Observation(position=position, velocity=(0.0, 0.0, 0.0), euler=(0.0, 0.0, psi),
                      euler_rate=(0.0, 0.0, 0.0))
    ref = ReferenceSample(position=position, velocity=(0.0, 0.0, 0.0),
                          acceleration=(0.0, 0.0, 0.0), psi=psi)
    return obs, ref


def test_hover_is_an_exact_equilibrium():
    """At the reference, at rest and level: T = m g and zero torques exactly, the
    integrators stay at zero and the setpoint is level at the reference yaw."""
    ctrl = make()
    obs, ref = hover()
    out, state = ctrl.step(0.0, ctrl.initial_state(obs, ref), obs, ref)
    assert out.thrust == MASS * G
    assert out.torque == (0.0, 0.0, 0.0)
    assert state.vel_int == (0.0, 0.0, 0.0) and state.rate_int == (0.0, 0.0, 0.0)
    assert out.attitude_d == pytest.approx((0.0, 0.0, 0.4), abs=1e-15)
    assert out.internals["tilt_cmd"] == 0.0


def test_attitude_reference_holds_the_altitude_by_hand():
    """Case 1 (an attitude reference): only z runs; at the reference height, at rest,
    tilted (0.2, -0.3): T = m g / (cos phi cos theta) (the vertical demand met by the tilted
    body axis: R_33 = cos phi cos theta, eq. 16), the setpoint is the reference attitude
    itself, and the logged commanded tilt is arccos(cos phi_d cos theta_d)."""
    ctrl = make()
    obs = Observation(position=(0.0, 0.0, 1.0), velocity=(0.0, 0.0, 0.0),
                      euler=(0.2, -0.3, 0.0), euler_rate=(0.0, 0.0, 0.0))
    ref = ReferenceSample(position=(0.0, 0.0, 1.0), velocity=(0.0, 0.0, 0.0),
                          acceleration=(0.0, 0.0, 0.0), psi=0.0, attitude=(0.1, 0.25, 0.0))
    out, state = ctrl.step(0.0, ctrl.initial_state(obs, ref), obs, ref)
    assert out.thrust == pytest.approx(MASS * G / (math.cos(0.2) * math.cos(-0.3)),
                                       rel=1e-14)
    assert out.attitude_d == pytest.approx((0.1, 0.25, 0.0), abs=1e-15)
    assert out.internals["tilt_cmd"] == pytest.approx(math.acos(math.cos(0.1)
                                                                * math.cos(0.25)), abs=1e-14)
    assert state.vel_int == (0.0, 0.0, 0.0)


def test_the_derivatives_act_on_the_measurement_by_hand():
    """Rate loop, h = 0.01 s: sp 1, w 0.2, w_prev 0.1 rad/s, K_p 2, K_d 0.03, I 0.075:
    tau = I (K_p (sp - w) - K_d (w - w_prev) / h) = 0.075 (1.6 - 0.3) = 0.0975 N m (PX4's
    D on the measured rate, not on the error); the velocity loop likewise, with a_d 0.5:
    a = a_d + K_p (v_sp - v) - K_d (v - v_prev) / h, v_sp = v_d + K_p,pos (p_d - p)."""
    torque, integral = rate_channel(0.01, 1.0, 0.2, 0.1, 0.0, 5.0, 2.0, 0.0, 0.03, 1.0,
                                    0.075)
    assert torque == pytest.approx(0.0975, rel=1e-14) and integral == 0.0
    accel, _ = velocity_channel(0.01, 0.0, 0.3, 0.1, 0.0, 1.0, 0.2, 0.5, 2.0, 4.0, 0.0,
                                0.05, 2.0)
    v_sp = 0.2 + 2.0 * (1.0 - 0.0)
    assert accel == pytest.approx(0.5 + 4.0 * (v_sp - 0.3) - 0.05 * (0.3 - 0.1) / 0.01,
                                  rel=1e-14)


def test_body_rates_are_the_kinematics_ones_bit_for_bit():
    rng = np.random.default_rng(5)
    for _ in range(50):
        phi, theta, *rates = rng.normal(size=5).tolist()
        assert frames.body_rates(phi, theta, *rates) == kinematics.body_rates(
            phi, theta, *rates)


@pytest.mark.parametrize("direction", [0.0, 0.7, 2.5, -1.9])
def test_tilt_limit_holds_for_a_huge_position_error(direction):
    """A 100 m horizontal error asks for a far larger tilt: the thrust axis is tilted exactly
    tilt_max towards the error, and the vertical demand is kept (T = m g / cos tilt_max)."""
    tilt_max = 0.5
    ctrl = make(tilt_max=tilt_max)
    obs, ref = hover(position=(0.0, 0.0, 1.0), psi=0.0)
    far = (100.0 * math.cos(direction), 100.0 * math.sin(direction), 1.0)
    ref = ref._replace(position=far)
    out, _ = ctrl.step(0.0, ctrl.initial_state(obs, ref), obs, ref)
    assert out.internals["tilt_cmd"] == pytest.approx(tilt_max, abs=1e-12)
    phi_d, theta_d, _ = out.attitude_d
    assert kinematics.tilt(phi_d, theta_d) == pytest.approx(tilt_max, abs=1e-12)
    b3 = kinematics.rotation_matrix(np.array(out.attitude_d))[:, 2]
    assert math.atan2(b3[1], b3[0]) == pytest.approx(direction, abs=1e-12)
    assert out.thrust == pytest.approx(MASS * G / math.cos(tilt_max), rel=1e-12)


def test_anti_windup_clamps_both_integrators():
    """A constant error that never closes: each integrator grows by K_i e h a period and
    stops at its clamp, on both signs."""
    limits = dict(vel_int_limit=(0.5, 0.7, 1.1), rate_int_limit=(0.3, 0.4, 0.2))
    ctrl = make(**limits)
    obs, ref = hover(position=(0.0, 0.0, 1.0), psi=0.0)
    ref = ref._replace(position=(-5.0, 5.0, 3.0))
    obs = obs._replace(euler_rate=(2.0, -2.0, 0.5))      # body rates away from the setpoint
    state = ctrl.initial_state(obs, ref)
    first, _ = ctrl.step(0.0, state, obs, ref)
    _, s1 = ctrl.step(0.0, state, obs, ref)
    h, g = ctrl.settings.period, ctrl.gains
    e_vz = g.pos_kp[2] * 2.0                              # v_sp - v on z
    assert s1.vel_int[2] == pytest.approx(g.vel_ki[2] * e_vz * h)
    for k in range(20000):
        _, state = ctrl.step(k * h, state, obs, ref)
    assert state.vel_int == pytest.approx((-0.5, 0.7, 1.1), abs=0.0)
    assert [abs(v) for v in state.rate_int] == list(limits["rate_int_limit"])
    assert first.internals["vel_int_x"] == 0.0


def test_rate_loop_torque_by_hand():
    """Level, on the reference, spinning at (p, q, r): the attitude loop asks for zero rate,
    so tau = I (-K_p w) + w x I w (integrators at zero, first derivative zero)."""
    ctrl = make()
    obs, ref = hover(psi=0.0)
    w = (0.2, -0.1, 0.05)
    obs = obs._replace(euler_rate=w)          # level: Euler rates are body rates
    out, _ = ctrl.step(0.0, ctrl.initial_state(obs, ref), obs, ref)
    kp = ctrl.gains.rate_kp
    i_w = np.array(INERTIA) * w
    want = np.array(INERTIA) * -np.array(kp) * w + np.cross(w, i_w)
    assert out.torque == pytest.approx(tuple(want), rel=1e-12)
    off, _ = make(gyroscopic_feedforward=False).step(0.0, ctrl.initial_state(obs, ref), obs,
                                                     ref)
    assert off.torque == pytest.approx(tuple(np.array(INERTIA) * -np.array(kp) * w),
                                       rel=1e-12)


def test_the_derivative_terms_act_on_the_measured_change_over_one_period():
    """Level on the reference, the last period at rest, now climbing at v_z and spinning at w:
    the velocity loop's derivative on the measurement gives a_z = -K_pv v_z - K_dv v_z / h
    (v_sp = 0, integrators at zero), so T = m (g + a_z) along the untilted b3; the rate loop's
    gives tau = I (-K_pr w - K_dr w / h) + w x I w. The next state keeps v and w for the next
    derivative."""
    ctrl = make(vel_kd=(0.0, 0.0, 0.002), rate_kd=(0.001, 0.002, 0.003))
    obs, ref = hover(psi=0.0)
    state = ctrl.initial_state(obs, ref)
    v_z, w = 0.3, (0.2, -0.1, 0.05)
    moving = obs._replace(velocity=(0.0, 0.0, v_z), euler_rate=w)
    out, nxt = ctrl.step(0.0, state, moving, ref)
    g, h = ctrl.gains, ctrl.settings.period
    a_z = -g.vel_kp[2] * v_z - 0.002 * v_z / h
    assert out.thrust == pytest.approx(MASS * (G + a_z), rel=1e-12)
    j_w = np.array(INERTIA) * w
    want = (np.array(INERTIA) * (-np.array(g.rate_kp) * w - np.array(g.rate_kd) * w / h)
            + np.cross(w, j_w))
    assert out.torque == pytest.approx(tuple(want), rel=1e-12)
    assert nxt.velocity == (0.0, 0.0, v_z) and nxt.rate == pytest.approx(w, abs=0.0)


def test_rate_setpoint_is_limited():
    """A yaw error of 3 rad asks for att_kp * 3 rad/s: the rate loop sees rate_max."""
    ctrl = make(rate_max=(3.8, 3.8, 0.5), rate_kd=(0.0, 0.0, 0.0))
    obs, ref = hover(psi=0.0)
    ref = ref._replace(psi=3.0)
    out, _ = ctrl.step(0.0, ctrl.initial_state(obs, ref), obs, ref)
    assert out.torque[2] == pytest.approx(INERTIA[2] * ctrl.gains.rate_kp[2] * 0.5, rel=1e-9)


def test_batched_equals_floats_bit_for_bit_and_take():
    """The stacked controller stepped once on (3, n) arrays equals each member stepped on
    floats, bit for bit, also with the tilt limit active for some members."""
    rng = np.random.default_rng(8)
    n = 6
    members = [PidController.from_params(
        ControllerParams(kind="pid", tilt_max=float(rng.uniform(0.2, 0.8)),
                         rate_kp=tuple(rng.uniform(10, 40, 3).tolist())),
        mass=float(rng.uniform(1.2, 1.8)), inertia=(0.075, 0.075, 0.13),
        translational_drag=(0.01, 0.01, 0.01), angular_damping=(0.004, 0.004, 0.012),
        gravity=9.81) for _ in range(n)]
    stacked = PidController.stacked(members)
    fields = {name: rng.normal(scale=s, size=(3, n)) for name, s in
              (("position", 2.0), ("velocity", 1.0), ("euler", 0.3), ("euler_rate", 0.5))}
    obs = Observation(**fields)
    ref = ReferenceSample(position=(0.1, -0.2, 1.0), velocity=(0.0, 0.0, 0.1),
                          acceleration=(0.1, 0.0, 0.0), psi=0.2)
    state = PidState(*(rng.normal(scale=0.1, size=(3, n)) for _ in range(4)))
    out, nxt = stacked.step(1.0, state, obs, ref)
    for i, member in enumerate(members):
        single = Observation(**{k: tuple(v[:, i].tolist()) for k, v in fields.items()})
        s_i = PidState(*(tuple(a[:, i].tolist()) for a in state))
        out_i, nxt_i = member.step(1.0, s_i, single, ref)
        assert all(isinstance(v, float) for v in out_i.wrench)
        assert [float(w[i]) for w in out.wrench] == list(out_i.wrench)
        assert [float(a[i]) for a in out.attitude_d] == list(out_i.attitude_d)
        assert {k: float(v[i]) for k, v in out.internals.items()} == out_i.internals
        for a, b in zip(nxt, nxt_i, strict=True):
            assert a[:, i].tolist() == list(b)
    keep = np.array([1, 4])
    sub = stacked.take(keep)
    assert sub.gains.tilt_max.tolist() == [members[1].gains.tilt_max,
                                           members[4].gains.tilt_max]
    assert sub.gains.rate_kp[:, 1].tolist() == list(members[4].gains.rate_kp)
    assert sub.model.mass.tolist() == [members[1].model.mass, members[4].model.mass]
    with pytest.raises(ValueError, match="batch_key"):
        PidController.stacked([members[0], make(gyroscopic_feedforward=False)])


def test_the_yaw_error_is_wrapped_the_short_way_across_pi():
    """Heading pi - 0.1, reference -pi + 0.1: the short way is +0.2 rad (through pi), not
    -2 pi + 0.2. Level and at rest, the yaw-rate setpoint is att_kp_z 0.2 = 0.6 rad/s (within
    rate_max), so tau_z = I_z K_pr,z 0.6 > 0; unwrapped it would be clipped to -rate_max."""
    ctrl = make(rate_max=(10.0, 10.0, 10.0))
    obs, ref = hover(psi=math.pi - 0.1)
    ref = ref._replace(psi=-math.pi + 0.1)
    out, _ = ctrl.step(0.0, ctrl.initial_state(obs, ref), obs, ref)
    g = ctrl.gains
    assert out.torque[2] == pytest.approx(INERTIA[2] * g.rate_kp[2] * g.att_kp[2] * 0.2,
                                          rel=1e-9)


def test_the_euler_rate_setpoint_is_turned_into_body_rates_at_the_tilted_attitude():
    """Tilted (phi, theta) = (0.3, -0.2), at rest, an attitude reference off by
    e = (0.05, -0.04, 0.1) rad: the Euler-rate setpoints d = att_kp e become body rates by the
    ZYX kinematics written out, p = d_phi - s_theta d_psi, q = c_phi d_theta + s_phi c_theta
    d_psi, r = -s_phi d_theta + c_phi c_theta d_psi, and with the rates at zero and no
    integral yet tau_i = I_i K_pr,i (p, q, r)_i (at a tilt they differ from the Euler rates)."""
    ctrl = make(rate_max=(50.0, 50.0, 50.0))
    phi, theta = 0.3, -0.2
    e = (0.05, -0.04, 0.1)
    obs = Observation(position=(0.0, 0.0, 1.0), velocity=(0.0, 0.0, 0.0),
                      euler=(phi, theta, 0.0), euler_rate=(0.0, 0.0, 0.0))
    ref = ReferenceSample(position=(0.0, 0.0, 1.0), velocity=(0.0, 0.0, 0.0),
                          acceleration=(0.0, 0.0, 0.0), psi=e[2],
                          attitude=(phi + e[0], theta + e[1], e[2]))
    out, _ = ctrl.step(0.0, ctrl.initial_state(obs, ref), obs, ref)
    g = ctrl.gains
    d_phi, d_theta, d_psi = (g.att_kp[i] * e[i] for i in range(3))
    body = (d_phi - math.sin(theta) * d_psi,
            math.cos(phi) * d_theta + math.sin(phi) * math.cos(theta) * d_psi,
            -math.sin(phi) * d_theta + math.cos(phi) * math.cos(theta) * d_psi)
    want = tuple(INERTIA[i] * g.rate_kp[i] * body[i] for i in range(3))
    assert out.torque == pytest.approx(want, rel=1e-9)


def test_an_attitude_reference_leaves_the_horizontal_velocity_integrators_alone():
    """With an attitude reference only the z channel runs: a horizontal position error,
    however large, must not wind up the x and y velocity integrators (nothing would ever
    unwind them), while z integrates K_i e h as usual."""
    ctrl = make()
    obs = Observation(position=(0.0, 0.0, 1.0), velocity=(0.0, 0.0, 0.0),
                      euler=(0.0, 0.0, 0.0), euler_rate=(0.0, 0.0, 0.0))
    ref = ReferenceSample(position=(3.0, -2.0, 1.5), velocity=(0.0, 0.0, 0.0),
                          acceleration=(0.0, 0.0, 0.0), psi=0.0, attitude=(0.0, 0.0, 0.0))
    state = ctrl.initial_state(obs, ref)
    for _ in range(5):
        _, state = ctrl.step(0.0, state, obs, ref)
    assert state.vel_int[:2] == (0.0, 0.0)
    g, h = ctrl.gains, ctrl.settings.period
    assert state.vel_int[2] == pytest.approx(5 * g.vel_ki[2] * g.pos_kp[2] * 0.5 * h,
                                             rel=1e-12)


def test_the_collective_thrust_is_never_negative():
    """A reference 100 m below asks for a downward acceleration far beyond g: rotors cannot
    pull, so T = max(m (g + a_z) / b3_z, 0) = 0, not a negative thrust."""
    ctrl = make()
    obs, ref = hover(position=(0.0, 0.0, 1.0), psi=0.0)
    ref = ref._replace(position=(0.0, 0.0, -99.0))
    out, _ = ctrl.step(0.0, ctrl.initial_state(obs, ref), obs, ref)
    assert out.thrust == 0.0


def test_the_default_outer_loop_matches_the_backstepping_loop():
    """With the attitude ideal, the lateral outer loop is x'' = a_sp = vel_kp (v_sp - v),
    v_sp = pos_kp (x_d - x) (the integrator aside): e'' + vel_kp e' + pos_kp vel_kp e = 0.
    The defaults make it the sliding kinds' backstepping loop, eq. 10 with xi_2 = e' + k1 e:
    e'' + (k1 + k2) e' + (1 + k1 k2) e = 0, (s + 4)^2 for Table II's k1 = 5, k2 = 3 (the
    scenario's defaults), on x and y (z, which needs no tilt, is its own)."""
    p = ControllerParams()
    for axis in (0, 1):
        outer = np.roots([1.0, p.vel_kp[axis], p.pos_kp[axis] * p.vel_kp[axis]])
        backstepping = np.roots([1.0, p.k1[axis] + p.k2[axis], 1.0 + p.k1[axis] * p.k2[axis]])
        assert np.sort_complex(outer) == pytest.approx(np.sort_complex(backstepping), abs=1e-6)


@pytest.mark.parametrize(("yaw_frame", "want"), [("reference", "pitch"), ("measured", "roll")])
def test_the_tilt_is_taken_at_the_heading_yaw_frame_names(yaw_frame, want):
    """Level, at rest, 0.1 m behind the reference along world x, yawed +pi/2 from psi_d = 0:
    the velocity loop asks a_x = vel_kp pos_kp 0.1 = 1.6 m/s^2, so b3 = (1.6, 0, g)/|.|, a
    tilt a = atan(1.6 / g) towards +x. With R_d at psi_d (Crazyflie) that is a pitch theta_d
    = a (R_y e3 = (sin a, 0, cos a)), which, the body yawed pi/2, would tilt the vehicle
    towards +y. At the measured yaw R_d = Rz(pi/2) Ry(theta) Rx(phi) has b3 = (sin phi,
    sin theta cos phi, cos theta cos phi): phi_d = a, theta_d = 0, a roll that tilts it
    towards +x; the yaw setpoint stays psi_d."""
    ctrl = make(yaw_frame=yaw_frame)
    obs = Observation(position=(-0.1, 0.0, 1.0), velocity=(0.0, 0.0, 0.0),
                      euler=(0.0, 0.0, math.pi / 2), euler_rate=(0.0, 0.0, 0.0))
    ref = ReferenceSample(position=(0.0, 0.0, 1.0), velocity=(0.0, 0.0, 0.0),
                          acceleration=(0.0, 0.0, 0.0), psi=0.0)
    out, _ = ctrl.step(0.0, ctrl.initial_state(obs, ref), obs, ref)
    g = ctrl.gains
    a = math.atan(g.vel_kp[0] * g.pos_kp[0] * 0.1 / G)
    tilt = (a, 0.0, 0.0) if want == "roll" else (0.0, a, 0.0)
    assert out.attitude_d == pytest.approx(tilt, abs=1e-12)


@pytest.mark.parametrize("psi", [math.pi / 4, 2.0, -2.7])
@pytest.mark.parametrize("error", [(0.07, -0.05), (-10.0, 6.0)], ids=["small", "tilt_limited"])
def test_the_measured_heading_tilt_points_the_body_axis_along_the_thrust_axis(psi, error):
    """yaw_frame = "measured" at any heading: level and at rest, the reference (x, y) error
    e asks a = vel_kp pos_kp e = 16 e m/s^2, so the thrust axis is b3 = (a_x, a_y, g)/|.|,
    tilted at most tilt_max (then (sin tilt_max u, cos tilt_max), u the error's direction).
    The commanded (phi_d, theta_d) at the measured yaw must give that axis exactly:
    Rz(psi) Ry(theta_d) Rx(phi_d) e3 = b3, and psi_d stays the reference's. (Lee's R_d, whose
    ZYX yaw is not psi when b3 tilts off the heading, would be off by up to 6 degrees at
    0.6 rad.)"""
    ctrl = make(yaw_frame="measured")
    obs = Observation(position=(0.0, 0.0, 1.0), velocity=(0.0, 0.0, 0.0),
                      euler=(0.0, 0.0, psi), euler_rate=(0.0, 0.0, 0.0))
    ref = ReferenceSample(position=(error[0], error[1], 1.0), velocity=(0.0, 0.0, 0.0),
                          acceleration=(0.0, 0.0, 0.0), psi=0.3)
    out, _ = ctrl.step(0.0, ctrl.initial_state(obs, ref), obs, ref)
    g = ctrl.gains
    a = np.array([g.vel_kp[0] * g.pos_kp[0] * error[0], g.vel_kp[1] * g.pos_kp[1] * error[1]])
    tilt = min(math.atan(np.hypot(*a) / G), ctrl_tilt_max())
    u = a / np.hypot(*a)
    want = np.array([math.sin(tilt) * u[0], math.sin(tilt) * u[1], math.cos(tilt)])
    phi_d, theta_d, psi_d = out.attitude_d
    axis = rotation_axis(phi_d, theta_d, psi)
    np.testing.assert_allclose(axis, want, atol=1e-12)
    assert psi_d == 0.3


def ctrl_tilt_max() -> float:
    return float(ControllerParams().tilt_max)


def rotation_axis(phi: float, theta: float, psi: float) -> np.ndarray:
    """Rz(psi) Ry(theta) Rx(phi) e3, written out."""
    rz = np.array([[math.cos(psi), -math.sin(psi), 0.0], [math.sin(psi), math.cos(psi), 0.0],
                   [0.0, 0.0, 1.0]])
    ry = np.array([[math.cos(theta), 0.0, math.sin(theta)], [0.0, 1.0, 0.0],
                   [-math.sin(theta), 0.0, math.cos(theta)]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(phi), -math.sin(phi)],
                   [0.0, math.sin(phi), math.cos(phi)]])
    return rz @ ry @ rx @ np.array([0.0, 0.0, 1.0])
