"""The MuJoCo plant of one run: the MJCF vehicle stepped by ``mj_step``, on Python floats.

One crossing point each way: :meth:`MujocoPlant.observe` reads qpos/qvel;
:meth:`MujocoPlant.hold_and_step` writes ctrl (rotor forces) and, before every physics step,
``xfrc_applied`` (disturbances, :class:`~quad_vtol.sim.forcing.Forcing`), and steps. No
``mjcb_control``: MuJoCo calls it once per integrator stage, the controller must run once per
control period.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from quad_vtol.control.signals import Observation
from quad_vtol.errors import ScenarioError
from quad_vtol.sim.disturbances import force_at
from quad_vtol.sim.forcing import Forcing, RotorModel, start_forces
from quad_vtol.sim.motors import MotorState
from quad_vtol.sim.plant import WARNING_CHECK_EVERY, Failure, diagnose, observation, suspect
from quad_vtol.vehicle.airframe import Airframe
from quad_vtol.vehicle.kinematics import euler_to_quat
from quad_vtol.vehicle.model import FEET, Handles, Vehicle

__all__ = ["MujocoPlant", "check_start_clear", "initial_com_position", "observation"]

_REST = (0.0, 0.0, 0.0)


class MujocoPlant:
    """One run in MuJoCo. ``model``, ``data`` and ``handles`` are MuJoCo's.

    Args:
        model, vehicle, handles: the compiled scene (:func:`quad_vtol.vehicle.model.build`).
        start: world CoM position at t = 0, m (:func:`initial_com_position`).
        attitude: (phi, theta, psi) at t = 0, rad.
        forcing: what is written before each physics step.
        substeps: physics steps per control period.
        tilt_limit: rad, beyond which the run has diverged.

    Attributes (besides the protocol's): airframe, the parts whose reaching below the
    ground is a ground strike (:class:`~quad_vtol.vehicle.airframe.Airframe`).
    """

    members = 1
    batched = False

    def __init__(self, model: mujoco.MjModel, vehicle: Vehicle, handles: Handles,
                 start: Sequence[float], attitude: Sequence[float], forcing: Forcing,
                 substeps: int, tilt_limit: float) -> None:
        self.model, self.vehicle, self.handles = model, vehicle, handles
        self.data = mujoco.MjData(model)
        self.start = tuple(float(v) for v in start)
        self.attitude = tuple(float(v) for v in attitude)
        self.forcing = forcing
        self.air_acts = forcing.aero is not None
        self.substeps = substeps
        self.timestep = float(model.opt.timestep)
        self.period = substeps * self.timestep
        self.tilt_limit = tilt_limit
        self._cos_tilt_limit = math.cos(tilt_limit)
        self.airframe = Airframe.of(model)
        self.rotors = RotorModel.of(model, handles)
        # views into MjData, made once (each attribute access builds a new view)
        adr, vadr = handles.qpos_adr, handles.qvel_adr
        self._xfrc = self.data.xfrc_applied[handles.body]
        self._qfrc_rot = self.data.qfrc_applied[vadr + 3:vadr + 6]
        self._body_qpos = self.data.qpos[adr:adr + 7]      # position, quaternion (w, x, y, z)
        self._body_qvel = self.data.qvel[vadr:vadr + 6]    # world velocity, body rates
        self._body_quat = self.data.qpos[adr + 3:adr + 7]
        rotors = [int(a) for a in handles.actuators]
        if rotors != list(range(rotors[0], rotors[0] + len(rotors))):
            raise ValueError("the rotor actuators must be consecutive")
        rotor_slice = slice(rotors[0], rotors[0] + len(rotors))
        self._ctrl = self.data.ctrl[rotor_slice]
        self._act = self.data.act[rotor_slice] if self.rotors.tau is not None else None
        self.motors = None if vehicle.rotor_speed is None else MotorState(vehicle.rotor_speed)
        self._unit_gain = self.rotors.ideal and all(g == 1.0 for g in self.rotors.gain)
        self.reset()

    # ------------------------------------------------------------------ the protocol
    def period_time(self, k: int) -> float:
        return (k * self.substeps) * self.timestep

    def reset(self) -> None:
        """At rest at the start position and attitude, t = 0."""
        mujoco.mj_resetData(self.model, self.data)
        adr = self.handles.qpos_adr
        self.data.qpos[adr:adr + 3] = self.start
        self.data.qpos[adr + 3:adr + 7] = euler_to_quat(*self.attitude)
        if self.motors is not None:
            self.motors.reset()
            self._ctrl[:] = self.motors.forces()
        mujoco.mj_forward(self.model, self.data)
        self._warnings0 = int(np.sum(self.data.warning.number))
        self._checked: tuple | None = None

    def observe(self) -> tuple[Observation, tuple, tuple]:
        """The controller's observation, the quaternion (w, x, y, z) and body rates (rad/s),
        as Python floats."""
        state, self._checked = self._checked, None      # what check() read, if it was last
        if state is None:
            state = self._body_qpos.tolist(), self._body_qvel.tolist()
        return observation(*state)

    def write_inputs(self, t: float) -> tuple:
        """Write the forcing at time t (s) for the next physics step; returns the
        disturbance (force world N, torque body N m)."""
        forcing = self.forcing
        if forcing.moving:                   # drag or the paper-model switches: the motion
            qvel = self._body_qvel.tolist()
            rotors = self.applied_forces() if forcing.aero is not None else None
            dist, xfrc, gyro = forcing(t, self._body_quat.tolist(), qvel[3:6], qvel[0:3],
                                       rotors)
        else:                                # the disturbance of t, rotated by the attitude
            dist, xfrc, gyro = forcing(t, self._body_quat.tolist(), _REST)
        self._xfrc[:] = xfrc
        if gyro is not None:
            self._qfrc_rot[:] = gyro
        return dist

    def actuate(self, forces: Sequence[float]) -> tuple:
        """Rotor force commands (N) into ctrl; returns the forces the rotors apply now
        (:func:`~quad_vtol.sim.forcing.start_forces`; MuJoCo applies limits and lag)."""
        self._ctrl[:] = forces
        if self._unit_gain:                   # ideal rotors of gain 1: force = ctrl exactly
            return tuple(forces)              # (no read-back: the loop's every period)
        return self.applied_forces()

    def applied_forces(self) -> tuple:
        """The force each rotor applies in the next physics step (N), from ctrl and the
        lag's state (:func:`~quad_vtol.sim.forcing.start_forces`): what a lagged, limited or
        weakened rotor really pushes, not its command."""
        ctrl = self._ctrl.tolist()
        if self._unit_gain:                   # ideal rotors of gain 1: force = ctrl exactly
            return tuple(ctrl)
        act = None if self._act is None else self._act.tolist()
        return start_forces(self.rotors, ctrl, act)

    def hold_and_step(self, k: int, forces: Sequence[float]) -> tuple[tuple, tuple]:
        """Hold rotor commands ``forces`` (N) for control period k, the forcing rewritten
        before each physics step. Returns the rotor forces applied at the period's start (N)
        and the disturbance then (force world N, torque body N m). Rotor-speed motors turn
        the forces into speed commands; ctrl is then the rotors' thrust k_f omega^2 before
        each physics step, and the speeds follow their commands after it."""
        model, data, motors, h = self.model, self.data, self.motors, self.timestep
        self._checked = None                 # the state moves on
        if motors is not None:
            motors.order(forces)
            forces = motors.forces()
        applied = self.actuate(forces)
        first = k * self.substeps
        dist = self.write_inputs(first * h)
        for j in range(self.substeps):
            if j:
                if motors is not None:
                    self._ctrl[:] = motors.forces()
                self.write_inputs((first + j) * h)
            mujoco.mj_step(model, data)
            if motors is not None:
                motors.advance(h)
        return applied, dist

    def check(self, k: int) -> list[Failure]:
        """A non-finite state, a MuJoCo warning (counters read every WARNING_CHECK_EVERY
        periods; a warning that made MuJoCo reset the data shows at once as its clock
        running backwards), excessive tilt or a ground strike."""
        qpos, qvel, clock = self._body_qpos.tolist(), self._body_qvel.tolist(), self.data.time
        self._checked = qpos, qvel          # the next observe() reads the same state
        flagged = suspect(qpos, qvel, clock, k, self.period, self._cos_tilt_limit,
                          self.airframe)
        if not flagged and k % WARNING_CHECK_EVERY:
            return []
        warnings = int(np.sum(self.data.warning.number))
        names = [] if warnings <= self._warnings0 else [
            mujoco.mjtWarning(i).name for i, w in enumerate(self.data.warning) if w.number > 0]
        error = diagnose(qpos, qvel, clock, warnings, self._warnings0, names, k, self.period,
                         self.tilt_limit, self.airframe)
        return [] if error is None else [(0, error)]

    def keep(self, live: np.ndarray) -> None:
        """A single run has no members to drop (the loop ends it when it fails)."""

    def scheduled_force(self, member: int, t: np.ndarray) -> np.ndarray:
        """The disturbances' scheduled world force at the row times ``t`` (s, (n,)): (n, 3),
        N, without the drag (:func:`~quad_vtol.sim.disturbances.force_at`)."""
        return force_at(self.forcing.disturbance, t)


def check_start_clear(airframe: Airframe, start: Sequence[float],
                      attitude: Sequence[float]) -> None:
    """Refuse a start whose airframe is already in the ground (a ground strike at t = 0).

    Args:
        airframe: the vehicle's parts (:class:`~quad_vtol.vehicle.airframe.Airframe`).
        start: the body origin's world position at t = 0, m (:func:`initial_com_position`).
        attitude: (phi, theta, psi) at t = 0, rad.

    Raises:
        ScenarioError: naming ``initial.attitude``, the part and how deep it is.
    """
    part, height = airframe.lowest_part(float(start[2]), euler_to_quat(*attitude))
    if height < 0.0:
        raise ScenarioError("", "initial.attitude", (
            f"at the start attitude {[float(a) for a in attitude]} rad, standing on its "
            f"landing gear, {part} is {-height:.4f} m below the ground (only the landing "
            "gear may touch it); start more level or higher (initial.position's z)"))


def initial_com_position(model: mujoco.MjModel, handles: Handles,
                         position: Sequence[float], attitude: Sequence[float]) -> np.ndarray:
    """World CoM position at the start. ``position``'s z is the height of the lowest
    landing-gear point above the ground (0: touching it), at the initial ``attitude`` (rad)."""
    data = mujoco.MjData(model)
    adr = handles.qpos_adr
    data.qpos[adr + 3:adr + 7] = euler_to_quat(*attitude)
    mujoco.mj_kinematics(model, data)
    feet = [model.geom(name).id for name in FEET]
    lowest = min(data.geom_xpos[g, 2] - model.geom_size[g, 0] for g in feet)
    x, y, z = position
    return np.array([x, y, data.qpos[adr + 2] + z - lowest])
