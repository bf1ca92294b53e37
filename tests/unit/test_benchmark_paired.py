"""The paired comparison (aggregates.paired, bootstrap_mean_interval) on hand-made values: the
bootstrap interval's closed-form limits, its coverage (why MIN_PAIRS), and a synthetic runs
table compared seed by seed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quad_vtol.studies.benchmark.aggregates import (
    BETTER,
    MIN_PAIRS,
    TOO_FEW,
    UNCLEAR,
    WORSE,
    bootstrap_mean_interval,
    paired,
)
from quad_vtol.studies.benchmark.outputs import paired_markdown


def test_a_constant_sample_has_a_zero_width_interval():
    assert bootstrap_mean_interval([0.25] * 7) == (0.25, 0.25)
    assert all(math.isnan(v) for v in bootstrap_mean_interval([]))


def test_the_interval_of_the_negated_sample_is_the_negated_interval():
    """Same resamples: each mean of -x is minus a mean of x, and the 2.5 % quantile of -m is
    minus the 97.5 % quantile of m."""
    x = np.random.default_rng(3).standard_normal(25)
    low, high = bootstrap_mean_interval(x)
    n_low, n_high = bootstrap_mean_interval(-x)
    assert n_low == pytest.approx(-high, rel=1e-12) and n_high == pytest.approx(-low, rel=1e-12)
    assert low < float(np.mean(x)) < high


def test_for_a_large_sample_the_interval_is_the_normal_one():
    """n = 400: the bootstrap means are nearly normal with sd s sqrt((n-1)/n) / sqrt(n), so the
    interval is mean +- 1.96 of that, within the resampling noise (~2 % of the half-width at
    10 000 resamples)."""
    x = np.random.default_rng(5).exponential(1.0, 400)        # skewed: the CLT does the work
    low, high = bootstrap_mean_interval(x)
    half = 1.96 * x.std(ddof=0) / math.sqrt(len(x))
    assert (high - low) / 2 == pytest.approx(half, rel=0.05)
    assert (low + high) / 2 == pytest.approx(float(np.mean(x)), abs=0.1 * half)


def _coverage(n: int, trials: int = 400) -> float:
    """How often the interval of n standard normal values holds the true mean 0."""
    rng = np.random.default_rng(1)
    hits = 0
    for i in range(trials):
        low, high = bootstrap_mean_interval(rng.standard_normal(n), resamples=2000, seed=i)
        hits += low <= 0.0 <= high
    return hits / trials


def test_min_pairs_is_where_the_interval_reaches_its_level():
    """The percentile interval under-covers for small n (it cannot reach past the sample):
    at n = 5 it holds the mean well under 95 % of the time, from MIN_PAIRS on within ~2
    binomial standard errors (1.1 % at 400 trials) of it."""
    assert _coverage(5) < 0.90
    assert _coverage(MIN_PAIRS) > 0.95 - 2.5 * math.sqrt(0.95 * 0.05 / 400)


def _row(task: str, controller: str, seed: int, rmse: float, status: str = "completed"):
    return {"task": task, "controller": controller, "replicate": seed, "status": status,
            "rms_position_error_m": rmse}


def test_paired_rows_by_hand():
    """Subject A against B and C on one task of 24 seeds: B is worse by 0.01 m +- 0.001 on
    every seed (A better), C better by 0.005 m (A worse); on seed 0 B fails, on seed 1 A
    fails, on seed 2 both; an interrupted run of C is left out."""
    rows = []
    for k in range(24):
        a = 0.1 + 0.001 * k
        wobble = 0.001 * (-1) ** k
        rows += [_row("t", "A", k, a, "diverged" if k in (1, 2) else "completed"),
                 _row("t", "B", k, a + 0.01 + wobble, "diverged" if k in (0, 2) else "completed"),
                 _row("t", "C", k, a - 0.005, "interrupted" if k == 23 else "completed")]
    b, c = paired(rows, ["t"], ["A", "B", "C"], "A")
    assert (b["subject"], b["controller"], c["controller"]) == ("A", "B", "C")
    assert (b["pairs"], b["only_subject_failed"], b["only_controller_failed"],
            b["both_failed"]) == (21, 1, 1, 1)
    kept = [k for k in range(24) if k not in (0, 1, 2)]
    assert b["diff_m"] == pytest.approx(np.mean([0.01 + 0.001 * (-1) ** k for k in kept]),
                                        rel=1e-9)
    assert b["subject_rmse_m"] == pytest.approx(np.mean([0.1 + 0.001 * k for k in kept]))
    assert b["diff_pct"] == pytest.approx(100 * b["diff_m"] / b["subject_rmse_m"])
    assert b["subject_wins"] == 21 and b["verdict"] == BETTER
    assert 0.009 <= b["diff_low_m"] < b["diff_m"] < b["diff_high_m"] <= 0.011
    assert c["pairs"] == 21 and c["only_subject_failed"] == 2       # seeds 1 and 2; 23 left out
    assert c["diff_m"] == pytest.approx(-0.005, rel=1e-9) and c["verdict"] == WORSE
    assert c["subject_wins"] == 0


def test_a_difference_that_changes_sign_is_no_clear_difference_and_few_pairs_no_verdict():
    """d = +-0.01 alternating over 20 seeds: mean 0, the interval holds 0; the same table cut
    to MIN_PAIRS - 1 seeds, however clear, gives no verdict."""
    rows = []
    for k in range(MIN_PAIRS):
        rows += [_row("t", "A", k, 0.5), _row("t", "B", k, 0.5 + 0.01 * (-1) ** k),
                 _row("u", "A", k, 0.5), _row("u", "B", k, 0.6)]
    few = [r for r in rows if r["task"] == "u" and r["replicate"] < MIN_PAIRS - 1]
    (t,) = paired(rows, ["t"], ["A", "B"], "A")
    assert t["diff_low_m"] < 0.0 < t["diff_high_m"] and t["verdict"] == UNCLEAR
    (u,) = paired(few, ["u"], ["A", "B"], "A")
    assert u["pairs"] == MIN_PAIRS - 1 and u["diff_low_m"] > 0 and u["verdict"] == TOO_FEW


def test_no_pair_is_a_row_of_dashes():
    rows = [_row("t", "A", 0, 0.1, "diverged"), _row("t", "B", 0, 0.1)]
    (row,) = paired(rows, ["t"], ["A", "B"], "A")
    assert row["pairs"] == 0 and row["only_subject_failed"] == 1 and row["verdict"] == TOO_FEW
    assert math.isnan(row["diff_m"]) and math.isnan(row["diff_pct"])
    line = paired_markdown([row])[-1]
    assert line == "| B | 0 | - | - | 0/0 | 1 / 0 / 0 | too few pairs |"


def test_paired_compares_the_metric_it_is_given():
    """metric=: the same seed-by-seed comparison on another per-run loss (attitude RMSE),
    while the default stays the position RMSE."""
    rows = []
    for k in range(MIN_PAIRS):
        for name, pos, att in (("A", 0.1, 0.02), ("B", 0.1 + 0.01 * (-1) ** k, 0.01)):
            rows.append({**_row("t", name, k, pos), "rms_attitude_error_rad": att})
    (position,) = paired(rows, ["t"], ["A", "B"], "A")
    (attitude,) = paired(rows, ["t"], ["A", "B"], "A", metric="rms_attitude_error_rad")
    assert position["verdict"] == UNCLEAR
    assert attitude["diff_m"] == pytest.approx(-0.01) and attitude["verdict"] == WORSE
    assert attitude["subject_rmse_m"] == pytest.approx(0.02)


def test_the_terminal_summary_gives_each_tasks_verdicts():
    """quad-vtol benchmark prints, under each task's ranks, the subject's verdict against each
    controller with the difference as a share of the subject's RMSE."""
    from quad_vtol.cli.benchmark import format_scorecard

    rows = []
    for k in range(MIN_PAIRS):
        rows += [_row("t", "A", k, 0.1), _row("t", "B", k, 0.12 + 0.001 * (-1) ** k),
                 _row("t", "C", k, 0.1, "diverged")]
    pairs = paired(rows, ["t"], ["A", "B", "C"], "A")
    card = [{"task": "t", "controller": c, "rank": i + 1, "rmse_mean_m": 0.1,
             "rmse_p95_m": 0.1, "rmse_cvar95_m": 0.1, "failures": 0, "runs": MIN_PAIRS}
            for i, c in enumerate("ABC")]
    text = format_scorecard(card, pairs)
    assert text.splitlines()[-1] == ("        A, seed by seed, against: B better (+20 %), "
                                     "C too few pairs")
