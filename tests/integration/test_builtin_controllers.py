"""Every built-in controller on the realistic vehicle: it hovers, flies the Case 2 profile
and rejects the paper's gusts; flown in a batch it equals its single runs bit for bit; and
the log's metadata records the kind and the gains that flew."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from quad_vtol.cli import main
from quad_vtol.log import read_log
from quad_vtol.scenario.params import load_scenario
from quad_vtol.sim.batch import fly_batch
from quad_vtol.sim.flight import Flight

from ..conftest import SCENARIOS

REALISTIC = SCENARIOS / "case2_vtol_realistic.toml"
KINDS = ["intsm", "ntsm", "smc", "pid", "se3"]


@pytest.mark.slow
@pytest.mark.parametrize("kind", KINDS)
def test_flies_case2_and_rejects_the_gusts_on_the_realistic_vehicle(kind):
    """Table III's climb to 1 m, hover, landing; the (1, 1, 0) N gusts at 5, 12 and 24 s
    move it less than 15 cm sideways and the hover height holds within 3 cm."""
    result = Flight.mujoco(load_scenario(REALISTIC, [f"controller.kind='{kind}'"])).run()
    assert result.status == "completed", result.reason
    m = result.metrics
    assert m["max_lateral_m"] < 0.15 and m["max_ez_m"] < 0.03
    traj = result.trajectory
    hover = (traj.time > 12.0) & (traj.time < 20.0)
    z = traj.column("state", "z") - traj.column("reference", "z")
    assert np.max(np.abs(z[hover])) < 0.03


@pytest.mark.parametrize("kind", KINDS)
def test_batched_equals_single(kind):
    scenarios = [load_scenario(REALISTIC, [f"controller.kind='{kind}'", "sim.duration=0.6",
                                           f"vehicle.mass={m}", f"sim.seed={i}"])
                 for i, m in enumerate((1.3, 1.5, 1.7))]
    for member, scenario in zip(fly_batch(scenarios), scenarios, strict=True):
        alone = Flight.mujoco(scenario).run()
        n = alone.trajectory.n
        assert member.trajectory.n == n
        np.testing.assert_array_equal(member.trajectory.table[:n], alone.trajectory.table[:n])


def test_the_log_records_the_kind_and_gains_that_flew(tmp_path):
    out = tmp_path / "pid.mcap"
    assert main(["run", str(REALISTIC), "--controller", "pid", "--set",
                 "controller.pos_kp=[1.5, 1.5, 2.0]", "--duration", "0.2",
                 "--out", str(out)]) == 0
    meta = read_log(out).metadata["scenario"]
    assert json.loads(meta["controller"]) == {"kind": "pid"}
    table = tomllib.loads(meta["toml"])["controller"]
    assert table["kind"] == "pid" and table["pos_kp"] == [1.5, 1.5, 2.0]
    assert "ks" not in table and "alpha" not in table        # the intsm keys did not fly
    assert "/quad/controller/pid" in read_log(out).topics


def test_the_log_records_se3_gains_from_its_design_rule_as_they_flew(tmp_path):
    """se3's unset gains come from its design rule at the design model (m = 1.5 kg, I =
    (0.075, 0.075, 0.13) kg m^2 here): the log's [controller] table holds them as flown,
    k_x = m 4^2 = 24 N/m, k_v = 2 m 4 = 12 N s/m, k_Omega = 2 I (16, 16, 4), beside the
    k_R the command line set."""
    out = tmp_path / "se3.mcap"
    assert main(["run", str(REALISTIC), "--controller", "se3", "--set",
                 "controller.kr=[20.0, 20.0, 2.0]", "--duration", "0.2",
                 "--out", str(out)]) == 0
    table = tomllib.loads(read_log(out).metadata["scenario"]["toml"])["controller"]
    assert table["kx"] == [24.0, 24.0, 24.0] and table["kv"] == [12.0, 12.0, 12.0]
    assert table["kr"] == [20.0, 20.0, 2.0]
    assert table["komega"] == pytest.approx([2.4, 2.4, 1.04], rel=1e-12)
