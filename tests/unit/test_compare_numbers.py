"""The numbers of compare and reproduce without flying: the deviations MuJoCo vs the analytic
model (hand-computed), which scenario each attribution row flies, reproduce's 'copes' rule
(docs/robustness.md), the Case 1 window statistics and eq. 31's reaching sample."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import quad_vtol.studies.compare as compare_module
import quad_vtol.studies.sweep as sweep_package
from quad_vtol.scenario.params import load_scenario
from quad_vtol.shipped import scenarios_dir
from quad_vtol.sim.table import BLOCKS, Trajectory, row_width
from quad_vtol.studies.compare import EFFECTS, attribution, deviations
from quad_vtol.studies.reproduce import _window_stats, first_sign_change, robustness_study


def _trajectory(rows: list[dict[tuple[str, str], float]]) -> Trajectory:
    offsets, start = {}, 0
    for block, names in BLOCKS.items():          # the row layout, block by block
        for i, name in enumerate(names):
            offsets[block, name] = start + i
        start += len(names)
    table = np.zeros((len(rows), row_width()))
    for k, row in enumerate(rows):
        for key, value in row.items():
            table[k, offsets[key]] = value
    traj = Trajectory(len(rows), table=table)
    traj.n = len(rows)
    return traj


def test_deviations_are_the_hand_computed_max_and_rms_over_the_common_periods():
    s, c = "state", "control"
    a = _trajectory([
        {(s, "t"): 0.00, (s, "x"): 3.0, (s, "y"): 4.0, (s, "phi"): 3.1, (s, "theta"): 0.1,
         (c, "f1_applied"): 1.0},
        {(s, "t"): 0.01, (s, "theta"): -0.2, (c, "f1_applied"): -2.0},
        {(s, "t"): 0.02, (s, "x"): -1.0, (s, "z"): 2.0, (s, "psi"): 0.3},
        {(s, "t"): 0.03, (s, "x"): 1e3, (s, "psi"): 3.0, (c, "f2_applied"): 1e3},  # a only
    ])
    b = _trajectory([{(s, "t"): 0.00, (s, "phi"): -3.1}, {(s, "t"): 0.01},
                     {(s, "t"): 0.02}])
    dev = deviations(a, b)
    wrapped = 2 * math.pi - 6.2            # 3.1 - (-3.1) = 6.2 rad wraps to -0.0832 rad
    expected = {
        "compared_s": 0.02,                                 # a.time of the last common row
        "max_position_deviation_m": 5.0,                    # |(3, 4, 0)|
        "max_attitude_deviation_rad": 0.3,
        "max_dx_m": 3.0, "rms_dx_m": math.sqrt((9 + 0 + 1) / 3),
        "max_dy_m": 4.0, "rms_dy_m": math.sqrt(16 / 3),
        "max_dz_m": 2.0, "rms_dz_m": math.sqrt(4 / 3),
        "max_dphi_rad": wrapped, "rms_dphi_rad": wrapped / math.sqrt(3),
        "max_dtheta_rad": 0.2, "rms_dtheta_rad": math.sqrt((0.01 + 0.04) / 3),
        "max_dpsi_rad": 0.3, "rms_dpsi_rad": 0.3 / math.sqrt(3),
        "max_rotor_force_deviation_N": 2.0,
        "rms_rotor_force_deviation_N": math.sqrt((1 + 4) / 12),   # 3 periods x 4 rotors
    }
    assert dev.keys() == expected.keys()
    # 1e-12: the inputs are exact to a few ulps (6.2 - 2 pi cancels ~1e-15 absolute)
    assert dev == pytest.approx(expected, rel=1e-12, abs=1e-12)


SCENARIOS = scenarios_dir()


def _still(n=3):
    traj = Trajectory(n, table=np.zeros((n, row_width())))
    traj.n = n
    return traj


def test_each_attribution_row_flies_its_effect_alone_and_the_first_none(monkeypatch):
    flown = []

    class StandIn:
        @staticmethod
        def mujoco(scenario):
            flown.append(scenario)
            return SimpleNamespace(run=lambda: SimpleNamespace(status="completed",
                                                               trajectory=_still()))

    monkeypatch.setattr(compare_module, "Flight", StandIn)
    scenario = load_scenario(SCENARIOS / "case2_vtol_realistic.toml")
    present = [e for e in EFFECTS if e.present(scenario)]
    assert len(present) >= 2                     # else "alone" and "all but" coincide
    rows = attribution(scenario, _still())
    assert [r["effect"] for r in rows][1:] == [e.name for e in EFFECTS]
    assert not any(e.present(flown[0]) for e in EFFECTS)            # paper-matched
    for effect, sc in zip(present, flown[1:], strict=True):
        assert [e.name for e in EFFECTS if e.present(sc)] == [effect.name]
    assert all(r["max_position_deviation_m"] == 0.0 for r in rows if "status" in r
               and r["status"] == "completed")


def test_a_robustness_member_copes_only_completed_and_strictly_within_copes(
        monkeypatch, tmp_path):
    ok = {"max_lateral_m": 0.05, "max_ez_m": 0.05, "max_tilt_rad": 0.2}
    rows = [{"vehicle.mass": 1.0, "status": "completed", **ok},
            {"vehicle.mass": 1.1, "status": "completed", **ok, "max_tilt_rad": 0.5},  # = limit
            {"vehicle.mass": 1.2, "status": "completed", **ok, "max_tilt_rad": 0.55},
            {"vehicle.mass": 1.3, "status": "completed", **ok, "max_lateral_m": 0.1},
            {"vehicle.mass": 1.4, "status": "diverged", **ok},
            {"vehicle.mass": 1.5, "status": "completed", "max_lateral_m": 0.05}]  # no e_z
    monkeypatch.setattr(sweep_package, "run_sweep",
                        lambda spec, out, **kw: SimpleNamespace(rows=rows))
    out = robustness_study(tmp_path, configs=("ideal",), factors=("mass",))
    table = out["tables"]["ideal_mass"]
    assert [r["value"] for r in table] == [1.0, 1.1, 1.2, 1.3, 1.4, 1.5]
    assert [r["copes"] for r in table] == [True, False, False, False, False, False]
    assert out["copes_if"] == {"max_lateral_m": 0.10, "max_ez_m": 0.10, "max_tilt_rad": 0.5}


def test_window_stats_are_the_rms_and_max_over_lo_inclusive_to_hi_exclusive():
    t = np.arange(6) * 0.5                                  # 0, 0.5, ..., 2.5 s
    e = np.array([[9.0, 0.0, 0.0], [1.0, -2.0, 0.0], [-3.0, 0.0, 4.0],
                  [1.0, 2.0, 0.0], [9.0, 9.0, 9.0], [9.0, 9.0, 9.0]])
    stats = _window_stats(t, e, 0.5, 2.0)                   # rows 1, 2, 3; not t = 2.0
    assert stats["rms_rad"] == pytest.approx(
        [math.sqrt(11 / 3), math.sqrt(8 / 3), math.sqrt(16 / 3)], rel=1e-12)
    assert stats["max_rad"] == [3.0, 2.0, 4.0]


def test_the_reaching_sample_is_the_first_whose_sign_differs_from_the_start():
    """eq. 31's reaching time t_r is t at the first sample where s has left its starting
    sign (the sample after the last one on the start's side), the last sample when s never
    does; a start at exactly 0 counts any non-zero sample as a change."""
    assert first_sign_change(np.array([3.0, 2.0, 1.0, -0.5, -1.0, 2.0])) == 3
    assert first_sign_change(np.array([-1.0, 0.0, 1.0])) == 1      # reaching zero counts
    assert first_sign_change(np.array([1.0, 0.5, 0.25, 0.125])) == 3   # never: the last
    assert first_sign_change(np.array([0.0, 0.0, 2.0])) == 2
