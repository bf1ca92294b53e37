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
from quad_vtol.params import ControllerParams


class Observation(NamedTuple):
    """What the controller sees (world frame, ZYX Euler angles).

    position: m; velocity: m/s; euler: (phi, theta, psi), rad; euler_rate: d(euler)/dt, rad/s.
    """

    position: np.ndarray
    velocity: np.ndarray
    euler: np.ndarray
    euler_rate: np.ndarray


class ReferenceSample(NamedTuple):
    """Desired motion at one instant, world frame: m, m/s, m/s^2, rad.

    ``attitude`` is set only by attitude references (Case 1): then the position loop runs
    on z alone and (phi_d, theta_d, psi_d) come from here.
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    psi: float
    attitude: np.ndarray | None = None


class ControllerState(NamedTuple):
    """filter: (3, 2) command-filter state (angle, rate) per axis; d_hat: eq. 32 estimate, N m."""

    filter: np.ndarray
    d_hat: np.ndarray


class ControlOutput(NamedTuple):
    """One control period's command and the internals worth logging.

    wrench: [T, tau_1, tau_2, tau_3], the input of the eq. 4 mixer (N, N m, body frame);
    attitude_d: filtered desired angles, rad; sliding: s of eq. 24; d_hat: estimate used,
    N m; xi1, xi2: eq. 6-7; gamma3: Gamma_3 of eq. 21.
    """

    wrench: np.ndarray
    attitude_d: np.ndarray
    sliding: np.ndarray
    d_hat: np.ndarray
    xi1: np.ndarray
    xi2: np.ndarray
    gamma3: np.ndarray

    @property
    def thrust(self) -> np.ndarray:
        """Collective thrust T, N."""
        return self.wrench[..., 0]

    @property
    def torque(self) -> np.ndarray:
        """(tau_1, tau_2, tau_3), body frame, N m."""
        return self.wrench[..., 1:]


class PaperController:
    """Backstepping + INTSM + estimator with the scenario's gains and the vehicle's model.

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
        self.mass = mass
        self.gravity = gravity
        self.inertia = np.asarray(inertia, dtype=float)
        self.angular_damping = np.asarray(angular_damping, dtype=float)
        self.drag_per_mass = np.asarray(translational_drag, dtype=float) / mass
        self.k1 = np.asarray(params.k1)
        self.k2 = np.asarray(params.k2)
        self.alpha = np.asarray(params.alpha)
        self.r = np.asarray(params.r)
        self.beta = np.asarray(params.beta)
        self.p_over_q = params.p / params.q
        self.ks = np.asarray(params.ks)
        self.width = np.asarray(params.boundary_layer)
        self.gain = np.asarray(params.adaptation_gain)
        self.filter = CommandFilter(params.filter_frequency, params.filter_damping, self.period)
        self._no_estimate = np.zeros(3)

    def attitude_command(self, obs: Observation, ref: ReferenceSample
                         ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """Outer loop: thrust (N), desired (phi, theta, psi) (rad), xi_1, xi_2 (arrays; a
        leading batch dimension, if the controller is stacked, runs through)."""
        xi1, xi2 = bs.tracking_errors(obs.position, obs.velocity, ref.position, ref.velocity,
                                      self.k1)
        u = bs.virtual_control(obs.velocity, ref.acceleration, xi1, xi2, self.k1, self.k2,
                               self.drag_per_mass, self.gravity)
        if ref.attitude is not None or self.params.position_loop == "z":
            attitude = ref.attitude if ref.attitude is not None else np.array([0.0, 0.0, ref.psi])
            thrust = bs.altitude_thrust(u[..., 2], obs.euler[..., 0], obs.euler[..., 1],
                                        self.mass)
            return thrust, np.broadcast_to(attitude, u.shape).astype(float), xi1, xi2
        thrust, phi_d, theta_d = bs.thrust_and_attitude(u, ref.psi, self.mass)
        attitude = np.empty(u.shape)
        attitude[..., 0], attitude[..., 1], attitude[..., 2] = phi_d, theta_d, ref.psi
        return thrust, attitude, xi1, xi2

    def initial_state(self, obs: Observation, ref: ReferenceSample) -> ControllerState:
        """Filter at rest on the first command; D_hat = 0."""
        _, attitude, _, _ = self.attitude_command(obs, ref)
        attitude = attitude.copy()
        attitude[..., 2] = obs.euler[..., 2] + intsm.wrap_angle(attitude[..., 2]
                                                                - obs.euler[..., 2])
        return ControllerState(filter=self.filter.reset(attitude),
                               d_hat=np.zeros_like(attitude))

    def step(self, t: float, state: ControllerState, obs: Observation, ref: ReferenceSample
             ) -> tuple[ControlOutput, ControllerState]:
        """One control period at time t (s): command to hold, and the next state."""
        thrust, attitude_cmd, xi1, xi2 = self.attitude_command(obs, ref)
        angle_d, rate_d, accel_d = self.filter.outputs(state.filter, attitude_cmd)
        e1 = intsm.wrap_angle(obs.euler - angle_d)                       # eq. 22
        e2 = obs.euler_rate - rate_d                                     # eq. 23
        s, g1, g2, g3 = intsm.sliding_terms(e1, e2, self.alpha, self.r, self.beta,
                                            self.p_over_q)
        switching = intsm.switching_term(s, self.ks, self.params.switching, self.width)
        estimating = self.params.estimator and t >= self.params.estimator_start - 1e-12
        d_hat = state.d_hat if estimating else self._no_estimate
        wrench = np.empty((*np.shape(thrust), 4))
        wrench[..., 0] = thrust
        wrench[..., 1:] = intsm.torque(obs.euler_rate, accel_d, g1, g2, switching, d_hat,
                                  self.inertia, self.angular_damping)
        next_d_hat = (d_hat + self.period * intsm.estimator_rate(s, g3, self.gain)
                      if estimating else d_hat)
        out = ControlOutput(wrench=wrench, attitude_d=angle_d, sliding=s, d_hat=d_hat,
                            xi1=xi1, xi2=xi2, gamma3=g3)
        next_state = ControllerState(filter=self.filter.advance(state.filter, attitude_cmd),
                                     d_hat=next_d_hat)
        return out, next_state
