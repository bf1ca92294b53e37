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
(as MuJoCo holds ``xfrc_applied`` and ctrl), so the two plants see the same work.
"""

from __future__ import annotations

import math

import numpy as np

from quad_vtol.control.controller import Observation
from quad_vtol.errors import SimulationDivergedError
from quad_vtol.kinematics import euler_rates_to_body_rates, euler_to_quat_wxyz
from quad_vtol.loop import ClosedLoopRunner
from quad_vtol.mixer import allocation_matrix
from quad_vtol.model import build
from quad_vtol.params import Scenario
from quad_vtol.sim import initial_com_position


class AnalyticRunner(ClosedLoopRunner):
    """Flies one scenario on the paper's eq. 1-2 (the vehicle's values read from the MJCF,
    so both plants use the same numbers)."""

    def __init__(self, scenario: Scenario) -> None:
        model, vehicle, handles = build(scenario.vehicle, scenario.sim)
        super().__init__(scenario, vehicle, initial_com_position(model, handles, scenario))
        self.timestep = scenario.sim.timestep
        self._allocation = allocation_matrix(vehicle.arm, vehicle.yaw_moment_coeff)
        self._inv_inertia = 1.0 / vehicle.inertia
        self._drag_per_mass = vehicle.translational_drag / vehicle.mass
        self._damping = vehicle.angular_damping
        self._gravity = np.array([0.0, 0.0, vehicle.gravity])
        self.reset()

    @property
    def time(self) -> float:
        return self._t

    def reset(self) -> None:
        """At rest at the start position and the initial attitude, t = 0."""
        self._t = 0.0
        self.x = np.zeros(12)
        self.x[0:3] = self.start_position
        self.x[6:9] = self.scenario.initial.attitude

    def hold_inputs(self, torque: np.ndarray, force: np.ndarray, torque_d: np.ndarray) -> None:
        """Inputs held over the next step: torque tau (N m), disturbance force F (world, N) and
        torque d (N m); they enter x' as F/m - g e_z and tau + d."""
        self._accel_offset = force / self.vehicle.mass - self._gravity
        self._torque_sum = torque + torque_d

    def derivative(self, x: np.ndarray, thrust: float) -> np.ndarray:
        """x' of eq. 1-2 at state x with thrust T (N) and the inputs of :meth:`hold_inputs`."""
        phi, theta, psi = x[6], x[7], x[8]
        cphi, sphi = math.cos(phi), math.sin(phi)
        ctheta, stheta = math.cos(theta), math.sin(theta)
        cpsi, spsi = math.cos(psi), math.sin(psi)
        a = thrust / self.vehicle.mass
        dx = np.empty(12)
        dx[0:3] = x[3:6]
        dx[3:6] = self._accel_offset - self._drag_per_mass * x[3:6]
        dx[3] += (cphi * stheta * cpsi + sphi * spsi) * a                     # eq. 16
        dx[4] += (cphi * stheta * spsi - sphi * cpsi) * a
        dx[5] += cphi * ctheta * a
        dx[6:9] = x[9:12]
        dx[9:12] = (self._torque_sum - self._damping * x[9:12]) * self._inv_inertia
        return dx

    def observe(self) -> tuple[Observation, np.ndarray, np.ndarray]:
        x = self.x
        euler = x[6:9].copy()
        euler[2] = (euler[2] + math.pi) % (2.0 * math.pi) - math.pi
        rates = x[9:12].copy()
        obs = Observation(position=x[0:3].copy(), velocity=x[3:6].copy(), euler=euler,
                          euler_rate=rates)
        return obs, euler_to_quat_wxyz(euler), euler_rates_to_body_rates(euler, rates)

    def hold_and_step(self, forces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 4 forward on the commanded forces (applied at once), then RK4 steps."""
        wrench = self._allocation @ forces
        thrust, torque = float(wrench[0]), wrench[1:]
        dist = None
        h = self.timestep
        for _ in range(self.substeps):
            force, torque_d = self.disturbance(self._t)
            if dist is None:
                dist = np.concatenate([force, torque_d])
            x = self.x
            self.hold_inputs(torque, force, torque_d)
            k1 = self.derivative(x, thrust)
            k2 = self.derivative(x + 0.5 * h * k1, thrust)
            k3 = self.derivative(x + 0.5 * h * k2, thrust)
            k4 = self.derivative(x + h * k3, thrust)
            self.x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            self._t += h  # accumulated like MuJoCo's data.time, so both see the same instants
        return forces.copy(), dist

    def check(self, k: int) -> None:
        if not np.all(np.isfinite(self.x)):
            raise SimulationDivergedError("non-finite state", self._t)
        self.check_pose(euler_to_quat_wxyz(self.x[6:9]))
