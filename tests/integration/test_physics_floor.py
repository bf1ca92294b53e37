"""The physics floor the speed benchmarks compare against (benchmarks/bench_rollout_floor.py)
is free flight: every member hovers where it starts, so no contact is solved and the floor is
not inflated. It once started lagged rotors at zero force: those vehicles fell, tipped over
and rolled out on the ground, ~1.5x dearer per step."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from mujoco import rollout

from quad_vtol.scenario.params import load_scenario

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"


def floor_module():
    path = ROOT / "benchmarks" / "bench_rollout_floor.py"
    spec = importlib.util.spec_from_file_location("bench_rollout_floor", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault(spec.name, module)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("base, overrides", [
    ("case2_vtol.toml", []),                                           # ideal rotors
    ("case2_vtol_realistic.toml", ["vehicle.mass=1.2"]),               # lagged, limited
    ("case2_vtol_realistic.toml", ["vehicle.thrust_scale=[0.7,1.0,1.0,1.0]"]),  # weak rotor
    ("case2_vtol.toml", ["vehicle.preset='crazyflie2'", "vehicle.rotor='lagged'"]),
])
def test_the_floor_hovers_in_free_flight(base, overrides):
    """Rolled out 2 s open loop from the floor's start with its hover commands, the vehicle
    stays within 1 cm of where it started, level to 1e-4 rad (a lagged rotor already at its
    hover force, each rotor giving m g / 4 whatever its gain)."""
    floor = floor_module()
    scenario = load_scenario(SCENARIOS / base, overrides)
    models, states, hover, _ = floor.member_models([scenario])
    model, state = models[0], states[0]
    steps = round(2.0 / model.opt.timestep)
    out = np.empty((1, steps, state.size))
    rollout.rollout([model], [mujoco.MjData(model)], state[None], hover[0][None, None, :],
                    nstep=steps, state=out)
    adr = floor.body_pose_index(model)
    start, end = state[adr:adr + 7], out[0, -1, adr:adr + 7]
    assert start[2] > 1.0                                   # raised clear of the ground
    np.testing.assert_allclose(end[:3], start[:3], atol=0.01)
    np.testing.assert_allclose(np.abs(end[3:]), np.abs(start[3:]), atol=1e-4)
