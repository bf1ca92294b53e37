"""Smooth references (sim/trajectories.py) against their closed forms and their own derivatives:
circle and lemniscate geometry after the ramp, the minimum-snap path through its waypoints,
at rest at its ends, C^6 at interior waypoints and optimal, a user function by path; and the
keys that do not apply to a reference kind (or rotor, or switching law) exit 2 with one line."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
from numpy.polynomial import Polynomial

from quad_vtol.cli import main
from quad_vtol.errors import ScenarioError
from quad_vtol.scenario.checks import MAX_MAGNITUDE
from quad_vtol.scenario.params import ReferenceParams, load_scenario
from quad_vtol.sim.references import CIRCLE_SPEED, LEMNISCATE_PERIOD, make_reference
from quad_vtol.sim.trajectories import (
    MinimumSnap,
    RampedAngle,
    UserReference,
    lemniscate_heading,
    smoothstep,
)

from ..conftest import ROOT, SCENARIOS

ORIGIN = np.array([0.4, -1.2, 0.13])    # world CoM at t = 0, m
DT = 1e-5                               # s, central-difference step
FIXTURES = ROOT / "tests" / "fixtures"
CASE2 = str(SCENARIOS / "case2_vtol.toml")
REALISTIC = str(SCENARIOS / "case2_vtol_realistic.toml")

TIMES = (0.0, 2.0, 5.0, 6.0, 9.0)
POINTS = ((0.0, 0.0, 0.0, 0.0), (1.0, 0.0, 1.0, 0.5), (1.0, 2.0, 1.5, -0.5),
          (0.0, 1.0, 1.0, 0.0), (0.0, 0.0, 1.0, 1.0))

SMOOTH = {
    "circle": ReferenceParams(kind="circle", radius=2.0, speed=1.5, yaw="tangent"),
    "circle_cw_offset": ReferenceParams(kind="circle", radius=0.8, period=4.0,
                                        direction="cw", center=(1.0, 1.0), height=0.5,
                                        ramp_time=1.0),
    "circle_no_ramp": ReferenceParams(kind="circle", ramp_time=0.0, psi=0.3),
    "lemniscate": ReferenceParams(kind="lemniscate", yaw="tangent", period=8.0),
    "lemniscate_cw": ReferenceParams(kind="lemniscate", yaw="tangent", direction="cw",
                                     size=(1.5, 1.0), center=(0.5, -0.2)),
    "polynomial": ReferenceParams(kind="polynomial", times=TIMES, waypoints=POINTS),
}


def derivative(values, t, dt=DT):
    """(f(t + dt) - f(t - dt)) / 2 dt of a vector function f."""
    return (np.asarray(values(t + dt)) - np.asarray(values(t - dt))) / (2 * dt)


@pytest.mark.parametrize("name", SMOOTH)
def test_velocity_and_acceleration_are_the_derivatives_over_the_whole_path(name):
    """At 2000 times over two laps (ramp and its end included) the central difference of the
    position is the analytic velocity and that of the velocity the acceleration (to the
    difference's error, (dt^2 / 6) p''' + rounding ~ 1e-9); psi never jumps (its difference
    over 2 dt stays below a yaw rate of 6 rad/s)."""
    ref = make_reference(SMOOTH[name], ORIGIN)
    for t in np.linspace(-0.5, 16.0, 2000):
        s = ref(t)
        assert derivative(lambda u: ref(u).position, t) == pytest.approx(s.velocity, abs=2e-8)
        assert derivative(lambda u: ref(u).velocity, t) == pytest.approx(s.acceleration,
                                                                         abs=2e-8)
        assert abs(ref(t + DT).psi - ref(t - DT).psi) < 6.0 * 2 * DT, t


@pytest.mark.parametrize("name", SMOOTH)
def test_every_smooth_reference_starts_at_the_start_at_rest(name):
    """v(0) = a(0) = 0 and the same before t = 0 (at rest, not extrapolated); with the default
    centres p(0) is the start. ramp_time = 0 is the documented exception: full speed at 0."""
    params = SMOOTH[name]
    ref = make_reference(params, ORIGIN)
    for t in (0.0, -1.0) if params.kind == "polynomial" or params.ramp_time else (-1.0,):
        s = ref(t)
        assert s.velocity == pytest.approx((0, 0, 0), abs=1e-12)
        assert s.acceleration == pytest.approx((0, 0, 0), abs=1e-12)
    if params.kind == "circle" and not params.ramp_time:       # no ramp: a velocity step
        assert np.linalg.norm(ref(0.0).velocity) == pytest.approx(CIRCLE_SPEED, abs=1e-12)
    if name in ("circle", "lemniscate", "polynomial"):   # default centres: through the start
        assert ref(0.0).position == pytest.approx(tuple(ORIGIN), abs=1e-12)


def test_smoothstep_and_its_integral():
    """sigma(0) = 0, sigma(1) = 1, sigma' and sigma'' zero at both ends, integral 1/2; the
    integral's and sigma's derivatives agree with central differences."""
    assert smoothstep(0.0) == (0.0, 0.0, 0.0, 0.0)
    assert smoothstep(1.0) == pytest.approx((0.5, 1.0, 0.0, 0.0), abs=1e-15)
    for tau in np.linspace(0.01, 0.99, 50):
        _, sigma, dsigma, ddsigma = smoothstep(tau)
        h = 1e-6
        up, down = smoothstep(tau + h), smoothstep(tau - h)
        assert (up[0] - down[0]) / (2 * h) == pytest.approx(sigma, abs=1e-8)
        assert (up[1] - down[1]) / (2 * h) == pytest.approx(dsigma, abs=1e-7)
        assert (up[2] - down[2]) / (2 * h) == pytest.approx(ddsigma, abs=1e-6)
        assert 0.0 < sigma < 1.0 and dsigma > 0.0


def test_ramped_angle_reaches_its_rate_at_the_ramp_end():
    """theta'(T) = rate and theta''(T) = 0 from both sides; theta(T) = rate T / 2; then
    theta grows at the rate exactly."""
    angle = RampedAngle(rate=0.7, ramp_time=3.0)
    below, above = angle(3.0 - 1e-9), angle(3.0 + 1e-9)
    assert below == pytest.approx((1.05, 0.7, 0.0), abs=1e-8)
    assert above == pytest.approx((1.05, 0.7, 0.0), abs=1e-8)
    assert angle(13.0) == pytest.approx((1.05 + 7.0, 0.7, 0.0), abs=1e-12)


def test_circle_radius_and_speed_are_exact_after_the_ramp():
    """Radius 2 m at 1.5 m/s ccw around (-2, 0) from the start: |p - c| = R at every t,
    |v| = 1.5 m/s and |a| = v^2 / R (centripetal, pointing at the centre) after the 2 s ramp,
    slower during it; tangent yaw is the direction of v; a lap takes 2 pi R / v."""
    params = SMOOTH["circle"]
    ref = make_reference(params, ORIGIN)
    center = ORIGIN + np.array([-2.0, 0.0, 0.0])
    for t in np.linspace(0.0, 20.0, 401):
        s = ref(t)
        p, v, a = (np.asarray(x) for x in (s.position, s.velocity, s.acceleration))
        assert np.linalg.norm(p - center) == pytest.approx(2.0, abs=1e-12)
        speed = np.linalg.norm(v)
        if t >= params.ramp_time:
            assert speed == pytest.approx(1.5, abs=1e-12)
            assert a == pytest.approx((center - p) * 1.5**2 / 2.0**2, abs=1e-12)
            heading = math.atan2(v[1], v[0])
            assert math.remainder(s.psi - heading, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
        elif t > 0:
            assert 0.0 < speed < 1.5
    lap = 2 * math.pi * 2.0 / 1.5
    assert ref(5.0 + lap).position == pytest.approx(ref(5.0).position, abs=1e-12)


def test_circle_period_direction_and_centre():
    """period = 4 s clockwise around (1, 1) at 0.5 m: the path starts at the circle's point
    nearest the start, the angular momentum about the centre is negative, one lap takes 4 s,
    the fixed yaw is psi; defaults fly 1 m/s."""
    params = SMOOTH["circle_cw_offset"]
    ref = make_reference(params, ORIGIN)
    center = ORIGIN + np.array([1.0, 1.0, 0.5])
    start = np.asarray(ref(0.0).position)
    assert start - center == pytest.approx(-0.8 * np.array([1, 1, 0]) / math.sqrt(2), abs=1e-12)
    for t in np.linspace(1.0, 9.0, 50):
        s = ref(t)
        r, v = np.asarray(s.position) - center, np.asarray(s.velocity)
        assert r[0] * v[1] - r[1] * v[0] == pytest.approx(-0.8 * 2 * math.pi * 0.8 / 4.0)
        assert s.position == pytest.approx(ref(t + 4.0).position, abs=1e-12)
        assert s.psi == 0.0
    default = make_reference(ReferenceParams(kind="circle"), ORIGIN)
    assert np.linalg.norm(default(10.0).velocity) == pytest.approx(CIRCLE_SPEED)


def test_lemniscate_crosses_itself_at_its_centre():
    """Gerono: x = a sin theta, y = b sin 2 theta. The start is the crossing point; it is
    passed again half a lap after the ramp (t = T/2 + period/2), along (-a, 2b) the first
    time after (a, 2b): two directions, a true crossing. Extents a and b; a lap returns."""
    params = ReferenceParams(kind="lemniscate", size=(1.2, 0.6), period=8.0, ramp_time=2.0)
    ref = make_reference(params, ORIGIN)
    w = 2 * math.pi / 8.0
    half = 1.0 + 4.0                                  # theta = pi
    assert ref(half).position == pytest.approx(tuple(ORIGIN), abs=1e-12)
    assert ref(half + 8.0).position == pytest.approx(tuple(ORIGIN), abs=1e-12)
    assert ref(half).velocity == pytest.approx((-1.2 * w, 2 * 0.6 * w, 0.0), abs=1e-12)
    assert ref(half + 4.0).velocity == pytest.approx((1.2 * w, 2 * 0.6 * w, 0.0), abs=1e-12)
    xy = np.array([ref(t).position[:2] for t in np.linspace(2.0, 10.0, 4001)]) - ORIGIN[:2]
    assert xy.max(axis=0) == pytest.approx((1.2, 0.6), abs=1e-6)
    assert xy.min(axis=0) == pytest.approx((-1.2, -0.6), abs=1e-6)
    assert ref(3.0).position == pytest.approx(ref(11.0).position, abs=1e-12)
    assert LEMNISCATE_PERIOD == 10.0


@pytest.mark.parametrize("direction", ["ccw", "cw"])
def test_lemniscate_tangent_yaw_faces_the_travel_and_is_periodic(direction):
    """psi_d = the direction of v (mod 2 pi) wherever the vehicle moves; it is the same one
    lap later (no drift: the lobes turn -3 pi/2 and +3 pi/2); ccw leaves towards +x +y."""
    params = ReferenceParams(kind="lemniscate", yaw="tangent", direction=direction,
                             ramp_time=1.0, period=6.0)
    ref = make_reference(params, ORIGIN)
    assert ref(0.0).psi == pytest.approx(math.pi / 4 + (0 if direction == "ccw" else math.pi))
    for t in np.linspace(0.05, 12.0, 500):
        s = ref(t)
        heading = math.atan2(s.velocity[1], s.velocity[0])
        assert math.remainder(s.psi - heading, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
        if t > 1.0:
            assert ref(t + 6.0).psi == pytest.approx(s.psi, abs=1e-9)


def test_clockwise_circle_tangent_yaw_faces_the_travel():
    """Clockwise, theta falls: v = R theta' (-sin, cos) with theta' < 0 points along the angle
    theta - pi / 2, so psi_d = theta_0 + theta - pi / 2 (mod 2 pi) is the direction of v,
    during the ramp (0 < theta' < rate) and after it."""
    params = ReferenceParams(kind="circle", radius=1.5, period=5.0, direction="cw",
                             yaw="tangent", ramp_time=1.0)
    ref = make_reference(params, ORIGIN)
    for t in np.linspace(0.05, 11.0, 300):
        s = ref(t)
        heading = math.atan2(s.velocity[1], s.velocity[0])
        assert math.remainder(s.psi - heading, 2 * math.pi) == pytest.approx(0.0, abs=1e-9), t


def test_lemniscate_heading_is_continuous_where_the_tangent_turns_to_minus_x():
    """Where cos theta = 0 (theta = pi/2, 3 pi/2) the tangent (a cos theta, 2 b cos 2 theta)
    is (0, -2 b): heading -pi/2 from both sides, no 2 pi jump between the +x and -x branches;
    over a whole lap of fine steps the heading never moves by more than a small turn."""
    a, b = 1.3, 0.7
    for corner in (math.pi / 2, 3 * math.pi / 2):
        for side in (-1e-7, 1e-7):
            assert lemniscate_heading(corner + side, a, b) == pytest.approx(-math.pi / 2,
                                                                            abs=1e-6)
    thetas = np.linspace(0.0, 2 * math.pi, 20001)
    headings = np.array([lemniscate_heading(th, a, b) for th in thetas])
    assert np.max(np.abs(np.diff(headings))) < 0.01
    assert headings[-1] == pytest.approx(headings[0], abs=1e-9)     # 2 pi periodic


# ----------------------------------------------------------------------------- minimum snap
def snap_ref() -> MinimumSnap:
    return make_reference(SMOOTH["polynomial"], ORIGIN)


def segment_polys(ref: MinimumSnap, i: int, axis: int) -> tuple[Polynomial, float]:
    """Segment i of one axis as a numpy Polynomial in t - t_i (s), and its duration: a second
    implementation of the evaluation, from the coefficients alone."""
    span = ref.times[i + 1] - ref.times[i]
    coef = ref.coefficients[i, axis] / span ** np.arange(8)     # c_k s^k = (c_k / T^k) u^k
    return Polynomial(coef), span


def test_polynomial_passes_its_waypoints_at_their_times():
    """p_d(t_i) = origin + waypoint i and psi_d(t_i) = psi_i (to 1e-12); the last one is held."""
    ref = snap_ref()
    for t, point in zip(TIMES, POINTS, strict=True):
        s = ref(t)
        assert s.position == pytest.approx(tuple(ORIGIN + point[:3]), abs=1e-12), t
        assert s.psi == pytest.approx(point[3], abs=1e-12)
    later = ref(30.0)
    assert later.position == pytest.approx(tuple(ORIGIN + POINTS[-1][:3]), abs=1e-12)
    assert later.velocity == (0.0, 0.0, 0.0) and later.acceleration == (0.0, 0.0, 0.0)


def test_minimum_snap_is_at_rest_at_both_ends():
    """Velocity, acceleration and jerk are zero at t_0 and t_M on every axis (psi too)."""
    ref = snap_ref()
    for t in (TIMES[0], TIMES[-1]):
        for order in (1, 2, 3):
            assert ref.derivative(t, order) == pytest.approx(np.zeros(4), abs=1e-10), (t, order)


def test_minimum_snap_is_continuous_to_the_sixth_derivative_at_interior_waypoints():
    """Left and right segments (evaluated with numpy's Polynomial, independently of the
    module) agree in position, velocity, acceleration, jerk, snap and derivatives 5 and 6 at
    every interior waypoint, relative to the size of that derivative along the path."""
    ref = snap_ref()
    for axis in range(4):
        for i in range(1, len(TIMES) - 1):
            left, span = segment_polys(ref, i - 1, axis)
            right, _ = segment_polys(ref, i, axis)
            for order in range(7):
                a, b = left.deriv(order)(span), right.deriv(order)(0.0)
                scale = max(1.0, max(abs(left.deriv(order)(u)) for u in np.linspace(0, span, 9)))
                assert a == pytest.approx(b, abs=1e-9 * scale), (axis, i, order)
            assert left(span) == pytest.approx(POINTS[i][axis], abs=1e-12)


def test_the_fast_evaluation_equals_the_general_derivative():
    """__call__'s precomputed position/velocity/acceleration table equals derivative(t, n),
    built from the coefficients row by row, at 500 times (outside [t_0, t_M] too)."""
    ref = snap_ref()
    for t in np.linspace(-1.0, 10.0, 500):
        s = ref(t)
        fast = np.array([*s.position, s.psi]) - np.append(ORIGIN, 0.0)
        np.testing.assert_allclose(fast, ref.derivative(t, 0), rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.velocity, ref.derivative(t, 1)[:3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.acceleration, ref.derivative(t, 2)[:3], rtol=0, atol=1e-12)


def test_jerk_is_the_derivative_of_the_acceleration_and_continuous():
    """derivative(t, 3) equals the central difference of derivative(t, 2), over the path."""
    ref = snap_ref()
    for t in np.linspace(0.01, 8.99, 400):
        fd = derivative(lambda u: ref.derivative(u, 2), t)
        assert fd == pytest.approx(ref.derivative(t, 3), abs=1e-7), t


def snap_cost(ref: MinimumSnap, bump=None) -> float:
    """Integral of the squared snap of axis x over the path, exact (polynomial integral); with
    ``bump(i) -> Polynomial`` added to each segment i (in t - t_i)."""
    total = 0.0
    for i in range(len(TIMES) - 1):
        poly, span = segment_polys(ref, i, 0)
        if bump is not None:
            poly = poly + bump(i)
        squared = (poly.deriv(4) ** 2).integ()
        total += squared(span) - squared(0.0)
    return total


def test_minimum_snap_is_optimal_against_feasible_perturbations():
    """Any C^3 change that keeps the waypoints and the rest at the ends raises the snap cost,
    and the first variation is zero: a bump inside one segment, (u (T - u))^4, and one across
    the waypoint at 5 s, (t - 2)^4 (t - 5) (6 - t)^4, which moves the velocity and every
    higher derivative there (the free interior derivatives are optimal)."""
    ref = snap_ref()
    inside = Polynomial.fromroots([0.0] * 4 + [3.0] * 4)              # segment 1 (2 -> 5 s)
    across = Polynomial.fromroots([2.0] * 4 + [5.0] + [6.0] * 4)      # in absolute t
    shift = {1: Polynomial([2.0, 1.0]), 2: Polynomial([5.0, 1.0])}    # t = t_i + u

    def bumps(eps, which):
        def bump(i):
            if which == "inside":
                return eps * inside if i == 1 else Polynomial([0.0])
            return eps * across(shift[i]) if i in shift else Polynomial([0.0])
        return bump

    base = snap_cost(ref)
    for which in ("inside", "across"):
        for eps in (1e-3, -1e-3, 0.05):
            assert snap_cost(ref, bumps(eps, which)) > base
        first = (snap_cost(ref, bumps(1e-4, which)) - snap_cost(ref, bumps(-1e-4, which)))
        second = snap_cost(ref, bumps(1e-4, which)) + snap_cost(ref, bumps(-1e-4, which)) \
            - 2 * base
        assert abs(first) < 1e-6 * second + 1e-9                       # first variation 0


def test_one_segment_minimum_snap_is_the_rest_to_rest_septic():
    """Two waypoints 0 -> 1 in T: p = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7 (s = t / T), the
    classic rest-to-rest 7th-order polynomial."""
    params = ReferenceParams(kind="polynomial", times=(0.0, 2.0),
                             waypoints=((0, 0, 0, 0), (1.0, -2.0, 0.5, 1.0)))
    ref = make_reference(params, ORIGIN)
    for t in np.linspace(0.0, 2.0, 21):
        s = t / 2.0
        shape = 35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7
        expected = ORIGIN + shape * np.array([1.0, -2.0, 0.5])
        assert ref(t).position == pytest.approx(tuple(expected), abs=1e-12)
        assert ref(t).psi == pytest.approx(shape, abs=1e-12)


# ----------------------------------------------------------------------------- user code
def test_a_user_function_by_path_is_the_reference():
    """tests/fixtures/my_reference.py:helix, its offsets added to the start; the helix's own
    velocity and acceleration are passed through (they are its derivatives)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("helix_check", FIXTURES / "my_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    ref = make_reference(ReferenceParams(kind="python",
                                         path=f"{FIXTURES}/my_reference.py:helix"), ORIGIN)
    for t in np.linspace(0.0, 10.0, 41):
        p, v, a, psi = module.helix(t)
        s = ref(t)
        assert s.position == pytest.approx(tuple(ORIGIN + p), abs=1e-15)
        assert s.velocity == pytest.approx(v, abs=0) and s.acceleration == pytest.approx(a, abs=0)
        assert s.psi == psi and s.attitude is None
        assert derivative(lambda u: ref(u).position, t) == pytest.approx(s.velocity, abs=1e-8)


def test_a_user_value_of_exactly_the_largest_magnitude_is_accepted():
    """Every scenario number may be as large as +-MAX_MAGNITUDE (within_magnitude refuses
    only |x| > it); a user reference's values share that bound, the bound itself included,
    and the next float above it is refused."""
    big = MAX_MAGNITUDE
    edge = UserReference((0.0, 0.0, 0.0), lambda t: ((big, 0, 0), (0, -big, 0), (0, 0, 0), 0.0),
                         "edge.py:f")
    assert edge(0.0).position == (big, 0.0, 0.0) and edge(0.0).velocity == (0.0, -big, 0.0)
    above = math.nextafter(big, math.inf)
    over = UserReference((0.0, 0.0, 0.0), lambda t: ((above, 0, 0), (0, 0, 0), (0, 0, 0), 0.0),
                         "over.py:f")
    with pytest.raises(ScenarioError, match="not finite within"):
        over(0.0)


def test_a_user_reference_relative_to_the_scenario_folder_flies(tmp_path, capsys):
    """path = "my_reference.py:helix" beside the scenario file; a 0.5 s run completes and the
    log's metadata names the path."""
    shutil.copy(FIXTURES / "my_reference.py", tmp_path / "my_reference.py")
    scenario = tmp_path / "helix.toml"
    scenario.write_text((SCENARIOS / "case2_vtol.toml").read_text())
    loaded = load_scenario(scenario, ["reference.kind='python'",
                                      "reference.path='my_reference.py:helix'"])
    assert loaded.reference.path == f"{tmp_path}/my_reference.py:helix"
    code = main(["run", str(scenario), "--out", str(tmp_path / "helix.mcap"), "--duration",
                 "0.5", "--set", "reference.kind='python'", "--set",
                 "reference.path='my_reference.py:helix'"])
    assert code == 0, capsys.readouterr().err


@pytest.mark.parametrize(("path", "message"), [
    ("missing.py:helix", "missing.py: no such file"),
    (f"{FIXTURES}/broken_import.py:f", "cannot import: ModuleNotFoundError"),
    (f"{FIXTURES}/my_reference.py:nope", "has no function 'nope'"),
    (f"{FIXTURES}/my_reference.py:NOT_A_FUNCTION", "float is not callable"),
    (f"{FIXTURES}/my_reference.py:two_values", "f(0) must return (position (3), velocity"),
    (f"{FIXTURES}/my_reference.py:short_position", "f(0) must return"),
    (f"{FIXTURES}/my_reference.py:raises", "RuntimeError: no trajectory today"),
    (f"{FIXTURES}/my_reference.py:nan_psi", "not finite within +-1e+12"),
    (f"{FIXTURES}/my_reference.py:huge", "not finite within +-1e+12"),
    ("no_colon_here", 'expected "file.py:function"'),
    ("quad_vtol.no_such_module:f", "cannot import: ModuleNotFoundError"),
])
def test_bad_user_references_exit_2_with_one_line(tmp_path, capsys, path, message):
    code = main(["run", CASE2, "--out", str(tmp_path / "x.mcap"), "--duration", "0.1",
                 "--set", "reference.kind='python'", "--set", f"reference.path={path!r}"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and message in err and "reference.path" in err, err
    assert len(err.splitlines()) == 1 and not (tmp_path / "x.mcap").exists()


def test_a_reference_gone_out_of_bounds_mid_run_ends_it_as_an_error(tmp_path, capsys):
    """1e300 m after 0.05 s: the run ends "error" naming the function (exit 1, the log
    finished); it used to fly on with overflowing arithmetic and end "completed"."""
    from quad_vtol.log import read_log

    out = tmp_path / "huge.mcap"
    code = main(["run", CASE2, "--out", str(out), "--duration", "0.2", "--set",
                 "reference.kind='python'", "--set",
                 f"reference.path='{FIXTURES}/my_reference.py:huge_later'"])
    assert code == 1
    summary = read_log(out).summary
    assert summary["status"] == "error" and "not finite within" in summary["reason"]
    capsys.readouterr()


def test_a_python_reference_needs_a_path():
    with pytest.raises(ScenarioError, match=r"reference\.path: reference\.kind = 'python' needs"):
        load_scenario(CASE2, ["reference.kind='python'"])


# ----------------------------------------------------------------------------- keys not applying
@pytest.mark.parametrize(("scenario", "overrides", "key", "where"), [
    (CASE2, ["reference.waypoints=[[0, 0, 1, 0]]"], "reference.waypoints",
     "reference.kind = 'vtol'"),
    (CASE2, ["reference.position=[1, 0, 1]"], "reference.position", "reference.kind = 'vtol'"),
    (CASE2, ["reference.radius=2.0"], "reference.radius", "reference.kind = 'vtol'"),
    (CASE2, ["reference.kind='hover'", "reference.climb_rate=0.2"], "reference.climb_rate",
     "reference.kind = 'hover'"),
    (CASE2, ["reference.kind='lemniscate'", "reference.radius=2.0"], "reference.radius",
     "reference.kind = 'lemniscate'"),
    (CASE2, ["reference.kind='lemniscate'", "reference.speed=2.0"], "reference.speed",
     "reference.kind = 'lemniscate'"),
    (CASE2, ["reference.kind='circle'", "reference.yaw='tangent'", "reference.psi=0.5"],
     "reference.psi", "reference.yaw = 'tangent'"),
    (CASE2, ["reference.kind='circle'", "reference.path='x.py:f'"], "reference.path",
     "reference.kind = 'circle'"),
    (CASE2, ["reference.kind='polynomial'", "reference.times=[0, 1]",
             "reference.waypoints=[[0, 0, 0, 0], [0, 0, 1, 0]]",
             "reference.interpolation='linear'"],
     "reference.interpolation", "reference.kind = 'polynomial'"),
    (CASE2, ["reference.kind='attitude'", "reference.psi=0.2"], "reference.psi",
     "reference.kind = 'attitude'"),
    (CASE2, ["vehicle.thrust_max=9.0"], "vehicle.thrust_max", "vehicle.rotor = 'ideal'"),
    (CASE2, ["vehicle.motor_time_constant=0.02"], "vehicle.motor_time_constant",
     "vehicle.rotor = 'ideal'"),
    (CASE2, ["controller.boundary_layer=0.1"], "controller.boundary_layer",
     "controller.switching = 'sgn'"),
    (REALISTIC, ["controller.kind='pid'", "controller.boundary_layer=0.1"],
     "controller.boundary_layer", "controller.kind = 'pid'"),
])
def test_a_key_that_does_not_apply_exits_2_naming_the_key_and_the_kind(
        tmp_path, capsys, scenario, overrides, key, where):
    sets = [arg for text in overrides for arg in ("--set", text)]
    code = main(["run", scenario, "--out", str(tmp_path / "x.mcap"), "--duration", "0.1", *sets])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert f"{key}: belongs to " in err and f"not to this {where}" in err, err


def test_a_key_that_does_not_apply_in_the_file_names_the_file(write_scenario, capsys):
    """reference.waypoints under kind = "vtol" and thrust_max on ideal rotors, in the file."""
    for text, key, where in (
            ('[reference]\nkind = "vtol"\nwaypoints = [[0.0, 0.0, 1.0, 0.0]]\n',
             "reference.waypoints", "reference.kind = 'vtol'"),
            ('[vehicle]\nthrust_max = 7.0\n', "vehicle.thrust_max", "vehicle.rotor = 'ideal'"),
            ('[controller]\nswitching = "sgn"\nboundary_layer = 0.1\n',
             "controller.boundary_layer", "controller.switching = 'sgn'")):
        path = write_scenario(text)
        assert main(["run", str(path), "--duration", "0.1"]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and f"{path}: {key}: belongs to " in err, err
        assert f"not to this {where}" in err, err
