"""Disturbances: Table I's torque, the gusts, and their stack for a batch of runs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quad_vtol.control.stacking import take_members
from quad_vtol.scenario.params import load_scenario
from quad_vtol.sim.disturbances import batch_key, make_disturbances, stack_disturbances

from ..conftest import SCENARIOS

CASE2 = SCENARIOS / "case2_vtol.toml"


def test_table1_torque_and_the_gusts_by_hand():
    d = make_disturbances(load_scenario(CASE2).disturbance)
    t = 5.5                                         # inside the first gust (5-6 s)
    force, torque = d(t)
    expected = 0.05 * math.sin(20 * t) + 0.05 * math.cos(10 * t) + 0.02
    assert force == (1.0, 1.0, 0.0) and torque == pytest.approx((expected,) * 3, abs=0)
    assert d(6.0)[0] == (0.0, 0.0, 0.0)             # [t_i, t_i + 1 s)
    # anchors worked by hand: d(0) = 0.05 + 0.02; over its common period pi/5 s the mean is
    # the 0.02 N m offset; |d| never exceeds Table I's bound D = 0.12 N m (0.05 + 0.05 + 0.02)
    assert d(0.0) == ((0.0, 0.0, 0.0), (0.07, 0.07, 0.07))
    samples = np.array([d(t)[1][0] for t in np.linspace(0.0, math.pi / 5, 20001)[:-1]])
    assert samples.mean() == pytest.approx(0.02, abs=1e-12)
    assert np.abs(samples).max() <= 0.12


def test_the_scales_multiply_the_torque_per_axis_and_the_gust_force():
    """disturbance.torque.scale = (2, 0.5, 0): Table I's d(t) times 2, 0.5 and 0 on roll,
    pitch and yaw; disturbance.wind.scale = 1.5: the gust force 1.5 (1, 1, 0) N (what the
    benchmark draws per seed as the gust amplitude)."""
    d = make_disturbances(load_scenario(CASE2, ["disturbance.torque.scale=[2.0, 0.5, 0.0]",
                                                "disturbance.wind.scale=1.5"]).disturbance)
    t = 5.5
    base = 0.05 * math.sin(20 * t) + 0.05 * math.cos(10 * t) + 0.02
    force, torque = d(t)
    assert force == (1.5, 1.5, 0.0)
    assert torque == (2.0 * base, 0.5 * base, 0.0)


def test_a_stack_gives_every_member_exactly_its_own_disturbance():
    members = [make_disturbances(load_scenario(CASE2, [
        f"disturbance.wind.scale={s}", f"disturbance.torque.scale=[{s},1.0,{2 * s}]"]).disturbance)
        for s in (0.5, 1.0, 1.7, 3.0)]
    stacked = stack_disturbances(members)
    for t in [*np.linspace(0.0, 30.0, 301), 5.0, 6.0, 12.0, 13.0]:
        force, torque = stacked(t)
        for i, member in enumerate(members):
            f, tau = member(t)
            assert tuple(np.broadcast_to(v, 4)[i] for v in force) == f
            assert tuple(np.broadcast_to(v, 4)[i] for v in torque) == tau
    keep = np.array([1, 3])
    sub = take_members(stacked, keep)
    force, _ = sub(5.5)
    assert [tuple(np.broadcast_to(v, 2)[j] for v in force) for j in range(2)] == \
        [members[i](5.5)[0] for i in keep]


def test_members_that_differ_in_more_than_numbers_do_not_stack():
    a = make_disturbances(load_scenario(CASE2).disturbance)
    b = make_disturbances(load_scenario(CASE2, ["disturbance.wind.gust_times=[1.0]"]).disturbance)
    c = make_disturbances(load_scenario(CASE2, ["disturbance.torque.kind='none'"]).disturbance)
    assert batch_key(a) != batch_key(b) and batch_key(a) != batch_key(c)
    for other in (b, c):
        with pytest.raises(ValueError, match="batch_key"):
            stack_disturbances([a, other])


def test_members_with_other_gust_times_stack():
    """Gust times are numbers: members whose gusts blow at other times share a batch."""
    a = make_disturbances(load_scenario(CASE2).disturbance)
    b = make_disturbances(load_scenario(
        CASE2, ["disturbance.wind.gust_times=[1.0, 2.5, 7.0]"]).disturbance)
    stacked = stack_disturbances([a, b])
    for t in (1.0, 2.0, 5.5, 7.2, 12.5):
        force, _ = stacked(t)
        assert [tuple(v[i] for v in force) for i in (0, 1)] == [a(t)[0], b(t)[0]]


def test_forcing_writes_the_body_torque_in_world_axes_and_the_paper_switches_by_hand():
    """xfrc_applied takes a world torque: the body torque rotated by R(quat) (checked against
    MuJoCo's own quaternion-to-matrix); eq. 2's drag on the Euler rates subtracts l K times
    each Euler rate in the body; the gyroscopic cancellation is omega x (I omega)."""
    import mujoco

    from quad_vtol.sim.forcing import Forcing
    from quad_vtol.vehicle.kinematics import euler_rates, euler_to_quat

    torque_body = (0.03, -0.02, 0.05)
    quat = euler_to_quat(0.4, -0.3, 1.1)
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, np.array(quat))
    forcing = Forcing(disturbance=lambda t: ((1.0, 2.0, 3.0), torque_body))
    _, xfrc, gyro = forcing(0.0, quat, (0.0, 0.0, 0.0))
    np.testing.assert_allclose(xfrc[3:], r.reshape(3, 3) @ torque_body, rtol=0, atol=1e-16)
    assert xfrc[:3] == (1.0, 2.0, 3.0) and gyro is None

    omega, damping, inertia = (0.7, -0.4, 0.9), (0.004, 0.005, 0.012), (0.075, 0.08, 0.13)
    paper = Forcing(disturbance=lambda t: ((0.0, 0.0, 0.0), torque_body),
                    euler_damping=damping, inertia=inertia)
    _, xfrc, gyro = paper(0.0, quat, omega)
    rates = euler_rates(0.4, -0.3, *omega)
    damped = np.array(torque_body) - np.array(damping) * np.array(rates)
    np.testing.assert_allclose(xfrc[3:], r.reshape(3, 3) @ damped, rtol=0, atol=1e-15)
    np.testing.assert_allclose(gyro, np.cross(omega, np.array(inertia) * omega), atol=1e-16)


def test_forcing_moves_with_the_state_when_any_motion_term_is_on():
    """moving: the forcing depends on the velocity or body rates when the drag, the
    Euler-rate damping or the gyroscopic cancellation (omega x I omega) is on, each alone;
    a disturbance alone is a function of time only."""
    from quad_vtol.sim.forcing import Forcing

    def still(t):
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)

    assert not Forcing(disturbance=still).moving
    assert Forcing(disturbance=still, inertia=(0.075, 0.075, 0.13)).moving
    assert Forcing(disturbance=still, euler_damping=(0.004, 0.004, 0.012)).moving
    assert Forcing(disturbance=still, aero=object()).moving


def test_start_forces_are_mujocos_actuator_model_by_hand():
    """force = gain * u, u the command clipped to ctrlrange, through the first-order lag's
    activation one step on: a + (u - a)(1 - e^(-h / tau)) for filterexact, a + (u - a) h / tau
    for filter; then clipped to forcerange. A lag alone (no limits) is not ideal."""
    from quad_vtol.sim.forcing import RotorModel, start_forces

    gain, tau, h = (2.0, 2.0, 2.0, 2.0), 0.02, 0.001
    ctrl, act = (1.0, 3.0, -1.0, 10.0), (0.5, 0.5, 0.5, 4.0)
    exact = RotorModel(gain, None, None, tau=tau, timestep=h)
    assert not exact.ideal
    share = 1.0 - math.exp(-h / tau)
    assert start_forces(exact, ctrl, act) == pytest.approx(
        [2.0 * (a + (u - a) * share) for u, a in zip(ctrl, act, strict=True)], rel=1e-14)
    euler = RotorModel(gain, None, None, tau=tau, timestep=h, exact_lag=False)
    assert start_forces(euler, ctrl, act) == pytest.approx(
        [2.0 * (a + (u - a) * h / tau) for u, a in zip(ctrl, act, strict=True)], rel=1e-14)
    clipped = RotorModel(gain, (0.0, 5.0), None, tau=None, timestep=h)
    assert start_forces(clipped, ctrl, None) == pytest.approx((2.0, 6.0, 0.0, 10.0), abs=0)
    limited = RotorModel(gain, None, (0.0, 5.0), tau=None, timestep=h)
    assert start_forces(limited, ctrl, None) == pytest.approx((2.0, 5.0, 0.0, 5.0), abs=0)
    ideal = RotorModel(gain, None, None, tau=None, timestep=h)
    assert ideal.ideal and start_forces(ideal, ctrl, None) == (2.0, 6.0, -2.0, 20.0)


def test_the_scheduled_force_on_row_times_is_what_the_loop_applied_bit_for_bit():
    """force_at evaluates the disturbances on an array of row times: each row must hold the
    force the loop's float evaluation gave at that time (gusts, a constant force and Table
    I's torque beside them), and the torque is left out."""
    from quad_vtol.sim.disturbances import force_at

    scenario = load_scenario(CASE2, ["disturbance.wind.gust_times=[0.0101, 0.5, 0.503]",
                                     "disturbance.wind.gust_duration=0.0303"])
    d = make_disturbances(scenario.disturbance)
    t = np.arange(1000) * 0.001
    got = force_at(d, t)
    assert got.shape == (1000, 3)
    expected = np.array([d(float(x))[0] for x in t])
    np.testing.assert_array_equal(got, expected)
    assert 0 < np.count_nonzero(got[:, 0]) < 1000
    calm = make_disturbances(load_scenario(CASE2, ["disturbance.wind.kind='none'"]).disturbance)
    np.testing.assert_array_equal(force_at(calm, t), np.zeros((1000, 3)))


def test_a_torque_scaled_to_weight_is_table1s_times_the_weight_moment_ratio():
    """torque.scale_to_weight: Table I's d(t) times m g l over the paper vehicle's
    1.5 kg * 9.81 m/s^2 * 0.33 m, so the torque is the same share of every vehicle's roll
    authority: a 0.5 kg vehicle with a 0.1 m arm at g = 9.81 gets 0.05 / 0.495 of it (not its
    weight m g, the wind's factor), and the gust force is left in newtons."""
    from types import SimpleNamespace

    vehicle = SimpleNamespace(mass=0.5, gravity=9.81, arm=0.1)
    params = load_scenario(CASE2, ["disturbance.torque.scale_to_weight=true"]).disturbance
    d = make_disturbances(params, vehicle)
    t = 5.5
    force, torque = d(t)
    table1 = 0.05 * math.sin(20 * t) + 0.05 * math.cos(10 * t) + 0.02
    assert torque == pytest.approx((table1 * 0.05 / 0.495,) * 3, rel=1e-12)
    assert force == (1.0, 1.0, 0.0)
