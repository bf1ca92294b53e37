"""The scenario's controller as a dm_env policy: TimeStep -> action.

It is the code ``quad-vtol run`` flies: the controller, mixer and reference of the
environment's :class:`~quad_vtol.sim.flight.Flight` (built by the same assembly, so the
controller's design model follows ``controller.plant_model`` exactly as in a run), fed the
observation through the plants' own conversion (:func:`quad_vtol.sim.plant.observation`).
Each call is one control period: the controller reads the state at the start of the period
and its state advances once, so stepping the environment with the returned action (held for
the period) is the loop's zero-order hold. With ``[sensors]`` on, the controller reads the
scenario's measured state, made from the observation by the run's own sensor model (the
environment's observation stays the true state), so the policy still flies the run.
"""

from __future__ import annotations

from typing import Any

import dm_env
import numpy as np
from dm_control.rl import control

from quad_vtol.control.signals import ControlOutput, Observation
from quad_vtol.errors import ScenarioError
from quad_vtol.sim.flight import Flight
from quad_vtol.sim.plant import observation


def controller_observation(obs: dict[str, np.ndarray]) -> tuple[float, Observation]:
    """Time (s) and the controller's Observation (world position/velocity, ZYX Euler angles
    and their rates) from an environment observation, as the plant observes."""
    qpos = [*obs["position"].tolist(), *obs["attitude_wxyz"].tolist()]
    qvel = [*obs["velocity"].tolist(), *obs["body_rates"].tolist()]
    return float(obs["time"][0]), observation(qpos, qvel)[0]


class ScenarioController:
    """The scenario's controller as a policy for :func:`quad_vtol.envs.load`'s env.

    Args:
        env: the environment; its action kind decides the output (rotor forces f1..f4 in N,
            or the wrench [T (N), tau (N m, body)]).
        nominal_model: keep the controller and mixer of the flight the environment was
            loaded with, instead of the episode's (a randomised vehicle's flight designs its
            controller by ``controller.plant_model``, as ``quad-vtol run`` does).

    ``output`` holds the last ControlOutput (wrench, desired attitude, internals).
    """

    def __init__(self, env: control.Environment, *, nominal_model: bool = False) -> None:
        self.env = env
        self._loaded: Flight | None = env.physics.flight if nominal_model else None
        self._state: Any = None
        self.output: ControlOutput | None = None

    def _begin_episode(self) -> None:
        flight = self.env.physics.flight
        designed = self._loaded or flight
        self.controller, self.mixer = designed.controller, designed.mixer
        self.reference = flight.reference
        self.sensors = flight.sensors(self.env.task.periods)    # None: perfect feedback
        self._period = 0

    def __call__(self, timestep: dm_env.TimeStep) -> np.ndarray:
        """The action to hold for the control period that starts at ``timestep``."""
        if timestep.first():
            self._begin_episode()
        elif self._state is None:
            raise ScenarioError("ScenarioController", "timestep",
                                "the first call must get the FIRST time step (env.reset())")
        t, obs = controller_observation(timestep.observation)
        ref = self.reference(t)
        sensors, k = self.sensors, self._period
        if sensors is not None:                   # as sim.loop.fly measures
            omega = tuple(timestep.observation["body_rates"].tolist())
            if timestep.first():
                self._sensed, first = sensors.start(obs, omega)
                self._state = self.controller.initial_state(first, ref)
            seen, self._sensed = sensors.measure(k, obs, omega, self._sensed)
            obs = seen.observation
        elif timestep.first():
            self._state = self.controller.initial_state(obs, ref)
        self._period = k + 1
        self.output, self._state = self.controller.step(t, self._state, obs, ref)
        if self.env.task.action_kind == "wrench":
            return np.array(self.output.wrench)
        forces, _ = self.mixer.forces(self.output.wrench)
        return np.array(forces)


#: The paper's controller is the scenario's (``controller.kind = "intsm"``, the default).
PaperController = ScenarioController
