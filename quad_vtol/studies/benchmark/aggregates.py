"""Benchmark statistics: failures per run, and per (task, controller) the mean, p95 and
CVaR_0.95 of the position RMSE, the failure rate with its Wilson interval, and the rank.

Definitions (``docs/benchmark.md`` has them with examples):

- a run *fails* when its status is ``diverged`` or ``error``; its kind (:func:`failure_kind`)
  comes from the reason the plant gave: ``tilt_limit``, ``ground_strike``, ``diverged``
  (non-finite state or command, a MuJoCo warning) or ``error``. ``interrupted`` runs (Ctrl-C)
  are left out of every aggregate.
- RMSE statistics are over the runs that did not fail (a failed run's RMSE stops at its
  failure, so it is not comparable); failures count in the failure rate and the rank.
- p95: ``numpy.quantile(x, 0.95)`` (linear interpolation between order statistics).
- CVaR_a (:func:`cvar`): the mean of the worst (1 - a) of the empirical distribution, each
  run weighing 1/n; where n (1 - a) is not whole, the boundary run counts with its fraction.
- Wilson score interval (:func:`wilson`) at z = 1.96.
- distinct outcomes (:func:`distinct_outcomes`): how many different flights a cell's runs
  flew. Runs whose seeds' draws never act (a vehicle that fails before the first drawn gust)
  fly one flight n times; the Wilson interval then counts n trials where there is one.
- rank (:func:`ranks`): controllers without failures first, by mean RMSE; then those with
  failures, by failure rate, then mean RMSE; equal keys share the best rank (1, 1, 3).
- paired comparison (:func:`paired`): the suite's subject (the paper's controller) against
  each other controller seed by seed. Common random numbers make seed i of a task the same
  draws for both, so in the difference d_i = RMSE_other,i - RMSE_subject,i (over the seeds
  where neither failed and both RMSEs are finite) the spread the two share cancels; its mean
  with its 95 % paired Student t interval (:func:`mean_interval`), how many seeds the
  subject won, and the seeds where only one of the two failed; a verdict (better, worse, no
  clear difference) from at least :data:`MIN_PAIRS` distinct pairs of flights, with its
  paired t test's p (:func:`t_test_p`) and that p adjusted by Holm's procedure (:func:`holm`)
  over all the verdicts on the same metric (:data:`PAIRED_METRICS`: position, attitude RMSE).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from quad_vtol.sim.plant import failure_kind

#: Statuses of runs that failed, and of runs left out of the statistics.
FAILED_STATUSES = ("diverged", "error")
EXCLUDED_STATUSES = ("interrupted",)

#: z of a two-sided 95 % interval.
Z95 = 1.96

#: CVaR level of the scorecard.
CVAR_ALPHA = 0.95

#: The loss the scorecard ranks by (sim.metrics: sqrt(mean |p - p_d|^2), m).
LOSS = "rms_position_error_m"

#: Per-run metrics whose mean over the runs that did not fail is in the scorecard.
MEAN_METRICS = ("max_position_error_m", "rms_attitude_error_rad", "recovery_max_s",
                "saturated_time_s", "effort_Ns", "chattering_Nm_per_s", "dhat_gap_Nm")


def cvar(values: Sequence[float], alpha: float = CVAR_ALPHA) -> float:
    """CVaR_alpha of a loss from n samples: the mean of the worst (1 - alpha) of them.

    With the sorted samples x_(1) >= x_(2) >= ... (worst first) and m = n (1 - alpha) =
    k + f (k whole, 0 <= f < 1): ``(x_(1) + ... + x_(k) + f x_(k+1)) / m``; so for n < 1 /
    (1 - alpha) (20 at alpha = 0.95) it is the worst sample, for n = 32 it is (x_(1) +
    0.6 x_(2)) / 1.6. NaN for no samples.

    Args:
        values: the losses (any unit). alpha: the level in [0, 1).

    Returns:
        CVaR in the loss's unit.
    """
    x = np.sort(np.asarray(values, float))[::-1]
    n = len(x)
    if n == 0:
        return math.nan
    m = n * (1.0 - alpha)
    k = min(n, math.floor(m + 1e-9))   # 1e-9: 20 * 0.05 is 1.0000000000000002
    f = max(0.0, m - k) if k < n else 0.0
    if k == 0:                          # fewer than 1 / (1 - alpha) samples: the worst
        return float(x[0])
    tail = float(np.sum(x[:k])) + (f * float(x[k]) if f > 1e-9 else 0.0)
    return tail / (k + (f if f > 1e-9 else 0.0))


def wilson(failures: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a rate ``failures / n``.

    ``centre = (p + z^2 / 2n) / (1 + z^2 / n)``, ``half = z / (1 + z^2 / n) sqrt(p (1 - p) / n
    + z^2 / 4n^2)``; (NaN, NaN) for n = 0. At p = 0 the low end is 0 exactly and at p = 1
    the high end 1 (centre = half there), which floating point misses by an ulp at many n:
    those ends are set, the others clamped to [0, 1].

    Returns:
        (low, high), fractions in [0, 1].
    """
    if n == 0:
        return math.nan, math.nan
    p = failures / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    low = 0.0 if failures == 0 else max(0.0, centre - half)
    high = 1.0 if failures == n else min(1.0, centre + half)
    return low, high


#: What makes two runs one flight: their status, reason and length and the metrics of the
#: whole trajectory, bit for bit (timings left out: they differ between identical flights).
OUTCOME_KEYS = ("status", "reason", "physics_steps", LOSS, "max_position_error_m",
                "rms_attitude_error_rad", "max_tilt_rad", "final_error_m", "effort_Ns",
                "chattering_Nm_per_s")


def distinct_outcomes(runs: Sequence[Mapping[str, Any]]) -> int:
    """How many different flights ``runs`` flew: distinct tuples of OUTCOME_KEYS, compared
    as their exact text (``repr``: NaN equals NaN, 0.1 and 0.1 + 1e-17 differ)."""
    return len({tuple(repr(run.get(key)) for key in OUTCOME_KEYS) for run in runs})


def _finite(values: Sequence[Any]) -> np.ndarray:
    x = np.array([v for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)],
                 float)
    return x[np.isfinite(x)]


def aggregate(rows: Sequence[Mapping[str, Any]], tasks: Sequence[str],
              controllers: Sequence[str]) -> list[dict[str, Any]]:
    """The scorecard: one row per (task, controller), tasks then controllers in the given
    order, ranked within each task (:func:`ranks`).

    Args:
        rows: runs.csv rows with ``task``, ``controller``, ``status`` and the metrics.
        tasks, controllers: names in scorecard order.

    Returns:
        Rows with task, controller, runs (finished, not interrupted), distinct_outcomes
        (:func:`distinct_outcomes` of those runs), failures,
        failure_rate, failure_low, failure_high (Wilson 95 %; NaN where the runs are one
        flight flown n > 1 times: its outcome is no estimate), each failure kind's count,
        rmse_mean_m, rmse_p95_m, rmse_cvar95_m (over runs that did not fail), the mean of
        each of MEAN_METRICS (``mean_<metric>``), not_recovered (runs that did not fail but
        never came back within 5 cm after some gust), and rank.
    """
    out = []
    for task in tasks:
        block = []
        for controller in controllers:
            runs = [r for r in rows if r["task"] == task and r["controller"] == controller
                    and r["status"] not in EXCLUDED_STATUSES]
            ok = [r for r in runs if r["status"] not in FAILED_STATUSES]
            failures = len(runs) - len(ok)
            distinct = distinct_outcomes(runs)
            # n runs of one flight are one outcome, certain under the draws: no interval
            low, high = (wilson(failures, len(runs)) if distinct > 1 or len(runs) < 2
                         else (math.nan, math.nan))
            loss = _finite([r.get(LOSS) for r in ok])
            row: dict[str, Any] = {
                "task": task, "controller": controller, "runs": len(runs),
                "distinct_outcomes": distinct,
                "failures": failures,
                "failure_rate": failures / len(runs) if runs else math.nan,
                "failure_low": low, "failure_high": high}
            for kind in ("tilt_limit", "ground_strike", "diverged", "error"):
                row[f"failed_{kind}"] = sum(
                    failure_kind(r["status"], str(r.get("reason", ""))) == kind for r in runs)
            row["rmse_mean_m"] = float(np.mean(loss)) if len(loss) else math.nan
            row["rmse_p95_m"] = float(np.quantile(loss, 0.95)) if len(loss) else math.nan
            row["rmse_cvar95_m"] = cvar(loss)
            for metric in MEAN_METRICS:
                values = _finite([r.get(metric) for r in ok])
                row[f"mean_{metric}"] = float(np.mean(values)) if len(values) else math.nan
            row["not_recovered"] = sum(
                1 for r in ok if isinstance(r.get("recovery_max_s"), float)
                and math.isnan(r["recovery_max_s"]))
            block.append(row)
        for row, rank in zip(block, ranks(block), strict=True):
            row["rank"] = rank
        out += block
    return out


def ranks(block: Sequence[Mapping[str, Any]]) -> list[int]:
    """Ranks of the controllers of one task (module docstring): sort key (has failures,
    failure rate if any, mean RMSE with NaN last); equal keys share the smallest rank."""
    def key(row: Mapping[str, Any]) -> tuple[int, float, float]:
        failed = row["failures"] > 0 or row["runs"] == 0
        rate = (row["failure_rate"] if row["runs"] else math.inf) if failed else 0.0
        mean = row["rmse_mean_m"]
        return int(failed), rate, math.inf if math.isnan(mean) else mean

    keys = [key(row) for row in block]
    return [1 + sum(other < mine for other in keys) for mine in keys]


def t_two_sided_probability(t: float, dof: int) -> float:
    """P(-t < T < t) for Student's T with ``dof`` >= 1 degrees of freedom, t >= 0, by the
    finite sums of Abramowitz & Stegun 26.7.3 (odd dof) and 26.7.4 (even dof), with
    theta = arctan(t / sqrt(dof)):

    - odd: (2 / pi) (theta + sin(theta) [cos(theta) + (2/3) cos^3(theta) + ... +
      (2 4 ... (dof-3)) / (1 3 ... (dof-2)) cos^(dof-2)(theta)]) (dof = 1: 2 theta / pi);
    - even: sin(theta) [1 + (1/2) cos^2(theta) + (1 3)/(2 4) cos^4(theta) + ... +
      (1 3 ... (dof-3)) / (2 4 ... (dof-2)) cos^(dof-2)(theta)].
    """
    theta = math.atan(t / math.sqrt(dof))
    sin, cos = math.sin(theta), math.cos(theta)
    if dof % 2:
        term = total = cos if dof > 1 else 0.0
        for k in range(1, (dof - 1) // 2):
            term *= (2 * k) / (2 * k + 1) * cos * cos
            total += term
        return 2.0 / math.pi * (theta + sin * total)
    term = total = 1.0
    for k in range(1, dof // 2):
        term *= (2 * k - 1) / (2 * k) * cos * cos
        total += term
    return sin * total


def t_quantile(level: float, dof: int) -> float:
    """The two-sided ``level`` quantile of Student's t with ``dof`` degrees of freedom: the t
    with P(-t < T < t) = level (:func:`t_two_sided_probability`, which grows with t), by
    bisection to the last bit (1.96... as dof grows; 12.706 at dof = 1, 4.303 at 2 for 95 %)."""
    low, high = 0.0, 1.0
    while t_two_sided_probability(high, dof) < level:
        high *= 2.0
    for _ in range(200):
        mid = 0.5 * (low + high)
        if mid in (low, high):
            break
        if t_two_sided_probability(mid, dof) < level:
            low = mid
        else:
            high = mid
    return high


def mean_interval(values: Sequence[float], level: float = 0.95) -> tuple[float, float]:
    """The Student t interval of the mean of ``values``: mean +- t s / sqrt(n), s the sample
    standard deviation (n - 1 in its denominator), t = :func:`t_quantile` (level, n - 1).
    Exact when the values are normal; for skewed ones it rests on the central limit theorem
    (docs/benchmark.md has its measured coverage). (NaN, NaN) for fewer than two values.

    Returns:
        (low, high), in the values' unit.
    """
    x = np.asarray(values, float)
    n = len(x)
    if n < 2:
        return math.nan, math.nan
    mean = float(np.mean(x))
    half = t_quantile(level, n - 1) * float(np.std(x, ddof=1)) / math.sqrt(n)
    return mean - half, mean + half


def t_test_p(values: Sequence[float]) -> float:
    """The two-sided p of Student's one-sample t test of mean 0 (the paired test of
    :func:`paired`'s differences): t = mean / (s / sqrt(n)), p = 1 - P(-|t| < T < |t|) at
    n - 1 degrees of freedom (:func:`t_two_sided_probability`). p < 1 - level where
    :func:`mean_interval` at that level excludes 0 (the same test; at the boundary, within
    rounding, the two can differ in the last bits). A constant sample: 0 if it is not 0, else
    1; NaN for fewer than two values."""
    x = np.asarray(values, float)
    n = len(x)
    if n < 2:
        return math.nan
    mean, s = float(np.mean(x)), float(np.std(x, ddof=1))
    if s == 0.0:
        return 1.0 if mean == 0.0 else 0.0
    return max(0.0, 1.0 - t_two_sided_probability(abs(mean) / (s / math.sqrt(n)), n - 1))


def sign_test_p(values: Sequence[float]) -> float:
    """The two-sided p of the exact sign test of median 0: of the n values that are not 0, k
    are positive; under the null K ~ Binomial(n, 1/2), and p = min(1, 2 min(P(K <= k),
    P(K >= k))) (Conover, *Practical Nonparametric Statistics*, 3rd ed., 1999, sec. 3.4).
    It asks whether one controller is lower on most seeds, whatever the sizes, so one seed
    far off (a gust both controllers meet worst) cannot carry it, as it can the t test's
    mean; NaN where every value is 0 or there is none."""
    x = np.asarray(values, float)
    k, n = int(np.sum(x > 0.0)), int(np.sum(x != 0.0))
    if n == 0:
        return math.nan

    def tail(j: int) -> float:           # P(K <= j), exact: sum of C(n, i) / 2^n
        return math.fsum(math.comb(n, i) for i in range(j + 1)) / 2.0 ** n
    return min(1.0, 2.0 * min(tail(k), tail(n - k)))


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p values (Holm 1979, "A simple sequentially rejective
    multiple test procedure", Scand. J. Statist. 6: 65-70), for the family of the finite
    ones: with p_(1) <= ... <= p_(m), the adjusted p_(i) = max over j <= i of
    min(1, (m - j + 1) p_(j)). Rejecting where the adjusted p is under alpha keeps the chance
    of any false rejection in the family at most alpha, whatever the tests' dependence. NaN
    entries (no test) stay NaN and do not count in m. In the given order."""
    tested = sorted((p, i) for i, p in enumerate(p_values) if not math.isnan(p))
    m = len(tested)
    out = [math.nan] * len(p_values)
    running = 0.0
    for j, (p, i) in enumerate(tested):
        running = max(running, min(1.0, (m - j) * p))
        out[i] = running
    return out


#: The per-run losses a benchmark compares seed by seed (:func:`paired`), each its own family
#: of verdicts for Holm's adjustment: metric -> (what it is, its unit).
PAIRED_METRICS = {LOSS: ("position RMSE", "m"), "rms_attitude_error_rad": ("attitude RMSE", "rad")}


#: The verdicts of :func:`paired`, from the subject's side.
BETTER, WORSE, UNCLEAR, TOO_FEW = "better", "worse", "no clear difference", "too few pairs"
NO_PAIRS = "no pairs"     # no seed where both flew to the end: the failure counts say why

#: Fewest distinct pairs of flights for a verdict. The t interval is exact for normal
#: differences at any n; skewed ones it under-covers the less the more pairs there are
#: (measured, docs/benchmark.md: exponential differences 88 % at n = 5, 92 % at 20), and
#: twenty seeds that fly one flight are one pair, not twenty.
MIN_PAIRS = 20


def paired(rows: Sequence[Mapping[str, Any]], tasks: Sequence[str],
           controllers: Sequence[str], subject: str, metric: str = LOSS
           ) -> list[dict[str, Any]]:
    """``subject`` against each other controller, seed by seed (module docstring): one row
    per (task, other controller), in the given order.

    Args:
        rows: runs.csv rows with task, controller, replicate (the seed's index, the same
            draws for every controller), status and ``metric``.
        tasks, controllers: names in scorecard order. subject: one of ``controllers``.
        metric: the per-run loss compared (default LOSS, the position RMSE; any runs.csv
            metric where lower is better, e.g. the attitude RMSE: :data:`PAIRED_METRICS`).

    Returns:
        Rows with task, subject, controller, metric, pairs (seeds where both flew to the end
        with a finite ``metric``), distinct_pairs (of those, the different pairs of flights:
        :data:`OUTCOME_KEYS`, as :func:`distinct_outcomes`), subject_mean and
        controller_mean (their mean ``metric`` over the pairs, in its unit), diff (mean of
        RMSE_controller - RMSE_subject: positive where the subject tracks better), diff_low
        and diff_high (its 95 % t interval, :func:`mean_interval`), diff_pct (diff over the
        subject's mean, %), subject_wins (seeds where the subject's RMSE is lower), both_failed,
        only_subject_failed, only_controller_failed (seeds), and verdict: 'better' or 'worse'
        (the subject's, where the interval excludes 0), 'no clear difference', 'too few
        pairs' (under :data:`MIN_PAIRS` distinct pairs) or 'no pairs' (no seed where both flew
        to the end: the failure counts say who failed); p_value, the paired t test's two-sided
        p (:func:`t_test_p`: under 0.05 where the verdict is 'better' or 'worse'), and
        p_holm, Holm's adjustment of it over every row of the result with a verdict
        (:func:`holm`: the verdicts whose p_holm is under 0.05 hold with a chance of at most
        5 % that any of them is there by chance); sign_p and sign_p_holm, the same for the
        sign test (:func:`sign_test_p`: is the subject lower on most seeds, whatever by how
        much), which one seed far off cannot carry; all NaN where there is no verdict.
    """
    def outcome(run: Mapping[str, Any]) -> tuple[str, ...]:
        return tuple(repr(run.get(key)) for key in OUTCOME_KEYS)

    def by_seed(task: str, controller: str) -> dict[Any, Mapping[str, Any]]:
        return {r["replicate"]: r for r in rows if r["task"] == task
                and r["controller"] == controller and r["status"] not in EXCLUDED_STATUSES}

    out = []
    for task in tasks:
        mine = by_seed(task, subject)
        for controller in controllers:
            if controller == subject:
                continue
            theirs = by_seed(task, controller)
            counts = {"both_failed": 0, "only_subject_failed": 0, "only_controller_failed": 0}
            ours, others, flights = [], [], set()
            for seed in sorted(set(mine) & set(theirs), key=str):
                a, b = mine[seed], theirs[seed]
                a_failed, b_failed = (a["status"] in FAILED_STATUSES,
                                      b["status"] in FAILED_STATUSES)
                if a_failed or b_failed:
                    key = ("both_failed" if a_failed and b_failed else
                           "only_subject_failed" if a_failed else "only_controller_failed")
                    counts[key] += 1
                    continue
                loss_a, loss_b = _finite([a.get(metric)]), _finite([b.get(metric)])
                if not (len(loss_a) and len(loss_b)):     # no loss to compare, as aggregate
                    continue
                ours.append(float(loss_a[0]))
                others.append(float(loss_b[0]))
                flights.add((outcome(a), outcome(b)))
            mine_x, theirs_x = np.array(ours), np.array(others)
            d = theirs_x - mine_x
            low, high = mean_interval(d)
            mean_subject = float(np.mean(mine_x)) if len(d) else math.nan
            diff = float(np.mean(d)) if len(d) else math.nan
            verdict = (NO_PAIRS if not len(d) else TOO_FEW if len(flights) < MIN_PAIRS else
                       BETTER if low > 0.0 else WORSE if high < 0.0 else UNCLEAR)
            out.append({
                "task": task, "subject": subject, "controller": controller, "metric": metric,
                "pairs": len(d), "distinct_pairs": len(flights), "subject_mean": mean_subject,
                "controller_mean": float(np.mean(theirs_x)) if len(d) else math.nan,
                "diff": diff, "diff_low": low, "diff_high": high,
                "diff_pct": 100.0 * diff / mean_subject if len(d) and mean_subject else math.nan,
                "subject_wins": int(np.sum(d > 0.0)), **counts, "verdict": verdict,
                "p_value": t_test_p(d) if verdict in (BETTER, WORSE, UNCLEAR) else math.nan,
                "p_holm": math.nan,                                   # set below
                "sign_p": sign_test_p(d) if verdict in (BETTER, WORSE, UNCLEAR) else math.nan,
                "sign_p_holm": math.nan})
    for tested, adjusted in (("p_value", "p_holm"), ("sign_p", "sign_p_holm")):
        for row, value in zip(out, holm([row[tested] for row in out]), strict=True):
            row[adjusted] = value
    return out
