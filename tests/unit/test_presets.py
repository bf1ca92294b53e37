"""Vehicle presets (vehicle/presets.py): every preset compiles on every rotor kind, passes the
eq. 4 allocation self-test against MuJoCo's actuator wrench, reads its published mass and
inertia back from the compiled model, has its geometry (arm sites, rotor discs, feet), and
hovers; explicit [vehicle] keys override a preset; the weight scales of scale_to_weight."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from quad_vtol.scenario.params import VehicleParams, load_scenario
from quad_vtol.sim.flight import Flight
from quad_vtol.vehicle.kinematics import rotation_matrix
from quad_vtol.vehicle.mixer import allocation_matrix
from quad_vtol.vehicle.model import FEET, QUADRANTS, build
from quad_vtol.vehicle.presets import (
    PAPER,
    PAPER_WEIGHT_MOMENT,
    PRESETS,
    nominal,
    resolve,
    torque_weight_scale,
    weight_scale,
)

from ..conftest import ROOT, free_joint_wrench

NAMES = tuple(PRESETS)
ROTOR_KINDS = ("ideal", "lagged", "speed")


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("rotor", ROTOR_KINDS)
def test_every_preset_compiles_with_its_numbers(name, rotor):
    p = PRESETS[name]
    _, vehicle, _ = build(VehicleParams(preset=name, rotor=rotor))
    assert vehicle.mass == p.mass
    np.testing.assert_array_equal(vehicle.inertia, p.inertia)
    assert vehicle.arm == pytest.approx(p.arm, rel=1e-15)
    assert vehicle.yaw_moment_coeff == pytest.approx(p.yaw_moment_coeff, rel=1e-15)
    np.testing.assert_allclose(vehicle.translational_drag, p.translational_drag, rtol=1e-15)
    np.testing.assert_allclose(vehicle.rotational_drag, p.rotational_drag, rtol=1e-15)
    if rotor == "ideal":
        assert (vehicle.thrust_min, vehicle.thrust_max) == (-np.inf, np.inf)
    else:
        assert vehicle.thrust_min == 0.0
        assert vehicle.thrust_max == pytest.approx(p.kf * p.omega_max**2, rel=1e-15)
    assert vehicle.motor_time_constant == pytest.approx(
        p.motor_time_constant if rotor == "lagged" else 0.0, rel=1e-7)
    assert (vehicle.rotor_speed is not None) == (rotor == "speed")


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("rotor", ("ideal", "speed"))
@pytest.mark.parametrize("euler", [(0.0, 0.0, 0.0), (0.3, -0.2, 1.1)])
def test_allocation_self_test_per_preset(name, rotor, euler):
    """Known f1..f4 into MuJoCo: the actuator wrench on the free joint is eq. 4 with the
    Vehicle's (read-back) arm and c (force = ctrl on both kinds)."""
    model, vehicle, h = build(VehicleParams(preset=name, rotor=rotor))
    f = PRESETS[name].thrust_max * np.array([0.2, 0.5, 0.8, 0.1])
    force_world, torque_body, applied = free_joint_wrench(model, h, f, np.array(euler))
    np.testing.assert_array_equal(applied, f)
    expected = allocation_matrix(vehicle.arm, vehicle.yaw_moment_coeff) @ f
    scale = np.array([1.0, vehicle.arm, vehicle.arm, vehicle.yaw_moment_coeff]) * f.sum()
    np.testing.assert_allclose(force_world, rotation_matrix(np.array(euler)) @ [0, 0, expected[0]],
                               atol=1e-13 * scale[0])
    np.testing.assert_allclose(torque_body, expected[1:], atol=1e-13 * scale[1])


@pytest.mark.parametrize("name", NAMES)
def test_geometry_is_the_presets(name):
    p = PRESETS[name]
    model, vehicle, h = build(VehicleParams(preset=name))
    sites = model.site_pos[h.sites]
    np.testing.assert_allclose(sites[:, :2], p.arm * np.array(QUADRANTS), rtol=1e-15)
    discs = [model.geom(f"rotor{i}") for i in range(1, 5)]
    for disc, site in zip(discs, sites, strict=True):
        np.testing.assert_allclose(model.geom_pos[disc.id][:2], site[:2], rtol=1e-15)
        radius = model.geom_size[disc.id][0]
        assert radius < p.arm  # neighbouring discs (2 l apart) do not overlap
        if p.geometry is not None:
            assert radius == p.geometry.rotor_radius
    feet = [model.geom(n).id for n in FEET]
    assert np.all(model.geom_pos[feet][:, 2] < 0.0)  # below the CoM
    lowest = -model.geom_pos[feet][:, 2] + model.geom_size[feet][:, 0]
    assert vehicle.rest_height == pytest.approx(lowest.max(), rel=1e-15)
    if p.geometry is not None:
        g = p.geometry
        signs = np.column_stack([np.array(QUADRANTS), np.ones(4)])
        np.testing.assert_allclose(model.geom_pos[feet], signs * np.array(g.foot), rtol=1e-15)
        np.testing.assert_allclose(model.geom_size[model.geom("hull").id], g.hull)
        np.testing.assert_allclose(model.geom_size[model.geom("hull_collision").id],
                                   g.hull_collision)
    # the vehicle stands on its feet: body and rotors clear the ground at rest
    assert vehicle.rest_height > model.geom_size[model.geom("hull_collision").id][2]


def test_a_crazyflie_is_a_92_mm_frame():
    """Motor to motor across the diagonal 92 mm, 46 mm props: not a shrunken 1.5 kg frame."""
    model, vehicle, h = build(VehicleParams(preset="crazyflie2"))
    sites = model.site_pos[h.sites]
    assert np.linalg.norm(sites[0] - sites[2]) == pytest.approx(0.092, rel=1e-12)
    assert 2 * model.geom_size[model.geom("rotor1").id][0] == pytest.approx(0.046, abs=1e-3)
    assert vehicle.rest_height == pytest.approx(0.020, rel=1e-12)
    paper_model, _, _ = build()
    ratio = vehicle.arm / PAPER.arm
    for name in ("hull", "foot1", "leg1"):  # every part scaled, not only the arms
        small = model.geom_size[model.geom(name).id][0]
        big = paper_model.geom_size[paper_model.geom(name).id][0]
        assert small < 0.5 * big
    assert ratio < 0.1


@pytest.mark.parametrize("name", NAMES)
def test_hover_key_holds_the_preset_still(name):
    model, vehicle, _ = build(VehicleParams(preset=name))
    key = model.key("hover")
    np.testing.assert_allclose(key.ctrl, vehicle.mass * vehicle.gravity / 4.0, rtol=1e-15)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, key.id)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.qacc, 0.0, atol=1e-9)


@pytest.mark.parametrize("name", NAMES)
def test_random_controls_raise_no_mujoco_warning(name):
    """Menagerie's model test: the scene stepped with random rotor commands warns of
    nothing (contacts, feet and hull on the ground included)."""
    model, vehicle, h = build(VehicleParams(preset=name, rotor="lagged"))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    for _ in range(400):
        data.ctrl[h.actuators] = rng.uniform(0.0, vehicle.thrust_max, 4)
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning)
    assert np.all(np.isfinite(data.qpos))


def test_explicit_keys_override_the_preset():
    p = PRESETS["crazyflie2"]
    params = VehicleParams(preset="crazyflie2", mass=0.032, rotor="speed", spin_down=0.1)
    resolved = resolve(params)
    assert (resolved.mass, resolved.spin_down) == (0.032, 0.1)
    assert (resolved.inertia, resolved.spin_up, resolved.kf) == (p.inertia, p.spin_up, p.kf)
    assert resolve(resolved) == resolved
    _, vehicle, _ = build(params)
    assert vehicle.mass == 0.032
    assert vehicle.rotor_speed.spin_down == 0.1
    # a longer arm moves the rotors out and keeps the discs' share of it
    model, vehicle, _ = build(VehicleParams(preset="crazyflie2", arm=2 * p.arm))
    assert vehicle.arm == pytest.approx(2 * p.arm, rel=1e-15)
    assert model.geom_size[model.geom("rotor1").id][0] == pytest.approx(
        2 * p.geometry.rotor_radius, rel=1e-15)
    # nominal: the preset's published body with the scenario's rotors
    assert nominal(VehicleParams(preset="x500", mass=2.5, rotor="lagged", thrust_max=9.0)) \
        == VehicleParams(preset="x500", rotor="lagged", thrust_max=9.0)


def test_paper_preset_is_the_mjcf_as_it_is():
    """The paper preset writes no body value: the MJCF's are Table I's (and a scenario's own
    MJCF keeps its own); its rotor numbers are today's defaults."""
    resolved = resolve(VehicleParams())
    assert (resolved.mass, resolved.inertia, resolved.arm) == (None, None, None)
    assert (resolved.thrust_max, resolved.motor_time_constant) == (7.3575, 0.03)
    assert PAPER.thrust_max == pytest.approx(PAPER.kf * PAPER.omega_max**2, rel=1e-15)
    assert PAPER.km / PAPER.kf == pytest.approx(PAPER.yaw_moment_coeff, rel=1e-15)


@pytest.mark.parametrize("name", NAMES)
def test_preset_numbers_are_consistent_and_sourced(name):
    p = PRESETS[name]
    assert p.sources and all(p.sources)
    assert p.yaw_moment_coeff == pytest.approx(p.km / p.kf, rel=1e-12)
    assert p.thrust_max == pytest.approx(p.kf * p.omega_max**2, rel=1e-12)
    ratio = 4 * p.thrust_max / (p.mass * 9.81)
    assert 1.5 < ratio < 2.5  # thrust-to-weight of a flyable quadrotor


def test_weight_scales():
    _, paper, _ = build()
    _, cf, _ = build(VehicleParams(preset="crazyflie2"))
    assert weight_scale(paper) == pytest.approx(1.5 * 9.81, rel=1e-15)
    assert weight_scale(cf) == pytest.approx(0.027 * 9.81, rel=1e-15)
    assert torque_weight_scale(paper) == pytest.approx(1.0, rel=1e-15)
    assert abs(PAPER_WEIGHT_MOMENT - 4.85595) < 1e-12
    assert torque_weight_scale(cf) == pytest.approx(0.027 * 9.81 * cf.arm / 4.85595, rel=1e-12)


def test_weight_scales_use_the_vehicles_own_gravity():
    """weight_scale is m g with the simulated vehicle's g (the scene's gravity, not the
    presets' 9.81): 2 kg under the Moon's 1.62 m/s^2 weigh 3.24 N; the torque factor is
    m g l over the paper vehicle's 1.5 * 9.81 * 0.33 N m."""
    from types import SimpleNamespace

    moon = SimpleNamespace(mass=2.0, gravity=1.62, arm=0.2)
    assert weight_scale(moon) == pytest.approx(3.24, rel=1e-15)
    assert torque_weight_scale(moon) == pytest.approx(2.0 * 1.62 * 0.2 / (1.5 * 9.81 * 0.33),
                                                      rel=1e-15)


def test_scenario_keys_pick_the_preset_and_real_is_lagged():
    case2 = ROOT / "scenarios" / "case2_vtol.toml"
    s = load_scenario(case2, ["vehicle.preset='x500'", "vehicle.rotor='real'"])
    assert (s.vehicle.preset, s.vehicle.rotor) == ("x500", "lagged")
    assert build(s.vehicle, s.sim)[1].thrust_max == pytest.approx(8.54858, rel=1e-12)


# ----------------------------------------------------------------------------- hover
#: Switching gains K_s (N m) per preset: Table II's 3 N m scaled to the inertia (roughly
#: K_s ~ I), so the switching term is the same angular acceleration on each vehicle.
KS = {"paper": "[3.0, 3.0, 3.0]", "crazyflie2": "[1e-3, 1e-3, 1e-3]",
      "x500": "[0.3, 0.3, 0.05]"}


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("rotor", ("ideal", "lagged"))
@pytest.mark.parametrize("kind", ("intsm", "pid"))
def test_every_preset_hovers(name, rotor, kind):
    """Case 2's scenario with the preset, started 0.5 m up and holding that point for 2 s,
    no disturbance, the controller designed for the preset (plant_model = exact). intsm keeps
    Table II but K_s (:data:`KS`); pid's gains are accelerations and bandwidths, so its
    defaults suit every preset."""
    gains = [f"controller.ks={KS[name]}"] if kind == "intsm" else []
    scenario = load_scenario(ROOT / "scenarios" / "case2_vtol.toml", [
        f"vehicle.preset='{name}'", f"vehicle.rotor='{rotor}'", f"controller.kind='{kind}'",
        "reference.kind='hover'", "initial.position=[0, 0, 0.5]", "controller.plant_model="
        "'exact'", "disturbance.wind.kind='none'", "disturbance.torque.kind='none'",
        "sim.duration=2.0", *gains])
    flight = Flight.mujoco(scenario)
    result = flight.run()
    assert result.status == "completed", result.reason
    traj = result.trajectory
    error = np.array([traj.column("state", a)[-200:] for a in "xyz"]).T - flight.start_position
    assert np.abs(error).max() < 0.02  # m: within 2 cm over the last 0.2 s
    tilt = np.abs(np.array([traj.column("state", a) for a in ("phi", "theta")]))
    assert tilt.max() < 0.05  # rad


# The sources' own numbers, typed from them (not from presets.py): a preset that drifts
# from its source fails here, not only a compile that drifts from its preset.
SOURCE_NUMBERS = {
    # MuJoCo Menagerie cf2.xml; RotorPy crazyflie_params.py (Förster 2015)
    "crazyflie2": dict(mass=0.027, inertia=(2.3951e-5, 2.3951e-5, 3.2347e-5), kf=2.3e-8,
                       km=7.8e-10, spin_up=0.072, spin_down=0.072, omega_max=2500.0),
    # PX4 Tools/simulation/gz/models/x500/model.sdf
    "x500": dict(mass=2.0, inertia=(0.02166666666666667, 0.02166666666666667, 0.04),
                 kf=8.54858e-06, km=0.016 * 8.54858e-06, spin_up=0.0125, spin_down=0.025,
                 omega_max=1000.0),
}


@pytest.mark.parametrize("preset", sorted(SOURCE_NUMBERS))
def test_a_compiled_preset_has_its_sources_numbers(preset):
    want = SOURCE_NUMBERS[preset]
    _, vehicle, _ = build(VehicleParams(preset=preset, rotor="speed"))
    motors = vehicle.rotor_speed
    assert vehicle.mass == pytest.approx(want["mass"], rel=1e-12)
    np.testing.assert_allclose(vehicle.inertia, want["inertia"], rtol=1e-9)
    for key in ("kf", "km", "spin_up", "spin_down", "omega_max"):
        assert getattr(motors, key) == pytest.approx(want[key], rel=1e-12), key


def test_a_heavier_x500_keeps_its_rotors_drag_coefficient():
    """RotorPy / Gazebo rotor drag, H = sum_i k_d omega_i v (k_d = rotorDragCoefficient
    8.06428e-5, a property of the rotor), at hover omega_i = sqrt(m g / (4 k_f)): by hand at
    the preset's 2 kg and at a 2.6 kg vehicle.mass (0.2443 and 0.2786 N s/m), as
    [vehicle.aero]'s k_r and as eq. 1's K. A rotor_drag given explicitly is the scenario's
    own, kept as given."""
    kd, kf, g = 8.06428e-5, 8.54858e-6, 9.81
    for mass in (None, 2.6):
        m = 2.0 if mass is None else mass
        by_hand = 4.0 * kd * math.sqrt(m * g / (4.0 * kf))
        resolved = resolve(VehicleParams(preset="x500", mass=mass))
        assert resolved.aero.rotor_drag == pytest.approx(by_hand, rel=1e-12)
        # eq. 1's in-plane K of the preset is the same rotor drag (aero off, what flies)
        assert resolved.translational_drag[:2] == pytest.approx((by_hand, by_hand), rel=1e-12)
        assert resolved.translational_drag[2] == 0.0
    assert resolve(VehicleParams(preset="x500", mass=2.6)).aero.rotor_drag == pytest.approx(
        0.2786, abs=1e-4)
    own = VehicleParams(preset="x500", mass=2.6,
                        aero=dataclasses.replace(VehicleParams().aero, rotor_drag=0.3))
    assert resolve(own).aero.rotor_drag == 0.3
    assert resolve(resolve(VehicleParams(preset="x500", mass=2.6))) == resolve(
        VehicleParams(preset="x500", mass=2.6))
