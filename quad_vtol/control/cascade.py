"""The cascade the sliding-mode controllers share: a backstepping position loop (eq. 6-19),
the command filter that gives the desired angles' derivatives, and an attitude law per axis.

:class:`SlidingCascade` is a pure step (:class:`~quad_vtol.control.protocol.Controller`):
state in, command and next state out. A subclass gives ``kind``, its gains class ``Gains``
(a frozen dataclass of numbers with ``k1``, ``k2`` and its own, ``from_params``) and
:meth:`SlidingCascade.attitude_law`: the torque from the attitude errors. The paper's INTSM
(:mod:`.controller`), Feng's NTSM (:mod:`.ntsm`) and the linear SMC of the paper's [8]
(:mod:`.smc`) are the three.

Each loop's law is written once on one axis's values: called per axis on Python floats in a
single run, or once on (3, n) arrays (a row per axis, a column per member) in a batch, which
the elementwise laws give the same bits. Numbers are frozen dataclasses stacked field by
field (:mod:`.stacking`); what is not a number is :class:`CascadeSettings`, which every
member of a batch shares.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numpy as np

from quad_vtol.control import backstepping as bs
from quad_vtol.control import intsm
from quad_vtol.control.command_filter import CommandFilter
from quad_vtol.control.design import DesignModel, NumericController
from quad_vtol.control.elementwise import Value, ops
from quad_vtol.control.signals import (
    Axes,
    ControlOutput,
    Observation,
    ReferenceSample,
    reference_axes,
)
from quad_vtol.scenario.params import ControllerParams


@dataclass(frozen=True)
class CascadeSettings:
    """What is not a number (or is shared by a batch): control period h (s), the switching
    law ('sgn' or 'sat'), p/q of eq. 24, whether and from when (s) the eq. 32 estimator runs,
    the position loop ('xyz' or 'z' for Case 1), the command filter's natural frequency
    (rad/s) and damping, and the protections that extend the paper (off: None /
    'reference'): the tilt limit of the acceleration command (rad), the yaw that rotates
    eq. 18-19 ('reference' or 'measured') and the reference prefilter's natural frequency
    (rad/s)."""

    period: float
    switching: str
    p_over_q: float
    estimator: bool
    estimator_start: float
    position_loop: str
    filter_frequency: float
    filter_damping: float
    max_tilt: float | None = None
    yaw_frame: str = "reference"
    reference_filter: float | None = None
    reference_filter_yaw: float | None = None

    @classmethod
    def from_params(cls, params: ControllerParams) -> CascadeSettings:
        return cls(period=1.0 / params.rate, switching=params.switching,
                   p_over_q=params.p / params.q, estimator=params.estimator,
                   estimator_start=params.estimator_start, position_loop=params.position_loop,
                   filter_frequency=params.filter_frequency,
                   filter_damping=params.filter_damping, max_tilt=params.max_tilt,
                   yaw_frame=params.yaw_frame, reference_filter=params.reference_filter,
                   reference_filter_yaw=params.reference_filter_yaw)


class CascadeState(NamedTuple):
    """y, dy: the command filter's desired angle and rate per axis, rad, rad/s; law: the
    attitude law's own state (the INTSM's D-hat per axis, N m; () for a memoryless law).
    Per-axis tuples, or (3, n) arrays in a batch. ref: the reference prefilter's (value,
    rate) per channel (x, y, z m, psi rad), shared by a batch; () when it is off."""

    y: Axes
    dy: Axes
    law: Any
    ref: tuple = ()

#: The attitude axes, as the logged internals name them.
AXIS_NAMES = ("phi", "theta", "psi")

#: U_z is kept at least this fraction of g when the tilt is limited (the thrust never
#: points down; a tilt limit on a falling command would otherwise divide by ~0).
MIN_VERTICAL_ACCEL = 0.2


class SlidingCascade(NumericController):
    """Backstepping position loop + command filter + a subclass's attitude law.

    Args:
        settings: what a batch shares (:class:`CascadeSettings`).
        gains: the subclass's ``Gains``, per-axis floats or stacked arrays.
        model: the design model (:class:`DesignModel`), floats or stacked arrays.
    """

    Settings = CascadeSettings

    def __init__(self, settings: CascadeSettings, gains: Any, model: DesignModel) -> None:
        super().__init__(settings, gains, model)
        self.filter = CommandFilter(settings.filter_frequency, settings.filter_damping,
                                    settings.period)
        self.prefilter = (None if settings.reference_filter is None else
                          CommandFilter(settings.reference_filter, 1.0, settings.period))
        yaw = settings.reference_filter_yaw or settings.reference_filter
        self.yaw_prefilter = (None if self.prefilter is None else
                              CommandFilter(yaw, 1.0, settings.period))
        #: The law's constant numbers (:meth:`law_numbers`) as given, and regrouped per axis
        #: for the float path (a single run: one tuple of the law's numbers per axis).
        self._numbers = self.law_numbers()
        self._axis_numbers = (tuple(zip(*self._numbers, strict=True))
                              if self._numbers and not isinstance(model.mass, np.ndarray)
                              else ((), (), ()))

    # ------------------------------------------------------------------ the outer loop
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
        if isinstance(like, np.ndarray):
            xi1, xi2, u = self.position_axis(
                like, obs.velocity, reference_axes(ref.position, like),
                reference_axes(ref.velocity, like), reference_axes(ref.acceleration, like),
                g.k1, g.k2, m.drag_per_mass, m.gravity_up)
        else:                                   # one run: the same law per axis, on floats
            xi1, xi2, u = zip(*map(self.position_axis, like, obs.velocity, ref.position,
                                   ref.velocity, ref.acceleration, g.k1, g.k2,
                                   m.drag_per_mass, m.gravity_up), strict=True)
        if ref.attitude is not None or self._attitude_only:
            attitude = ref.attitude if ref.attitude is not None else (0.0, 0.0, ref.psi)
            thrust = bs.altitude_thrust(u[2], obs.euler[0], obs.euler[1], m.mass)
            return thrust, reference_axes(attitude, like), xi1, xi2
        ux, uy, uz = u[0], u[1], u[2]
        if self.settings.max_tilt is not None:
            ux, uy, uz = limit_tilt(ux, uy, uz, self.settings.max_tilt, m.gravity_up[2])
        frame = obs.euler[2] if self.settings.yaw_frame == "measured" else ref.psi
        thrust, phi_d, theta_d = bs.thrust_and_attitude(ux, uy, uz, frame, m.mass)
        if isinstance(like, np.ndarray):
            command = np.array((phi_d, theta_d, np.full_like(phi_d, ref.psi)))
        else:
            command = (phi_d, theta_d, ref.psi)
        return thrust, command, xi1, xi2

    # ------------------------------------------------------------------ the attitude law
    #: Per-axis values the law logs, in the order :meth:`axis_law` returns them after its
    #: torque and next state; logged as NAME_phi, NAME_theta, NAME_psi.
    logged: ClassVar[tuple[str, ...]] = ("s",)
    #: The logged internals' names: each of :attr:`logged` per axis (NAME_phi, ...).
    internal_names: ClassVar[tuple[str, ...]] = ("s_phi", "s_theta", "s_psi")

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls.internal_names = tuple(f"{n}_{a}" for n in cls.logged for a in AXIS_NAMES)

    def initial_law(self, like: Axes) -> Axes:
        """The attitude law's state per axis at the start (zero; ``like``: the layout)."""
        return zeros_like(like)

    def law_numbers(self) -> tuple:
        """The per-axis numbers (gains, design model) :meth:`axis_law` takes last, each a
        3-tuple (a single run) or a (3, n) array (a batch); read once, at construction."""
        raise NotImplementedError

    def law_inputs(self, t: float, law: Axes) -> tuple[Axes, tuple]:
        """The law state each axis uses at time t (s), and the values of this period that
        every axis shares, which :meth:`axis_law` takes after the law state (default: the
        state as it is, nothing shared)."""
        return law, ()

    def axis_law(self, e1: Value, e2: Value, accel_d: Value, rate: Value, law: Value,
                 *shared_and_numbers: Value) -> tuple[Value, ...]:
        """One axis: the torque (N m) from the angle error e_1 (rad), the rate error e_2
        (rad/s), the desired angular acceleration (rad/s^2) and the Euler rate (rad/s), the
        law's state, the shared values of :meth:`law_inputs` and the axis's
        :meth:`law_numbers`; returns the torque, the law's next state, then the
        :attr:`logged` values."""
        raise NotImplementedError

    def attitude_axis(self, y: Value, dy: Value, command: Value, angle: Value, rate: Value,
                      law: Value, shared: tuple, numbers: tuple) -> tuple[Value, ...]:
        """One attitude axis for one period (floats, or (3, n) arrays for every axis of a
        batch): the command filter's desired angle y (rad), rate dy (rad/s) and
        acceleration (its command taken to within pi of y: :func:`~.intsm.nearest_turn`),
        eq. 22-23's errors e_1 = wrap(angle - y), e_2 = rate - dy, then the law.
        ``shared``, ``numbers``: :meth:`law_inputs`' shared values and the axis's
        :meth:`law_numbers`. Returns (torque, desired angle, the filter's next angle and
        rate, the law's next state, the logged values)."""
        # a command that wrapped (psi_d past +-pi: the same heading) is taken the near way
        # round from the filter's angle, not through a whole turn
        ddy, y_next, dy_next = self.filter.step(y, dy, intsm.nearest_turn(command, y))
        torque, law_next, *logged = self.axis_law(intsm.wrap_angle(angle - y), rate - dy, ddy,
                                                  rate, law, *shared, *numbers)
        return (torque, y, y_next, dy_next, law_next, *logged)

    # ------------------------------------------------------------------ the prefilter
    def filtered_reference(self, ref: ReferenceSample, channels: tuple
                           ) -> tuple[ReferenceSample, tuple]:
        """The prefilter's output for this period as a ReferenceSample (its rates and
        accelerations as feed-forward) and its next state; ``ref`` unchanged when off."""
        if self.prefilter is None or ref.attitude is not None:
            return ref, channels
        filters = (self.prefilter,) * 3 + (self.yaw_prefilter,)
        raw = (*ref.position, intsm.nearest_turn(ref.psi, channels[3][0]))   # as the filter
        steps = [f.step(y, dy, u) for f, (y, dy), u in zip(filters, channels, raw, strict=True)]
        (x, vx), (y, vy), (z, vz), (psi, _) = channels               # the filters' outputs
        (ax, *_), (ay, *_), (az, *_), _ = steps
        nxt = tuple((y_next, dy_next) for _, y_next, dy_next in steps)
        return ReferenceSample((x, y, z), (vx, vy, vz), (ax, ay, az), psi), nxt

    def initial_reference(self, ref: ReferenceSample) -> tuple:
        """The prefilter at rest on the first reference (() when it is off)."""
        if self.prefilter is None:
            return ()
        return tuple(self.prefilter.reset(v) for v in (*ref.position, ref.psi))

    # ------------------------------------------------------------------ the protocol
    def initial_state(self, obs: Observation, ref: ReferenceSample) -> CascadeState:
        """Filter at rest on the first command (its yaw unwrapped next to the current yaw)."""
        channels = self.initial_reference(ref)
        ref, _ = self.filtered_reference(ref, channels)
        _, command, _, _ = self.attitude_command(obs, ref)
        phi_d, theta_d, psi_d = command
        psi_d = obs.euler[2] + intsm.wrap_angle(psi_d - obs.euler[2])
        if isinstance(obs.position, np.ndarray):
            y = np.array(np.broadcast_arrays(phi_d, theta_d, psi_d))
            return CascadeState(y=y, dy=y * 0.0, law=self.initial_law(y), ref=channels)
        y = (phi_d, theta_d, psi_d)
        return CascadeState(y=y, dy=tuple(a * 0.0 for a in y), law=self.initial_law(y),
                            ref=channels)

    def step(self, t: float, state: CascadeState, obs: Observation, ref: ReferenceSample
             ) -> tuple[ControlOutput, CascadeState]:
        """One control period at time t (s): command to hold, and the next state."""
        ref, channels = self.filtered_reference(ref, state.ref)
        thrust, command, _, _ = self.attitude_command(obs, ref)
        law, shared = self.law_inputs(t, state.law)
        if isinstance(obs.position, np.ndarray):          # a batch: each law once on (3, n)
            torque, y, y_next, dy_next, law_next, *logged = self.attitude_axis(
                state.y, state.dy, command, obs.euler, obs.euler_rate, law, shared,
                self._numbers)
            values = [v for values in logged for v in values]
        else:                                             # one run: the same law per axis
            torque, y, y_next, dy_next, law_next, values = self._attitude_floats(
                state, command, obs, law, shared)
        out = ControlOutput(wrench=(thrust, torque[0], torque[1], torque[2]),
                            attitude_d=y,
                            internals=dict(zip(self.internal_names, values, strict=True)))
        return out, CascadeState(y=y_next, dy=dy_next, law=law_next, ref=channels)

    def _attitude_floats(self, state: CascadeState, command: Axes, obs: Observation,
                         law: Axes, shared: tuple) -> tuple:
        """:meth:`attitude_axis` on each axis's floats: (torque, desired angle, the filter's
        next angle and rate, the law's next state, each a 3-tuple), then the logged values
        in :attr:`internal_names`' order."""
        axis = self.attitude_axis
        a, b, c = [axis(y, dy, u, angle, rate, law_y, shared, numbers)
                   for y, dy, u, angle, rate, law_y, numbers
                   in zip(state.y, state.dy, command, obs.euler, obs.euler_rate, law,
                          self._axis_numbers, strict=True)]
        logged = [v for j in range(5, len(a)) for v in (a[j], b[j], c[j])]
        return ((a[0], b[0], c[0]), (a[1], b[1], c[1]), (a[2], b[2], c[2]),
                (a[3], b[3], c[3]), (a[4], b[4], c[4]), logged)


def limit_tilt(ux: Value, uy: Value, uz: Value, max_tilt: float, gravity: Value
               ) -> tuple[Value, Value, Value]:
    """The acceleration command (m/s^2, world) with U_z >= MIN_VERTICAL_ACCEL g and the
    horizontal part scaled down so that atan2(|U_xy|, U_z) <= max_tilt (rad): the thrust
    direction R e_z of eq. 16 then tilts at most max_tilt. Elementwise."""
    xp = ops(ux)
    uz = xp.maximum(uz, MIN_VERTICAL_ACCEL * gravity)
    horizontal = xp.sqrt(ux * ux + uy * uy)
    allowed = math.tan(max_tilt) * uz if max_tilt < 0.5 * math.pi else math.inf
    scale = xp.minimum(1.0, allowed / xp.maximum(horizontal, 1e-12))
    return ux * scale, uy * scale, uz


def zeros_like(like: Axes) -> Axes:
    """Zero per axis, in the layout of ``like`` (a tuple of floats or a (3, n) array)."""
    return like * 0.0 if isinstance(like, np.ndarray) else (0.0, 0.0, 0.0)


__all__ = [
    "CascadeSettings",
    "CascadeState",
    "SlidingCascade",
    "limit_tilt",
    "zeros_like",
]
