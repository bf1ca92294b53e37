"""The paper's predecessors on the shared cascade: Feng's NTSM and the linear SMC of [8].

Each attitude law is checked against its derivation: with the torque it commands applied to
the error dynamics of eq. 2 (e_1' = e_2, e_2' = (tau - D rate + d) / I - phi_d''), s s' is
negative whenever K_s > |d| (the reaching condition), and the laws' own identities hold.
"""

from __future__ import annotations

import numpy as np
import pytest

from quad_vtol.control import intsm, ntsm, smc
from quad_vtol.control.elementwise import ARRAY_OPS, FLOAT_OPS
from quad_vtol.control.ntsm import NtsmController
from quad_vtol.control.registry import build_controller
from quad_vtol.control.signals import Observation, ReferenceSample
from quad_vtol.control.smc import SmcController
from quad_vtol.scenario.params import ControllerParams
from quad_vtol.vehicle.kinematics import rotation_matrix

RNG = np.random.default_rng(8)
N = 2000
E1, E2 = RNG.uniform(-0.5, 0.5, N), RNG.uniform(-2.0, 2.0, N)
RATE, ACCEL = RNG.uniform(-1.0, 1.0, N), RNG.uniform(-5.0, 5.0, N)
INERTIA, D, KS = 0.075, 0.004, 0.3
D_TRUE = RNG.uniform(-0.25, 0.25, N)        # |d| < K_s


def e2_rate(tau):
    """e_2' under the torque ``tau`` (eq. 2's error dynamics with the disturbance d)."""
    return (tau - D * RATE + D_TRUE) / INERTIA - ACCEL


def test_ntsm_is_the_intsm_surface_without_its_e1_power():
    """Feng's s = e_1 + sig(e_2)^(p/q) / beta and Gamma_2 equal the INTSM's as alpha -> inf."""
    beta, pq = 1.3, 5.0 / 3.0
    s, g2 = ntsm.sliding_terms(E1, E2, beta, pq)
    s_i, g1_i, g2_i, _ = intsm.sliding_terms(E1, E2, 1e300, 4.0, beta, pq)
    np.testing.assert_allclose(s, s_i, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(g1_i, 1.0)
    np.testing.assert_allclose(g2, g2_i, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(s, E1 + np.sign(E2) * np.abs(E2) ** pq / beta, rtol=1e-12)


@pytest.mark.parametrize("law", ["intsm", "ntsm", "smc"])
def test_the_reaching_condition_holds_for_every_bounded_disturbance(law):
    """s s' <= -(margin) |s| < 0 with K_s > |d|: s' from the closed-loop error dynamics.
    For the paper's INTSM, s' is eq. 24 differentiated by hand,
    s' = (1 + (r+1)/alpha |e_1|^r) e_2 + p/(q beta) |e_2|^(p/q-1) e_2', and its estimate D-hat
    enters as the disturbance left over: K_s > |d - D-hat|."""
    if law == "intsm":
        alpha, r, beta, pq = 2.0, 4.0, 1.0, 5.0 / 3.0
        d_hat = RNG.uniform(-0.04, 0.04, N)
        s, g1, g2, _ = intsm.sliding_terms(E1, E2, alpha, r, beta, pq)
        tau = intsm.torque(RATE, ACCEL, g1, g2, intsm.switching_term(s, KS, "sgn", 0.0),
                           d_hat, INERTIA, D)
        slope = pq / beta * np.abs(E2) ** (pq - 1.0)
        s_dot = (1.0 + (r + 1.0) / alpha * np.abs(E1) ** r) * E2 + slope * e2_rate(tau)
        margin = slope * (KS - np.abs(D_TRUE - d_hat)) / INERTIA
    elif law == "ntsm":
        beta, pq = 1.0, 5.0 / 3.0
        s, g2 = ntsm.sliding_terms(E1, E2, beta, pq)
        tau = ntsm.torque(RATE, ACCEL, g2, intsm.switching_term(s, KS, "sgn", 0.0), INERTIA, D)
        s_dot = E2 + pq / beta * np.abs(E2) ** (pq - 1.0) * e2_rate(tau)
        margin = pq / beta * np.abs(E2) ** (pq - 1.0) * (KS - np.abs(D_TRUE)) / INERTIA
    else:
        lam = 10.0
        s = smc.sliding_variable(E1, E2, lam)
        tau = smc.torque(RATE, ACCEL, E2, lam, intsm.switching_term(s, KS, "sgn", 0.0), INERTIA, D)
        s_dot = e2_rate(tau) + lam * E2
        margin = (KS - np.abs(D_TRUE)) / INERTIA
    assert np.all(s * s_dot <= -margin * np.abs(s) * (1 - 1e-9) + 1e-12)


def test_smc_on_its_surface_decays_exponentially_with_rate_lambda():
    """On s = 0, e_1' = -lambda e_1: e_1(t) = e_1(0) exp(-lambda t) (no finite time)."""
    lam, h = 4.0, 1e-4
    e1 = 0.2
    for _ in range(5000):                      # 0.5 s along the surface
        e1 += h * -lam * e1                    # e_2 = -lambda e_1 on s = 0
    assert smc.sliding_variable(e1, -lam * e1, lam) == 0.0
    assert e1 == pytest.approx(0.2 * np.exp(-lam * 0.5), rel=1e-3)


@pytest.mark.parametrize("cls", [NtsmController, SmcController])
def test_batched_equals_floats_bit_for_bit(cls):
    """The stacked controller on (3, n) arrays gives each member's float result exactly."""
    n = 4
    members = [cls.from_params(ControllerParams(kind=cls.kind, ks=float(k)), mass=1.5,
                               inertia=np.array([0.075, 0.075, 0.13]),
                               translational_drag=np.full(3, 0.01),
                               angular_damping=np.array([0.004, 0.004, 0.012]), gravity=9.81)
               for k in (0.2, 0.5, 1.0, 3.0)]
    stacked = cls.stacked(members)
    fields = {k: RNG.normal(scale=0.3, size=(3, n)) for k in
              ("position", "velocity", "euler", "euler_rate")}
    ref = ReferenceSample((0.1, -0.2, 1.0), (0.0, 0.0, 0.1), (0.0, 0.0, 0.0), 0.3)
    obs = Observation(**fields)
    state = stacked.initial_state(obs, ref)
    out, _ = stacked.step(0.5, state, obs, ref)
    for i, member in enumerate(members):
        single = Observation(**{k: tuple(v[:, i].tolist()) for k, v in fields.items()})
        s_i = member.initial_state(single, ref)
        out_i, _ = member.step(0.5, s_i, single, ref)
        assert [float(w[i]) for w in out.wrench] == list(out_i.wrench)
        assert {k: float(v[i]) for k, v in out.internals.items()} == out_i.internals
    assert set(out.internals) == set(cls.internal_names)


def test_the_registry_builds_every_sliding_kind_on_the_shared_outer_loop():
    """intsm, ntsm and smc command the same thrust and desired attitude (eq. 6-19)."""
    obs = Observation((0.1, 0.0, 0.9), (0.0, 0.1, 0.0), (0.02, -0.01, 0.1), (0.0, 0.0, 0.0))
    ref = ReferenceSample((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.1)
    thrusts = set()
    for kind in ("intsm", "ntsm", "smc"):
        c = build_controller(ControllerParams(kind=kind), mass=1.5,
                             inertia=np.array([0.075, 0.075, 0.13]),
                             translational_drag=np.full(3, 0.01),
                             angular_damping=np.array([0.004, 0.004, 0.012]), gravity=9.81)
        assert c.kind == kind
        out, _ = c.step(0.0, c.initial_state(obs, ref), obs, ref)
        thrusts.add(out.wrench[0])
    assert len(thrusts) == 1


@pytest.mark.parametrize("kind", ["intsm", "ntsm", "smc", "pid", "se3"])
@pytest.mark.parametrize("tilt", [(0.0, 0.0), (0.3, -0.2), (-0.5, 0.4)])
def test_with_an_attitude_reference_the_thrust_holds_the_weight_at_the_measured_tilt(kind,
                                                                                      tilt):
    """Case 1 (an attitude reference): only the altitude loop runs. On its z reference, at
    rest, its demand is g, so the thrust's vertical component T cos(phi) cos(theta) (R e3's
    z, R = Rz Ry Rx) equals the weight m g at whatever attitude the vehicle has."""
    phi, theta = tilt
    obs = Observation((0.2, -0.1, 1.0), (0.0, 0.0, 0.0), (phi, theta, 0.3), (0.0, 0.0, 0.0))
    ref = ReferenceSample((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0,
                          attitude=(0.1, 0.05, 0.0))
    c = build_controller(ControllerParams(kind=kind), mass=1.5,
                         inertia=np.array([0.075, 0.075, 0.13]),
                         translational_drag=np.full(3, 0.01),
                         angular_damping=np.array([0.004, 0.004, 0.012]), gravity=9.81)
    out, _ = c.step(0.0, c.initial_state(obs, ref), obs, ref)
    assert out.wrench[0] * np.cos(phi) * np.cos(theta) == pytest.approx(1.5 * 9.81, rel=1e-12)


@pytest.mark.parametrize("kind", ["intsm", "ntsm", "smc"])
@pytest.mark.parametrize("frame", ["reference", "measured"])
def test_yaw_frame_rotates_eq18_19_by_the_chosen_yaw(kind, frame):
    """1 m behind the reference along x, at rest, yawed 0.7 rad with psi_d = 0: U = (U_x, 0,
    U_z). Eq. 18-19 solve R(phi_d, theta_d, psi) e3 = U / |U| for the yaw psi they are given:
    psi_d (the paper) gives phi_d = 0; yaw_frame = "measured" the vehicle's 0.7 rad, so the
    thrust axis at the attitude (phi_d, theta_d, 0.7) has no world y part, and phi_d =
    arcsin(U_x sin 0.7 / |U|) > 0."""
    c = build_controller(ControllerParams(kind=kind, yaw_frame=frame), mass=1.5,
                         inertia=np.array([0.075, 0.075, 0.13]),
                         translational_drag=np.full(3, 0.01),
                         angular_damping=np.array([0.004, 0.004, 0.012]), gravity=9.81)
    obs = Observation((-1.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.7), (0.0, 0.0, 0.0))
    ref = ReferenceSample((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)
    _, (phi_d, theta_d, psi_d), _, _ = c.attitude_command(obs, ref)
    yaw = 0.7 if frame == "measured" else 0.0
    axis = rotation_matrix(np.array([phi_d, theta_d, yaw]))[:, 2]
    assert axis[0] > 0.1 and abs(axis[1]) < 1e-15 and psi_d == 0.0
    if frame == "measured":
        assert phi_d == pytest.approx(np.arcsin(axis[0] * np.sin(0.7)), abs=1e-12)
        assert phi_d > 0.0
    else:
        assert phi_d == 0.0


@pytest.mark.parametrize("kind", ["intsm", "ntsm", "smc"])
@pytest.mark.parametrize("prefilter", [None, 2.0])
def test_a_reference_yaw_that_wraps_at_pi_is_the_same_heading(kind, prefilter):
    """psi_d = 3 + 0.2 t passes pi at 0.71 s. Given raw or wrapped to [-pi, pi) (the same
    heading; waypoint and user references may wrap), the commanded torques agree to
    rounding over 1.5 s, with the yaw prefilter on or off. Before, the command filter and
    the prefilter followed the wrapped psi_d through a whole turn (the vehicle turned the
    long way round, its yaw error reaching pi)."""
    keys = {} if prefilter is None else {"reference_filter": prefilter,
                                         "reference_filter_yaw": 0.6}
    def controller():
        return build_controller(ControllerParams(kind=kind, **keys), mass=1.5,
                                inertia=np.array([0.075, 0.075, 0.13]),
                                translational_drag=np.full(3, 0.01),
                                angular_damping=np.array([0.004, 0.004, 0.012]),
                                gravity=9.81)
    raw, wrapped = controller(), controller()
    h = 1e-3
    states = None
    worst = 0.0
    for k in range(1500):
        t = k * h
        psi_d = 3.0 + 0.2 * t
        yaw = intsm.wrap_angle(psi_d - 0.01)            # measured: wrapped, near psi_d
        obs = Observation((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, yaw), (0.0, 0.0, 0.2))
        refs = [ReferenceSample((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), psi)
                for psi in (psi_d, intsm.wrap_angle(psi_d))]
        if states is None:
            states = [c.initial_state(obs, r) for c, r in zip((raw, wrapped), refs, strict=True)]
        outs = []
        for i, (c, r) in enumerate(zip((raw, wrapped), refs, strict=True)):
            out, states[i] = c.step(t, states[i], obs, r)
            outs.append(out.torque[2])
        worst = max(worst, abs(outs[0] - outs[1]))
    assert intsm.wrap_angle(3.0 + 0.2 * 1.499) < 0.0          # the wrapped psi_d did wrap
    assert worst < 1e-9


def test_nearest_turn_keeps_the_bits_of_an_angle_within_pi_and_floats_equal_arrays():
    """Within pi of ``near`` the angle comes back bit for bit (turn count 0); beyond, it is
    moved by whole turns to within pi; floats give the arrays' bits (floor included)."""
    rng = np.random.default_rng(4)
    near = rng.uniform(-10.0, 10.0, 5000)
    close = near + rng.uniform(-3.14, 3.14, 5000)
    assert np.array_equal(intsm.nearest_turn(close, near), close)
    far = near + rng.uniform(-40.0, 40.0, 5000)
    moved = intsm.nearest_turn(far, near)
    assert np.all(np.abs(moved - near) <= np.pi + 1e-12)
    turns = (far - moved) / (2.0 * np.pi)
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-9)
    floats = [intsm.nearest_turn(float(a), float(b)) for a, b in zip(far, near, strict=True)]
    assert floats == moved.tolist()
    values = np.concatenate([rng.uniform(-5.0, 5.0, 1000),
                             [-0.0, 0.0, -1.0, 2.0, np.nan, np.inf, -np.inf]])
    np.testing.assert_array_equal([FLOAT_OPS.floor(float(v)) for v in values],
                                  ARRAY_OPS.floor(values))
