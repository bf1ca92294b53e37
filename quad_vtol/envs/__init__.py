"""dm_control integration: a dm_env environment flying a scenario, and its paper policy.

>>> env = load("scenarios/case2_vtol.toml")          # doctest: +SKIP
>>> policy = PaperController(env)                     # doctest: +SKIP

See ``docs/envs.md``. Modules: :mod:`.physics` (the dm_control Physics on a Flight's MuJoCo
plant), :mod:`.task` (observations, actions, reward, termination),
:mod:`.policy` (the paper's controller), :mod:`.variants` (vehicle variants).
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from dm_control.rl import control

from quad_vtol.envs.physics import QuadrotorPhysics
from quad_vtol.envs.policy import PaperController, ScenarioController
from quad_vtol.envs.task import ACTION_KINDS, ActionKind, VtolTask
from quad_vtol.envs.variants import RANDOMIZABLE, Randomization, variant
from quad_vtol.errors import ScenarioError
from quad_vtol.scenario.checks import control_periods
from quad_vtol.scenario.params import Scenario, load_scenario, validate
from quad_vtol.sim.flight import Flight

__all__ = ["ACTION_KINDS", "RANDOMIZABLE", "PaperController", "QuadrotorPhysics",
           "ScenarioController", "VtolTask", "load", "variant"]


def load(scenario: str | Path | Scenario, *, seed: int | None = None,
         action: ActionKind = "rotor_forces",
         randomize: Mapping[str, tuple[Any, Any]] | None = None) -> control.Environment:
    """A dm_env environment flying ``scenario`` (a TOML path or a Scenario).

    Args:
        scenario: vehicle, disturbances, reference, initial state and sim options.
        seed: seed of the episode draws (default: the scenario's ``sim.seed``).
        action: 'rotor_forces' (f1..f4, N) or 'wrench' ([T (N), tau_1..3 (N m, body)],
            mixed by eq. 4 with the runner's Mixer).
        randomize: ``{field: (lo, hi)}`` of VehicleParams fields (see RANDOMIZABLE), drawn
            uniformly at each reset and the model rebuilt through MjSpec.

    One step is one control period (1 / controller.rate, a whole number of physics steps,
    checked by dm_control); an episode lasts sim.duration (as many periods as ``quad-vtol
    run``) or ends with discount 0 when the runner's divergence checks fail.
    """
    if isinstance(scenario, (str, Path)):
        scenario = load_scenario(scenario)
    elif isinstance(scenario, Scenario):
        scenario = validate(scenario, scenario.name)
    else:
        raise ScenarioError("quad_vtol.envs.load", "scenario",
                            f"expected a TOML path or a Scenario, found {type(scenario).__name__}")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, numbers.Integral)
                             or seed < 0):
        raise ScenarioError("quad_vtol.envs.load", "seed",
                            f"expected a whole number >= 0, found {seed!r}")
    randomization = Randomization(scenario.vehicle, dict(randomize)) if randomize else None
    rng = np.random.default_rng(scenario.sim.seed if seed is None else seed)
    flight = Flight.mujoco(scenario)
    task = VtolTask(scenario, action=action, rng=rng, randomization=randomization,
                    periods=control_periods(scenario.sim.duration, flight.period))
    # the task ends the episode (VtolTask.get_termination); dm_control's time limit would
    # end it without the divergence checks of the last step
    return control.Environment(QuadrotorPhysics.from_flight(flight), task,
                               time_limit=float("inf"),
                               control_timestep=1.0 / scenario.controller.rate)
