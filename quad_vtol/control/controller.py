"""The paper's controller (Fig. 2): eq. 6-10 -> eq. 17-19 -> command filter -> eq. 21-32.

:meth:`PaperController.step` is a pure function of (time, controller state, observation,
reference): it returns the command and the next state, and is called exactly once per
control period by every runner (MuJoCo, the analytic model), which hold its output (ZOH).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from quad_vtol.control import backstepping as bs
from quad_vtol.control import intsm
from quad_vtol.control.command_filter import CommandFilter
from quad_vtol.control.elementwise import Value
from quad_vtol.scenario.params import ControllerParams

#: Three per-axis values, (x, y, z) or (phi, theta, psi): floats in a single run, arrays
#: (one entry per run) in a stack of runs.
Axes = tuple[Value, Value, Value]

_NO_ESTIMATE = (0.0, 0.0, 0.0)


def axes(values: object) -> Axes:
    """Three per-axis Python floats from any length-3 sequence or array."""
    x, y, z = np.asarray(values, dtype=float).tolist()
    return x, y, z


class Observation(NamedTuple):
    """What the controller sees (world frame, ZYX Euler angles).

    position: m; velocity: m/s; euler: (phi, theta, psi), rad; euler_rate: d(euler)/dt, rad/s.
    """

    position: Axes
    velocity: Axes
    euler: Axes
    euler_rate: Axes


class ReferenceSample(NamedTuple):
    """Desired motion at one instant, world frame: m, m/s, m/s^2, rad.

    ``attitude`` is set only by attitude references (Case 1): then the position loop runs
    on z alone and (phi_d, theta_d, psi_d) come from here.
    """

    position: Axes
    velocity: Axes
    acceleration: Axes
    psi: float
    attitude: Axes | None = None


class ControllerState(NamedTuple):
    """filter: the command filter's (angle, rate) per axis, rad, rad/s; d_hat: eq. 32
    estimate per axis, N m."""

    filter: tuple[tuple[Value, Value], tuple[Value, Value], tuple[Value, Value]]
    d_hat: Axes


class ControlOutput(NamedTuple):
    """One control period's command and the internals worth logging.

    wrench: (T, tau_1, tau_2, tau_3), the input of the eq. 4 mixer (N, N m, body frame);
    attitude_d: filtered desired angles, rad; sliding: s of eq. 24; d_hat: estimate used,
    N m; xi1, xi2: eq. 6-7; gamma3: Gamma_3 of eq. 21 (all per axis).
    """

    wrench: tuple[Value, Value, Value, Value]
    attitude_d: Axes
    sliding: Axes
    d_hat: Axes
    xi1: Axes
    xi2: Axes
    gamma3: Axes

    @property
    def thrust(self) -> Value:
        """Collective thrust T, N."""
        return self.wrench[0]

    @property
    def torque(self) -> Axes:
        """(tau_1, tau_2, tau_3), body frame, N m."""
        return self.wrench[1:]


class PaperController:
    """Backstepping + INTSM + estimator with the scenario's gains and the vehicle's model.

    The laws run axis by axis on Python floats (see :mod:`.elementwise`); gains and vehicle
    values are kept as per-axis tuples.

    Args:
        params: the scenario's [controller] table (Table II and the open settings).
        mass: m, kg; inertia: (I_x, I_y, I_z), kg m^2; translational_drag: (K_x, K_y, K_z),
        N s/m; angular_damping: (l K_phi, l K_theta, K_psi), N m s; gravity: g, m/s^2.
    """

    def __init__(self, params: ControllerParams, *, mass: float, inertia: np.ndarray,
                 translational_drag: np.ndarray, angular_damping: np.ndarray,
                 gravity: float) -> None:
        self.params = params
        self.period = 1.0 / params.rate
        self.mass = float(mass)
        self.gravity = float(gravity)
        self.inertia = axes(inertia)
        self.angular_damping = axes(angular_damping)
        self.drag_per_mass = axes(np.asarray(translational_drag, dtype=float) / mass)
        self.gravity_up = (0.0, 0.0, self.gravity)  # g e_z, per axis
        self.k1 = axes(np.broadcast_to(params.k1, 3))
        self.k2 = axes(np.broadcast_to(params.k2, 3))
        self.alpha = axes(np.broadcast_to(params.alpha, 3))
        self.r = axes(np.broadcast_to(params.r, 3))
        self.beta = axes(np.broadcast_to(params.beta, 3))
        self.p_over_q = params.p / params.q
        self.ks = axes(np.broadcast_to(params.ks, 3))
        self.width = axes(np.broadcast_to(params.boundary_layer, 3))
        self.gain = axes(np.broadcast_to(params.adaptation_gain, 3))
        self.filter = CommandFilter(params.filter_frequency, params.filter_damping, self.period)
        self._attitude_only = params.position_loop == "z"

    def attitude_command(self, obs: Observation, ref: ReferenceSample
                         ) -> tuple[Value, Axes, Axes, Axes]:
        """Outer loop: thrust (N), desired (phi, theta, psi) (rad), xi_1, xi_2."""
        xi1, xi2, u = [], [], []
        for p, v, p_d, v_d, a_d, k1, k2, drag, g in zip(
                obs.position, obs.velocity, ref.position, ref.velocity, ref.acceleration,
                self.k1, self.k2, self.drag_per_mass, self.gravity_up, strict=True):
            e1, e2 = bs.tracking_errors(p, v, p_d, v_d, k1)                  # eq. 6-7
            u.append(bs.virtual_control(v, a_d, e1, e2, k1, k2, drag, g))   # eq. 10
            xi1.append(e1)
            xi2.append(e2)
        if ref.attitude is not None or self._attitude_only:
            attitude = ref.attitude if ref.attitude is not None else (0.0, 0.0, ref.psi)
            thrust = bs.altitude_thrust(u[2], obs.euler[0], obs.euler[1], self.mass)
            return thrust, tuple(attitude), tuple(xi1), tuple(xi2)
        thrust, phi_d, theta_d = bs.thrust_and_attitude(u[0], u[1], u[2], ref.psi, self.mass)
        return thrust, (phi_d, theta_d, ref.psi), tuple(xi1), tuple(xi2)

    def initial_state(self, obs: Observation, ref: ReferenceSample) -> ControllerState:
        """Filter at rest on the first command (its yaw unwrapped next to the current yaw);
        D_hat = 0."""
        _, (phi_d, theta_d, psi_d), _, _ = self.attitude_command(obs, ref)
        psi_d = obs.euler[2] + intsm.wrap_angle(psi_d - obs.euler[2])
        attitude = (phi_d, theta_d, psi_d)
        return ControllerState(filter=tuple(self.filter.reset(a) for a in attitude),
                               d_hat=tuple(a * 0.0 for a in attitude))

    def step(self, t: float, state: ControllerState, obs: Observation, ref: ReferenceSample
             ) -> tuple[ControlOutput, ControllerState]:
        """One control period at time t (s): command to hold, and the next state."""
        thrust, command, xi1, xi2 = self.attitude_command(obs, ref)
        estimating = self.params.estimator and t >= self.params.estimator_start - 1e-12
        d_used = state.d_hat if estimating else _NO_ESTIMATE
        law, p_over_q, period, flt = self.params.switching, self.p_over_q, self.period, self.filter
        torque, angle_d, sliding, gamma3, filters, d_next = [], [], [], [], [], []
        for (y, dy), cmd, angle, rate, d_hat, alpha, r, beta, ks, width, gain, inertia, damping \
                in zip(state.filter, command, obs.euler, obs.euler_rate, d_used, self.alpha,
                       self.r, self.beta, self.ks, self.width, self.gain, self.inertia,
                       self.angular_damping, strict=True):
            y, dy, ddy = flt.outputs(y, dy, cmd)           # desired angle and its derivatives
            e1 = intsm.wrap_angle(angle - y)               # eq. 22
            e2 = rate - dy                                 # eq. 23
            s, g1, g2, g3 = intsm.sliding_terms(e1, e2, alpha, r, beta, p_over_q)
            switching = intsm.switching_term(s, ks, law, width)
            torque.append(intsm.torque(rate, ddy, g1, g2, switching, d_hat, inertia, damping))
            d_next.append(d_hat + period * intsm.estimator_rate(s, g3, gain)
                          if estimating else d_hat)
            filters.append(flt.advance(y, dy, cmd))
            angle_d.append(y)
            sliding.append(s)
            gamma3.append(g3)
        out = ControlOutput(wrench=(thrust, *torque), attitude_d=tuple(angle_d),
                            sliding=tuple(sliding), d_hat=d_used, xi1=xi1, xi2=xi2,
                            gamma3=tuple(gamma3))
        return out, ControllerState(filter=tuple(filters), d_hat=tuple(d_next))
