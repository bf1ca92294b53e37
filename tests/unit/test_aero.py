"""Aerodynamic drag from the air-relative velocity: the quadratic body drag and the rotor
drag by hand, the frames at a tilted attitude, and a stack equal to its members bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quad_vtol.control.stacking import stack_fields
from quad_vtol.errors import ScenarioError
from quad_vtol.scenario.params import VehicleAeroParams, scenario_from_dict
from quad_vtol.sim.aero import (
    PAPER_HOVER_THRUST,
    RHO_AIR,
    AeroParams,
    aero_force,
    make_aero,
    rotor_drag_gain,
    to_body,
)
from quad_vtol.vehicle.kinematics import euler_to_quat, rotation_matrix
from quad_vtol.vehicle.presets import resolve

LEVEL = (1.0, 0.0, 0.0, 0.0)
TILT = (0.4, -0.3, 1.1)                       # (phi, theta, psi), rad
BODY_ONLY = AeroParams(drag_area=(0.02, 0.03, 0.05), rotor_drag=0.0)
ROTOR_ONLY = AeroParams(drag_area=(0.0, 0.0, 0.0), rotor_drag=0.7)


def test_quadratic_body_drag_by_hand():
    """Level: F_i = 1/2 rho C_d A_i |v_rel| v_rel_i, along the air's motion."""
    fx, fy, fz = aero_force(BODY_ONLY, (3.0, -4.0, 0.0), LEVEL)
    q = 0.5 * RHO_AIR * 5.0
    assert (fx, fy, fz) == pytest.approx((q * 0.02 * 3.0, q * 0.03 * -4.0, 0.0), rel=1e-15)
    up = aero_force(BODY_ONLY, (0.0, 0.0, 2.0), LEVEL)            # doubling v: 4 F
    assert up == pytest.approx((0.0, 0.0, 0.5 * RHO_AIR * 0.05 * 4.0), rel=1e-15)
    assert aero_force(BODY_ONLY, (0.0, 0.0, 4.0), LEVEL)[2] == pytest.approx(4 * up[2])
    iso = AeroParams(drag_area=(0.02, 0.02, 0.02), rotor_drag=0.0)
    v = np.array([1.5, -0.7, 2.2])
    f = np.array(aero_force(iso, tuple(v), euler_to_quat(*TILT)))   # isotropic: along v_rel
    np.testing.assert_allclose(f, 0.5 * RHO_AIR * 0.02 * np.linalg.norm(v) * v, rtol=1e-14)


def test_no_relative_velocity_no_force():
    for params in (AeroParams(), BODY_ONLY, ROTOR_ONLY):
        assert aero_force(params, (0.0, 0.0, 0.0), euler_to_quat(*TILT)) == (0.0, 0.0, 0.0)


def test_rotor_drag_is_linear_and_perpendicular_to_body_z():
    quat = euler_to_quat(*TILT)
    rot = rotation_matrix(np.array(TILT))
    z_body = rot[:, 2]
    v = np.array([2.0, -1.0, 3.0])
    f = np.array(aero_force(ROTOR_ONLY, tuple(v), quat))
    assert abs(f @ z_body) < 1e-15
    in_plane = v - (v @ z_body) * z_body
    np.testing.assert_allclose(f, 0.7 * in_plane, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(aero_force(ROTOR_ONLY, tuple(2 * v), quat), 2 * f, rtol=1e-14)


def test_frames_at_a_tilted_attitude_agree_with_the_rotation_matrix():
    """F = R F_body(R^T v_rel), R = Rz Ry Rx built from the Euler angles."""
    params = AeroParams()
    rot = rotation_matrix(np.array(TILT))
    quat = euler_to_quat(*TILT)
    v = np.array([4.0, 1.0, -0.5])
    vb = rot.T @ v
    np.testing.assert_allclose(to_body(quat, tuple(v)), vb, rtol=1e-14, atol=1e-15)
    body = (0.5 * params.air_density * np.linalg.norm(vb) * np.array(params.drag_area) * vb
            + params.rotor_drag * vb * np.array([1.0, 1.0, 0.0]))
    np.testing.assert_allclose(aero_force(params, tuple(v), quat), rot @ body, rtol=1e-13)


def test_rotor_drag_scales_with_the_rotor_speeds():
    """RotorPy: sum of omega_i = sqrt(f_i / k_eta): 1 at hover, 2 at four times the thrust,
    and a rotor pushing nothing (or backwards) adds nothing."""
    p = AeroParams()
    hover = PAPER_HOVER_THRUST / 4
    assert rotor_drag_gain(p) == p.rotor_drag
    assert rotor_drag_gain(p, (hover,) * 4) == pytest.approx(p.rotor_drag, rel=1e-15)
    assert rotor_drag_gain(p, (4 * hover,) * 4) == pytest.approx(2 * p.rotor_drag, rel=1e-15)
    assert rotor_drag_gain(p, (hover, hover, 0.0, -1.0)) == pytest.approx(p.rotor_drag / 2)


def test_a_stack_gives_every_member_exactly_its_own_force():
    rng = np.random.default_rng(11)
    n = 5
    members = [AeroParams(drag_area=tuple(rng.uniform(0.0, 0.05, 3)),
                          rotor_drag=float(rng.uniform(0.0, 1.0)),
                          hover_thrust=float(rng.uniform(5.0, 20.0)),
                          air_density=float(rng.uniform(1.0, 1.3))) for _ in range(n)]
    stacked = stack_fields(members)
    for _ in range(20):
        quats = [euler_to_quat(*rng.uniform(-1.0, 1.0, 3)) for _ in range(n)]
        v = rng.uniform(-8.0, 8.0, (n, 3))
        forces = rng.uniform(-1.0, 8.0, (n, 4))
        got = aero_force(stacked, tuple(v.T), tuple(np.array(quats).T), tuple(forces.T))
        for i, m in enumerate(members):
            one = aero_force(m, tuple(float(x) for x in v[i]), quats[i],
                             tuple(float(f) for f in forces[i]))
            assert tuple(float(g[i]) for g in got) == one


def test_the_vehicle_aero_table():
    assert make_aero(VehicleAeroParams(), 14.7) is None            # off in the paper
    sc = scenario_from_dict({"vehicle": {"aero": {"enabled": True, "rotor_drag": 0.5}}})
    with pytest.raises(ValueError, match="unset"):
        make_aero(sc.vehicle.aero, 9.81)                          # drag_area: the preset's
    params = make_aero(resolve(sc.vehicle).aero, 9.81)
    assert params == AeroParams(drag_area=AeroParams().drag_area, rotor_drag=0.5,
                                hover_thrust=9.81, air_density=RHO_AIR)
    with pytest.raises(ScenarioError, match="enabled = true") as info:
        scenario_from_dict({"vehicle": {"aero": {"drag_area": 0.01}}})
    assert info.value.key == "vehicle.aero.drag_area"
    # the defaults: RotorPy's Hummingbird scaled to the 1.5 kg vehicle
    hummingbird = 2 * np.array([0.5e-2, 0.5e-2, 1e-2]) / RHO_AIR * (0.5 / 0.34) ** 2
    np.testing.assert_allclose(AeroParams().drag_area, hummingbird, rtol=0.03)
    omega = math.sqrt(0.5 * 9.81 / 4 / 5.57e-6)
    assert AeroParams().rotor_drag == pytest.approx(4 * 1.19e-4 * omega / 0.5 * 1.5, rel=0.01)


@pytest.mark.parametrize(("preset", "drag_area", "rotor_drag"), [
    # paper: the Hummingbird's 2 c_D / rho scaled by (0.5 m / 0.34 m)^2, rounded; its
    # 4 k_d omega_hover per kg (0.45 1/s) times 1.5 kg
    ("paper", (0.018, 0.018, 0.035), 0.67),
    # RotorPy's Crazyflie: c_D = 0; k_d = 1.02506e-6 kg/rad at omega_hover =
    # sqrt(0.027 kg 9.81 / (4 2.3e-8)) = 1696.8 rad/s, four rotors: 6.957e-3 N s/m
    ("crazyflie2", (0.0, 0.0, 0.0), 4 * 1.02506e-6 * 1696.8),
    # X500: the Hummingbird's areas (8.163e-3, 8.163e-3, 1.633e-2 m^2) times its span
    # 2 sqrt(2) 0.174 = 0.4921 m over 0.34 m, squared (2.095); Gazebo's
    # rotorDragCoefficient 8.06428e-5 at omega_hover = sqrt(2 kg 9.81 / (4 8.54858e-6)) =
    # 757.5 rad/s, four rotors: 0.2443 N s/m
    ("x500", (0.01710, 0.01710, 0.03421), 4 * 8.06428e-5 * 757.5),
])
def test_unset_drag_is_the_presets_own(preset, drag_area, rotor_drag):
    """Each preset's [vehicle.aero] values against its sources' numbers worked by hand; a
    scenario's own value wins."""
    sc = scenario_from_dict({"vehicle": {"preset": preset, "aero": {"enabled": True}}})
    aero = resolve(sc.vehicle).aero
    np.testing.assert_allclose(aero.drag_area, drag_area, rtol=1e-3, atol=1e-12)
    assert aero.rotor_drag == pytest.approx(rotor_drag, rel=1e-4)
    own = scenario_from_dict({"vehicle": {"preset": preset,
                                          "aero": {"enabled": True, "rotor_drag": 0.1}}})
    assert resolve(own.vehicle).aero.rotor_drag == 0.1
    assert resolve(own.vehicle).aero.drag_area == aero.drag_area


def test_the_default_coefficients_hold_at_the_paper_vehicles_hover():
    """The defaults are the paper's 1.5 kg vehicle: four rotors at m g / 4 = 1.5 * 9.81 / 4 N
    (written out, not through PAPER_HOVER_THRUST) give the hover rotor drag k_r = 0.67 N s/m
    (sum sqrt(f_i) / (2 sqrt(m g)) = 1; a 10 % wrong m or g would be ~5 % off)."""
    assert rotor_drag_gain(AeroParams(), (1.5 * 9.81 / 4,) * 4) == pytest.approx(0.67,
                                                                                  rel=1e-12)
