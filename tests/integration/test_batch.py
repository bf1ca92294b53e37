"""BatchRunner: members flown together equal the same scenarios flown alone, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from quad_vtol.scenario.params import load_scenario
from quad_vtol.sim.batch import BatchRunner, group_key
from quad_vtol.sim.mujoco_plant import MujocoRunner
from quad_vtol.studies.sweep import WALL_CLOCK_METRICS

from ..conftest import SCENARIOS

CASES = {
    # scenario, shared overrides, per-member overrides (one member each)
    "case 1 (attitude reference, z loop, estimator switched on mid-flight)": (
        "case1_attitude.toml", ["sim.duration=0.6", "controller.estimator_start=0.3"],
        [["vehicle.mass=1.4"], ["vehicle.mass=1.6", "controller.ks=[2.0,2.0,1.0]"]]),
    "the paper-model switches (per-member torques, member-by-member stepping)": (
        "case2_vtol.toml", ["sim.duration=0.6"],
        [["sim.rotational_drag_frame='euler'"], ["sim.gyroscopic=false"], []]),
    "two physics steps per control period": (
        "case2_vtol_realistic.toml", ["sim.duration=0.6", "controller.rate=500.0"],
        [["vehicle.mass=1.3"], ["vehicle.mass=1.7"]]),
    "members that diverge: a MuJoCo warning (and reset), a flip": (
        "case2_vtol_realistic.toml", ["sim.duration=0.6"],
        [["disturbance.wind.kind='constant'", "disturbance.wind.force=[1e12,0.0,0.0]"],
         ["disturbance.torque.scale=[60.0,60.0,0.0]"], ["vehicle.mass=1.6"]]),
}


@pytest.mark.parametrize("name", CASES)
def test_members_equal_single_runs(name):
    base, shared, members = CASES[name]
    scenarios = [load_scenario(SCENARIOS / base, shared + own) for own in members]
    assert len({group_key(s) for s in scenarios}) == 1
    if "diverge" in name:
        statuses = [MujocoRunner(s).run().reason for s in scenarios]
        assert "MuJoCo warning" in statuses[0] and "tilt" in statuses[1] and not statuses[2]
    results = BatchRunner(scenarios).run()
    for scenario, member in zip(scenarios, results, strict=True):
        alone = MujocoRunner(scenario).run()
        assert (member.status, member.reason) == (alone.status, alone.reason)
        n = alone.trajectory.n
        assert member.trajectory.n == n > 0
        np.testing.assert_array_equal(member.trajectory.table[:n], alone.trajectory.table[:n])
        assert ({k: v for k, v in member.metrics.items() if k not in WALL_CLOCK_METRICS}
                == {k: v for k, v in alone.metrics.items() if k not in WALL_CLOCK_METRICS})


def test_incompatible_members_are_refused():
    a = load_scenario(SCENARIOS / "case2_vtol.toml")
    b = load_scenario(SCENARIOS / "case2_vtol.toml", ["controller.switching='sat'"])
    with pytest.raises(ValueError, match="group_key"):
        BatchRunner([a, b])
