"""The MuJoCo batch plant: n runs stepped together in C by ``mujoco.batch.Batch``.

Per control period the whole batch costs a constant number of Python calls, whatever n:
ctrl and ``xfrc_applied`` are written into the batch's state rows as (n, ...) arrays, one
``Batch.step`` advances every live member (C, the GIL released), and the observation, the
applied forces and the divergence screen are read back as arrays. Members run on their own
MjModel (:meth:`mujoco.batch.Batch.set_models`: a randomised mass or inertia is a member's
own model) and keep their own MjData (``persistent=True``: the constraint solver's warm
start stays each member's), so every member equals the same run flown alone by
:class:`~quad_vtol.sim.mujoco_plant.MujocoPlant`, bit for bit (tested). Member failures are
explained member by member (:func:`~quad_vtol.sim.plant.diagnose`), only when the screen
flags one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from quad_vtol.control.signals import Observation
from quad_vtol.control.stacking import take_members
from quad_vtol.errors import SimulationDivergedError
from quad_vtol.sim.forcing import Forcing, member_values, start_forces
from quad_vtol.sim.motors import MotorState
from quad_vtol.sim.mujoco_plant import MujocoPlant
from quad_vtol.sim.plant import WARNING_CHECK_EVERY, Failure, diagnose, observation, suspect
from quad_vtol.vehicle.kinematics import euler_to_quat

#: Batch.warning is (n, mjNWARNING, 2) of mjWarningStat (lastinfo, number): the count's index.
WARNING_NUMBER = 1


class BatchPlant:
    """n compatible MuJoCo runs in one ``mujoco.batch.Batch`` (one thread: a sweep runs one
    batch per core).

    Args:
        plants: the members as single-run plants (their models, starts and attitudes);
            they must share the control period, the physics step, the tilt limit, the rotor
            model and the kind of forcing.
        forcing: the members' forcings stacked (:func:`quad_vtol.sim.disturbances.
            stack_disturbances` and arrays for the switches).
        nthread: the batch's threads (1: the caller runs one batch per core).
    """

    batched = True

    def __init__(self, plants: Sequence[MujocoPlant], forcing: Forcing, nthread: int = 1
                 ) -> None:
        first = plants[0]
        if any((p.substeps, p.timestep, p.tilt_limit, p.rotors, p.airframe) !=
               (first.substeps, first.timestep, first.tilt_limit, first.rotors, first.airframe)
               for p in plants):
            raise ValueError("the plants of one batch must share period, step, tilt limit, "
                             "rotor model and airframe")
        self.members = len(plants)
        self.plants = list(plants)
        self.substeps, self.timestep = first.substeps, first.timestep
        self.period, self.tilt_limit = first.period, first.tilt_limit
        self.airframe = first.airframe
        self._cos_tilt_limit = math.cos(self.tilt_limit)
        self.rotors, self.forcing, self._forcing_all = first.rotors, forcing, forcing
        self.air_acts = forcing.aero is not None
        self.handles = first.handles
        self.batch = mjbatch.Batch(first.model, nsim=self.members, nthread=nthread,
                                   persistent=True)
        self.batch.set_models([p.model for p in plants])
        h = self.handles
        adr, vadr = h.qpos_adr, h.qvel_adr
        rotors = [int(a) for a in h.actuators]
        self._rotors = slice(rotors[0], rotors[-1] + 1)
        self._qpos, self._qvel = self.batch.bind("qpos"), self.batch.bind("qvel")
        self._ctrl, self._clock = self.batch.bind("ctrl"), self.batch.bind("time")
        self._act = self.batch.bind("act") if self.rotors.tau is not None else None
        self._xfrc = self.batch.bind("xfrc_applied")
        self._qfrc = self.batch.bind("qfrc_applied")
        self._pos = slice(adr, adr + 7)
        self._vel = slice(vadr, vadr + 6)
        self._rot = slice(vadr + 3, vadr + 6)
        self.live = np.arange(self.members)
        self._all = True
        self._errors: dict[int, str] = {}   # MuJoCo errors of the last step, by member
        motor = first.vehicle.rotor_speed
        if any(p.vehicle.rotor_speed != motor for p in plants):
            raise ValueError("the plants of one batch must share the rotor-speed model")
        self.motors = None if motor is None else MotorState(motor, self.members)
        self.reset()

    # ------------------------------------------------------------------ the protocol
    def period_time(self, k: int) -> float:
        return (k * self.substeps) * self.timestep

    def reset(self) -> None:
        """Every member at rest at its start position and attitude, t = 0."""
        self.batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
        adr = self.handles.qpos_adr
        for i, p in enumerate(self.plants):          # once per run, not per period
            self._qpos[i, adr:adr + 3] = p.start
            self._qpos[i, adr + 3:adr + 7] = euler_to_quat(*p.attitude)
        self.live = np.arange(self.members)
        self._all = True
        if self.motors is not None:
            self.motors.reset()
            self._ctrl[:, self._rotors] = member_values(self.motors.forces(), self.members)
        self.batch.forward()
        self._warnings0 = self.batch.warning[:, :, WARNING_NUMBER].sum(axis=1)
        self.forcing = self._forcing_all

    def _rows(self, array: np.ndarray, columns: slice) -> np.ndarray:
        """The live members' ``columns`` of a bound (n, k) array, transposed to (k, m)."""
        if self._all:
            return array[:, columns].T
        return array[self.live, columns].T

    def observe(self) -> tuple[Observation, np.ndarray, np.ndarray]:
        """Observation with (3, m) blocks, quaternion (4, m) and body rates (3, m)."""
        obs, quat, omega = observation(self._rows(self._qpos, self._pos),
                                       self._rows(self._qvel, self._vel))
        return obs, np.array(quat), np.array(omega)

    def _write_inputs(self, t: float) -> tuple:
        qpos, qvel = self._rows(self._qpos, self._pos), self._rows(self._qvel, self._vel)
        m = qpos.shape[1]
        rotors = self._applied_forces() if self.forcing.aero is not None else None
        dist, xfrc, gyro = self.forcing(t, qpos[3:7], qvel[3:6], qvel[0:3], rotors)
        body = self.handles.body
        if self._all:
            self._xfrc[:, body, :] = member_values(xfrc, m)
            if gyro is not None:
                self._qfrc[:, self._rot] = member_values(gyro, m)
        else:
            self._xfrc[self.live, body, :] = member_values(xfrc, m)
            if gyro is not None:
                self._qfrc[self.live, self._rot] = member_values(gyro, m)
        return dist

    def _step(self) -> None:
        ids = None if self._all else self.live
        try:
            self.batch.step(ids)
        except mjbatch.SimulationError as exc:   # those members kept their state
            self._errors = {int(i): self.batch.error(int(i)) for i in exc.ids}

    def hold_and_step(self, k: int, forces: Sequence[np.ndarray]) -> tuple[tuple, tuple]:
        """Every live member's rotor commands (N, four (m,) arrays) held for period k.
        Returns the applied forces at the start and the disturbance then (per-axis values
        for every member)."""
        m = len(self.live)
        if self.motors is not None:
            self.motors.order(forces)
            commands = member_values(self.motors.forces(), m)
        else:
            commands = member_values(forces, m)
        self._write_ctrl(commands)
        applied = self._applied_forces()
        first = k * self.substeps
        dist = self._write_inputs(first * self.timestep)
        self._step()
        self._spin()
        for j in range(1, self.substeps):
            if self.motors is not None:
                self._write_ctrl(member_values(self.motors.forces(), m))
            self._write_inputs((first + j) * self.timestep)
            self._step()
            self._spin()
        return applied, dist

    def _applied_forces(self) -> tuple:
        """:meth:`MujocoPlant.applied_forces` for every live member: four (m,) arrays, N."""
        act = None if self._act is None else tuple(self._rows(self._act, self._rotors))
        return start_forces(self.rotors, tuple(self._rows(self._ctrl, self._rotors)), act)

    def _write_ctrl(self, commands: np.ndarray) -> None:
        """Every live member's ctrl of the rotors, (m, 4)."""
        if self._all:
            self._ctrl[:, self._rotors] = commands
        else:
            self._ctrl[self.live, self._rotors] = commands

    def _spin(self) -> None:
        """Rotor-speed motors: the speeds after the physics step just taken."""
        if self.motors is not None:
            self.motors.advance(self.timestep)

    def check(self, k: int) -> list[Failure]:
        """:meth:`MujocoPlant.check` for every live member: a vectorised screen, then the
        flagged members one by one."""
        qpos, qvel = self._rows(self._qpos, self._pos), self._rows(self._qvel, self._vel)
        clock = self._clock if self._all else self._clock[self.live]
        flagged = suspect(qpos, qvel, clock, k, self.period, self._cos_tilt_limit,
                          self.airframe)
        warnings = self.batch.warning[:, :, WARNING_NUMBER]
        counts = warnings.sum(axis=1)[self.live]
        if k % WARNING_CHECK_EVERY == 0:
            flagged = flagged | (counts > self._warnings0[self.live])
        errors = self._errors
        failures: list[Failure] = []
        for j in np.nonzero(flagged)[0]:
            i = int(self.live[j])
            names = [mujoco.mjtWarning(w).name for w, count in enumerate(warnings[i])
                     if count > 0]
            error = diagnose(qpos[:, j].tolist(), qvel[:, j].tolist(), float(clock[j]),
                             int(counts[j]), int(self._warnings0[i]), names, k, self.period,
                             self.tilt_limit, self.airframe)
            if error is not None:
                failures.append((int(j), error))
        for j, i in enumerate(self.live.tolist()):
            if i in errors and all(f[0] != j for f in failures):
                failures.append((j, SimulationDivergedError(
                    f"MuJoCo error: {errors[i]}", (k + 1) * self.period)))
        self._errors = {}
        return sorted(failures, key=lambda f: f[0])

    def scheduled_force(self, member: int, t: np.ndarray) -> np.ndarray:
        """Member ``member``'s (index among all members) scheduled world force at the row
        times ``t``: (n, 3), N (:meth:`MujocoPlant.scheduled_force`)."""
        return self.plants[member].scheduled_force(member=0, t=t)

    def keep(self, live: np.ndarray) -> None:
        """Fly on with the live members at positions ``live`` only."""
        self.live = self.live[live]
        self._all = len(self.live) == self.members
        self.forcing = take_members(self._forcing_all, self.live)
        if self.motors is not None:
            self.motors.keep(live)
