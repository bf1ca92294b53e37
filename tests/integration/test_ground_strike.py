"""A ground strike ends a run when the airframe, not the landing gear, reaches the ground."""

from __future__ import annotations

import itertools
import math

import mujoco
import numpy as np

from quad_vtol.cli.main import main
from quad_vtol.log import read_log
from quad_vtol.vehicle.kinematics import euler_to_quat
from quad_vtol.vehicle.model import build

from ..conftest import SCENARIOS

CASE2 = str(SCENARIOS / "case2_vtol.toml")
PERIOD = 1e-3   # s, Case 2's control period
G = 9.81
#: A dead vehicle: no thrust, no disturbance, no drag, level.
DEAD = ["vehicle.thrust_scale=[0.0,0.0,0.0,0.0]", "disturbance.torque.kind='none'",
        "disturbance.wind.kind='none'", "vehicle.translational_drag=[0.0,0.0,0.0]",
        "initial.attitude=[0.0,0.0,0.0]"]


def _run(tmp_path, overrides: list[str], duration: float) -> dict:
    out = tmp_path / "run.mcap"
    argv = ["run", CASE2, "--out", str(out), "--duration", str(duration)]
    for item in overrides:
        argv += ["--set", item]
    main(argv)
    return read_log(out)


def _hull_bottom(qpos: list[float]) -> float:
    """The hull collision box's lowest corner at the body pose ``qpos`` (position,
    quaternion), from MuJoCo's own pose of the geom."""
    model = build()[0]
    data = mujoco.MjData(model)
    data.qpos[:7] = qpos
    mujoco.mj_kinematics(model, data)
    g = model.geom("hull_collision").id
    rot, size = data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
    corners = [np.array(signs) * size for signs in itertools.product((-1.0, 1.0), repeat=3)]
    return float(min(data.geom_xpos[g, 2] + rot[2] @ corner for corner in corners))


def test_a_vehicle_falling_with_no_ground_strikes_when_its_hull_reaches_the_plane(tmp_path):
    """Contacts off (the paper's model), no thrust: free fall from rest, so the hull's bottom
    (the lowest part, h0 above the plane at the start) reaches z = 0 at sqrt(2 h0 / g); the
    run ends there, within the period the check runs at (and one more for the integrator's
    discretisation). The old rule (the CoM 5 cm under the ground) fired 0.05 m later."""
    log = _run(tmp_path, ["sim.contacts=false", *DEAD], 1.0)
    assert log.summary["status"] == "diverged"
    assert "ground strike: hull_collision" in log.summary["reason"]
    assert log.summary["failure"] == "ground_strike"          # the kind, as runs.csv's
    state = log.topics["/quad/state"]
    qpos0 = [state["x"][0], state["y"][0], state["z"][0],
             *euler_to_quat(state["phi"][0], state["theta"][0], state["psi"][0])]
    h0 = _hull_bottom(qpos0)
    assert 0.1 < h0 < 0.12                       # 0.138 - 0.03 m: standing, level
    t_strike = math.sqrt(2.0 * h0 / G)
    t_div = log.summary["metrics"]["diverged_at_s"]
    assert t_strike - PERIOD <= t_div <= t_strike + 2 * PERIOD, (t_div, t_strike)


def test_standing_on_the_landing_gear_is_no_strike(tmp_path):
    """Contacts on, no thrust: the vehicle stands on its feet for the whole second (only the
    landing gear touches the ground), and the run completes."""
    log = _run(tmp_path, DEAD, 1.0)
    assert log.summary["status"] == "completed"
    z = np.asarray(log.topics["/quad/state"]["z"])
    assert abs(z[-1] - z[0]) < 2e-3                # resting on the floor, not falling


def test_a_start_with_a_rotor_in_the_ground_is_refused(tmp_path, capsys):
    """Standing on two feet at a roll of 0.5 rad, rotors 1 and 2 (y < 0) would start below
    the floor (by hand: the CoM at 0.16 sin a + 0.12 cos a + 0.018 = 0.200 m, a disc's
    lowest point 0.200 - (0.33 + 0.18) sin a + (0.02 - 0.004) cos a = -0.030 m): bad input,
    one line naming the key and the part, exit 2, no log. 1 m up, the same start flies."""
    out = tmp_path / "run.mcap"
    argv = ["run", CASE2, "--out", str(out), "--duration", "0.05",
            "--set", "initial.attitude=[0.5,0.0,0.0]"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "initial.attitude" in err
    depth = float(err.split(" is ")[1].split(" m below")[0])
    assert "rotor1" in err and abs(depth - 0.030) < 5e-4
    assert not out.exists()
    assert main([*argv, "--set", "initial.position=[0.0,0.0,1.0]"]) == 0
