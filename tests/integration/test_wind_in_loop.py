"""Wind as air velocity on the drag model, in the loop: the logged air velocity is the
field's, the drag at rest is the closed form, still air with drag off pushes nothing, and
scale_to_weight gusts are in units of m g."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quad_vtol.errors import ScenarioError
from quad_vtol.scenario.params import load_scenario
from quad_vtol.sim.flight import Flight, compiled
from quad_vtol.vehicle.presets import resolve

from ..conftest import SCENARIOS

CASE2 = SCENARIOS / "case2_vtol.toml"
STEADY = ["disturbance.torque.kind='none'", "disturbance.wind.kind='steady'",
          "disturbance.wind.speed=5.0", "disturbance.wind.direction=[1.0, 0.0, 0.0]",
          "initial.attitude=[0.0, 0.0, 0.0]", "sim.duration=0.2"]


def test_steady_wind_drags_the_resting_vehicle_by_the_closed_form():
    """At period 0 the vehicle is level and at rest, so v_rel = (5, 0, 0) m/s in body axes:
    F_x = 1/2 rho CdA_x |v| v + k_r (sum sqrt f_i / (2 sqrt(m g))) v (RotorPy's forms)."""
    scenario = load_scenario(CASE2, [*STEADY, "vehicle.aero.enabled=true"])
    traj = Flight.mujoco(scenario).run().trajectory
    np.testing.assert_array_equal(traj.column("disturbance", "wind_x"), 5.0)
    aero = resolve(scenario.vehicle).aero
    forces = traj.columns("control", "f1", "f2", "f3", "f4")[0]
    gain = aero.rotor_drag * np.sum(np.sqrt(np.maximum(forces, 0.0))) / (
        2.0 * math.sqrt(1.5 * 9.81))
    expected = 0.5 * aero.air_density * aero.drag_area[0] * 5.0 * 5.0 + gain * 5.0
    assert traj.column("disturbance", "fx")[0] == pytest.approx(expected, rel=1e-9)
    assert traj.column("disturbance", "fy")[0] == pytest.approx(0.0, abs=1e-12)


def test_the_rotor_drag_follows_the_lagged_rotors_thrust_not_their_command():
    """Lagged rotors start spun down (act = 0): at period 0 each pushes a fraction h / tau_m
    of its command (RK4's filter, one step on: vehicle.model.lag_dynamics), and the rotor
    drag (RotorPy's sum k_d omega_i over the rotors' actual speeds) scales with sqrt of that
    applied force, not the command's."""
    scenario = load_scenario(SCENARIOS / "case2_vtol_realistic.toml",
                             [*STEADY, "vehicle.aero.enabled=true"])
    traj = Flight.mujoco(scenario).run().trajectory
    aero = resolve(scenario.vehicle).aero
    commanded = traj.columns("control", "f1", "f2", "f3", "f4")[0]
    applied = traj.columns("control", "f1_applied", "f2_applied", "f3_applied",
                           "f4_applied")[0]
    assert scenario.sim.integrator == "RK4"
    lag = 0.001 / scenario.vehicle.motor_time_constant
    np.testing.assert_allclose(applied, lag * commanded, rtol=1e-12)
    vehicle = compiled(scenario.vehicle, scenario.sim)[1]
    weight = vehicle.mass * vehicle.gravity
    gain = aero.rotor_drag * np.sum(np.sqrt(applied)) / (2.0 * math.sqrt(weight))
    expected = 0.5 * aero.air_density * aero.drag_area[0] * 5.0 * 5.0 + gain * 5.0
    assert traj.column("disturbance", "fx")[0] == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("preset", ["paper", "crazyflie2", "x500"])
def test_with_aero_on_the_rotor_drag_is_counted_once(preset):
    """A preset's eq. 1 drag is its rotor H-force at hover (4 k_d omega_hover), RotorPy's
    rotor drag, which [vehicle.aero] models on the air-relative velocity: with aero on the
    free joint's linear damping is off, so the drag of a vehicle moving at 1 m/s in still air
    is aero's alone (it was both, 2x for the Crazyflie); with aero off, eq. 1's K is there.
    The vehicle's values (a controller's design model) keep K either way."""
    import mujoco

    base = ["disturbance.torque.kind='none'", "disturbance.wind.kind='none'",
            f"vehicle.preset='{preset}'"]
    off = load_scenario(CASE2, base)
    on = load_scenario(CASE2, [*base, "vehicle.aero.enabled=true"])
    model_off, vehicle_off, handles = compiled(off.vehicle, off.sim)
    model_on, vehicle_on, _ = compiled(on.vehicle, on.sim)
    linear = slice(handles.qvel_adr, handles.qvel_adr + 3)
    np.testing.assert_array_equal(model_off.dof_damping[linear], vehicle_off.translational_drag)
    assert vehicle_off.translational_drag[0] > 0.0
    np.testing.assert_array_equal(model_on.dof_damping[linear], 0.0)
    np.testing.assert_array_equal(vehicle_on.translational_drag, vehicle_off.translational_drag)
    data = mujoco.MjData(model_on)                 # moving at 1 m/s along x: no joint drag
    data.qvel[handles.qvel_adr] = 1.0
    mujoco.mj_forward(model_on, data)
    assert data.qfrc_passive[handles.qvel_adr] == 0.0


def test_air_velocity_without_the_drag_model_is_refused():
    """Without [vehicle.aero] the air would push nothing: bad input, not a calm flight."""
    with pytest.raises(ScenarioError, match=r"vehicle\.aero\.enabled = true"):
        load_scenario(CASE2, STEADY)


def test_gusts_scaled_to_weight_are_in_units_of_m_g():
    scenario = load_scenario(CASE2, ["vehicle.mass=2.0", "disturbance.wind.scale_to_weight=true",
                                     "disturbance.wind.force=[0.1, 0.0, 0.0]",
                                     "disturbance.wind.gust_times=[0.1]", "sim.duration=0.3",
                                     "disturbance.torque.kind='none'"])
    traj = Flight.mujoco(scenario).run().trajectory
    fx = traj.column("disturbance", "fx")
    assert fx.max() == pytest.approx(0.1 * 2.0 * 9.81, rel=1e-12)
    assert fx[0] == 0.0


GUSTS = ["disturbance.torque.kind='none'", "disturbance.wind.kind='gusts'",
         "disturbance.wind.gust_times=[0.3, 1.0]", "disturbance.wind.gust_duration=0.2",
         "reference.kind='hover'", "initial.position=[0.0, 0.0, 1.0]",
         "initial.attitude=[0.0, 0.0, 0.0]", "sim.duration=2.0"]


def test_a_force_gust_is_found_from_its_schedule_when_the_drag_is_on():
    """With [vehicle.aero] on, the logged force is the gust plus the drag, which is not zero
    once the vehicle moves: the gust windows come from the scheduled force, so both gusts,
    on [0.3, 0.5) and [1.0, 1.2) s, are found, and the recovery is gust_recovery's on those
    windows built by hand from the schedule."""
    from quad_vtol.sim.metrics import compute_metrics, gust_recovery

    result = Flight.mujoco(load_scenario(CASE2, [*GUSTS, "vehicle.aero.enabled=true",
                                                "disturbance.wind.scale=4.0"])).run()
    traj = result.trajectory
    t = traj.time
    from_log = compute_metrics(traj, 0.001)    # the logged force, drag and all
    assert from_log.get("gusts") != 2.0
    blowing = ((t >= 0.3) & (t < 0.5)) | ((t >= 1.0) & (t < 1.2))
    distance = np.linalg.norm(traj.columns("state", "x", "y", "z")
                              - traj.columns("reference", "x", "y", "z"), axis=1)
    expected = gust_recovery(t, distance, blowing[:, None].astype(float))
    assert expected["gusts"] == 2.0 and expected["recovery_max_s"] > 0.1   # 4 N gusts
    got = {k: result.metrics[k] for k in expected}
    assert got == pytest.approx(expected, abs=0.0, nan_ok=True)


def test_gust_windows_from_the_schedule_are_those_of_the_logged_force_without_drag():
    """Without drag the logged force is the schedule's, row for row: the metrics computed
    from the log's own force are those the loop reported from the schedule (4 N gusts, so
    that the recovery, 0.4 s, moves with a window one period off)."""
    from quad_vtol.sim.metrics import compute_metrics

    result = Flight.mujoco(load_scenario(CASE2, [*GUSTS, "disturbance.wind.scale=4.0"])).run()
    again = compute_metrics(result.trajectory, 0.001)
    assert again["gusts"] == result.metrics["gusts"] == 2.0
    assert result.metrics["recovery_max_s"] > 0.1
    assert {k: again[k] for k in again} == {k: result.metrics[k] for k in again}


ONE_MINUS_COSINE = [
    *GUSTS[:1], "disturbance.wind.kind='one_minus_cosine'", "disturbance.wind.amplitude=10.0",
    "disturbance.wind.gust_length=2.0", "disturbance.wind.airspeed=10.0",
    "disturbance.wind.gust_times=[0.5]", "disturbance.wind.direction=[1.0, 0.0, 0.0]",
    *GUSTS[4:]]


def test_a_wind_gust_is_found_from_the_air_velocity_where_the_air_acts():
    """A 1 - cos gust (air velocity, through the drag): its window is the rows where the air
    moves, [start, start + 2 d_m / V] = [0.5, 0.9] s; its recovery is gust_recovery's on that
    window by hand."""
    from quad_vtol.sim.metrics import gust_recovery

    result = Flight.mujoco(load_scenario(CASE2, [*ONE_MINUS_COSINE,
                                                 "vehicle.aero.enabled=true"])).run()
    traj = result.trajectory
    wind, t = traj.column("disturbance", "wind_x"), traj.time
    assert np.all(wind[(t < 0.5) | (t > 0.9 + 1e-9)] == 0.0) and wind.max() > 9.9
    distance = np.linalg.norm(traj.columns("state", "x", "y", "z")
                              - traj.columns("reference", "x", "y", "z"), axis=1)
    expected = gust_recovery(t, distance, (wind != 0.0)[:, None].astype(float))
    assert expected["gusts"] == 1.0 and expected["recovery_max_s"] > 0.1
    assert {k: result.metrics[k] for k in expected} == expected


def test_each_batch_member_recovers_from_its_own_gusts():
    """Members of one batch with their own gust lengths (drag on): each member's gust
    windows, hence its recovery, are its own schedule's, as in its single run."""
    from quad_vtol.sim.batch import fly_batch

    members = [load_scenario(CASE2, [*GUSTS, "vehicle.aero.enabled=true",
                                     "disturbance.wind.scale=4.0",
                                     f"disturbance.wind.gust_duration={d}"])
               for d in (0.05, 0.2)]
    batch = fly_batch(members)
    singles = [Flight.mujoco(m).run() for m in members]
    assert singles[0].metrics["recovery_max_s"] != singles[1].metrics["recovery_max_s"]
    for got, single in zip(batch, singles, strict=True):
        for key in ("gusts", "recovery_max_s", "recovery_mean_s"):
            assert got.metrics[key] == single.metrics[key], key


def test_the_log_records_the_drag_that_flew(tmp_path):
    """The log's resolved scenario holds the preset's drag that [vehicle.aero] left unset
    (the X500's span-scaled area and its Gazebo rotor drag), and loads back to it."""
    import tomllib

    from quad_vtol.cli.main import main
    from quad_vtol.log import read_log
    from quad_vtol.scenario.params import scenario_from_dict
    from quad_vtol.vehicle.presets import X500

    out = tmp_path / "x500.mcap"
    assert main(["run", str(CASE2), "--set", "vehicle.preset='x500'", "--set",
                 "vehicle.aero.enabled=true", "--duration", "0.05", "--out", str(out)]) == 0
    toml = tomllib.loads(read_log(out).metadata["scenario"]["toml"])
    assert toml["vehicle"]["aero"]["rotor_drag"] == X500.aero_rotor_drag
    assert tuple(toml["vehicle"]["aero"]["drag_area"]) == X500.aero_drag_area
    assert scenario_from_dict(toml).vehicle.aero.rotor_drag == X500.aero_rotor_drag
