"""Every vehicle preset hovers with every built-in controller, on ideal and on lagged,
limited rotors. The sliding kinds' gains are Table I's scaled to the vehicle: torque gains
(K_s, the INTSM's adaptation gain of eq. 32, whose D-hat is a torque) by the inertia ratio;
the PID cascade's torque is I times its rate loop's output, so it scales by itself, and
SE(3)'s defaults come from its design rule at the design model (se3.design_rule: m and J
times the loops' frequencies), so they scale by themselves too."""

from __future__ import annotations

import numpy as np
import pytest

from quad_vtol.scenario.params import load_scenario
from quad_vtol.sim.flight import Flight
from quad_vtol.vehicle import presets

from ..conftest import SCENARIOS

KINDS = ["intsm", "ntsm", "smc", "pid", "se3"]


def scaled_gains(name: str, kind: str) -> list[str]:
    """Table I's gains (case2_vtol_realistic.toml's feasible K_s) scaled; pid and se3 keep
    their defaults."""
    paper, vehicle = presets.preset("paper"), presets.preset(name)
    inertia = np.array(vehicle.inertia) / np.array(paper.inertia)
    if kind in ("intsm", "ntsm", "smc"):
        gains = [f"controller.ks={(np.array([0.3, 0.3, 0.05]) * inertia).tolist()}",
                 "controller.switching='sat'"]
        if kind == "intsm":
            gains.append(f"controller.adaptation_gain={inertia.tolist()}")
        return gains
    return []


@pytest.mark.parametrize("rotor", ["ideal", "lagged"])
@pytest.mark.parametrize("name", ["paper", "crazyflie2", "x500"])
def test_every_preset_hovers_with_every_controller(name, rotor):
    for kind in KINDS:
        scenario = load_scenario(SCENARIOS / "case2_vtol.toml", [
            f"vehicle.preset='{name}'", f"vehicle.rotor='{rotor}'", "reference.kind='hover'",
            "initial.position=[0.0, 0.0, 0.5]", "disturbance.wind.kind='none'",
            "disturbance.torque.kind='none'", "sim.duration=2.0", f"controller.kind='{kind}'",
            *scaled_gains(name, kind)])
        result = Flight.mujoco(scenario).run()
        assert result.status == "completed", (name, rotor, kind, result.reason)
        traj = result.trajectory
        position = traj.columns("state", "x", "y", "z")
        drift = np.linalg.norm(position - position[0], axis=1)
        # lagged rotors start at zero thrust: the vehicle sags while they spin up (the
        # Crazyflie's 72 ms motors most, ~8 cm), then holds its point
        assert drift.max() < 0.10, (name, rotor, kind, drift.max())
        assert drift[traj.time > 1.5].max() < 0.02, (name, rotor, kind)   # ~3 rad/s loops
