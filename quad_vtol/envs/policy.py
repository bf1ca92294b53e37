"""The paper's controller as a dm_env policy: TimeStep -> action.

It is the code ``quad-vtol run`` flies:
:func:`quad_vtol.sim.mujoco_plant.make_controller`, the plant's
reference object and the eq. 4 :class:`~quad_vtol.vehicle.mixer.Mixer`. Each call is one control
period: the controller reads the observation (the state at the start of the period) and
its ControllerState advances once, so stepping the environment with the returned action
(held for the period) is the runner's zero-order hold.
"""

from __future__ import annotations

import dm_env
import numpy as np
from dm_control.rl import control

from quad_vtol.control.controller import ControllerState, ControlOutput, Observation, axes
from quad_vtol.errors import ScenarioError
from quad_vtol.sim.mujoco_plant import make_controller
from quad_vtol.vehicle.kinematics import euler_rates, quat_to_euler
from quad_vtol.vehicle.mixer import Mixer


def controller_observation(observation: dict[str, np.ndarray]) -> tuple[float, Observation]:
    """Time (s) and the controller's Observation (world position/velocity, ZYX Euler angles
    and their rates) from an environment observation, as ``MujocoRunner.observe``."""
    phi, theta, psi = quat_to_euler(*axes4(observation["attitude_wxyz"]))
    p, q, r = axes(observation["body_rates"])
    obs = Observation(position=axes(observation["position"]),
                      velocity=axes(observation["velocity"]), euler=(phi, theta, psi),
                      euler_rate=euler_rates(phi, theta, p, q, r))
    return float(observation["time"][0]), obs


def axes4(values: np.ndarray) -> tuple[float, float, float, float]:
    """Four Python floats (a quaternion w, x, y, z) from an array."""
    w, x, y, z = np.asarray(values, dtype=float).tolist()
    return w, x, y, z


class PaperController:
    """Backstepping + INTSM (eq. 6-32) as a policy for :func:`quad_vtol.envs.load`'s env.

    Args:
        env: the environment; its action kind decides the output (rotor forces f1..f4 in N,
            or the wrench [T (N), tau (N m, body)]).
        nominal_model: keep the controller's model (mass, inertia, drag, arm, c) at the
            vehicle the environment was loaded with, instead of re-reading the episode's
            (randomised) vehicle at each FIRST step.

    ``output`` holds the last ControlOutput (thrust, torques, sliding variables, ...).
    """

    def __init__(self, env: control.Environment, *, nominal_model: bool = False) -> None:
        self.env = env
        self._nominal = env.physics.vehicle if nominal_model else None
        self._state: ControllerState | None = None
        self.output: ControlOutput | None = None

    def _begin_episode(self) -> None:
        physics, task = self.env.physics, self.env.task
        vehicle = self._nominal or physics.vehicle
        self.controller = make_controller(task.scenario, vehicle)
        self.mixer = Mixer(vehicle.arm, vehicle.yaw_moment_coeff, vehicle.thrust_min,
                           vehicle.thrust_max)
        self.reference = physics.plant.reference

    def __call__(self, timestep: dm_env.TimeStep) -> np.ndarray:
        """The action to hold for the control period that starts at ``timestep``."""
        if timestep.first():
            self._begin_episode()
        elif self._state is None:
            raise ScenarioError("PaperController", "timestep",
                                "the first call must get the FIRST time step (env.reset())")
        t, obs = controller_observation(timestep.observation)
        ref = self.reference(t)
        if timestep.first():
            self._state = self.controller.initial_state(obs, ref)
        self.output, self._state = self.controller.step(t, self._state, obs, ref)
        if self.env.task.action_kind == "wrench":
            return np.array(self.output.wrench)
        forces, _ = self.mixer.forces(self.output.wrench)
        return np.array(forces)
