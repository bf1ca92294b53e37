"""Issue 12's target: on the realistic vehicle (one-sided, limited, lagged rotors) with the
paper's gusts, every built-in controller completes 2 m hover-to-hover steps in all eight
horizontal directions and pi-rad yaw steps both ways (scenarios/lateral_steps.toml, each
controller with its protections), and the INTSM's D-hat stays within its bound."""

from __future__ import annotations

import numpy as np
import pytest

from quad_vtol.control.intsm import wrap_angle
from quad_vtol.scenario.params import load_scenario
from quad_vtol.sim.flight import Flight

from ..conftest import SCENARIOS

STEPS = SCENARIOS / "lateral_steps.toml"
#: 5 % of the 2 m step: a hover-to-hover step is completed when the vehicle is back this
#: close to its waypoint before the next one.
SETTLED_M = 0.10
#: Within this of the yaw waypoint at the end of each yaw hold, rad (about 3 degrees).
SETTLED_YAW_RAD = 0.1


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["intsm", "ntsm", "smc", "pid", "se3"])
def test_every_controller_completes_the_steps(kind):
    scenario = load_scenario(STEPS, [f"controller.kind='{kind}'"])
    result = Flight.mujoco(scenario).run()
    assert result.status == "completed", result.reason
    traj = result.trajectory
    ref = scenario.reference
    ends = [round((t - 0.01) / 0.001) for t in (*ref.times[1:], scenario.sim.duration)]
    position = traj.columns("state", "x", "y", "z")[ends]
    target = traj.columns("reference", "x", "y", "z")[ends]
    assert np.all(np.linalg.norm(position - target, axis=1) < SETTLED_M)
    yaw_error = wrap_angle(traj.column("state", "psi") - traj.column("reference", "psi"))
    assert np.all(np.abs(yaw_error[ends]) < SETTLED_YAW_RAD)
    if traj.has("internals", "dhat_phi"):
        d_hat = traj.columns("internals", "dhat_phi", "dhat_theta", "dhat_psi")
        assert np.all(np.abs(d_hat) <= np.array(scenario.controller.estimator_bound))
