"""make_reference: every kind against its closed form, and its velocity against the numerical
derivative of its position (away from the corners), anchored at the start position."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quad_vtol.scenario.params import ReferenceParams, load_scenario
from quad_vtol.sim.references import make_reference

from ..conftest import SCENARIOS

ORIGIN = np.array([0.4, -1.2, 0.13])    # world CoM at t = 0, m (a vehicle on its gear)
DT = 1e-5                               # s, central-difference step


def at(offset):
    """The world point ``offset`` (m) from the origin."""
    return tuple(ORIGIN + np.asarray(offset, dtype=float))


def central_velocity(ref, t):
    """(p(t + dt) - p(t - dt)) / 2 dt, m/s."""
    ahead, behind = ref(t + DT).position, ref(t - DT).position
    return tuple((a - b) / (2 * DT) for a, b in zip(ahead, behind, strict=True))


def assert_consistent(ref, times, corners):
    """At every t at least 2 DT from a corner: velocity = d position / dt (to the rounding
    of the difference, ~1e-9 m/s), and zero acceleration where the motion is piecewise
    linear."""
    checked = 0
    for t in times:
        if any(abs(t - c) < 2 * DT for c in corners):
            continue
        sample = ref(t)
        assert central_velocity(ref, t) == pytest.approx(sample.velocity, abs=1e-8), t
        assert sample.acceleration == (0.0, 0.0, 0.0)
        checked += 1
    assert checked > 0.9 * len(times)


def test_vtol_profile_climbs_holds_and_lands_on_the_case2_times():
    """Case 2 (Table III): z_d = 0.1 t up to 1 m at t = 10 s, hold until 20 s, z_d = 3 - 0.1 t
    down to the ground at 30 s, then 0; x_d, y_d at the start; psi_d = 0; v_z = +-0.1."""
    params = load_scenario(SCENARIOS / "case2_vtol.toml").reference
    ref = make_reference(params, ORIGIN)
    rate, height, hold = params.climb_rate, params.hover_height, params.hover_duration
    t_top = height / rate
    t_down, t_ground = t_top + hold, t_top + hold + t_top
    assert (t_top, t_down, t_ground) == pytest.approx((10.0, 20.0, 30.0))
    x0, y0, z0 = ORIGIN
    expected = {0.0: (0.0, 0.1), 2.5: (0.25, 0.1), 9.99: (0.999, 0.1), 10.0: (1.0, 0.1),
                10.01: (1.0, 0.0), 15.0: (1.0, 0.0), 20.0: (1.0, 0.0), 20.5: (0.95, -0.1),
                25.0: (0.5, -0.1), 29.99: (0.001, -0.1), 30.5: (0.0, 0.0), 100.0: (0.0, 0.0)}
    for t, (z, vz) in expected.items():
        s = ref(t)
        assert s.position == pytest.approx((x0, y0, z0 + z), abs=1e-12), t
        assert s.velocity == pytest.approx((0.0, 0.0, vz), abs=1e-15), t
        assert s.psi == 0.0 and s.attitude is None
    assert_consistent(ref, np.linspace(0.0, 40.0, 801)[1:], (t_top, t_down, t_ground))


def test_vtol_profile_follows_its_parameters():
    """climb_rate 0.25 m/s to 2 m (8 s), hold 3 s, land by 19 s; psi_d as given."""
    params = ReferenceParams(kind="vtol", climb_rate=0.25, hover_height=2.0,
                             hover_duration=3.0, psi=0.6)
    ref = make_reference(params, ORIGIN)
    z0 = ORIGIN[2]
    for t, z in ((4.0, 1.0), (8.0, 2.0), (9.5, 2.0), (11.0, 2.0), (15.0, 1.0), (19.0, 0.0),
                 (25.0, 0.0)):
        assert ref(t).position[2] == pytest.approx(z0 + z, abs=1e-12), t
    assert ref(5.0).psi == 0.6
    assert_consistent(ref, np.linspace(0.0, 25.0, 501)[1:], (8.0, 11.0, 19.0))


def test_hover_holds_its_point_relative_to_the_start():
    """p_d = origin + position, v_d = a_d = 0, psi_d as given, at every t."""
    params = ReferenceParams(kind="hover", position=(1.0, -2.0, 1.5), psi=-0.8)
    ref = make_reference(params, ORIGIN)
    for t in (0.0, 3.3, 1e4):
        s = ref(t)
        assert s.position == pytest.approx(at((1.0, -2.0, 1.5)), abs=1e-15)
        assert s.velocity == (0.0, 0.0, 0.0) and s.acceleration == (0.0, 0.0, 0.0)
        assert s.psi == -0.8


TIMES = (0.0, 2.0, 5.0, 6.0)
POINTS = ((0.0, 0.0, 0.5, 0.0), (1.0, 0.0, 1.0, 0.5), (1.0, 2.0, 1.0, -0.5),
          (0.0, 0.0, 0.0, 0.0))


def test_step_waypoints_hold_each_point_from_its_time():
    """interpolation = step: on [t_i, t_i+1) the reference is point i (origin-relative) with
    zero velocity and psi_i; after the last time it holds the last point."""
    params = ReferenceParams(kind="waypoints", times=TIMES, waypoints=POINTS)
    ref = make_reference(params, ORIGIN)
    for i, t0 in enumerate(TIMES):
        t1 = TIMES[i + 1] if i + 1 < len(TIMES) else t0 + 10.0
        for t in (t0, 0.5 * (t0 + t1), t1 - 1e-9):
            s = ref(t)
            assert s.position == pytest.approx(at(POINTS[i][:3]), abs=1e-15), t
            assert s.velocity == (0.0, 0.0, 0.0)
            assert s.psi == POINTS[i][3]


def test_linear_waypoints_pass_each_point_at_its_time_at_constant_speed():
    """interpolation = linear: p_d(t_i) = point i; between points the velocity is the
    segment's (p_i+1 - p_i) / (t_i+1 - t_i) and psi is ramped too; after the last time
    the last point is held at rest."""
    params = ReferenceParams(kind="waypoints", times=TIMES, waypoints=POINTS,
                             interpolation="linear")
    ref = make_reference(params, ORIGIN)
    for t, point in zip(TIMES, POINTS, strict=True):
        s = ref(t)
        assert s.position == pytest.approx(at(point[:3]), abs=1e-12), t
        assert s.psi == pytest.approx(point[3], abs=1e-12)
    # segment 1 -> 2: (1, 0, 1, 0.5) to (1, 2, 1, -0.5) over 3 s
    s = ref(3.5)
    assert s.velocity == pytest.approx((0.0, 2.0 / 3.0, 0.0), abs=1e-15)
    assert s.position == pytest.approx(at((1.0, 1.0, 1.0)), abs=1e-12)
    assert s.psi == pytest.approx(0.0, abs=1e-12)
    after = ref(9.0)
    assert after.position == pytest.approx(tuple(ORIGIN), abs=1e-15)
    assert after.velocity == (0.0, 0.0, 0.0)
    assert_consistent(ref, np.linspace(0.0, 9.0, 181)[1:], TIMES)


def test_attitude_reference_holds_the_start_and_gives_the_attitude():
    """Case 1: p_d = the start, v_d = 0, (phi_d, theta_d, psi_d) as given, psi_d = psi."""
    params = ReferenceParams(kind="attitude", attitude=(0.1, -0.2, math.pi / 3))
    ref = make_reference(params, ORIGIN)
    for t in (0.0, 7.0):
        s = ref(t)
        assert s.position == pytest.approx(tuple(ORIGIN), abs=0.0)
        assert s.velocity == (0.0, 0.0, 0.0)
        assert s.attitude == pytest.approx((0.1, -0.2, math.pi / 3), abs=0.0)
        assert s.psi == math.pi / 3


def test_case1_scenario_reference_is_its_attitude():
    """The shipped Case 1 file flies the attitude reference it declares."""
    params = load_scenario(SCENARIOS / "case1_attitude.toml").reference
    s = make_reference(params, ORIGIN)(1.0)
    assert params.kind == "attitude"
    assert s.attitude == pytest.approx(params.attitude, abs=0.0)
    assert s.psi == params.attitude[2]
