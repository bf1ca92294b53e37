"""The aerodynamic force from the air-relative velocity: body (parasitic) and rotor drag.

RotorPy's model (spencerfolk/rotorpy, ``vehicles/multirotor.py``, ``compute_body_wrench``),
written for the air-relative velocity ``v_rel = w - v`` (world, m/s: the air's velocity as the
vehicle sees it, so the force points along it) and taken to the body frame FLU at attitude
quat (w, x, y, z):

- body drag, quadratic: ``D = 1/2 rho diag(C_d A) |v_rel| v_rel`` (RotorPy:
  ``-|v_air| diag(c_D) v_air`` with c_D = 1/2 rho C_d A per body axis, v_air = -v_rel);
- rotor (H-force) drag, linear, in the rotor plane (body x-y): ``H = k_r v_rel_xy``, where
  RotorPy sums ``-k_d omega_i v_air`` over the rotors. Without rotor speeds k_r is the value at
  hover; given the rotor forces f_i it scales as RotorPy's sum of omega_i = sqrt(f_i / k_eta):
  ``k_r sum_i sqrt(f_i) / (2 sqrt(T_hover))`` (1 at f_i = T_hover / 4).

Left out (small at a quadrotor's speeds, or another model's business): RotorPy's induced
inflow along body z (k_z, a change of thrust), the body-rate part of each rotor's local
airspeed, blade flapping moments, and the torque of unequal rotor drags about the centre of
mass. Both forces act at the centre of mass.

Elementwise: every value is a float for one run, or an array with the member axis last for a
batch (:func:`quad_vtol.control.stacking.stack_fields` stacks :class:`AeroParams`), with the
same bits (arithmetic and sqrt only).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from quad_vtol.control.elementwise import Value, ops
from quad_vtol.control.signals import Axes
from quad_vtol.scenario.params import RHO_AIR, VehicleAeroParams
from quad_vtol.vehicle.kinematics import rotate

#: The paper's vehicle (Table I: 1.5 kg), its hover thrust m g, N.
PAPER_HOVER_THRUST = 1.5 * 9.81


@dataclass(frozen=True)
class AeroParams:
    """Drag coefficients of one vehicle (defaults: the paper's 1.5 kg vehicle).

    Args:
        drag_area: C_d A per body axis (x, y, z), m^2. Default (0.018, 0.018, 0.035): RotorPy's
            AscTec Hummingbird (0.5 kg, 0.34 m motor-to-motor span) has c_D = (0.005, 0.005,
            0.01) kg/m, i.e. C_d A = 2 c_D / rho = (0.0082, 0.0082, 0.0163) m^2; a ~0.5 m span
            frame has (0.5 / 0.34)^2 = 2.2 times the area (mass^(2/3) scaling from 0.5 to 1.5 kg
            gives 2.1). RotorPy's Crazyflie has none (c_D = 0).
        rotor_drag: k_r, N s/m, at hover. Default 0.67: RotorPy's Hummingbird has k_d = 1.19e-4
            kg/rad per rotor at omega_hover = sqrt(m g / (4 k_eta)) = 469 rad/s, so 4 k_d
            omega_hover / m = 0.45 1/s (its Crazyflie: 0.24 1/s); the H-force goes with thrust
            times advance ratio, and the tip speeds are alike (47 and 41 m/s), so the
            per-kilogram value carries over: 0.45 1/s * 1.5 kg.
        hover_thrust: T_hover, N, the total thrust at which rotor_drag holds (m g).
        air_density: rho, kg/m^3.
    """

    drag_area: Axes = (0.018, 0.018, 0.035)
    rotor_drag: Value = 0.67
    hover_thrust: Value = PAPER_HOVER_THRUST
    air_density: Value = RHO_AIR


def to_body(quat_wxyz: Sequence[Value], v: Sequence[Value]) -> tuple[Value, Value, Value]:
    """v (world) in the body frame of attitude (w, x, y, z): the rotation by the conjugate
    quaternion (the inverse of :func:`~quad_vtol.vehicle.kinematics.rotate`). Elementwise."""
    w, x, y, z = quat_wxyz
    return rotate((w, -x, -y, -z), v)


def body_drag(params: AeroParams, v_rel_body: Sequence[Value]) -> tuple[Value, Value, Value]:
    """Quadratic body drag, N, body frame: ``1/2 rho C_d A_i |v_rel| v_rel_i`` per body axis i.

    Args:
        v_rel_body: air-relative velocity w - v in the body frame, m/s.
    """
    vx, vy, vz = v_rel_body
    speed = ops(vx).sqrt(vx * vx + vy * vy + vz * vz)
    q = 0.5 * params.air_density * speed
    ax, ay, az = params.drag_area
    return q * ax * vx, q * ay * vy, q * az * vz


def rotor_drag_gain(params: AeroParams, rotor_forces: Sequence[Value] | None = None) -> Value:
    """k_r (N s/m) at the rotors' thrusts: RotorPy's sum of k_d omega_i with omega_i =
    sqrt(f_i / k_eta), relative to hover: ``k_r sum_i sqrt(max(f_i, 0)) / (2 sqrt(T_hover))``
    for four rotors; ``rotor_drag`` itself when ``rotor_forces`` is None.

    Args:
        rotor_forces: the four rotor forces f_i, N (None: hover).
    """
    if rotor_forces is None:
        return params.rotor_drag
    xp = ops(rotor_forces[0])
    total = 0.0
    for f in rotor_forces:
        total = total + xp.sqrt(xp.maximum(f, 0.0))
    return params.rotor_drag * total / (2.0 * ops(params.hover_thrust).sqrt(params.hover_thrust))


def aero_force(params: AeroParams, v_rel_world: Sequence[Value], quat: Sequence[Value],
               rotor_forces: Sequence[Value] | None = None) -> tuple[Value, Value, Value]:
    """Body drag plus rotor drag, world frame, N.

    Args:
        params: the vehicle's coefficients (floats, or arrays with the member axis last).
        v_rel_world: air-relative velocity w - v, world frame, m/s.
        quat: attitude (w, x, y, z), body (FLU) -> world.
        rotor_forces: the four rotor forces f_i, N, to scale the rotor drag with the rotor
            speeds (:func:`rotor_drag_gain`); None: the hover value.

    Returns:
        (fx, fy, fz), N, world frame, acting at the centre of mass.
    """
    vx, vy, vz = to_body(quat, v_rel_world)
    dx, dy, dz = body_drag(params, (vx, vy, vz))
    k = rotor_drag_gain(params, rotor_forces)
    return rotate(quat, (dx + k * vx, dy + k * vy, dz))


def make_aero(params: VehicleAeroParams, hover_thrust: float) -> AeroParams | None:
    """The coefficients of ``[vehicle.aero]``; None when it is not enabled.

    Args:
        params: the table with the preset's values filled in
            (:func:`quad_vtol.vehicle.presets.resolve`); ValueError where one is unset.
        hover_thrust: the simulated vehicle's m g, N (where rotor_drag holds).
    """
    if not params.enabled:
        return None
    if params.drag_area is None or params.rotor_drag is None:
        raise ValueError("[vehicle.aero] has unset values: resolve the vehicle's preset first")
    return AeroParams(drag_area=tuple(params.drag_area), rotor_drag=params.rotor_drag,
                      hover_thrust=hover_thrust, air_density=params.air_density)
