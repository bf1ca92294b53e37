"""The PID's tilt in the vehicle's heading: a pi-rad yaw step at hover, on the realistic
rotors of lateral_steps.toml. With R_d's roll and pitch at psi_d (Crazyflie's Euler errors)
every lateral correction during the turn is a tilt in the wrong frame (at a yaw error of
pi/2 sideways, at pi backwards: positive feedback), and the vehicle wanders off its hover
point; at the measured yaw (``yaw_frame = "measured"``) the correction is the right tilt
at every heading, and the hover point holds while the vehicle turns."""

from __future__ import annotations

import pytest

from quad_vtol.scenario.params import load_scenario
from quad_vtol.sim.flight import Flight

from ..conftest import SCENARIOS

YAW_STEP = ["controller.kind='pid'", "reference.times=[0.0, 0.5, 6.0]",
            "reference.waypoints=[[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 3.14159], "
            "[0.0, 0.0, 0.0, 3.14159]]", "sim.duration=5.0"]


@pytest.mark.parametrize("yaw_frame", ["reference", "measured"])
def test_a_yaw_step_holds_the_hover_point_only_with_the_tilt_in_the_measured_heading(yaw_frame):
    scenario = load_scenario(SCENARIOS / "lateral_steps.toml",
                             [*YAW_STEP, f"controller.yaw_frame='{yaw_frame}'"])
    result = Flight.mujoco(scenario).run()
    assert result.status == "completed", result.reason
    psi = result.trajectory.column("state", "psi")[-1]
    assert abs(abs(psi) - 3.14159) < 0.05                  # it turned
    if yaw_frame == "measured":
        assert result.metrics["max_lateral_m"] < 0.01
    else:
        assert result.metrics["max_lateral_m"] > 0.1       # the wrong-frame tilt wanders
