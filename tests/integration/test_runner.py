"""The runner's loop: zero-order hold, divergence, interruption."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from quad_vtol.cli.main import main
from quad_vtol.control.controller import PaperController
from quad_vtol.log import read_log
from quad_vtol.log.writer import partial_path
from quad_vtol.scenario.params import load_scenario
from quad_vtol.sim.flight import Flight

from ..conftest import ROOT, SCENARIOS


@pytest.mark.parametrize("integrator", ["RK4", "Euler", "implicitfast"])
def test_controller_steps_once_per_control_period(monkeypatch, integrator):
    calls = []
    original = PaperController.step

    def counting(self, t, *args):
        calls.append(t)
        return original(self, t, *args)

    monkeypatch.setattr(PaperController, "step", counting)
    sc = load_scenario(SCENARIOS / "case2_vtol.toml",
                       [f"sim.integrator={integrator}", "controller.rate=250.0",
                        "sim.timestep=0.001", "sim.duration=0.2"])
    runner = Flight.mujoco(sc)
    result = runner.run()
    assert result.status == "completed"
    assert len(calls) == 50                         # 0.2 s at 250 Hz, 4 physics steps each
    assert calls[:3] == pytest.approx([0.0, 0.004, 0.008])
    assert runner.plant.data.time == pytest.approx(0.2)
    # zero-order hold: the command is constant over each period's four physics steps
    assert result.trajectory.n == 50


def test_divergence_ends_the_run_with_a_finished_log(tmp_path):
    out = tmp_path / "diverged.mcap"
    code = main(["run", str(SCENARIOS / "case2_vtol.toml"), "--out", str(out),
                 "--set", "sim.tilt_limit=0.005"])
    assert code == 1
    log = read_log(out)
    assert log.complete and log.summary["status"] == "diverged"
    assert "tilt" in log.summary["reason"]


def test_ctrl_c_exits_130_with_a_finished_log(tmp_path):
    out = tmp_path / "interrupted.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "quad_vtol.cli.main", "run",
                             str(SCENARIOS / "case2_vtol.toml"), "--out", str(out)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    live = partial_path(out)  # the log is written here until it is finished
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not live.exists() or live.stat().st_size < 200_000):
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGINT)
    proc.communicate(timeout=60)
    assert proc.returncode == 130
    log = read_log(out)
    assert log.complete and log.summary["status"] == "interrupted"
    assert 0 < len(log.topics["/quad/state"]["t"]) < 30000
