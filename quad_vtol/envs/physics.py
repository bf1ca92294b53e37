"""dm_control Physics of the quadrotor: a :class:`~quad_vtol.sim.flight.Flight`'s MuJoCo
plant, with named readouts.

The physics wraps the very ``MjModel``/``MjData`` of the flight's
:class:`~quad_vtol.sim.mujoco_plant.MujocoPlant` and steps through the plant's own
``hold_and_step`` (rotor commands held, the forcing rewritten before every physics step), so
the environment and ``quad-vtol run`` share one plant and one assembly (vehicle, known
vehicle, controller, mixer, reference, disturbances, divergence checks).
"""

from __future__ import annotations

import warnings

import mujoco
import numpy as np

with warnings.catch_warnings():   # dm_control's renderer search imports GLFW, which warns of
    warnings.filterwarnings("ignore", module="glfw")    # a missing DISPLAY when headless
    from dm_control.mujoco import engine, wrapper

from quad_vtol.sim.flight import Flight
from quad_vtol.sim.mujoco_plant import MujocoPlant
from quad_vtol.vehicle.model import Vehicle


class QuadrotorPhysics(engine.Physics):
    """The quadrotor scene as a dm_control Physics; ``flight`` is the Flight it flies.

    MuJoCo warnings do not raise PhysicsError here: the task turns them (and the plant's
    other divergence checks) into termination.
    """

    flight: Flight

    @classmethod
    def from_flight(cls, flight: Flight) -> QuadrotorPhysics:
        """A physics on the flight plant's model and data (shared, not copied)."""
        physics = cls(wrapper.MjData(flight.plant.data))
        physics.flight = flight
        physics._pending = None
        return physics

    def use_flight(self, flight: Flight) -> None:
        """Switch to another flight (a rebuilt vehicle variant)."""
        self._reload_from_data(wrapper.MjData(flight.plant.data))
        self.flight = flight
        self._pending = None

    @property
    def plant(self) -> MujocoPlant:
        """The MuJoCo plant stepped."""
        return self.flight.plant

    @property
    def vehicle(self) -> Vehicle:
        """Physical values of the compiled model (mass, inertia, arm, c, rotor limits)."""
        return self.flight.vehicle

    # ------------------------------------------------------------------ readouts
    def com_position(self) -> np.ndarray:
        """CoM position (x, y, z), world frame, m (a copy)."""
        return self.plant._body_qpos[0:3].copy()

    def com_velocity(self) -> np.ndarray:
        """CoM velocity, world frame, m/s (a copy)."""
        return self.plant._body_qvel[0:3].copy()

    def attitude_wxyz(self) -> np.ndarray:
        """Attitude quaternion (w, x, y, z), body (FLU) to world (a copy)."""
        return self.plant._body_qpos[3:7].copy()

    def body_rates(self) -> np.ndarray:
        """Angular velocity (p, q, r), body frame, rad/s (a copy)."""
        return self.plant._body_qvel[3:6].copy()

    # ------------------------------------------------------------------ stepping
    def hold(self, period: int, forces: np.ndarray) -> None:
        """Rotor force commands f1..f4 (N) for control period ``period`` (the next step)."""
        self._pending = (period, tuple(float(f) for f in forces))

    def step(self, nstep: int = 1) -> None:
        """One control period: the plant's ``hold_and_step`` with the held commands
        (``nstep`` must be the plant's substeps). With ``legacy_step`` (dm_control's
        default) an ``mj_step1`` follows so that derived quantities (body poses, contacts)
        match qpos/qvel; it changes no state."""
        plant = self.plant
        if self._pending is None or nstep != plant.substeps:
            raise RuntimeError("QuadrotorPhysics steps one control period after hold()")
        period, forces = self._pending
        self.applied, self.disturbance = plant.hold_and_step(period, forces)
        self._pending = None
        if self.legacy_step:
            mujoco.mj_step1(plant.model, plant.data)
