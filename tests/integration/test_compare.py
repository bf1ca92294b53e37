"""The paper's analytic model against MuJoCo, the comparison command, eq. 31, the plots."""

from __future__ import annotations

import json

import numpy as np
import pytest

from quad_vtol.cli.main import main
from quad_vtol.scenario.params import load_scenario
from quad_vtol.sim.flight import Flight
from quad_vtol.studies.compare import deviations, paper_matched
from quad_vtol.studies.reproduce import eq31_study
from quad_vtol.viz.plots import FIGURES

from ..conftest import SCENARIOS


def _pair(name: str, overrides: list[str]):
    sc = load_scenario(SCENARIOS / name, overrides)
    return Flight.analytic(sc).run().trajectory, Flight.mujoco(sc).run().trajectory


def test_analytic_model_holds_still_in_exact_hover():
    """No disturbance, level, T = m g: eq. 1-2 have an equilibrium the RK4 keeps exactly."""
    sc = load_scenario(SCENARIOS / "case2_vtol.toml", [
        "reference.kind=hover", "reference.position=[0,0,0]", "initial.position=[0,0,1]",
        "initial.attitude=[0,0,0]", "disturbance.torque.kind=none",
        "disturbance.wind.kind=none", "sim.duration=1"])
    traj = Flight.analytic(sc).run().trajectory
    position = traj.columns("state", "x", "y", "z")
    np.testing.assert_allclose(position - position[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(traj.column("control", "thrust"), 1.5 * 9.81, rtol=1e-12)


def test_analytic_free_fall_matches_the_closed_form():
    """Rotors commanded to zero thrust: z(t) = z0 - g t^2/2 (drag K/m v ~ 1e-4 relative)."""
    sc = load_scenario(SCENARIOS / "case2_vtol.toml", ["disturbance.torque.kind=none",
                                                        "disturbance.wind.kind=none",
                                                        "initial.attitude=[0,0,0]"])
    plant = Flight.analytic(sc).plant
    z0 = plant.x[2]
    for k in range(500):  # 0.5 s
        plant.hold_and_step(k, (0.0, 0.0, 0.0, 0.0))
    t = plant.period_time(500)
    k_over_m = 0.01 / 1.5
    # exact solution with linear drag: z = z0 - g/c t + g/c^2 (1 - e^{-c t}), c = K/m
    exact = z0 - 9.81 / k_over_m * t + 9.81 / k_over_m**2 * (1 - np.exp(-k_over_m * t))
    assert plant.x[2] == pytest.approx(exact, abs=1e-9)


def test_mujoco_and_analytic_agree_on_an_ideal_case2_run():
    analytic, mujoco = _pair("case2_vtol.toml", ["sim.duration=6.5"])  # gust at 5-6 s included
    dev = deviations(analytic, mujoco)
    assert dev["max_position_deviation_m"] < 0.5e-3
    assert dev["max_attitude_deviation_rad"] < 3e-3
    assert dev["max_position_deviation_m"] > 0.0                       # two different models


def test_the_comparison_is_not_of_a_model_with_itself():
    """On one-sided lagged rotors MuJoCo departs from the ideal model far more, and
    switching MuJoCo to the paper's assumptions brings it back."""
    ideal_analytic, mujoco_ideal = _pair("case2_vtol.toml", ["sim.duration=2"])
    analytic, mujoco = _pair("case2_vtol_realistic.toml", ["sim.duration=2"])
    ideal_dev = deviations(ideal_analytic, mujoco_ideal)
    real_dev = deviations(analytic, mujoco)
    assert real_dev["max_position_deviation_m"] > 20 * ideal_dev["max_position_deviation_m"]
    matched = paper_matched(load_scenario(SCENARIOS / "case2_vtol_realistic.toml",
                                          ["sim.duration=2"]))
    assert matched.vehicle.motor_time_constant == 0.0 and not matched.sim.contacts
    matched_dev = deviations(analytic, Flight.mujoco(matched).run().trajectory)
    assert matched_dev["max_position_deviation_m"] < 0.1 * real_dev["max_position_deviation_m"]


def test_eq31_bound_holds_on_the_nominal_analytic_system():
    """Time to bring |e1| below e0/100 stays under eq. 31's bound to reach 0 from e0; and the
    sliding phase takes about what the bound's integral says (it drops only e^5/alpha)."""
    for row in eq31_study(initial_errors=(0.05, 0.1), duration=1.0):
        assert row["reaching_time_s"] < 0.05 * row["bound_from_e0_s"]   # reaching is quick
        assert row["convergence_time_s"] <= row["bound_from_e0_s"]
        assert row["sliding_time_s"] == pytest.approx(row["bound_sliding_to_eps_s"], rel=0.02)


def test_compare_command_writes_report_and_plots(tmp_path, capsys):
    out = tmp_path / "cmp"
    code = main(["compare", str(SCENARIOS / "case2_vtol_realistic.toml"), "--out", str(out),
                 "--duration", "1"])
    assert code == 0
    report = json.loads((out / "report.json").read_text())
    for key in ("max_position_deviation_m", "max_attitude_deviation_rad", "max_dx_m",
                "rms_dz_m", "max_dpsi_rad", "max_rotor_force_deviation_N"):
        assert key in report and np.isfinite(report[key])
    effects = {row["effect"]: row for row in report["attribution"]}
    assert effects["motor lag"]["max_position_deviation_m"] > (
        effects["none (paper-matched MuJoCo)"]["max_position_deviation_m"])
    for name in ("report.md", "overlay.png", "difference.png", "mujoco.mcap", "analytic.mcap"):
        assert (out / name).stat().st_size > 0
    assert "max position deviation" in capsys.readouterr().out


def test_a_comparison_whose_flight_diverged_exits_1_with_its_report(tmp_path, capsys):
    """Case 2 on real rotors tips over at 5.7 s in MuJoCo (README): the comparison is
    written, and the exit code says a model did not complete (1, as for run)."""
    out = tmp_path / "cmp"
    code = main(["compare", str(SCENARIOS / "case2_vtol.toml"), "--out", str(out),
                 "--duration", "7", "--no-attribution", "--set", "vehicle.rotor='real'"])
    report = json.loads((out / "report.json").read_text())
    assert report["status"]["mujoco"] == "diverged" and code == 1
    assert (out / "report.md").is_file()
    capsys.readouterr()


def test_plot_command_writes_every_figure(tmp_path):
    log = tmp_path / "run.mcap"
    assert main(["run", str(SCENARIOS / "case2_vtol.toml"), "--out", str(log),
                 "--duration", "2"]) == 0
    out = tmp_path / "figs"
    assert main(["plot", str(log), "--out", str(out)]) == 0
    from PIL import Image

    for name in FIGURES:
        with Image.open(out / name) as image:
            width, height = image.size
            assert width >= 600 and height >= 400
            pixels = np.asarray(image.convert("L"))
            assert pixels.std() > 10          # not blank: axes, lines, labels


def test_plot_rejects_garbage(tmp_path, capsys):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    assert main(["plot", str(junk), "--out", str(tmp_path / "f")]) == 2
    assert "junk.mcap" in capsys.readouterr().err
