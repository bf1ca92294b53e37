"""Vehicle presets (``vehicle.preset``): published vehicles, each number with its source.

A preset gives a vehicle's numbers (mass, inertia, arm, yaw coefficient, drag, rotor limits,
motor time constants, rotor-speed coefficients) and its geometry (hull, arms, rotor discs,
legs, feet, collision geoms), which :func:`quad_vtol.vehicle.model.build` applies to the MJCF
through MjSpec. Explicit ``[vehicle]`` keys override the preset's numbers
(:func:`resolve`).

- ``paper``: the paper's Table I vehicle, i.e. ``models/quadrotor.xml`` as it is (its body
  values are the MJCF's own, so a scenario's own MJCF file keeps its values; the rotor numbers
  the paper leaves open are assumptions, docs/assumptions.md).
- ``crazyflie2``: the Bitcraze Crazyflie 2.x (27 g, 92 mm motor-to-motor diagonal).
- ``x500``: the Holybro X500 as PX4 simulates it (PX4-Autopilot,
  ``Tools/simulation/gz/models/x500/model.sdf``).

Frames and units as in :class:`quad_vtol.vehicle.model.Vehicle`: body FLU at the CoM, SI.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from quad_vtol.scenario.params import RHO_AIR, VehicleParams

Vec3 = tuple[float, float, float]

#: g used to derive hover-point values of the presets (the scene's gravity), m/s^2.
G = 9.81


@dataclass(frozen=True)
class Geometry:
    """The MJCF's shapes for one vehicle, body frame FLU, m. Each (x, y, z) is the first
    quadrant's; rotor, leg and foot i take the signs of thrust site i (eq. 4's X layout:
    (+, -), (-, -), (-, +), (+, +)).

    Attributes:
        hull: half sizes of the visual body box.
        hull_collision: half sizes of the body's collision box.
        arm_radius: radius of the arm capsules (centre to each rotor).
        rotor_radius: rotor (propeller) disc radius.
        rotor_half_height: half thickness of the disc.
        rotor_height: height of the disc above the arms' plane.
        leg_radius: radius of the leg capsules.
        leg_top: where each leg leaves the body.
        foot: centre of each foot sphere (z < 0: below the CoM).
        foot_radius: radius of the foot spheres (the collision geoms on the ground).
        camera_scale: factor on the chase camera's offset (1: the MJCF's 1.5 kg frame).
    """

    hull: Vec3
    hull_collision: Vec3
    arm_radius: float
    rotor_radius: float
    rotor_half_height: float
    rotor_height: float
    leg_radius: float
    leg_top: Vec3
    foot: Vec3
    foot_radius: float
    camera_scale: float


@dataclass(frozen=True)
class VehiclePreset:
    """One vehicle's published numbers (SI; the fields of :class:`VehicleParams` they fill).

    Attributes:
        name: the ``vehicle.preset`` value.
        mass: kg. inertia: principal (I_x, I_y, I_z), kg m^2.
        arm: l of eq. 4, m (rotor offset along body x and y: the centre-to-rotor distance
            over sqrt 2).
        yaw_moment_coeff: c of eq. 4, m (= km / kf).
        translational_drag: (K_x, K_y, K_z) of eq. 1, N s/m.
        rotational_drag: (K_phi, K_theta, K_psi) of eq. 2.
        thrust_max: per-rotor force limit of the lagged rotor, N (= kf omega_max^2).
        motor_time_constant: the lagged rotor's first-order lag, s.
        kf, km, spin_up, spin_down, omega_min, omega_max, esc_delay: the rotor-speed model
            (:class:`quad_vtol.vehicle.rotors.RotorSpeedModel`).
        aero_drag_area: ``vehicle.aero.drag_area`` when unset, C_d A per body axis, m^2.
        aero_rotor_drag: ``vehicle.aero.rotor_drag`` when unset, k_r at hover, N s/m.
        geometry: the MJCF's shapes, or None to keep the MJCF's own.
        body_from_mjcf: the body values (mass to rotational_drag) are the MJCF's own, not
            written into it (the paper preset: a scenario's own MJCF keeps its values).
        sources: where each number comes from.
    """

    name: str
    mass: float
    inertia: Vec3
    arm: float
    yaw_moment_coeff: float
    translational_drag: Vec3
    rotational_drag: Vec3
    thrust_max: float
    motor_time_constant: float
    kf: float
    km: float
    spin_up: float
    spin_down: float
    omega_min: float
    omega_max: float
    esc_delay: int
    aero_drag_area: Vec3
    aero_rotor_drag: float
    geometry: Geometry | None
    body_from_mjcf: bool
    sources: tuple[str, ...]


def _hover_speed(kf: float, mass: float) -> float:
    """Rotor speed at hover, rad/s: k_f omega^2 = m g / 4."""
    return math.sqrt(mass * G / (4.0 * kf))


def _rotor_drag(per_rotor: Vec3, kf: float, mass: float) -> Vec3:
    """Linear drag of four rotors at hover, N s/m per axis: RotorPy's and Gazebo's rotor drag
    is F = -k omega v per rotor (k in N s/m per rad/s), linear in v at a fixed omega."""
    omega = _hover_speed(kf, mass)
    return tuple(4.0 * k * omega for k in per_rotor)  # type: ignore[return-value]


#: RotorPy's AscTec Hummingbird (rotorpy/vehicles/hummingbird_params.py): parasitic drag
#: c_D = (0.5e-2, 0.5e-2, 1e-2) kg/m per body axis, motor-to-motor span 2 x 0.17 m.
_HB_CD, _HB_SPAN = (0.5e-2, 0.5e-2, 1e-2), 0.34


def _scaled_drag_area(span: float) -> Vec3:
    """C_d A (m^2) per body axis of a frame of motor-to-motor span ``span`` (m): the
    Hummingbird's 2 c_D / rho (1/2 rho C_d A = c_D, rho = RHO_AIR) times
    (span / 0.34)^2, the frontal area growing with the frame's square."""
    return tuple(2.0 * c / RHO_AIR * (span / _HB_SPAN) ** 2 for c in _HB_CD)  # type: ignore


# --------------------------------------------------------------------------- paper (Table I)
# Body: Table I (m, I, l, K, K_phi..psi); c = 0.016 m is an assumption (docs/assumptions.md),
# as are the rotor numbers the paper does not give: thrust-to-weight 2 (f_max = 2 m g / 4 =
# 7.3575 N), a 30 ms lag, and for rotor = "speed" omega_max = 1000 rad/s (a 10-inch class
# motor, as the X500's), so kf = f_max / omega_max^2 and km = c kf.
_PAPER_OMEGA_MAX = 1000.0
_PAPER_KF = 7.3575 / _PAPER_OMEGA_MAX**2
PAPER = VehiclePreset(
    name="paper", mass=1.5, inertia=(0.075, 0.075, 0.13), arm=0.33, yaw_moment_coeff=0.016,
    translational_drag=(0.01, 0.01, 0.01), rotational_drag=(0.012, 0.012, 0.012),
    thrust_max=7.3575, motor_time_constant=0.03,
    kf=_PAPER_KF, km=0.016 * _PAPER_KF, spin_up=0.03, spin_down=0.03, omega_min=0.0,
    omega_max=_PAPER_OMEGA_MAX, esc_delay=0,
    aero_drag_area=(0.018, 0.018, 0.035), aero_rotor_drag=0.67,   # docs/scenarios.md
    geometry=None, body_from_mjcf=True,
    sources=("Table I of the paper (m, I, l, K, K_phi, K_theta, K_psi; models/quadrotor.xml)",
             "assumptions (docs/assumptions.md): c = 0.016 m, thrust-to-weight 2, 30 ms lag, "
             "omega_max = 1000 rad/s"))

# --------------------------------------------------------------------------- Crazyflie 2.x
# mass, inertia: MuJoCo Menagerie bitcraze_crazyflie_2/cf2.xml (<inertial mass="0.027"
#   diaginertia="2.3951e-5 2.3951e-5 3.2347e-5">, from the datasheet and Landry 2015's
#   identification, as its README says).
# arm: 92 mm motor-to-motor diagonal (Bitcraze datasheet), i.e. 46 mm centre to motor (the
#   Crazyflie firmware's CRAZYFLIE_ARM_LENGTH = 0.046 m, "based on Förster's system
#   identification"), so l = 0.046 / sqrt 2.
# kf, km, tau, omega limits, rotor drag: RotorPy rotorpy/vehicles/crazyflie_params.py ("See
#   System Identification of the Crazyflie 2.0 Nano Quadrocopter, Förster 2015"): k_eta =
#   2.3e-8 N/(rad/s)^2, k_m = 7.8e-10 N m/(rad/s)^2, tau_m = 0.072 s (one constant: spin-up =
#   spin-down), rotor_speed_min 0, rotor_speed_max 2500 rad/s (f_max = 0.144 N, thrust-to-
#   weight 2.2), k_d = 1.02506e-6 and k_z = 7.553e-7 kg/rad (rotor drag F = -k omega v,
#   taken at hover: K = 4 k omega_hover); parasitic drag c_D = 0 there; no ESC delay.
# geometry: propeller radius 23.1 mm (gym-pybullet-drones cf2x.urdf prop_radius =
#   2.31348e-2 m); body the 30 x 30 x 12 mm battery-and-board cuboid of the Crazyflie
#   parameter files; CoM 20 mm above the floor at rest (firmware CRAZYFLIE_COG_HEIGHT =
#   0.02 m): it stands on its four motor mounts, under the rotors.
_CF_KF, _CF_KM, _CF_MASS, _CF_OMEGA_MAX = 2.3e-8, 7.8e-10, 0.027, 2500.0
_CF_ARM = 0.046 / math.sqrt(2.0)
_CF_ROTOR_DRAG = _rotor_drag((1.02506e-6, 1.02506e-6, 7.553e-7), _CF_KF, _CF_MASS)
CRAZYFLIE2 = VehiclePreset(
    name="crazyflie2", mass=_CF_MASS, inertia=(2.3951e-5, 2.3951e-5, 3.2347e-5), arm=_CF_ARM,
    yaw_moment_coeff=_CF_KM / _CF_KF,
    translational_drag=_CF_ROTOR_DRAG, rotational_drag=(0.0, 0.0, 0.0),
    thrust_max=_CF_KF * _CF_OMEGA_MAX**2, motor_time_constant=0.072,
    kf=_CF_KF, km=_CF_KM, spin_up=0.072, spin_down=0.072, omega_min=0.0,
    omega_max=_CF_OMEGA_MAX, esc_delay=0,
    aero_drag_area=(0.0, 0.0, 0.0), aero_rotor_drag=_CF_ROTOR_DRAG[0],
    geometry=Geometry(hull=(0.015, 0.015, 0.006), hull_collision=(0.015, 0.015, 0.006),
                      arm_radius=0.002, rotor_radius=0.0231, rotor_half_height=0.0005,
                      rotor_height=0.008, leg_radius=0.0035,
                      leg_top=(_CF_ARM, _CF_ARM, -0.004), foot=(_CF_ARM, _CF_ARM, -0.017),
                      foot_radius=0.003, camera_scale=0.12),
    body_from_mjcf=False,
    sources=("MuJoCo Menagerie bitcraze_crazyflie_2/cf2.xml: mass 0.027 kg, diaginertia "
             "2.3951e-5 2.3951e-5 3.2347e-5 kg m^2 (Landry 2015)",
             "Bitcraze: 92 mm motor-to-motor diagonal; firmware CRAZYFLIE_ARM_LENGTH 0.046 m, "
             "CRAZYFLIE_COG_HEIGHT 0.02 m (after Förster 2015)",
             "RotorPy rotorpy/vehicles/crazyflie_params.py (after Förster 2015): k_eta 2.3e-8, "
             "k_m 7.8e-10, tau_m 0.072 s, rotor speed 0..2500 rad/s, k_d 1.02506e-6, "
             "k_z 7.553e-7",
             "gym-pybullet-drones cf2x.urdf: prop_radius 2.31348e-2 m"))

# --------------------------------------------------------------------------- X500 (PX4 Gazebo)
# PX4-Autopilot Tools/simulation/gz/models/x500/model.sdf:
#   base_link <mass> 2.0, <inertia> ixx = iyy = 0.02166666666666667, izz = 0.04 (the four
#   16 g rotor links are left out);
#   rotor_i <pose> (+-0.174, +-0.174, 0.06): l = 0.174 m, discs 0.06 m above the arms; rotor
#   collision box 0.2792 m long: disc radius 0.1396 m;
#   MulticopterMotorModel: motorConstant 8.54858e-06 N/(rad/s)^2, momentConstant 0.016 m
#   (km = 0.016 kf), timeConstantUp 0.0125 s, timeConstantDown 0.025 s, maxRotVelocity
#   1000 rad/s (f_max = 8.55 N, thrust-to-weight 1.74), rotorDragCoefficient 8.06428e-05
#   (F = -k omega v perpendicular to the rotor axis; taken at hover: K_x = K_y =
#   4 k omega_hover, K_z = 0); <velocity_decay/> empty: no body angular damping;
#   base_link_collision_0 box 0.3536 x 0.3536 x 0.05 m; landing skids (collision_3, _4) at
#   y = +-0.132 m, z = -0.2195 m, 0.25 m long, 15 mm thick; struts (collision_1, _2) from
#   y = +-0.062 m, z = -0.024 m.
# The lagged rotor takes the spin-up constant (the thrust rise the controller waits for).
_X5_KF, _X5_MASS = 8.54858e-06, 2.0
_X5_ROTOR_DRAG = _rotor_drag((8.06428e-05, 8.06428e-05, 0.0), _X5_KF, _X5_MASS)
X500 = VehiclePreset(
    name="x500", mass=_X5_MASS, inertia=(0.02166666666666667, 0.02166666666666667, 0.04),
    arm=0.174, yaw_moment_coeff=0.016,
    translational_drag=_X5_ROTOR_DRAG, rotational_drag=(0.0, 0.0, 0.0),
    thrust_max=_X5_KF * 1000.0**2, motor_time_constant=0.0125,
    kf=_X5_KF, km=0.016 * _X5_KF, spin_up=0.0125, spin_down=0.025, omega_min=0.0,
    omega_max=1000.0, esc_delay=0,
    aero_drag_area=_scaled_drag_area(2.0 * math.sqrt(2.0) * 0.174),
    aero_rotor_drag=_X5_ROTOR_DRAG[0],
    geometry=Geometry(hull=(0.06, 0.06, 0.025), hull_collision=(0.1768, 0.1768, 0.025),
                      arm_radius=0.008, rotor_radius=0.1396, rotor_half_height=0.002,
                      rotor_height=0.06, leg_radius=0.0075, leg_top=(0.05, 0.062, -0.024),
                      foot=(0.125, 0.132, -0.2195), foot_radius=0.0075, camera_scale=0.6),
    body_from_mjcf=False,
    sources=("PX4-Autopilot Tools/simulation/gz/models/x500/model.sdf: base_link mass and "
             "inertia, rotor poses, MulticopterMotorModel (motorConstant, momentConstant, "
             "timeConstantUp/Down, maxRotVelocity, rotorDragCoefficient), collision boxes",))

#: Every preset by its ``vehicle.preset`` name.
PRESETS: dict[str, VehiclePreset] = {p.name: p for p in (PAPER, CRAZYFLIE2, X500)}

#: VehicleParams fields a preset fills when the scenario leaves them unset: body values ...
BODY_FIELDS = ("mass", "inertia", "arm", "yaw_moment_coeff", "translational_drag",
               "rotational_drag")
#: ... and rotor values.
ROTOR_FIELDS = ("thrust_max", "motor_time_constant", "kf", "km", "spin_up", "spin_down",
                "omega_min", "omega_max", "esc_delay")
#: ... and the drag of [vehicle.aero] (the preset's ``aero_<name>``).
AERO_FIELDS = ("drag_area", "rotor_drag")


def preset(name: str) -> VehiclePreset:
    """The preset called ``name`` (``vehicle.preset``)."""
    return PRESETS[name]


def resolve(params: VehicleParams) -> VehicleParams:
    """``params`` with every unset (None) number taken from its preset: explicit keys win.

    The paper preset leaves the body values unset (the MJCF's own, Table I for the shipped
    file); every preset fills the rotor values and the drag of [vehicle.aero] (its rotor
    drag, taken at its own mass, scaled by sqrt(m / m_preset) for a ``mass`` of the
    scenario's: the same rotors, at the hover speed of that mass; so is the eq. 1 drag of the
    presets that fill it, the Crazyflie's and the X500's, which is that rotor drag). Resolving
    twice changes nothing.

    Args:
        params: a scenario's ``[vehicle]`` table.

    Returns:
        The same table with the preset's numbers where ``params`` had None.
    """
    p = preset(params.preset)
    names = ROTOR_FIELDS if p.body_from_mjcf else BODY_FIELDS + ROTOR_FIELDS
    filled: dict = {n: getattr(p, n) for n in names if getattr(params, n) is None}
    aero = {n: getattr(p, f"aero_{n}") for n in AERO_FIELDS if getattr(params.aero, n) is None}
    if params.mass is not None:
        # the preset's rotor drag 4 k_d omega_hover holds at its own mass; the same rotors at
        # another mass hover at omega ~ sqrt(m g): it scales with sqrt(m / m_preset), both as
        # [vehicle.aero]'s k_r and as the eq. 1 drag of the presets whose K is that drag
        scale = math.sqrt(params.mass / p.mass)
        if "rotor_drag" in aero:
            aero["rotor_drag"] = p.aero_rotor_drag * scale
        if "translational_drag" in filled:
            filled["translational_drag"] = tuple(k * scale for k in p.translational_drag)
    if aero:
        filled["aero"] = dataclasses.replace(params.aero, **aero)
    return dataclasses.replace(params, **filled) if filled else params


def nominal(params: VehicleParams) -> VehicleParams:
    """The vehicle a controller with ``controller.plant_model = "nominal"`` is designed for:
    the preset's published body values with the scenario's MJCF, rotor kind and rotor
    numbers (its mass, inertia, arm, c, drag and thrust_scale changes are model error)."""
    keep = {n: getattr(params, n) for n in ("model", "preset", "rotor", *ROTOR_FIELDS)}
    return VehicleParams(**keep)


#: The paper vehicle's weight moment m g l, N m (Table I: 1.5 kg, 9.81 m/s^2, 0.33 m).
PAPER_WEIGHT_MOMENT = PAPER.mass * G * PAPER.arm


def weight_scale(vehicle: Any) -> float:
    """The factor of a ``scale_to_weight`` wind force: the weight m g, N.

    Args:
        vehicle: the simulated vehicle (:class:`quad_vtol.vehicle.model.Vehicle`: ``mass``
            kg, ``gravity`` m/s^2).

    Returns:
        m g, N: a wind ``force`` of (0.1, 0, 0) with ``scale_to_weight`` is 0.1 m g along x.
    """
    return float(vehicle.mass * vehicle.gravity)


def torque_weight_scale(vehicle: Any) -> float:
    """The factor of a ``scale_to_weight`` torque disturbance: the vehicle's weight moment
    m g l over the paper vehicle's (:data:`PAPER_WEIGHT_MOMENT`), dimensionless.

    Table I's d(t) (N m, made for the paper vehicle) times this factor is the same share of
    every vehicle's roll and pitch authority (1 for Table I's vehicle).

    Args:
        vehicle: the simulated vehicle (``mass`` kg, ``gravity`` m/s^2, ``arm`` m).
    """
    return float(vehicle.mass * vehicle.gravity * vehicle.arm / PAPER_WEIGHT_MOMENT)
