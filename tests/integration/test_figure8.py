"""scenarios/figure8.toml: the realistic vehicle (one-sided rotors limited to 7.36 N, 30 ms
lag, the sat-law gains, the estimator, the Table I torque disturbance) flies one lap of a
4 m x 2 m lemniscate with tangent yaw after a 3 s ramp, and tracks it.

Measured on MuJoCo (RK4, 1 kHz, this file): max |p - p_d| = 0.029 m over the run, at
t = 0.26 s: the vehicle is released at rest 1 m up and its lagged rotors rise from 0 to the
hover thrust over ~30 ms (the sag is the start, not the path); 0.0058 m from t = 1 s on
(0.15 % of the 4 m path, with the Table I torque disturbance on); max |psi - psi_d| =
0.21 rad, at the lobe's fastest turn (1 rad/s, 0.67 rad/s^2 asked of a yaw loop with
K_s = 0.05 N m). The bounds below leave a factor of about 2 on each (1.7, 2.6, 1.7) for
the platform's rounding and small retunings, and still fail a lap that asks too much: with
period = 12 s (1.86 rad/s^2 of yaw acceleration, the whole yaw authority) the rotors saturate,
the error reaches 0.4 m and the run diverges at 15.4 s.
"""

from __future__ import annotations

import numpy as np

from quad_vtol.control.intsm import wrap_angle
from quad_vtol.scenario.params import load_scenario
from quad_vtol.sim.flight import Flight

from ..conftest import SCENARIOS

MAX_ERROR_M = 0.05             # whole run: measured 0.029 m (the start sag)
MAX_ERROR_AFTER_1S_M = 0.015   # measured 0.0058 m
MAX_YAW_ERROR_RAD = 0.35       # measured 0.21 rad


def test_figure8_flies_its_lap_within_the_measured_bounds():
    scenario = load_scenario(SCENARIOS / "figure8.toml")
    assert scenario.reference.kind == "lemniscate" and scenario.reference.yaw == "tangent"
    assert scenario.vehicle.rotor == "lagged"
    result = Flight.mujoco(scenario).run()
    assert result.status == "completed", result.reason
    traj = result.trajectory
    t = traj.column("state", "t")
    position = traj.columns("state", "x", "y", "z")
    desired = traj.columns("reference", "x", "y", "z")
    error = np.linalg.norm(position - desired, axis=1)
    assert t[-1] > 21.5 - 1e-3                                    # the whole lap was flown
    assert error.max() < MAX_ERROR_M
    assert error[t >= 1.0].max() < MAX_ERROR_AFTER_1S_M
    yaw_error = wrap_angle(traj.column("state", "psi") - traj.column("reference", "psi"))
    assert np.abs(yaw_error).max() < MAX_YAW_ERROR_RAD
    # the path was flown, not a hover: the reference spans the lemniscate's 4 m x 2 m, and the
    # heading turned through both lobes (about -3 pi / 2 and back)
    span = desired.max(axis=0) - desired.min(axis=0)
    assert np.allclose(span[:2], (4.0, 2.0), atol=0.01) and span[2] == 0.0
    heading = traj.column("reference", "psi")
    assert heading.max() - heading.min() > 4.0
