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
from collections.abc import Sequence

from quad_vtol.control.controller import Observation, axes
from quad_vtol.control.intsm import wrap_angle
from quad_vtol.errors import SimulationDivergedError
from quad_vtol.scenario.params import Scenario
from quad_vtol.sim.loop import ClosedLoopRunner
from quad_vtol.sim.mujoco_plant import initial_com_position
from quad_vtol.vehicle.kinematics import body_rates, euler_to_quat
from quad_vtol.vehicle.mixer import combine
from quad_vtol.vehicle.model import build


class AnalyticRunner(ClosedLoopRunner):
    """Flies one scenario on the paper's eq. 1-2 (the vehicle's values read from the MJCF,
    so both plants use the same numbers). The state ``x`` is a list of 12 Python floats."""

    def __init__(self, scenario: Scenario) -> None:
        model, vehicle, handles = build(scenario.vehicle, scenario.sim)
        super().__init__(scenario, vehicle, initial_com_position(model, handles, scenario))
        self.timestep = scenario.sim.timestep
        self._mass = float(vehicle.mass)
        self._inv_inertia = axes(1.0 / vehicle.inertia)
        self._drag_per_mass = axes(vehicle.translational_drag / vehicle.mass)
        self._damping = axes(vehicle.angular_damping)
        self._gravity = float(vehicle.gravity)
        self.reset()

    @property
    def time(self) -> float:
        return self._t

    def reset(self) -> None:
        """At rest at the start position and the initial attitude, t = 0."""
        self._t = 0.0
        self.x = [*axes(self.start_position), 0.0, 0.0, 0.0,
                  *axes(self.scenario.initial.attitude), 0.0, 0.0, 0.0]

    def hold_inputs(self, torque: Sequence[float], force: Sequence[float],
                    torque_d: Sequence[float]) -> None:
        """Inputs held over the next step: torque tau (N m), disturbance force F (world, N) and
        torque d (N m); they enter x' as F/m - g e_z and tau + d."""
        m = self._mass
        self._accel_offset = (force[0] / m, force[1] / m, force[2] / m - self._gravity)
        (t1, t2, t3), (d1, d2, d3) = torque, torque_d
        self._torque_sum = (t1 + d1, t2 + d2, t3 + d3)

    def derivative(self, x: Sequence[float], thrust: float) -> tuple[float, ...]:
        """x' of eq. 1-2 at state x with thrust T (N) and the inputs of :meth:`hold_inputs`."""
        _, _, _, vx, vy, vz, phi, theta, psi, dphi, dtheta, dpsi = x
        cphi, sphi = math.cos(phi), math.sin(phi)
        ctheta, stheta = math.cos(theta), math.sin(theta)
        cpsi, spsi = math.cos(psi), math.sin(psi)
        a = thrust / self._mass
        ax, ay, az = self._accel_offset
        kx, ky, kz = self._drag_per_mass
        t1, t2, t3 = self._torque_sum
        d1, d2, d3 = self._damping
        i1, i2, i3 = self._inv_inertia
        return (vx, vy, vz,
                ax - kx * vx + (cphi * stheta * cpsi + sphi * spsi) * a,          # eq. 1, 16
                ay - ky * vy + (cphi * stheta * spsi - sphi * cpsi) * a,
                az - kz * vz + cphi * ctheta * a,
                dphi, dtheta, dpsi,
                (t1 - d1 * dphi) * i1, (t2 - d2 * dtheta) * i2, (t3 - d3 * dpsi) * i3)  # eq. 2

    def observe(self) -> tuple[Observation, tuple, tuple]:
        x = self.x
        phi, theta, psi = x[6], x[7], wrap_angle(x[8])
        dphi, dtheta, dpsi = x[9:12]
        obs = Observation(position=tuple(x[0:3]), velocity=tuple(x[3:6]),
                          euler=(phi, theta, psi),
                          euler_rate=(dphi, dtheta, dpsi))
        return (obs, euler_to_quat(phi, theta, psi),
                body_rates(phi, theta, dphi, dtheta, dpsi))

    def hold_and_step(self, forces: Sequence[float]) -> tuple[tuple, tuple]:
        """Eq. 4 forward on the commanded forces (applied at once), then RK4 steps."""
        thrust, *torque = combine(*forces, self.vehicle.arm, self.vehicle.yaw_moment_coeff)
        dist = None
        h = self.timestep
        half, sixth = 0.5 * h, h / 6.0
        for _ in range(self.substeps):
            force, torque_d = self.disturbance(self._t)
            if dist is None:
                dist = (*force, *torque_d)
            x = self.x
            self.hold_inputs(torque, force, torque_d)
            k1 = self.derivative(x, thrust)
            k2 = self.derivative([a + half * b for a, b in zip(x, k1, strict=True)], thrust)
            k3 = self.derivative([a + half * b for a, b in zip(x, k2, strict=True)], thrust)
            k4 = self.derivative([a + h * b for a, b in zip(x, k3, strict=True)], thrust)
            self.x = [a + sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                      for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)]
            self._t += h  # accumulated like MuJoCo's data.time, so both see the same instants
        return tuple(forces), dist

    def check(self, k: int) -> None:
        if not math.isfinite(sum(self.x)):
            raise SimulationDivergedError("non-finite state", self._t)
        self.check_pose(euler_to_quat(*self.x[6:9]))
