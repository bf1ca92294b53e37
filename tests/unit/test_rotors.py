"""Rotor-speed motors (vehicle/rotors.py): first-order speed response with separate spin-up
and spin-down constants, f = kf omega^2 inverted, speed limits, floats = arrays bit for bit,
and the MJCF of rotor = "speed" (ideal force actuators, c = km / kf, the model read back)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from quad_vtol.scenario.params import VehicleParams
from quad_vtol.sim.motors import MotorState
from quad_vtol.vehicle.model import build
from quad_vtol.vehicle.presets import X500
from quad_vtol.vehicle.rotors import RotorSpeedModel

from ..conftest import free_joint_wrench

#: X500-like: kf, km of PX4's Gazebo X500, spin-up faster than spin-down, idle 100 rad/s.
MOTOR = RotorSpeedModel(kf=8.54858e-6, km=1.36777e-7, spin_up=0.0125, spin_down=0.025,
                        omega_min=100.0, omega_max=1000.0)
H = 1e-4  # s: the step of the responses below (tau / H whole numbers)


def respond(motor: RotorSpeedModel, omega: float, command: float, duration: float) -> float:
    """omega after ``duration`` s of ``command`` held, stepped at H."""
    for _ in range(round(duration / H)):
        omega = motor.step(omega, command, H)
    return omega


def test_spin_up_reaches_63_percent_at_its_time_constant():
    start, command = 200.0, 900.0
    at_tau = respond(MOTOR, start, command, MOTOR.spin_up)
    assert at_tau == pytest.approx(command - (command - start) * math.exp(-1.0), rel=1e-12)
    # 1 - 1/e = 63.2 % of the way there, and not the spin-down constant's 39.3 %
    assert (at_tau - start) / (command - start) == pytest.approx(0.6321, abs=1e-4)


def test_spin_down_reaches_63_percent_at_its_own_time_constant():
    start, command = 900.0, 200.0
    at_up_tau = respond(MOTOR, start, command, MOTOR.spin_up)
    assert (start - at_up_tau) / (start - command) == pytest.approx(
        1.0 - math.exp(-MOTOR.spin_up / MOTOR.spin_down), rel=1e-12)  # 39.3 %: slower
    at_tau = respond(MOTOR, start, command, MOTOR.spin_down)
    assert (start - at_tau) / (start - command) == pytest.approx(1.0 - math.exp(-1.0),
                                                                 rel=1e-12)


def test_one_step_is_the_exact_solution_whatever_the_step():
    """Exact discretisation: one step of 5 ms equals fifty of 0.1 ms (to rounding)."""
    one = MOTOR.step(300.0, 800.0, 0.005)
    assert one == pytest.approx(respond(MOTOR, 300.0, 800.0, 0.005), rel=1e-13)
    assert one == pytest.approx(800.0 - 500.0 * math.exp(-0.005 / MOTOR.spin_up), rel=1e-15)


def test_the_response_settles_at_kf_omega_squared():
    f = 6.0  # N
    command = MOTOR.speed_command(f)
    omega = respond(MOTOR, MOTOR.omega_min, command, 20 * MOTOR.spin_up)
    assert MOTOR.thrust(omega) == pytest.approx(f, rel=1e-7)
    assert MOTOR.yaw_moment(omega) == pytest.approx(MOTOR.km / MOTOR.kf * f, rel=1e-7)


def test_speed_command_inverts_the_thrust_and_keeps_to_the_limits():
    lo, hi = MOTOR.thrust_min, MOTOR.thrust_max
    assert (lo, hi) == (MOTOR.kf * 100.0**2, MOTOR.kf * 1000.0**2)
    for f in np.linspace(lo, hi, 17):
        assert MOTOR.thrust(MOTOR.speed_command(float(f))) == pytest.approx(f, rel=1e-14)
    assert MOTOR.speed_command(hi * 1.5) == 1000.0
    assert MOTOR.speed_command(lo * 0.5) == 100.0
    assert MOTOR.speed_command(-3.0) == 100.0  # a rotor cannot pull
    assert MOTOR.yaw_moment_coeff == MOTOR.km / MOTOR.kf


def test_step_keeps_commands_beyond_the_limits_within_them():
    assert respond(MOTOR, 500.0, 5000.0, 1.0) == pytest.approx(1000.0, rel=1e-12)
    assert respond(MOTOR, 500.0, -50.0, 1.0) == pytest.approx(100.0, rel=1e-12)
    for omega in (100.0, 640.0, 1000.0):  # already at the command: stays exactly
        assert MOTOR.step(omega, omega, H) == omega


def test_zero_time_constants_follow_the_command_at_once():
    instant = RotorSpeedModel(kf=1e-6, km=1e-8, spin_up=0.0, spin_down=0.0, omega_min=0.0,
                              omega_max=1000.0)
    assert instant.step(0.0, 700.0, H) == 700.0
    assert instant.step(700.0, 10.0, H) == 10.0


def test_arrays_equal_floats_bit_for_bit():
    rng = np.random.default_rng(13)
    n = 400
    omega = rng.uniform(0.0, 1100.0, n)
    command = rng.uniform(-100.0, 1200.0, n)
    forces = rng.uniform(-1.0, 10.0, n)
    h = 0.00125
    batch = (MOTOR.step(omega, command, h), MOTOR.speed_command(forces),
             MOTOR.thrust(omega), MOTOR.yaw_moment(omega))
    for i in range(n):
        w, c, f = float(omega[i]), float(command[i]), float(forces[i])
        single = (MOTOR.step(w, c, h), MOTOR.speed_command(f), MOTOR.thrust(w),
                  MOTOR.yaw_moment(w))
        assert tuple(float(b[i]) for b in batch) == single
    assert {MOTOR.step(omega, command, h)[i] > omega[i] for i in range(n)} == {True, False}


@pytest.mark.parametrize("bad", [dict(kf=0.0), dict(km=-1e-8), dict(km=0.0), dict(spin_up=-0.01),
                                 dict(omega_min=1000.0), dict(esc_delay=-1)])
def test_bad_numbers_are_refused(bad):
    with pytest.raises(ValueError):
        RotorSpeedModel(**{**MOTOR.__dict__, **bad})


def test_speed_rotors_are_ideal_force_actuators_with_c_km_over_kf():
    """rotor = "speed": force = ctrl within [kf w_min^2, kf w_max^2], yaw gear km / kf, the
    model read back from the compiled MJCF; the wrench of ctrl = kf omega^2 is eq. 4's with
    the yaw moment km omega^2."""
    model, vehicle, h = build(VehicleParams(preset="x500", rotor="speed", omega_min=50.0,
                                            esc_delay=2))
    speed = vehicle.rotor_speed
    assert speed == RotorSpeedModel(kf=X500.kf, km=X500.km, spin_up=X500.spin_up,
                                    spin_down=X500.spin_down, omega_min=50.0,
                                    omega_max=X500.omega_max, esc_delay=2)
    assert vehicle.yaw_moment_coeff == pytest.approx(X500.km / X500.kf, rel=1e-15)
    assert (vehicle.thrust_min, vehicle.thrust_max) == (speed.thrust_min, speed.thrust_max)
    assert vehicle.motor_time_constant == 0.0
    for a in h.actuators:
        assert model.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE
    omega = np.array([600.0, 700.0, 800.0, 650.0])
    f = speed.thrust(omega)
    _, torque, applied = free_joint_wrench(model, h, f, np.zeros(3))
    np.testing.assert_array_equal(applied, f)  # force = ctrl
    spin = np.array([-1.0, 1.0, -1.0, 1.0])  # eq. 4: rotors 1, 3 negative, 2, 4 positive
    assert torque[2] == pytest.approx(float(spin @ speed.yaw_moment(omega)), rel=1e-12)
    # other rotors carry no rotor-speed model
    assert build(VehicleParams(preset="x500", rotor="lagged"))[1].rotor_speed is None


# ----------------------------------------------------------------------------- the plants' state
def test_an_esc_delay_of_d_periods_hands_the_motors_the_command_of_d_periods_ago():
    """MotorState.order: with esc_delay = 2, after the order of period k the motors' command
    is that of period k - 2 (omega_c = sqrt(f / kf)), first-in first-out; before two periods
    have passed it is the idle omega_min. Distinct forces each period tell the orders apart."""
    motor = RotorSpeedModel(**{**MOTOR.__dict__, "esc_delay": 2})
    state = MotorState(motor)
    forces = [0.5, 2.0, 4.5, 1.0, 3.0, 6.0]             # N, all within the speed limits
    for k, f in enumerate(forces):
        state.order((f, f, f, f))
        expected = math.sqrt(forces[k - 2] / motor.kf) if k >= 2 else motor.omega_min
        assert state.command == pytest.approx([expected] * 4, rel=1e-15), k


def test_a_batch_that_drops_members_keeps_their_speeds_commands_and_pending_orders():
    """MotorState.keep(live) leaves the live members only in the speeds, the current commands
    and the orders still on their way (esc_delay = 2): member 1 of 3 dropped after the first
    order, the two left idle at omega_min until that order lands two periods on, then take
    their own omega_c = sqrt(f / kf) of it."""
    motor = RotorSpeedModel(**{**MOTOR.__dict__, "esc_delay": 2})
    state = MotorState(motor, members=3)
    state.keep(np.array([0, 1, 2]))                      # before any command: the idle one
    first = np.array([1.0, 2.0, 3.0])
    state.order([first] * 4)
    live = np.array([0, 2])
    state.keep(live)
    assert state.members == 2
    state.advance(H)                                     # still the idle command
    for w in state.omega:
        np.testing.assert_array_equal(w, [motor.omega_min] * 2)
    state.order([np.array([4.0, 6.0])] * 4)
    state.order([np.array([7.0, 9.0])] * 4)              # ``first`` reaches the motors
    for c in state.command:
        np.testing.assert_allclose(c, np.sqrt(first[live] / motor.kf), rtol=1e-15)
    state.advance(H)
    assert all(w.shape == (2,) for w in state.omega)
    assert all(f.shape == (2,) for f in state.forces())
