"""The paper's ideal analytic model (eq. 1-2 with eq. 16's rotation) under the shared loop.

State x = (p, v, eta, eta') in the world frame: position p (m), velocity v (m/s), ZYX Euler
angles eta = (phi, theta, psi) (rad) and their rates (rad/s)::

    p'   = v
    v'   = -(K/m) v + R(eta) e_z T/m - g e_z + F/m                       (eq. 1, eq. 16)
    eta'' = (-D eta' + tau + d) / I,   D = (l K_phi, l K_theta, K_psi)   (eq. 2)

with [T, tau] = M f (eq. 4) from the rotor forces the mixer commands, applied at once (the
paper's actuators: no lag; the mixer's own limits are the vehicle's). F (world force) and d
(the body-frame torque disturbance, taken as acting on the Euler axes as in eq. 2) come from
the same disturbance objects as the MuJoCo run. There is no ground: the vehicle starts where
MuJoCo's stands and nothing holds it up but thrust.

Integrated with fixed-step RK4 at the scenario's physics step, inputs held over each step
(as MuJoCo holds ``xfrc_applied`` and ctrl), so the two plants see the same work. The model
is a pure function, :func:`paper_dynamics` (t, x, u, params) -> x', stepped by :func:`rk4`;
:class:`AnalyticPlant` holds its state for the closed loop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from quad_vtol.control.intsm import wrap_angle
from quad_vtol.control.signals import Observation, axes
from quad_vtol.errors import SimulationDivergedError
from quad_vtol.sim.disturbances import force_at
from quad_vtol.sim.plant import Failure, cos_tilt
from quad_vtol.vehicle.kinematics import body_rates, euler_to_quat
from quad_vtol.vehicle.mixer import combine
from quad_vtol.vehicle.model import Vehicle

#: The state: position (m), velocity (m/s), ZYX Euler angles (rad) and their rates (rad/s).
State = Sequence[float]


@dataclass(frozen=True)
class PaperModelParams:
    """The numbers of eq. 1-2: mass m (kg), 1/I per axis (1/(kg m^2)), K/m per axis (1/s),
    D = (l K_phi, l K_theta, K_psi) (N m s) and g (m/s^2)."""

    mass: float
    inv_inertia: tuple[float, float, float]
    drag_per_mass: tuple[float, float, float]
    damping: tuple[float, float, float]
    gravity: float

    @classmethod
    def of(cls, vehicle: Vehicle) -> PaperModelParams:
        """The compiled vehicle's values (so both plants use the same numbers)."""
        return cls(mass=float(vehicle.mass), inv_inertia=axes(1.0 / vehicle.inertia),
                   drag_per_mass=axes(vehicle.translational_drag / vehicle.mass),
                   damping=axes(vehicle.angular_damping), gravity=float(vehicle.gravity))


def paper_dynamics(t: float, x: State, u: Sequence[float], p: PaperModelParams
                   ) -> tuple[float, ...]:
    """x' of eq. 1-2 (time-invariant; ``t`` in s for the f(t, x, u, params) convention).

    Args:
        x: the 12-float state. u: (T (N), tau_1..3 (N m), F_x..z (world, N), d_1..3 (N m)):
        thrust, the eq. 4 torques, the disturbance force and torque. p: the model's numbers.
    """
    _, _, _, vx, vy, vz, phi, theta, psi, dphi, dtheta, dpsi = x
    thrust, t1, t2, t3, fx, fy, fz, d1, d2, d3 = u
    m = p.mass
    ax, ay, az = fx / m, fy / m, fz / m - p.gravity
    cphi, sphi = math.cos(phi), math.sin(phi)
    ctheta, stheta = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    a = thrust / m
    kx, ky, kz = p.drag_per_mass
    s1, s2, s3 = t1 + d1, t2 + d2, t3 + d3
    c1, c2, c3 = p.damping
    i1, i2, i3 = p.inv_inertia
    return (vx, vy, vz,
            ax - kx * vx + (cphi * stheta * cpsi + sphi * spsi) * a,          # eq. 1, 16
            ay - ky * vy + (cphi * stheta * spsi - sphi * cpsi) * a,
            az - kz * vz + cphi * ctheta * a,
            dphi, dtheta, dpsi,
            (s1 - c1 * dphi) * i1, (s2 - c2 * dtheta) * i2, (s3 - c3 * dpsi) * i3)  # eq. 2


def rk4(f: Any, t: float, x: State, u: Sequence[float], p: Any, h: float) -> list[float]:
    """One classical Runge-Kutta step of x' = f(t, x, u, p) over h (s), u held."""
    half, sixth = 0.5 * h, h / 6.0
    k1 = f(t, x, u, p)
    k2 = f(t + half, [a + half * b for a, b in zip(x, k1, strict=True)], u, p)
    k3 = f(t + half, [a + half * b for a, b in zip(x, k2, strict=True)], u, p)
    k4 = f(t + h, [a + h * b for a, b in zip(x, k3, strict=True)], u, p)
    return [a + sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
            for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)]


class AnalyticPlant:
    """The paper's eq. 1-2 as a plant of one run; ``x`` is its 12-float state.

    Args:
        vehicle: the compiled vehicle (its mass, inertia, drag, arm and c).
        start: CoM position at t = 0 (where MuJoCo's stands), m; attitude: rad.
        disturbance: t (s) -> (force world N, torque body N m).
        substeps: physics steps per control period; timestep: h, s; tilt_limit: rad.
    """

    members = 1
    batched = False
    air_acts = False               # the paper's model has no air

    def __init__(self, vehicle: Vehicle, start: Sequence[float], attitude: Sequence[float],
                 disturbance: Any, substeps: int, timestep: float, tilt_limit: float) -> None:
        self.vehicle = vehicle
        self.params = PaperModelParams.of(vehicle)
        self.start, self.attitude = axes(start), axes(attitude)
        self.disturbance = disturbance
        self.substeps, self.timestep = substeps, timestep
        self.period = substeps * timestep
        self.tilt_limit = tilt_limit
        self.reset()

    def period_time(self, k: int) -> float:
        return (k * self.substeps) * self.timestep

    def reset(self) -> None:
        """At rest at the start position and the initial attitude."""
        self.x = [*self.start, 0.0, 0.0, 0.0, *self.attitude, 0.0, 0.0, 0.0]

    def observe(self) -> tuple[Observation, tuple, tuple]:
        x = self.x
        phi, theta, psi = x[6], x[7], wrap_angle(x[8])
        dphi, dtheta, dpsi = x[9:12]
        obs = Observation(position=tuple(x[0:3]), velocity=tuple(x[3:6]),
                          euler=(phi, theta, psi), euler_rate=(dphi, dtheta, dpsi))
        return (obs, euler_to_quat(phi, theta, psi),
                body_rates(phi, theta, dphi, dtheta, dpsi))

    def hold_and_step(self, k: int, forces: Sequence[float]) -> tuple[tuple, tuple]:
        """Eq. 4 forward on the commanded forces (applied at once), then RK4 steps."""
        wrench = combine(*forces, self.vehicle.arm, self.vehicle.yaw_moment_coeff)
        first, h, dist = k * self.substeps, self.timestep, None
        for j in range(self.substeps):
            t = (first + j) * h
            force, torque_d = self.disturbance(t)
            if dist is None:                      # no air: the paper's model has no wind
                dist = (*force, *torque_d, 0.0, 0.0, 0.0)
            self.x = rk4(paper_dynamics, t, self.x, (*wrench, *force, *torque_d),
                         self.params, h)
        return tuple(forces), dist

    def check(self, k: int) -> list[Failure]:
        t = (k + 1) * self.period
        if not math.isfinite(sum(self.x)):
            return [(0, SimulationDivergedError("non-finite state", t))]
        _, qx, qy, _ = euler_to_quat(*self.x[6:9])
        r33 = cos_tilt(qx, qy)
        if r33 < math.cos(self.tilt_limit):
            angle = math.acos(max(-1.0, min(1.0, r33)))
            return [(0, SimulationDivergedError(
                f"tilt {angle:.3f} rad beyond sim.tilt_limit = {self.tilt_limit} rad", t))]
        return []

    def keep(self, live: np.ndarray) -> None:
        """A single run has no members to drop."""

    def scheduled_force(self, member: int, t: np.ndarray) -> np.ndarray:
        """The disturbances' world force at the row times ``t``: (n, 3), N."""
        return force_at(self.disturbance, t)
