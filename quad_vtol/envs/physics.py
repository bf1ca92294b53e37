"""dm_control Physics of the quadrotor: MujocoRunner's model and data, named readouts.

The physics wraps the very ``MjModel``/``MjData`` of a
:class:`~quad_vtol.sim.mujoco_plant.MujocoRunner`
(its *plant*), and steps through the plant's own input crossing: before *every* physics
step :meth:`QuadrotorPhysics.step` calls ``plant.apply_disturbance`` (``xfrc_applied``, as
``MujocoRunner.hold_and_step`` does), because dm_control's ``Task.before_step`` runs only
once per control step. So the environment and ``quad-vtol run`` share one plant code path:
the vehicle built through MjSpec, the initial state, the disturbances and the divergence
checks.
"""

from __future__ import annotations

import mujoco
import numpy as np
from dm_control.mujoco import engine, wrapper

from quad_vtol.sim.mujoco_plant import MujocoRunner
from quad_vtol.vehicle.model import Vehicle


class QuadrotorPhysics(engine.Physics):
    """The quadrotor scene as a dm_control Physics; ``plant`` is the MujocoRunner it wraps.

    MuJoCo warnings do not raise PhysicsError here: the task turns them (and the runner's
    other divergence checks) into termination.
    """

    plant: MujocoRunner

    @classmethod
    def from_plant(cls, plant: MujocoRunner) -> QuadrotorPhysics:
        """A physics on ``plant.model`` / ``plant.data`` (shared, not copied)."""
        physics = cls(wrapper.MjData(plant.data))
        physics.plant = plant
        return physics

    def use_plant(self, plant: MujocoRunner) -> None:
        """Switch to another plant (a rebuilt vehicle variant)."""
        self._reload_from_data(wrapper.MjData(plant.data))
        self.plant = plant

    @property
    def vehicle(self) -> Vehicle:
        """Physical values of the compiled model (mass, inertia, arm, c, rotor limits)."""
        return self.plant.vehicle

    # ------------------------------------------------------------------ readouts
    def com_position(self) -> np.ndarray:
        """CoM position (x, y, z), world frame, m (a copy)."""
        adr = self.plant.handles.qpos_adr
        return self.plant.data.qpos[adr:adr + 3].copy()

    def com_velocity(self) -> np.ndarray:
        """CoM velocity, world frame, m/s (a copy)."""
        adr = self.plant.handles.qvel_adr
        return self.plant.data.qvel[adr:adr + 3].copy()

    def attitude_wxyz(self) -> np.ndarray:
        """Attitude quaternion (w, x, y, z), body (FLU) to world (a copy)."""
        adr = self.plant.handles.qpos_adr
        return self.plant.data.qpos[adr + 3:adr + 7].copy()

    def body_rates(self) -> np.ndarray:
        """Angular velocity (p, q, r), body frame, rad/s (a copy)."""
        adr = self.plant.handles.qvel_adr
        return self.plant.data.qvel[adr + 3:adr + 6].copy()

    # ------------------------------------------------------------------ stepping
    def set_rotor_forces(self, forces: np.ndarray) -> None:
        """Rotor force commands f1..f4 (N) into ctrl; MuJoCo applies limits and motor lag."""
        self.plant.actuate(forces)

    def step(self, nstep: int = 1) -> None:
        """``nstep`` physics steps holding the current ctrl, the disturbance rewritten into
        ``xfrc_applied`` before each (the runner's ``apply_disturbance``). With
        ``legacy_step`` (dm_control's default) an ``mj_step1`` follows so that derived
        quantities (body poses, contacts) match qpos/qvel; it changes no state."""
        plant = self.plant
        model, data = plant.model, plant.data
        for _ in range(nstep):
            plant.apply_disturbance(data.time)
            mujoco.mj_step(model, data)
        if self.legacy_step:
            mujoco.mj_step1(model, data)
