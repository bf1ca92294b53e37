"""The plant protocol, and the divergence checks every plant shares.

A plant is the thing stepped (dm_control's Physics, not its loop): the closed loop of
:mod:`quad_vtol.sim.loop` drives any plant through six calls. Values are Python floats for
a plant of one run (``members == 1``, ``batched`` False) and arrays with one entry per live
member for a batch plant (``batched`` True; observation blocks then (3, m), see
:mod:`quad_vtol.control.signals`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np

from quad_vtol.control.elementwise import Value
from quad_vtol.control.signals import Observation
from quad_vtol.errors import SimulationDivergedError
from quad_vtol.vehicle.airframe import Airframe
from quad_vtol.vehicle.kinematics import euler_rates, quat_to_euler

#: MuJoCo's warning counters are read every this many control periods.
WARNING_CHECK_EVERY = 50

#: A failed member: its position among the live members, and why.
Failure = tuple[int, SimulationDivergedError]


class Plant(Protocol):
    """What the closed loop needs of a plant.

    Attributes: members (runs flown, 1 for a single run), batched (values are arrays),
    period (control period, s), substeps (physics steps per period), air_acts (the air
    velocity pushes the vehicle: ``[vehicle.aero]`` on).
    """

    members: int
    batched: bool
    period: float
    substeps: int
    air_acts: bool

    def reset(self) -> None:
        """Put every member in its initial state, t = 0."""

    def period_time(self, k: int) -> float:
        """Time at the start of control period k, s (k * substeps * h, never accumulated)."""

    def observe(self) -> tuple[Observation, Sequence[Value], Sequence[Value]]:
        """(controller observation, quaternion (w, x, y, z), body rates (p, q, r) rad/s)."""

    def hold_and_step(self, k: int, forces: Sequence[Value]) -> tuple[tuple, tuple]:
        """Hold rotor commands f1..f4 (N) over control period k. Returns the forces the
        rotors apply at the period's start (N) and the disturbance then (force world N,
        torque body N m)."""

    def check(self, k: int) -> list[Failure]:
        """The members whose state after period k is not physical."""

    def keep(self, live: np.ndarray) -> None:
        """Fly on with the members ``live`` only (positions among the current ones)."""

    def scheduled_force(self, member: int, t: np.ndarray) -> np.ndarray:
        """Member ``member``'s (index among all members) scheduled disturbance force at the
        times ``t`` (s, (n,)): (n, 3), N, world; the gusts' schedule, without any drag."""


def observation(qpos: Sequence[Value], qvel: Sequence[Value]
                ) -> tuple[Observation, tuple, tuple]:
    """(controller observation, quaternion (w, x, y, z), body rates (p, q, r) rad/s) from the
    free joint's qpos (world position m, quaternion) and qvel (world velocity m/s, body rates
    rad/s). Elementwise: floats of one run, or rows of (n,) arrays of a batch (then the
    observation's blocks are (3, n) arrays)."""
    x, y, z, qw, qx, qy, qz = qpos
    vx, vy, vz, p, q, r = qvel
    phi, theta, psi = quat_to_euler(qw, qx, qy, qz)
    rates = euler_rates(phi, theta, p, q, r)
    if isinstance(x, np.ndarray):
        obs = Observation(position=np.array((x, y, z)), velocity=np.array((vx, vy, vz)),
                          euler=np.array((phi, theta, psi)), euler_rate=np.array(rates))
    else:
        obs = Observation(position=(x, y, z), velocity=(vx, vy, vz), euler=(phi, theta, psi),
                          euler_rate=rates)
    return obs, (qw, qx, qy, qz), (p, q, r)


def cos_tilt(qx: Value, qy: Value) -> Value:
    """cos(tilt) = R_33 = c phi c theta (eq. 16's third column, z entry) = 1 - 2 (q_x^2 + q_y^2)
    for a unit quaternion (w, x, y, z); elementwise."""
    return 1.0 - 2.0 * (qx * qx + qy * qy)


def suspect(qpos: Sequence[Value], qvel: Sequence[Value], clock: Value, k: int, period: float,
            cos_tilt_limit: float, airframe: Airframe) -> Value:
    """Elementwise screen of the state after period k: non-finite, tilted beyond the limit,
    a part of the ``airframe`` below the ground (a ground strike), or a clock that ran
    backwards (MuJoCo reset the data after a warning). :func:`diagnose` says which, for a
    member it flags."""
    total = sum(qpos) + sum(qvel)
    broken = (total != total) | (abs(total) == math.inf)
    return (broken | (cos_tilt(qpos[4], qpos[5]) < cos_tilt_limit)
            | airframe.struck(qpos[2], qpos[3:7]) | (clock < (k + 0.5) * period))


def failure_kind(status: str, reason: str) -> str:
    """Why a run failed ('' if it did not): tilt_limit, ground_strike (from the reasons
    :func:`diagnose` gives), diverged (any other: a non-finite state or command, a MuJoCo
    warning or error) or error (the run raised: a user's code, the machine)."""
    if status == "error":
        return "error"
    if status != "diverged":
        return ""
    if "tilt" in reason:
        return "tilt_limit"
    if "ground" in reason:
        return "ground_strike"
    return "diverged"


def diagnose(qpos: Sequence[float], qvel: Sequence[float], clock: float, warnings: int,
             warnings0: int, warning_names: Sequence[str], k: int, period: float,
             tilt_limit: float, airframe: Airframe) -> SimulationDivergedError | None:
    """Why one member's state after period k is not physical (floats), or None.

    Args:
        qpos, qvel: the body's 7 + 6 values. clock: MuJoCo's time, s. warnings, warnings0:
        MuJoCo's warning count now and at the start (read every WARNING_CHECK_EVERY periods
        and when the clock ran backwards; pass equal counts otherwise). warning_names: the
        kinds of warning raised. tilt_limit: rad. airframe: the parts that must not reach
        below the ground (:mod:`quad_vtol.vehicle.airframe`).
    """
    t = (k + 1) * period
    if not math.isfinite(sum(qpos) + sum(qvel)):
        return SimulationDivergedError("non-finite state", t)
    if warnings > warnings0:
        return SimulationDivergedError(f"MuJoCo warning {', '.join(warning_names)}", t)
    r33 = cos_tilt(qpos[4], qpos[5])
    if r33 < math.cos(tilt_limit):
        angle = math.acos(max(-1.0, min(1.0, r33)))
        return SimulationDivergedError(
            f"tilt {angle:.3f} rad beyond sim.tilt_limit = {tilt_limit} rad", t)
    part, height = airframe.lowest_part(qpos[2], qpos[3:7])
    if height < 0.0:
        return SimulationDivergedError(f"ground strike: {part} reached z = {height:.2e} m "
                                       "(only the landing gear may touch the ground)", t)
    return None


__all__ = ["WARNING_CHECK_EVERY", "Failure", "Plant", "cos_tilt",
           "diagnose", "observation", "suspect"]
