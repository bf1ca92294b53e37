"""What the controller measures: the ``[sensors]`` model (noise, bias walks, latency, hold).

The loop hands the true state of period k to :meth:`SensorModel.measure` and gives the
controller what comes back, once per control period::

    obs, quat, omega = plant.observe()                      # truth at period k
    measured, sstate = sensors.measure(k, obs, omega, sstate)
    out, cstate = controller.step(t, cstate, measured.observation, ref)

``measure`` is pure: its state (:class:`SensorState`, the truths not yet delivered and the
last position sample) goes in and comes out, like a controller's. Its random numbers are drawn
once, when the model is built (:func:`perturbation_table`: ``n_periods`` x 12 floats), so a
period is an indexed lookup plus a few additions.

Order of operations at period k (``N = latency_periods``, ``M`` control periods per position
measurement, h_c the control period):

1. latency: the truth used is the one of period ``j = max(k - N, 0)`` (the first N periods see
   the initial state), and so are its noise and bias (the measurement made at j arrives at k);
2. each channel c (position m, velocity m/s, attitude rad, body rates rad/s) adds its white
   noise and bias of period j: ``y_c = x_c(j) + sigma_c n_c(j) + b_c(j)`` with n ~ N(0, 1) and
   the bias random walk ``b_c(i + 1) = b_c(i) + sigma_b,c sqrt(h_c) w_c(i)``, w ~ N(0, 1),
   ``b_c(0)`` the initial bias (so Var b_c(i) = sigma_b,c^2 i h_c);
3. position and velocity are sampled only at the periods j that are multiples of M and held
   in between (attitude and rates every period);
4. the Euler rates the controller sees are the noisy body rates converted at the noisy attitude,
   :func:`quad_vtol.vehicle.kinematics.euler_rates` (phi_m, theta_m, p_m, q_m, r_m), as an
   estimator fed by a gyro and an attitude estimate would do. Angles are not wrapped: psi_m may
   lie slightly beyond +-pi.

Channels with no noise, no walk and no initial bias are passed through untouched, so a model
that is off (or on with every number zero, N = 0 and M = 1) returns the truth bit for bit.

A batch (values (3, n), member axis last) stacks the members' tables (each member its own
``sim.seed``) into (n_periods, 12, n): the arithmetic is elementwise, so every member measures
exactly what it measures flown alone.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from quad_vtol.control.signals import Axes, Observation
from quad_vtol.scenario.params import Scenario, SensorParams
from quad_vtol.vehicle.kinematics import euler_rates

#: The measured channels, in the order of the table's columns (three per channel).
CHANNELS = ("position", "velocity", "attitude", "rate")

#: Columns of the perturbation table: 3 per channel.
WIDTH = 3 * len(CHANNELS)

#: The sensors' stream of ``sim.seed``: their generator is
#: ``default_rng(SeedSequence(sim.seed, spawn_key=(SENSOR_STREAM,)))``, so other seeded
#: draws of the same run (a turbulence model, a sweep's own draws) are independent of it.
SENSOR_STREAM = 0x5E45


class Measurement(NamedTuple):
    """What the sensors deliver at one period.

    observation: what the controller sees (world position m, velocity m/s, ZYX Euler angles
    rad, Euler rates rad/s); body_rate: the measured (p, q, r), rad/s, body frame. Tuples of
    floats for one run, (3, n) arrays for a batch (body_rate of an untouched channel: as the
    plant gave it).
    """

    observation: Observation
    body_rate: Axes


class SensorState(NamedTuple):
    """The sensors' state between two periods.

    pending: the truths (Observation, body rates) of the last N periods not yet delivered,
    oldest first (empty without latency); held: the measured (position m, velocity m/s) of the
    last position sample.
    """

    pending: tuple[tuple[Observation, Axes], ...]
    held: tuple[Axes, Axes]


def bias_walk(increments: np.ndarray, sigma: np.ndarray, period: float,
              initial: np.ndarray) -> np.ndarray:
    """A random walk per column: b(0) = initial, b(i + 1) = b(i) + sigma sqrt(h_c) w(i).

    Args:
        increments: w, standard normal draws, (n_periods, columns).
        sigma: the walk's standard deviation per sqrt(s) of each column, (columns,), units of
            the channel per sqrt(s).
        period: h_c, the control period, s.
        initial: b(0) per column, (columns,).

    Returns:
        b(i) for i = 0 .. n_periods - 1, (n_periods, columns); Var b(i) = sigma^2 i h_c.
    """
    steps = increments[:-1] * (sigma * math.sqrt(period))
    walk = np.empty_like(increments)
    walk[0] = 0.0
    np.cumsum(steps, axis=0, out=walk[1:])
    return walk + initial


def perturbation_table(params: SensorParams, *, seed: int, period: float, n_periods: int
                       ) -> np.ndarray:
    """Every period's additive error, white noise plus bias: (n_periods, 12) floats, columns
    (x, y, z, vx, vy, vz, phi, theta, psi, p, q, r) in the units of each channel.

    The draws are one (n_periods, 24) standard normal table (period by period: the 12 white
    noise values, then the 12 walk increments), whatever the sigmas: a shorter run sees the
    first periods of a longer one, and a sigma scales its own column only.

    Args:
        params: the ``[sensors]`` table.
        seed: ``sim.seed`` (the generator is on :data:`SENSOR_STREAM` of it).
        period: h_c, the control period, s.
        n_periods: control periods of the run (rows of the table).
    """
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(SENSOR_STREAM,)))
    draws = rng.standard_normal((n_periods, 2 * WIDTH))
    noise = np.concatenate([getattr(params, f"{c}_noise") for c in CHANNELS])
    walk = np.concatenate([getattr(params, f"{c}_bias_walk") for c in CHANNELS])
    initial = np.concatenate([getattr(params, f"{c}_bias") for c in CHANNELS])
    return draws[:, :WIDTH] * noise + bias_walk(draws[:, WIDTH:], walk, period, initial)


def channels_on(params: SensorParams) -> tuple[bool, ...]:
    """Per channel (:data:`CHANNELS`), whether it is perturbed at all (a sigma, a walk or an
    initial bias not zero); all False when the model is off."""
    if not params.enabled:
        return (False,) * len(CHANNELS)
    return tuple(any(getattr(params, f"{c}_{kind}") != (0.0, 0.0, 0.0)
                     for kind in ("noise", "bias_walk", "bias")) for c in CHANNELS)


def periods_per_position(params: SensorParams, rate: float) -> int:
    """M, control periods per position measurement (1: every period) at ``rate`` Hz."""
    if not params.enabled or params.position_rate == 0.0:
        return 1
    return round(rate / params.position_rate)


def _add(values: Axes, row: Sequence[float] | np.ndarray, start: int) -> Axes:
    """values + row[start:start + 3]: three floats, or a (3, n) array plus a (3, n) block."""
    if isinstance(row, np.ndarray):
        return np.asarray(values) + row[start:start + 3]
    a, b, c = values
    return a + row[start], b + row[start + 1], c + row[start + 2]


@dataclass(frozen=True, eq=False)
class SensorModel:
    """The ``[sensors]`` model of one run, or of a batch (stacked, member axis last).

    Attributes:
        table: each period's perturbation (:func:`perturbation_table`), (n_periods, 12) for one
            run, (n_periods, 12, n) for a batch; None when no channel is perturbed.
        channels: per channel of :data:`CHANNELS`, whether it is perturbed.
        latency: N, control periods.
        hold: M, control periods per position and velocity measurement.
        n_periods: the periods it can measure (k < n_periods).
    """

    table: np.ndarray | None
    channels: tuple[bool, ...]
    latency: int
    hold: int
    n_periods: int

    @classmethod
    def build(cls, params: SensorParams, *, seed: int, rate: float, n_periods: int
              ) -> SensorModel:
        """The model of one run.

        Args:
            params: the ``[sensors]`` table (validated: position_rate divides ``rate``).
            seed: ``sim.seed``.
            rate: the control rate, Hz (h_c = 1 / rate).
            n_periods: control periods of the run.
        """
        channels = channels_on(params)
        table = (perturbation_table(params, seed=seed, period=1.0 / rate, n_periods=n_periods)
                 if any(channels) else None)
        latency = params.latency_periods if params.enabled else 0
        return cls(table, channels, latency, periods_per_position(params, rate), n_periods)

    @classmethod
    def from_scenario(cls, scenario: Scenario, n_periods: int) -> SensorModel:
        """The model of ``scenario`` (its ``[sensors]``, ``sim.seed``, ``controller.rate``)
        for a run of ``n_periods`` control periods."""
        return cls.build(scenario.sensors, seed=scenario.sim.seed,
                         rate=scenario.controller.rate, n_periods=n_periods)

    @property
    def ideal(self) -> bool:
        """Whether the controller sees the truth (nothing perturbed, no latency, no hold)."""
        return self.table is None and self.latency == 0 and self.hold == 1

    @property
    def batched(self) -> bool:
        """Whether this model measures a batch ((3, n) values)."""
        return self.table is not None and self.table.ndim == 3

    def batch_key(self) -> tuple:
        """What the members of one batch must share: the channels perturbed, N, M and the
        number of periods (every number may differ)."""
        return (self.channels, self.latency, self.hold, self.n_periods)

    @classmethod
    def stacked(cls, members: Sequence[SensorModel]) -> SensorModel:
        """One model measuring every member (tables stacked, member axis last); the members
        must share :meth:`batch_key`."""
        first = members[0]
        if len({m.batch_key() for m in members}) != 1:
            raise ValueError("the sensor models of one batch must share batch_key()")
        table = None if first.table is None else np.stack([m.table for m in members], axis=-1)
        return cls(table, first.channels, first.latency, first.hold, first.n_periods)

    def take(self, keep: np.ndarray) -> SensorModel:
        """The stacked model restricted to the members ``keep`` (positions among its own)."""
        if self.table is None:
            return self
        return SensorModel(self.table[..., keep], self.channels, self.latency, self.hold,
                           self.n_periods)

    def initial_state(self, obs: Observation, body_rate: Axes) -> SensorState:
        """The state before period 0, from the truth at period 0 (what the first N periods see).

        Args:
            obs: the true observation at period 0 (world m, m/s; ZYX rad, rad/s).
            body_rate: the true (p, q, r) at period 0, rad/s, body frame.
        """
        held = (obs.position, obs.velocity)
        if self.table is not None:
            row = self._row(0)
            held = (_add(obs.position, row, 0) if self.channels[0] else obs.position,
                    _add(obs.velocity, row, 3) if self.channels[1] else obs.velocity)
        return SensorState(((obs, body_rate),) * self.latency, held)

    def start(self, obs: Observation, body_rate: Axes) -> tuple[SensorState, Observation]:
        """The state before period 0 (:meth:`initial_state`) and what a controller's own
        initial state is made from: period 0's measurement (its state left unadvanced, so
        period 0 is then measured once more from the same state, as the loop does).

        Args:
            obs, body_rate: the truth at period 0 (:meth:`initial_state`).
        """
        state = self.initial_state(obs, body_rate)
        return state, self.measure(0, obs, body_rate, state)[0].observation

    def measure(self, k: int, obs: Observation, body_rate: Axes, state: SensorState
                ) -> tuple[Measurement, SensorState]:
        """What the controller sees at period k (the module docstring's steps 1-4), pure.

        Call it for k = 0, 1, 2, ... in order, from :meth:`initial_state`.

        Args:
            k: the control period, 0 <= k < n_periods.
            obs: the true observation at period k (world position m, velocity m/s, ZYX Euler
                angles rad, Euler rates rad/s; floats or (3, n) arrays).
            body_rate: the true (p, q, r) at period k, rad/s, body frame.
            state: the state after period k - 1.

        Returns:
            (the measurement delivered at period k, the state after period k).
        """
        if self.ideal:
            return Measurement(obs, body_rate), state
        pending = state.pending
        if self.latency:
            (obs, body_rate), pending = state.pending[0], (*state.pending[1:], (obs, body_rate))
        j = max(k - self.latency, 0)  # the period whose truth, noise and bias arrive now
        row = self._row(j) if self.table is not None else ()
        on_position, on_velocity, on_attitude, on_rate = self.channels
        if j % self.hold == 0:
            held = (_add(obs.position, row, 0) if on_position else obs.position,
                    _add(obs.velocity, row, 3) if on_velocity else obs.velocity)
        else:
            held = state.held
        euler, euler_rate = obs.euler, obs.euler_rate
        if on_attitude:
            euler = _add(euler, row, 6)
        if on_rate:
            body_rate = _add(body_rate, row, 9)
        if on_attitude or on_rate:
            p, q, r = body_rate
            euler_rate = euler_rates(euler[0], euler[1], p, q, r)
            if isinstance(row, np.ndarray):
                euler_rate = np.array(euler_rate)
        observation = Observation(held[0], held[1], euler, euler_rate)
        return Measurement(observation, body_rate), SensorState(pending, held)

    def _row(self, j: int) -> list[float] | np.ndarray:
        """Period j's 12 perturbations: floats for one run, a (12, n) block for a batch."""
        row = self.table[j]
        return row if row.ndim == 2 else row.tolist()


__all__ = [
    "CHANNELS",
    "SENSOR_STREAM",
    "WIDTH",
    "Measurement",
    "SensorModel",
    "SensorState",
    "bias_walk",
    "channels_on",
    "periods_per_position",
    "perturbation_table",
]
