"""The paper's controller (Fig. 2): eq. 6-10 -> eq. 17-19 -> command filter -> eq. 21-32.

:class:`PaperController` is a pure step (:class:`~quad_vtol.control.protocol.Controller`):
state in, command and next state out, called once per control period by the closed loop,
which holds its output (ZOH). Its numbers are two frozen dataclasses, :class:`IntsmGains`
(Table II) and :class:`DesignModel` (the vehicle it is designed for); what is not a number
is :class:`IntsmSettings`, which every member of a batch shares.

One law per loop, written once: :meth:`PaperController.position_axis` (eq. 6-10) and
:meth:`PaperController.attitude_axis` (filter, eq. 22-24, 21, 32) take one axis's values. In a
single run they are called per axis on Python floats; in a batch once, on (3, n) arrays (a
row per axis, a column per member), which the elementwise laws give the same bits.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from quad_vtol.control import backstepping as bs
from quad_vtol.control import intsm
from quad_vtol.control.command_filter import CommandFilter
from quad_vtol.control.elementwise import Value
from quad_vtol.control.signals import (
    Axes,
    ControlOutput,
    Observation,
    ReferenceSample,
    axes,
    reference_axes,
)
from quad_vtol.control.stacking import stack_fields, take_members
from quad_vtol.scenario.params import ControllerParams

__all__ = ["Axes", "ControlOutput", "ControllerState", "DesignModel", "IntsmGains",
           "IntsmSettings", "Observation", "PaperController", "ReferenceSample", "axes",
           "per_axis"]


def per_axis(law: Callable[..., tuple], *args: Any) -> tuple:
    """``law`` on every axis: once on (3, n) arrays, or three times on per-axis floats
    (then each output is gathered back into a 3-tuple). Returns the law's outputs."""
    if isinstance(args[0], np.ndarray):
        return law(*args)
    return tuple(zip(*(law(*values) for values in zip(*args, strict=True)), strict=True))


@dataclass(frozen=True)
class IntsmGains:
    """Table II and the open settings that are numbers, per axis (x, y, z) or
    (phi, theta, psi).

    k1, k2: eq. 6-10 gains, 1/s; alpha, r, beta: eq. 24; ks: switching gain K_s of eq. 21,
    N m; width: boundary layer of the 'sat' law, rad; gain: adaptation gain of eq. 32.
    """

    k1: Axes
    k2: Axes
    alpha: Axes
    r: Axes
    beta: Axes
    ks: Axes
    width: Axes
    gain: Axes

    @classmethod
    def from_params(cls, params: ControllerParams) -> IntsmGains:
        """The [controller] table's gains, each broadcast to three axes."""
        def three(value: object) -> tuple[float, float, float]:
            return axes(np.broadcast_to(value, 3))
        return cls(k1=three(params.k1), k2=three(params.k2), alpha=three(params.alpha),
                   r=three(params.r), beta=three(params.beta), ks=three(params.ks),
                   width=three(params.boundary_layer), gain=three(params.adaptation_gain))


@dataclass(frozen=True)
class DesignModel:
    """The vehicle the controller is designed for.

    mass: m, kg; inertia: (I_x, I_y, I_z), kg m^2; angular_damping: (l K_phi, l K_theta,
    K_psi), N m s; drag_per_mass: K/m per axis, 1/s; gravity_up: g e_z = (0, 0, g), m/s^2.
    """

    mass: Value
    inertia: Axes
    angular_damping: Axes
    drag_per_mass: Axes
    gravity_up: Axes

    @classmethod
    def of(cls, *, mass: float, inertia: Sequence[float], translational_drag: Sequence[float],
           angular_damping: Sequence[float], gravity: float) -> DesignModel:
        """From physical values: m (kg), I (kg m^2), K (N s/m), D (N m s), g (m/s^2)."""
        return cls(mass=float(mass), inertia=axes(inertia),
                   angular_damping=axes(angular_damping),
                   drag_per_mass=axes(np.asarray(translational_drag, dtype=float) / mass),
                   gravity_up=(0.0, 0.0, float(gravity)))


@dataclass(frozen=True)
class IntsmSettings:
    """What is not a number (or is shared by a batch): control period h (s), the switching
    law ('sgn' or 'sat'), p/q of eq. 24, whether and from when (s) the eq. 32 estimator runs,
    the position loop ('xyz' or 'z' for Case 1) and the command filter's natural frequency
    (rad/s) and damping."""

    period: float
    switching: str
    p_over_q: float
    estimator: bool
    estimator_start: float
    position_loop: str
    filter_frequency: float
    filter_damping: float

    @classmethod
    def from_params(cls, params: ControllerParams) -> IntsmSettings:
        return cls(period=1.0 / params.rate, switching=params.switching,
                   p_over_q=params.p / params.q, estimator=params.estimator,
                   estimator_start=params.estimator_start, position_loop=params.position_loop,
                   filter_frequency=params.filter_frequency,
                   filter_damping=params.filter_damping)


class ControllerState(NamedTuple):
    """y, dy: the command filter's desired angle and rate per axis, rad, rad/s; d_hat: the
    eq. 32 estimate per axis, N m. Per-axis tuples, or (3, n) arrays in a batch."""

    y: Axes
    dy: Axes
    d_hat: Axes


class PaperController:
    """Backstepping + INTSM + estimator with the scenario's gains and a design model.

    Args:
        settings: what a batch shares (:class:`IntsmSettings`).
        gains: Table II (:class:`IntsmGains`), per-axis floats or stacked arrays.
        model: the design model (:class:`DesignModel`), floats or stacked arrays.
    """

    kind = "intsm"

    def __init__(self, settings: IntsmSettings, gains: IntsmGains, model: DesignModel) -> None:
        self.settings = settings
        self.gains = gains
        self.model = model
        self.filter = CommandFilter(settings.filter_frequency, settings.filter_damping,
                                    settings.period)
        self._attitude_only = settings.position_loop == "z"

    @classmethod
    def from_params(cls, params: ControllerParams, **model: Any) -> PaperController:
        """From the [controller] table and :meth:`DesignModel.of`'s physical values."""
        return cls(IntsmSettings.from_params(params), IntsmGains.from_params(params),
                   DesignModel.of(**model))

    # ------------------------------------------------------------------ batching
    def batch_key(self) -> tuple:
        return (self.kind, self.settings)

    @classmethod
    def stacked(cls, members: Sequence[PaperController]) -> PaperController:
        """One controller for every member: gains and model stacked field by field."""
        if len({m.batch_key() for m in members}) != 1:
            raise ValueError("the controllers of one batch must share batch_key()")
        return cls(members[0].settings, stack_fields([m.gains for m in members]),
                   stack_fields([m.model for m in members]))

    def take(self, keep: np.ndarray) -> PaperController:
        return PaperController(self.settings, take_members(self.gains, keep),
                               take_members(self.model, keep))

    # ------------------------------------------------------------------ the laws
    @staticmethod
    def position_axis(p: Value, v: Value, p_d: Value, v_d: Value, a_d: Value, k1: Value,
                      k2: Value, drag: Value, g: Value) -> tuple[Value, Value, Value]:
        """One position axis: (xi_1 (m), xi_2 (m/s), U (m/s^2)) of eq. 6-7 and 10."""
        xi1, xi2 = bs.tracking_errors(p, v, p_d, v_d, k1)
        return xi1, xi2, bs.virtual_control(v, a_d, xi1, xi2, k1, k2, drag, g)

    def attitude_command(self, obs: Observation, ref: ReferenceSample
                         ) -> tuple[Value, Axes, Axes, Axes]:
        """Outer loop: thrust (N), desired (phi, theta, psi) (rad), xi_1, xi_2."""
        g, m, like = self.gains, self.model, obs.position
        xi1, xi2, u = per_axis(self.position_axis, obs.position, obs.velocity,
                               reference_axes(ref.position, like),
                               reference_axes(ref.velocity, like),
                               reference_axes(ref.acceleration, like),
                               g.k1, g.k2, m.drag_per_mass, m.gravity_up)
        if ref.attitude is not None or self._attitude_only:
            attitude = ref.attitude if ref.attitude is not None else (0.0, 0.0, ref.psi)
            thrust = bs.altitude_thrust(u[2], obs.euler[0], obs.euler[1], m.mass)
            return thrust, reference_axes(attitude, like), xi1, xi2
        thrust, phi_d, theta_d = bs.thrust_and_attitude(u[0], u[1], u[2], ref.psi, m.mass)
        if isinstance(like, np.ndarray):
            command = np.array((phi_d, theta_d, np.full_like(phi_d, ref.psi)))
        else:
            command = (phi_d, theta_d, ref.psi)
        return thrust, command, xi1, xi2

    def attitude_axis(self, y: Value, dy: Value, command: Value, angle: Value, rate: Value,
                      d_hat: Value, estimating: bool, alpha: Value, r: Value, beta: Value,
                      ks: Value, width: Value, gain: Value, inertia: Value, damping: Value
                      ) -> tuple[Value, ...]:
        """One attitude axis for one period: the filter's desired angle and its derivatives,
        eq. 22-24, the eq. 21 torque and the eq. 32 update. Returns (torque N m, desired
        angle rad, s, next y, next dy, next D-hat)."""
        st = self.settings
        y, dy, ddy = self.filter.outputs(y, dy, command)     # desired angle, rate, accel
        e1 = intsm.wrap_angle(angle - y)                     # eq. 22
        e2 = rate - dy                                       # eq. 23
        s, g1, g2, g3 = intsm.sliding_terms(e1, e2, alpha, r, beta, st.p_over_q)
        switching = intsm.switching_term(s, ks, st.switching, width)
        torque = intsm.torque(rate, ddy, g1, g2, switching, d_hat, inertia, damping)
        d_next = d_hat + st.period * intsm.estimator_rate(s, g3, gain) if estimating else d_hat
        y_next, dy_next = self.filter.advance(y, dy, command)
        return torque, y, s, y_next, dy_next, d_next

    # ------------------------------------------------------------------ the protocol
    def initial_state(self, obs: Observation, ref: ReferenceSample) -> ControllerState:
        """Filter at rest on the first command (its yaw unwrapped next to the current yaw);
        D_hat = 0."""
        _, command, _, _ = self.attitude_command(obs, ref)
        phi_d, theta_d, psi_d = command
        psi_d = obs.euler[2] + intsm.wrap_angle(psi_d - obs.euler[2])
        if isinstance(obs.position, np.ndarray):
            y = np.array(np.broadcast_arrays(phi_d, theta_d, psi_d))
            return ControllerState(y=y, dy=y * 0.0, d_hat=y * 0.0)
        y = (phi_d, theta_d, psi_d)
        return ControllerState(y=y, dy=tuple(a * 0.0 for a in y),
                               d_hat=tuple(a * 0.0 for a in y))

    def step(self, t: float, state: ControllerState, obs: Observation, ref: ReferenceSample
             ) -> tuple[ControlOutput, ControllerState]:
        """One control period at time t (s): command to hold, and the next state."""
        thrust, command, _, _ = self.attitude_command(obs, ref)
        st, g, m = self.settings, self.gains, self.model
        estimating = st.estimator and t >= st.estimator_start - 1e-12
        d_used = state.d_hat if estimating else state.d_hat * 0.0 if isinstance(
            state.d_hat, np.ndarray) else (0.0, 0.0, 0.0)
        flags = (estimating,) * 3 if not isinstance(obs.euler, np.ndarray) else estimating
        torque, angle_d, s, y, dy, d_next = per_axis(
            self.attitude_axis, state.y, state.dy, command, obs.euler, obs.euler_rate, d_used,
            flags, g.alpha, g.r, g.beta, g.ks, g.width, g.gain, m.inertia,
            m.angular_damping)
        internals = {"s_phi": s[0], "s_theta": s[1], "s_psi": s[2],
                     "dhat_phi": d_used[0], "dhat_theta": d_used[1], "dhat_psi": d_used[2]}
        out = ControlOutput(wrench=(thrust, torque[0], torque[1], torque[2]),
                            attitude_d=angle_d, internals=internals)
        return out, ControllerState(y=y, dy=dy, d_hat=d_next)

