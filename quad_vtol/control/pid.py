"""The cascaded PID of the PX4 and Crazyflie firmwares, as a pure batchable controller.

Loops, outer to inner, each a small function (frames: world z up, body FLU, thrust along
+body z; R = Rz(psi) Ry(theta) Rx(phi) body -> world):

1. position P (PX4 ``PositionControl::_positionControl``): v_sp = v_d + K_p (p_d - p);
2. velocity PID (``_velocityControl``): a_sp = a_d + K_pv e_v + I_v - K_dv dv/dt, with
   e_v = v_sp - v, the integrator I_v = K_iv int e_v dt clamped to +-vel_int_limit
   (anti-windup by clamping, as PX4 clamps its vertical integrator and Crazyflie's
   ``pidUpdate`` its ``iLimit``) and the derivative on the measured velocity (PX4 uses the
   estimated acceleration; here the finite difference of v over the control period);
3. thrust vector (``_accelerationControl``): body z axis b3 = (a_x, a_y, g) / |.|, tilted at
   most ``tilt_max`` from world z (``ControlMath::limitTilt``), and the collective thrust
   T = m (g + a_z) / (b3 . e3), which keeps the vertical demand when the tilt is limited
   (horizontal authority goes first); T >= 0;
4. attitude setpoint (``ControlMath::bodyzToAttitude``): R_d = [b1d, b2d, b3d] with the
   reference yaw psi_d (:func:`~quad_vtol.control.frames.attitude_from_thrust_axis`);
5. attitude P (Crazyflie ``attitudeControllerCorrectAttitudePID``): the ZYX Euler errors of
   R_d against the measured angles (yaw wrapped to [-pi, pi)), times ``att_kp``, are Euler-rate
   setpoints, mapped to body rates by the exact ZYX kinematics (Crazyflie uses them as body
   rates directly, which is the same at hover; PX4's quaternion error agrees to first
   order), then limited to +-rate_max (PX4 ``MC_*RATE_MAX``). R_d's roll and pitch are
   angles in its own heading psi_d, so away from psi_d they tilt the wrong way (at a yaw
   error of pi/2 a pitch towards the target moves the vehicle sideways, at pi away from
   it); with ``yaw_frame = "measured"`` they are taken at the measured yaw instead, the
   desired thrust axis b3 in the vehicle's own heading, and only the yaw error is against
   psi_d: the tilt comes first, as PX4's reduced attitude (``AttitudeControl::update``)
   gives it;
6. body-rate PID (PX4 ``RateControl::update``, Crazyflie ``attitudeControllerCorrectRatePID``):
   tau = I (K_pr e_w + I_r - K_dr dw/dt) + w x I w, with the integrator clamped to
   +-rate_int_limit and the derivative on the measured rate. PX4 outputs a normalised torque;
   multiplying by the design inertia I makes the gains physical: K_pr is the rate loop's
   bandwidth in rad/s for every vehicle. The gyroscopic term w x I w is optional
   (``gyroscopic_feedforward``).

The integrators are updated after the output is formed from their current value (PX4's
order), explicit Euler over the control period h.

With an attitude reference (Case 1) or ``position_loop = "z"`` only the z channel of 1-3
runs; the attitude comes from the reference and T = m (g + a_z) / (c phi c theta) at the
measured attitude, as the paper's altitude loop.

References: PX4 user guide, "Multicopter PID tuning guide" and the mc_pos_control,
mc_att_control and mc_rate_control module docs (PX4-Autopilot src/modules/mc_pos_control/
PositionControl, src/lib/rate_control); Bitcraze crazyflie-firmware src/modules/src/
controller/controller_pid.c, position_controller_pid.c, attitude_pid_controller.c.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from quad_vtol.control import frames
from quad_vtol.control.backstepping import altitude_thrust, thrust_and_attitude
from quad_vtol.control.design import NumericController, three
from quad_vtol.control.elementwise import Value, ops
from quad_vtol.control.intsm import wrap_angle
from quad_vtol.control.signals import (
    Axes,
    ControlOutput,
    Observation,
    ReferenceSample,
    reference_axes,
)
from quad_vtol.scenario.params import ControllerParams

__all__ = ["PidController", "PidGains", "PidSettings", "PidState"]


@dataclass(frozen=True)
class PidGains:
    """The cascade's numbers, per axis: (x, y, z) for the translational loops, body (p, q, r)
    or (roll, pitch, yaw) for the rotational ones.

    pos_kp: 1/s; vel_kp: 1/s; vel_ki: 1/s^2; vel_kd: dimensionless; vel_int_limit: m/s^2;
    tilt_max: rad (one number); att_kp: 1/s; rate_max: rad/s; rate_kp: 1/s; rate_ki: 1/s^2;
    rate_kd: dimensionless; rate_int_limit: rad/s^2.
    """

    pos_kp: Axes
    vel_kp: Axes
    vel_ki: Axes
    vel_kd: Axes
    vel_int_limit: Axes
    tilt_max: Value
    att_kp: Axes
    rate_max: Axes
    rate_kp: Axes
    rate_ki: Axes
    rate_kd: Axes
    rate_int_limit: Axes

    @classmethod
    def from_params(cls, params: ControllerParams) -> PidGains:
        """The [controller] table's pid keys (each Vec3 broadcast to three axes)."""
        return cls(pos_kp=three(params.pos_kp), vel_kp=three(params.vel_kp),
                   vel_ki=three(params.vel_ki), vel_kd=three(params.vel_kd),
                   vel_int_limit=three(params.vel_int_limit),
                   tilt_max=float(params.tilt_max), att_kp=three(params.att_kp),
                   rate_max=three(params.rate_max), rate_kp=three(params.rate_kp),
                   rate_ki=three(params.rate_ki), rate_kd=three(params.rate_kd),
                   rate_int_limit=three(params.rate_int_limit))


@dataclass(frozen=True)
class PidSettings:
    """What a batch shares: control period h (s), the position loop ('xyz' or 'z' for an
    attitude reference), whether w x I w is fed forward and the heading R_d's tilt is taken
    at ('reference': psi_d; 'measured': the vehicle's yaw)."""

    period: float
    position_loop: str
    gyroscopic_feedforward: bool
    yaw_frame: str = "reference"

    @classmethod
    def from_params(cls, params: ControllerParams) -> PidSettings:
        return cls(period=1.0 / params.rate, position_loop=params.position_loop,
                   gyroscopic_feedforward=params.gyroscopic_feedforward,
                   yaw_frame=params.yaw_frame)


class PidState(NamedTuple):
    """vel_int: velocity integrator per (x, y, z), m/s^2; rate_int: rate integrator per body
    axis, rad/s^2; velocity: the last period's velocity, m/s (for dv/dt); rate: the last
    period's body rates, rad/s (for dw/dt). Per-axis tuples, or (3, n) arrays in a batch."""

    vel_int: Axes
    rate_int: Axes
    velocity: Axes
    rate: Axes


# ----------------------------------------------------------------------------- the loops
def position_p(p: Value, p_d: Value, v_d: Value, kp: Value) -> Value:
    """Velocity setpoint of one axis, m/s: v_d + K_p (p_d - p) (PX4 _positionControl)."""
    return v_d + kp * (p_d - p)


def pid_axis(error: Value, integral: Value, derivative: Value, feedforward: Value, kp: Value,
             ki: Value, kd: Value, limit: Value, h: float) -> tuple[Value, Value]:
    """One PID channel with the derivative on the measurement and a clamped integrator.

    Args:
        error: setpoint minus measurement.
        integral: the integrator's current value (already times K_i), output units.
        derivative: d(measurement)/dt.
        feedforward: added to the output (a_d for the velocity loop, 0 for the rates).
        kp, ki, kd: gains; limit: the integrator's clamp (anti-windup), output units.
        h: the control period, s.

    Returns:
        (output, next integral): ff + K_p e + I - K_d d, and clip(I + K_i e h, -limit, limit).
    """
    out = feedforward + kp * error + integral - kd * derivative
    return out, ops(error).clip(integral + ki * error * h, -limit, limit)


def velocity_channel(h: float, p: Value, v: Value, v_prev: Value, integral: Value,
                     p_d: Value, v_d: Value, a_d: Value, pos_kp: Value, kp: Value, ki: Value,
                     kd: Value, limit: Value) -> tuple[Value, Value]:
    """Loops 1-2 on one axis (or every axis at once, (3, n) arrays): position P, then the
    velocity PID with the derivative of the measured velocity v (m/s) over the period h (s)
    from v_prev. Returns (acceleration demand m/s^2, the velocity integrator's next value)."""
    v_sp = position_p(p, p_d, v_d, pos_kp)
    return pid_axis(v_sp - v, integral, (v - v_prev) / h, a_d, kp, ki, kd, limit, h)


def rate_channel(h: float, rate_sp: Value, w: Value, w_prev: Value, integral: Value,
                 rate_max: Value, kp: Value, ki: Value, kd: Value, limit: Value,
                 inertia: Value) -> tuple[Value, Value]:
    """Loop 6 on one body axis (or every axis at once): the rate setpoint (rad/s) limited to
    +-rate_max, the rate PID on the measured rate w with its derivative over h from w_prev,
    times the inertia (kg m^2). Returns (torque N m, the rate integrator's next value)."""
    sp = ops(rate_sp).clip(rate_sp, -rate_max, rate_max)
    out, nxt = pid_axis(sp - w, integral, (w - w_prev) / h, 0.0, kp, ki, kd, limit, h)
    return inertia * out, nxt


def thrust_axis(a_x: Value, a_y: Value, g: Value, tilt_max: Value
                ) -> tuple[frames.Vec, Value]:
    """Unit thrust axis b3 (world frame) for the horizontal acceleration demand (a_x, a_y),
    m/s^2, tilted at most ``tilt_max`` (rad) from world z (PX4 ``limitTilt`` on
    b3 = (a_x, a_y, g)/|.|: it keeps the direction of the horizontal demand). Returns b3 and
    the tilt of the unlimited demand, rad."""
    xp = ops(a_x)
    horizontal = xp.sqrt(a_x * a_x + a_y * a_y)
    demand_tilt = xp.arctan2(horizontal, g)
    limited = demand_tilt > tilt_max
    safe = xp.where(limited, horizontal, 1.0)       # > 0 wherever the tilt is limited
    s, c = xp.sin(tilt_max), xp.cos(tilt_max)
    b3_free = frames.normalized((a_x, a_y, g + 0.0 * a_x))
    b3 = (xp.where(limited, s * a_x / safe, b3_free[0]),
          xp.where(limited, s * a_y / safe, b3_free[1]),
          xp.where(limited, c + 0.0 * a_x, b3_free[2]))
    return b3, demand_tilt


def collective_thrust(a_z: Value, b3_z: Value, g: Value, mass: Value) -> Value:
    """T = m (g + a_z) / (b3 . e3), N, at least 0: the vertical demand met along b3 (PX4
    _accelerationControl)."""
    return ops(a_z).maximum(mass * (g + a_z) / b3_z, 0.0)


def gyroscopic(p: Value, q: Value, r: Value, inertia: Axes) -> frames.Vec:
    """w x I w for body rates (p, q, r), rad/s, and principal inertia I, kg m^2: N m."""
    ix, iy, iz = inertia
    return frames.cross((p, q, r), (ix * p, iy * q, iz * r))


class PidController(NumericController):
    """The PX4 / Crazyflie cascade (module docstring) with the scenario's gains.

    Args:
        settings: what a batch shares (:class:`PidSettings`).
        gains: :class:`PidGains`, per-axis floats or stacked arrays.
        model: the design model (:class:`~quad_vtol.control.design.DesignModel`): mass
            for the thrust, inertia for the torques, g (drag and damping are not used: the
            integrators take them out, as in the firmwares).
    """

    kind = "pid"
    internal_names = ("vel_int_x", "vel_int_y", "vel_int_z", "rate_int_p", "rate_int_q",
                      "rate_int_r", "tilt_cmd")

    Settings = PidSettings
    Gains = PidGains

    # ------------------------------------------------------------------ the protocol
    def initial_state(self, obs: Observation, ref: ReferenceSample) -> PidState:
        """Integrators at zero; the last velocity and rates are the current ones (so the
        first derivative terms are zero)."""
        phi, theta, _ = obs.euler
        rates = frames.body_rates(phi, theta, *obs.euler_rate)
        if isinstance(obs.position, np.ndarray):
            zero = obs.position * 0.0
            return PidState(vel_int=zero, rate_int=zero.copy(), velocity=obs.velocity.copy(),
                            rate=np.array(rates))
        return PidState(vel_int=(0.0, 0.0, 0.0), rate_int=(0.0, 0.0, 0.0),
                        velocity=tuple(obs.velocity), rate=rates)

    def step(self, t: float, state: PidState, obs: Observation, ref: ReferenceSample
             ) -> tuple[ControlOutput, PidState]:
        """One control period at time t (s): the command to hold and the next state."""
        g, m, st = self.gains, self.model, self.settings
        h = st.period
        batch = isinstance(obs.position, np.ndarray)
        like = obs.position
        grav = m.gravity_up[2]
        p_d = reference_axes(ref.position, like)
        v_d = reference_axes(ref.velocity, like)
        a_d = reference_axes(ref.acceleration, like)
        attitude_mode = ref.attitude is not None or self._attitude_only

        # 1-2. position P -> velocity PID, every axis (x, y, z): once on (3, n) arrays in a
        # batch, per axis on floats
        velocity_args = (obs.position, obs.velocity, state.velocity, state.vel_int, p_d, v_d,
                         a_d, g.pos_kp, g.vel_kp, g.vel_ki, g.vel_kd, g.vel_int_limit)
        if batch:
            accel, vel_int = velocity_channel(h, *velocity_args)
            vel_int = list(vel_int)
        else:
            accel, vel_int = (list(v) for v in zip(
                *map(functools.partial(velocity_channel, h), *velocity_args), strict=True))
        phi, theta, psi = obs.euler
        xp = ops(phi)
        if attitude_mode:
            vel_int[0], vel_int[1] = state.vel_int[0], state.vel_int[1]
            att = ref.attitude if ref.attitude is not None else (0.0, 0.0, ref.psi)
            phi_d, theta_d, psi_d = (a + 0.0 * phi for a in att)
            thrust = altitude_thrust(grav + accel[2], phi, theta, m.mass)
            tilt_cmd = xp.arccos(xp.clip(xp.cos(phi_d) * xp.cos(theta_d), -1.0, 1.0))
        else:
            # 3-4. tilt-limited thrust axis, collective thrust, attitude setpoint
            b3, _ = thrust_axis(accel[0], accel[1], grav, g.tilt_max)
            thrust = collective_thrust(accel[2], b3[2], grav, m.mass)
            psi_ref = ref.psi + 0.0 * phi      # one per member
            if st.yaw_frame == "measured":    # the tilt in the vehicle's heading, then yaw:
                # eq. 18-19 of the unit axis b3 at the measured yaw (phi_d, theta_d with
                # Rz(psi) Ry(theta_d) Rx(phi_d) e3 = b3 exactly)
                _, phi_d, theta_d = thrust_and_attitude(*b3, psi, 1.0)
                psi_d = psi_ref
            else:
                phi_d, theta_d, psi_d = frames.matrix_euler(
                    frames.attitude_from_thrust_axis(b3, psi_ref))
            tilt_cmd = xp.arccos(xp.clip(b3[2], -1.0, 1.0))

        # 5. attitude P on the Euler errors -> body-rate setpoint, limited
        e_angle = (phi_d - phi, theta_d - theta, wrap_angle(psi_d - psi))
        dphi_sp, dtheta_sp, dpsi_sp = (g.att_kp[i] * e_angle[i] for i in range(3))
        rate_sp = frames.body_rates(phi, theta, dphi_sp, dtheta_sp, dpsi_sp)
        rates = frames.body_rates(phi, theta, *obs.euler_rate)

        # 6. body-rate PID -> torque (every axis: once on (3, n) arrays in a batch)
        rate_args = (rate_sp, rates, state.rate, state.rate_int, g.rate_max, g.rate_kp,
                     g.rate_ki, g.rate_kd, g.rate_int_limit, m.inertia)
        if batch:
            torque, rate_int = rate_channel(h, *(np.asarray(a) for a in rate_args[:2]),
                                            *rate_args[2:])
        else:
            torque, rate_int = zip(*map(functools.partial(rate_channel, h), *rate_args),
                                   strict=True)
        if st.gyroscopic_feedforward:
            gyro = gyroscopic(*rates, m.inertia)
            torque = [torque[i] + gyro[i] for i in range(3)]

        vi, ri = state.vel_int, state.rate_int     # the integrators this output used
        internals = {"vel_int_x": vi[0], "vel_int_y": vi[1], "vel_int_z": vi[2],
                     "rate_int_p": ri[0], "rate_int_q": ri[1], "rate_int_r": ri[2],
                     "tilt_cmd": tilt_cmd}
        if batch:
            attitude_d: Axes = np.array((phi_d, theta_d, psi_d))
            nxt_state = PidState(vel_int=np.array(vel_int), rate_int=np.array(rate_int),
                                 velocity=obs.velocity.copy(), rate=np.array(rates))
        else:
            attitude_d = (phi_d, theta_d, psi_d)
            nxt_state = PidState(vel_int=tuple(vel_int), rate_int=tuple(rate_int),
                                 velocity=tuple(obs.velocity), rate=rates)
        out = ControlOutput(wrench=(thrust, torque[0], torque[1], torque[2]),
                            attitude_d=attitude_d, internals=internals)
        return out, nxt_state
