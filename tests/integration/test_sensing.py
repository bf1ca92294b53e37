"""The controller flies on what the sensors give it: the loop records the measured state
beside the truth, logs it on /quad/measured, and a latency of N periods is the truth N
periods earlier, exactly."""

from __future__ import annotations

import numpy as np

from quad_vtol.cli import main
from quad_vtol.log import read_log
from quad_vtol.scenario.params import load_scenario
from quad_vtol.sim.flight import Flight

from ..conftest import SCENARIOS

REALISTIC = SCENARIOS / "case2_vtol_realistic.toml"
FIELDS = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")


def test_latency_alone_is_the_truth_n_periods_earlier():
    n = 5
    run = Flight.mujoco(load_scenario(REALISTIC, ["sim.duration=1.0", "sensors.enabled=true",
                                                  f"sensors.latency_periods={n}"])).run()
    truth = run.trajectory.columns("state", *FIELDS)
    seen = run.trajectory.columns("measured", *FIELDS)
    np.testing.assert_array_equal(seen[n:], truth[:-n])
    np.testing.assert_array_equal(seen[:n], np.repeat(truth[:1], n, axis=0))


def test_sensors_off_is_the_paper_bit_for_bit():
    """[sensors] enabled with every number zero flies exactly the run without sensors."""
    plain = Flight.mujoco(load_scenario(REALISTIC, ["sim.duration=1.0"])).run()
    zero = Flight.mujoco(load_scenario(REALISTIC, ["sim.duration=1.0",
                                                   "sensors.enabled=true"])).run()
    np.testing.assert_array_equal(plain.trajectory.block("state"),
                                  zero.trajectory.block("state"))


def test_the_log_holds_what_the_controller_saw(tmp_path):
    out = tmp_path / "noisy.mcap"
    assert main(["run", str(SCENARIOS / "sensor_noise_delay.toml"), "--out", str(out),
                 "--duration", "1"]) == 0
    log = read_log(out)
    truth, seen = log.topics["/quad/state"], log.topics["/quad/measured"]
    assert len(seen["t"]) == len(truth["t"]) == 1000
    np.testing.assert_array_equal(seen["t"], truth["t"])
    error = np.asarray(seen["x"]) - np.asarray(truth["x"])
    assert 0 < np.std(error) < 0.01               # noisy, at the scenario's millimetre scale
