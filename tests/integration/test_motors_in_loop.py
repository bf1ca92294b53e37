"""Rotor-speed motors in the MuJoCo plant: the thrust a rotor applies follows the exact
first-order speed response, k_f omega(t)^2 with omega(t) = omega_c + (omega_0 - omega_c)
exp(-t / tau), and an ESC delay holds the old command for its periods."""

from __future__ import annotations

import math

import pytest

from quad_vtol.scenario.params import load_scenario
from quad_vtol.sim.flight import Flight

from ..conftest import SCENARIOS

CASE2 = SCENARIOS / "case2_vtol.toml"


def plant_with(*overrides: str):
    return Flight.mujoco(load_scenario(CASE2, ["vehicle.rotor='speed'", *overrides])).plant


def test_the_applied_thrust_is_the_first_order_speed_response():
    plant = plant_with()
    motor = plant.vehicle.rotor_speed
    f_cmd = 3.0
    omega_c = math.sqrt(f_cmd / motor.kf)
    omega_0 = motor.omega_min
    h = plant.timestep
    for k in range(60):
        applied, _ = plant.hold_and_step(k, (f_cmd,) * 4)
        t = k * h                     # the applied force is the one at the period's start
        omega = omega_c + (omega_0 - omega_c) * math.exp(-t / motor.spin_up)
        assert applied[0] == pytest.approx(motor.kf * omega * omega, rel=1e-9)


def test_an_esc_delay_holds_the_previous_command_for_its_periods():
    plant = plant_with("vehicle.esc_delay=3")
    idle = plant.vehicle.rotor_speed.thrust(plant.vehicle.rotor_speed.omega_min)
    seen = [plant.hold_and_step(k, (3.0,) * 4)[0][0] for k in range(6)]
    assert seen[:4] == pytest.approx([idle] * 4, rel=1e-12)   # the command lands after 3
    assert seen[5] > seen[4] > idle


def test_the_realistic_case2_flies_on_rotor_speed_motors():
    """case2_vtol_realistic.toml's feasible gains (the paper's K_s = 3 N m saturates any
    limited rotor: docs/reproduction.md) on speed-controlled rotors."""
    result = Flight.mujoco(load_scenario(SCENARIOS / "case2_vtol_realistic.toml",
                                         ["vehicle.rotor='speed'", "sim.duration=12"])).run()
    assert result.status == "completed"
    z = result.trajectory.column("state", "z")
    assert z[-1] - z[0] == pytest.approx(1.0, abs=0.05)      # climbed to the 1 m hover
