"""summary.json's quantiles and success rate over a table of rows (exact)."""

from __future__ import annotations

from pathlib import Path

import pytest

from quad_vtol.studies.sweep.outputs import summarize
from quad_vtol.studies.sweep.spec import SweepSpec


def test_summary_quantiles_and_rates_are_those_of_the_completed_rows():
    spec = SweepSpec(path=Path("s.toml"), base=Path("b.toml"), runs=110, seed=0,
                     grid={"vehicle.mass": tuple(range(110))})   # 6 never ran (Ctrl-C)
    # 101 completed rows with metric 0, 1, ..., 100 (in shuffled order), then one diverged
    # (a huge value that must not count), one error and one interrupted (not finished).
    order = [(37 * k) % 101 for k in range(101)]
    rows = [{"index": i, "seed": i, "vehicle.mass": i, "status": "completed", "reason": "",
             "physics_steps": 10, "max_ez_m": float(v)} for i, v in enumerate(order)]
    rows += [{"index": 101, "seed": 0, "vehicle.mass": 101, "status": "diverged",
              "reason": "tilt", "physics_steps": 3, "max_ez_m": 1e6},
             {"index": 102, "seed": 0, "vehicle.mass": 102, "status": "error",
              "reason": "x", "physics_steps": 0},
             {"index": 103, "seed": 0, "vehicle.mass": 103, "status": "interrupted",
              "reason": "x", "physics_steps": 0}]
    summary = summarize(spec, rows, wall_s=2.0)
    # numpy's linear quantile of 0..100 at q is exactly 100 q (1e-9: float rounding of q)
    assert summary["quantiles"]["max_ez_m"] == pytest.approx(
        {"p0": 0.0, "p5": 5.0, "p50": 50.0, "p95": 95.0, "p100": 100.0}, abs=1e-9)
    assert summary["completed"] == 101 and summary["finished"] == 103
    assert summary["success_rate"] == 101 / 110   # completed / runs (not / rows), exact
    assert summary["physics_steps"] == 101 * 10 + 3
    assert summary["quad_steps_per_s"] == (101 * 10 + 3) / 2.0
    assert summary["statuses"] == {"completed": 101, "diverged": 1, "error": 1,
                                   "interrupted": 1}


def test_a_metric_some_completed_runs_have_not_is_counted_not_hidden():
    """Two completed runs, one that never recovered from its gust (recovery NaN), one of 0.3
    s: the quantiles are those of the 0.3 (the finite values), and not_finite says one
    completed run has none, where p100 = 0.3 alone read as if every run recovered (found by
    an interfaces review). A diverged run's NaN does not count; a metric NaN on every
    completed run has no quantiles but its count."""
    spec = SweepSpec(path=Path("s.toml"), base=Path("b.toml"), runs=3, seed=0,
                     grid={"vehicle.mass": (1.0, 2.0, 3.0)})
    rows = [{"index": 0, "seed": 0, "vehicle.mass": 1.0, "status": "completed", "reason": "",
             "physics_steps": 1, "recovery_max_s": float("nan"), "dhat_gap_Nm": float("nan")},
            {"index": 1, "seed": 0, "vehicle.mass": 2.0, "status": "completed", "reason": "",
             "physics_steps": 1, "recovery_max_s": 0.3, "dhat_gap_Nm": float("nan")},
            {"index": 2, "seed": 0, "vehicle.mass": 3.0, "status": "diverged", "reason": "t",
             "physics_steps": 1, "recovery_max_s": float("nan"), "dhat_gap_Nm": 1.0}]
    summary = summarize(spec, rows, wall_s=1.0)
    assert summary["quantiles"]["recovery_max_s"] == {f"p{q}": 0.3 for q in (0, 5, 50, 95, 100)}
    assert summary["not_finite"] == {"recovery_max_s": 1, "dhat_gap_Nm": 2}
    assert "dhat_gap_Nm" not in summary["quantiles"]
