"""Case 2 flown end to end through the CLI, checked from its MCAP log."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from quad_vtol.cli.main import main
from quad_vtol.log import (
    CONTROL_FIELDS,
    DISTURBANCE_FIELDS,
    REFERENCE_FIELDS,
    STATE_FIELDS,
    read_log,
)
from quad_vtol.scenario.params import load_scenario, scenario_from_dict

from ..conftest import SCENARIOS

REQUIRED_METRICS = ("max_ez_m", "rms_ez_m", "max_lateral_m", "max_tilt_rad",
                    "saturation_fraction")


def _fly(tmp_path_factory, name):
    out = tmp_path_factory.mktemp(name) / f"{name}.mcap"
    code = main(["run", str(SCENARIOS / f"{name}.toml"), "--out", str(out)])
    return code, read_log(out)


@pytest.fixture(scope="module")
def case2(tmp_path_factory):
    return _fly(tmp_path_factory, "case2_vtol")


@pytest.fixture(scope="module")
def realistic(tmp_path_factory):
    return _fly(tmp_path_factory, "case2_vtol_realistic")


def _check_vtol_flight(log):
    s, r = log.topics["/quad/state"], log.topics["/quad/reference"]
    t = s["t"]
    z0 = s["z"][0]
    climb = s["z"].max() - z0
    assert climb == pytest.approx(1.0, abs=0.02)                       # Table III: 1 m
    hover = (t > 10.0) & (t <= 20.0)
    ez = s["z"] - r["z"]
    assert np.sqrt(np.mean(ez[hover] ** 2)) < 0.01                     # hover z RMS < 1 cm
    lateral = np.hypot(s["x"] - r["x"], s["y"] - r["y"])
    assert lateral.max() < 0.10                                        # gusts: < 10 cm
    start = np.array([s["x"][0], s["y"][0], s["z"][0]])
    end = np.array([s["x"][-1], s["y"][-1], s["z"][-1]])
    assert np.linalg.norm(end - start) < 0.02                          # landed within 2 cm
    tilt = np.arccos(np.cos(s["phi"]) * np.cos(s["theta"]))
    assert tilt.max() < 0.2
    assert log.summary["metrics"]["max_lateral_m"] == pytest.approx(lateral.max())
    assert log.summary["metrics"]["max_ez_m"] == pytest.approx(np.abs(ez).max())


def test_case2_flies_as_the_paper_says(case2):
    code, log = case2
    assert code == 0 and log.complete and log.summary["status"] == "completed"
    assert log.summary["failure"] == ""                        # it did not fail
    _check_vtol_flight(log)


def test_realistic_scenario_flies_inside_the_rotor_limits(realistic):
    code, log = realistic
    assert code == 0 and log.summary["status"] == "completed"
    _check_vtol_flight(log)
    c = log.topics["/quad/control"]
    scenario = load_scenario(SCENARIOS / "case2_vtol_realistic.toml")
    f_max = scenario.vehicle.thrust_max
    for i in range(1, 5):
        assert np.all(c[f"f{i}_applied"] >= -1e-12)
        assert np.all(c[f"f{i}_applied"] <= f_max + 1e-9)
        assert np.all((c[f"f{i}"] >= 0) & (c[f"f{i}"] <= f_max + 1e-9))


def test_log_has_every_topic_field_and_timestamp(case2):
    _, log = case2
    tables = {"/quad/state": STATE_FIELDS, "/quad/reference": REFERENCE_FIELDS,
              "/quad/control": CONTROL_FIELDS, "/quad/disturbance": DISTURBANCE_FIELDS}
    n = len(log.topics["/quad/state"]["t"])
    assert n == 30000
    for topic, fields in tables.items():
        assert set(fields) <= set(log.topics[topic]), topic
        assert len(log.topics[topic]["log_time_ns"]) == n
    t = log.topics["/quad/state"]["t"]
    np.testing.assert_array_equal(log.topics["/quad/state"]["log_time_ns"],
                                  np.round(t * 1e9).astype(np.int64))
    tf = log.topics["/tf"]
    np.testing.assert_array_equal(tf["x"], log.topics["/quad/state"]["x"])
    np.testing.assert_allclose(tf["qw"] ** 2 + tf["qx"] ** 2 + tf["qy"] ** 2 + tf["qz"] ** 2, 1.0,
                               atol=1e-9)
    for key in REQUIRED_METRICS:
        assert np.isfinite(log.summary["metrics"][key])
    # the gusts of the scenario are in the disturbance topic: 1 N on x during [5, 6) s
    d = log.topics["/quad/disturbance"]
    gust = (t >= 5.0) & (t < 6.0)
    np.testing.assert_array_equal(d["fx"][gust], 1.0)
    assert np.all(d["fx"][(t > 6.0) & (t < 12.0)] == 0.0)
    # the resolved scenario in the metadata loads back to the same scenario
    meta = log.metadata["scenario"]
    assert meta["mujoco_version"] and meta["quad_vtol_version"]
    again = scenario_from_dict(tomllib.loads(meta["toml"]))
    assert again.controller == load_scenario(SCENARIOS / "case2_vtol.toml").controller
    assert again.vehicle.mass == 1.5


def test_paper_gains_on_real_rotors_saturate(tmp_path):
    """The testbed shows what the paper's gains do on one-sided limited rotors (measured, see
    docs): here only that the mixer reports saturation and the log is finished."""
    out = tmp_path / "paper_real.mcap"
    code = main(["run", str(SCENARIOS / "case2_vtol.toml"), "--out", str(out), "--duration",
                 "1", "--set", "vehicle.rotor=real"])
    log = read_log(out)
    assert log.complete
    assert code in (0, 1)
    assert log.summary["metrics"]["saturation_fraction"] > 0.9
