"""When things happen in a run: time is k h (never accumulated), so an event at T starts at
period round(T / h); the logged f*_applied is the rotor force at the period's start (what
mj_fwdActuation gives for that state and command); and MuJoCo's warning log is written
where the process runs, never into the checkout."""

from __future__ import annotations

import copy
import re
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from quad_vtol.scenario.params import load_scenario
from quad_vtol.sim.flight import Flight
from quad_vtol.vehicle.presets import resolve

from ..conftest import ROOT, SCENARIOS

CASE2 = SCENARIOS / "case2_vtol.toml"
REALISTIC = SCENARIOS / "case2_vtol_realistic.toml"
GUST_T = 12.0   # s: 12000 steps of 1 ms, where t += h accumulates to 11.99999999999 ...


@pytest.mark.parametrize("rate, substeps", [(1000.0, 1), (250.0, 4)])
def test_a_gust_at_t_starts_at_period_round_t_over_h(rate, substeps):
    """One gust at T = 12 s: the first period whose logged disturbance f_x is non-zero is
    round(T / h_c), and every period's time is exactly (k * substeps) * h (the plant's
    period_time), at 1 kHz and at 250 Hz (4 physics steps per period)."""
    scenario = load_scenario(CASE2, [f"disturbance.wind.gust_times=[{GUST_T}]",
                                     "sim.duration=12.5", f"controller.rate={rate}",
                                     "log.enabled=false"])
    flight = Flight.mujoco(scenario)
    assert flight.plant.substeps == substeps
    result = flight.run()
    traj = result.trajectory
    assert result.status == "completed"
    period = substeps * scenario.sim.timestep
    assert traj.n == round(12.5 / period)
    k = np.arange(traj.n)
    assert np.array_equal(traj.time, (k * substeps) * scenario.sim.timestep)
    fx = traj.column("disturbance", "fx")
    first = int(np.flatnonzero(fx)[0])
    assert first == round(GUST_T / period)
    assert traj.time[first] == GUST_T
    assert fx[first] == scenario.disturbance.wind.force[0]


def start_actuator_force(plant, forces):
    """mj_fwdActuation's rotor forces (N) for the plant's current state with ctrl =
    ``forces``, on a copy of its MjData (so the run itself is untouched)."""
    model, data = plant.model, copy.copy(plant.data)
    acts = plant.handles.actuators
    data.ctrl[acts] = forces
    mujoco.mj_fwdPosition(model, data)
    mujoco.mj_fwdVelocity(model, data)
    mujoco.mj_fwdActuation(model, data)
    return tuple(data.actuator_force[acts].tolist())


@pytest.mark.parametrize("integrator", ["RK4", "Euler"])
@pytest.mark.parametrize("path, rate", [(CASE2, 1000.0), (REALISTIC, 1000.0), (REALISTIC, 500.0)],
                         ids=["ideal", "lagged-limited", "lagged-limited-2-steps"])
def test_applied_force_is_the_force_at_the_period_start(path, rate, integrator):
    """hold_and_step returns, bit for bit, the actuator force MuJoCo computes for the state
    at the period's start and the period's command: ideal rotors (f = command) and the
    limited, lagged ones (command clamped to [0, f_max], act' = act + (u - act) s, force
    clamped, s = h / tau under RK4's filter and 1 - e^{-h/tau} under Euler's filterexact:
    vehicle.model.lag_dynamics), with commands beyond both ends of the ctrl range; under RK4
    and Euler, with one and two physics steps per period."""
    scenario = load_scenario(path, [f"sim.integrator='{integrator}'", f"controller.rate={rate}"])
    plant = Flight.mujoco(scenario).plant
    plant.reset()
    acts = plant.handles.actuators
    rng = np.random.default_rng(11)
    vehicle = resolve(scenario.vehicle)  # the preset's numbers where the file sets none
    f_max = vehicle.thrust_max
    tau, h = vehicle.motor_time_constant, scenario.sim.timestep
    clamped = differs_after_step = 0
    for k in range(40):
        forces = rng.uniform(-0.5 * f_max, 1.6 * f_max, 4).tolist()
        act = plant.data.act[acts].tolist() if plant.model.na else None
        expected = start_actuator_force(plant, forces)
        applied, _ = plant.hold_and_step(k, forces)
        assert tuple(applied) == expected, k
        differs_after_step += tuple(plant.data.actuator_force[acts].tolist()) != expected
        if path == CASE2:
            assert expected == tuple(forces)       # ideal rotors apply the command as given
            continue
        # by hand: the first-order lag one step on from the state's activation
        step = h / tau if integrator == "RK4" else 1.0 - np.exp(-h / tau)
        for a, command, force in zip(act, forces, expected, strict=True):
            u = min(max(command, 0.0), f_max)
            clamped += u != command
            assert force == pytest.approx(a + (u - a) * step, rel=1e-12)
            assert 0.0 <= force <= f_max
    if path == REALISTIC:
        assert clamped > 40                        # both ends of the ctrl range were hit
        if integrator == "RK4":
            # after mj_step MjData holds the last RK4 stage's force, not the start's
            assert differs_after_step == 40


def test_mujoco_warning_log_is_written_where_the_run_is_not_into_the_checkout(tmp_path):
    """A run that diverges with a MuJoCo warning (a 1e12 N gust at 0.2417 s, so the warning's
    'Time = ...' is this run's own), started in tmp_path: MuJoCo writes MUJOCO_LOG.TXT into
    the working directory (tmp_path), and the repository root's MUJOCO_LOG.TXT gains no
    line of this run."""
    root_log = ROOT / "MUJOCO_LOG.TXT"
    before = root_log.read_bytes() if root_log.exists() else b""
    done = subprocess.run(
        [sys.executable, "-m", "quad_vtol.cli", "run", str(CASE2),
         "--set", "disturbance.wind.kind='gusts'", "--set", "disturbance.wind.gust_times=[0.2417]",
         "--set", "disturbance.wind.force=[1e12,0,0]", "--duration", "0.3"],
        cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 1, done.stderr
    assert "MuJoCo warning" in done.stdout
    here = tmp_path / "MUJOCO_LOG.TXT"
    assert here.exists(), "MuJoCo's warning log is no longer written to the working directory"
    stamps = re.findall(r"Time = (0\.24\d\d)", here.read_text())
    assert stamps, here.read_text()
    after = root_log.read_bytes() if root_log.exists() else b""
    added = after[len(before):] if after.startswith(before) else after
    for stamp in set(stamps):
        assert f"Time = {stamp}".encode() not in added
