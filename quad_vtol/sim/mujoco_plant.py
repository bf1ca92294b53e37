"""The MuJoCo plant: the MJCF vehicle stepped by MuJoCo under the shared closed loop.

One crossing point each way: :meth:`MujocoRunner.observe` reads qpos/qvel;
:meth:`MujocoRunner.hold_and_step` writes ctrl (rotor forces) and ``xfrc_applied``
(disturbances, rewritten before every physics step) and steps. No ``mjcb_control``: MuJoCo
calls it once per integrator stage, the controller must run once per control period.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from quad_vtol.control.controller import Observation, axes
from quad_vtol.control.elementwise import Value
from quad_vtol.errors import SimulationDivergedError
from quad_vtol.scenario.params import Scenario
from quad_vtol.sim.loop import (  # re-exported: the runner's public names live here too
    ClosedLoopRunner,
    Progress,
    RunResult,
    make_controller,
    steps_per_period,
    write_rows,
)
from quad_vtol.vehicle.kinematics import euler_rates, euler_to_quat, quat_to_euler, rotate
from quad_vtol.vehicle.model import FEET, Handles, build

__all__ = ["MujocoRunner", "Progress", "RunResult", "initial_com_position", "make_controller",
           "steps_per_period", "write_rows"]

#: Below this height (m) of the CoM under the ground the vehicle has fallen through it.
GROUND_PENETRATION_LIMIT = 0.05

#: MuJoCo's warning counters are read every this many control periods.
WARNING_CHECK_EVERY = 50


class MujocoRunner(ClosedLoopRunner):
    """Flies one scenario in MuJoCo. ``model``, ``data`` and ``handles`` are MuJoCo's."""

    def __init__(self, scenario: Scenario) -> None:
        self.model, vehicle, self.handles = build(scenario.vehicle, scenario.sim)
        self.data = mujoco.MjData(self.model)
        super().__init__(scenario, vehicle, initial_com_position(self.model, self.handles,
                                                                 scenario))
        self._h: Handles = self.handles
        self._euler_drag = scenario.sim.rotational_drag_frame == "euler"
        self._cancel_gyroscopic = not scenario.sim.gyroscopic
        # views into MjData, made once (each attribute access builds a new view)
        adr, vadr = self.handles.qpos_adr, self.handles.qvel_adr
        self._xfrc = self.data.xfrc_applied[self.handles.body]
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        self._body_qpos = self._qpos[adr:adr + 7]      # position, quaternion (w, x, y, z)
        self._body_qvel = self._qvel[vadr:vadr + 6]    # world velocity, body rates
        self._body_quat = self._qpos[adr + 3:adr + 7]
        rotors = list(self.handles.actuators)
        if rotors == list(range(rotors[0], rotors[0] + len(rotors))):
            rotors = slice(rotors[0], rotors[0] + len(rotors))   # a view, not a copy
        self._ctrl = self.data.ctrl[rotors] if isinstance(rotors, slice) else None
        self._force = self.data.actuator_force[rotors] if isinstance(rotors, slice) else None
        self._rotors = rotors
        self.reset()

    # -------------------------------------------------------------- crossing points
    @property
    def time(self) -> float:
        return self.data.time

    def reset(self) -> None:
        """Initial state of the scenario: at rest at ``initial`` (position and attitude)."""
        mujoco.mj_resetData(self.model, self.data)
        adr = self._h.qpos_adr
        self.data.qpos[adr:adr + 3] = self.start_position
        self.data.qpos[adr + 3:adr + 7] = euler_to_quat(*axes(self.scenario.initial.attitude))
        mujoco.mj_forward(self.model, self.data)
        self._warnings0 = int(np.sum(self.data.warning.number))

    def observe(self) -> tuple[Observation, tuple, tuple]:
        """The controller's observation, the quaternion (w, x, y, z) and body rates (rad/s),
        as Python floats."""
        return observation(self._body_qpos.tolist(), self._body_qvel.tolist())

    def apply_disturbance(self, t: float) -> tuple[float, ...]:
        """Write force (world) and torque (body, rotated to world) into xfrc_applied, plus the
        paper-model switches of [sim] when set. Returns the disturbance (F world, d body)."""
        force, torque_body = self.disturbance(t)
        quat = self._body_quat.tolist()
        dist = (*force, *torque_body)
        if self._euler_drag:
            drag = self._euler_rate_drag(quat)
            torque_body = tuple(a + b for a, b in zip(torque_body, drag, strict=True))
        self._xfrc[:] = (*force, *rotate(quat, torque_body))  # torque body -> world
        if self._cancel_gyroscopic:
            vadr = self._h.qvel_adr
            omega = self.data.qvel[vadr + 3:vadr + 6]
            self.data.qfrc_applied[vadr + 3:vadr + 6] = np.cross(omega,
                                                                 self.vehicle.inertia * omega)
        return dist

    def _euler_rate_drag(self, quat: list[float]) -> tuple[float, float, float]:
        """Eq. 2's drag -D eta' on the Euler rates, as a body torque (N m)."""
        phi, theta, _ = quat_to_euler(*quat)
        p, q, r = self._body_qvel[3:6].tolist()
        rates = euler_rates(phi, theta, p, q, r)
        damping = self.vehicle.angular_damping.tolist()
        return tuple(-d * rate for d, rate in zip(damping, rates, strict=True))

    def actuate(self, forces: tuple) -> None:
        """Rotor force commands (N) into ctrl; MuJoCo applies limits and motor lag."""
        if self._ctrl is not None:
            self._ctrl[:] = forces
        else:
            self.data.ctrl[self._rotors] = forces

    def applied_forces(self) -> tuple:
        """The rotor forces MuJoCo applies now (N), after limits and lag."""
        if self._force is not None:
            return tuple(self._force.tolist())
        return tuple(self.data.actuator_force[self._rotors].tolist())

    def hold_and_step(self, forces: tuple) -> tuple[tuple, tuple]:
        """Hold rotor commands ``forces`` (N) for one control period of physics steps, with
        the disturbance rewritten before each step. Returns the rotor forces MuJoCo applied
        (N, first step) and the disturbance (force world N, torque body N m) at the start."""
        data, model = self.data, self.model
        self.actuate(forces)
        dist = self.apply_disturbance(data.time)
        mujoco.mj_step(model, data)
        applied = self.applied_forces()
        for _ in range(self.substeps - 1):
            self.apply_disturbance(data.time)
            mujoco.mj_step(model, data)
        return applied, dist

    def check(self, k: int) -> None:
        """Raise SimulationDivergedError on a non-finite state, a MuJoCo warning (counters
        read every WARNING_CHECK_EVERY periods; a warning that made MuJoCo reset the data
        shows at once as time running backwards), excessive tilt or falling through the
        ground."""
        data = self.data
        t = data.time
        qpos = self._body_qpos.tolist()
        if not math.isfinite(sum(qpos) + sum(self._body_qvel.tolist())):
            raise SimulationDivergedError("non-finite state", t)
        reset = t < (k + 0.5) * self.period  # MuJoCo reset the data (and its clock)
        if reset or k % WARNING_CHECK_EVERY == 0:
            warnings = int(np.sum(data.warning.number))
            if warnings > self._warnings0:
                kinds = [mujoco.mjtWarning(i).name for i, w in enumerate(data.warning)
                         if w.number > 0]
                raise SimulationDivergedError(f"MuJoCo warning {', '.join(kinds)}",
                                              (k + 1) * self.period if reset else t)
        self.check_pose(qpos[3:7])
        if qpos[2] < -GROUND_PENETRATION_LIMIT:
            raise SimulationDivergedError(f"fell through the ground (z = {qpos[2]:.3f} m)", t)


def observation(qpos: Sequence[Value], qvel: Sequence[Value]
                ) -> tuple[Observation, tuple, tuple]:
    """(controller observation, quaternion (w, x, y, z), body rates (p, q, r) rad/s) from the
    free joint's qpos (world position m, quaternion) and qvel (world velocity m/s, body rates
    rad/s). Elementwise: floats of one run or arrays of a stack of runs."""
    x, y, z, qw, qx, qy, qz = qpos
    vx, vy, vz, p, q, r = qvel
    phi, theta, psi = quat_to_euler(qw, qx, qy, qz)
    obs = Observation(position=(x, y, z), velocity=(vx, vy, vz), euler=(phi, theta, psi),
                      euler_rate=euler_rates(phi, theta, p, q, r))
    return obs, (qw, qx, qy, qz), (p, q, r)


def initial_com_position(model: mujoco.MjModel, handles: Handles, scenario: Scenario
                         ) -> np.ndarray:
    """World CoM position at the start. initial.position's z is the height of the lowest
    landing-gear point above the ground (0: touching it), at the initial attitude."""
    data = mujoco.MjData(model)
    adr = handles.qpos_adr
    data.qpos[adr + 3:adr + 7] = euler_to_quat(*axes(scenario.initial.attitude))
    mujoco.mj_kinematics(model, data)
    feet = [model.geom(name).id for name in FEET]
    lowest = min(data.geom_xpos[g, 2] - model.geom_size[g, 0] for g in feet)
    x, y, z = scenario.initial.position
    return np.array([x, y, data.qpos[adr + 2] + z - lowest])
