"""The benchmark's per-run metrics in quad_vtol.sim.metrics against closed forms: 3D position
RMSE and max, gust windows from the gust signal (scheduled force, air velocity), time to
recover within 5 cm."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quad_vtol.sim.metrics import compute_metrics, gust_recovery, gust_windows

from .test_metrics import H, table


def test_position_rmse_is_the_root_mean_square_of_the_3d_distance():
    """e = (3c, 4c, 0) on the first half, 0 after: |e| = 5c there, so RMSE = 5c / sqrt(2),
    max = 5c (per-axis RMS would give 3c / sqrt(2) and 4c / sqrt(2))."""
    n, c = 1000, 0.01
    half = (np.arange(n) < n // 2).astype(float)
    m = compute_metrics(table(n, state__x=3 * c * half, state__y=4 * c * half), H)
    assert m["rms_position_error_m"] == pytest.approx(5 * c / math.sqrt(2), rel=1e-12)
    assert m["max_position_error_m"] == pytest.approx(5 * c, rel=1e-12)


def test_gust_windows_are_the_runs_of_nonzero_force_that_ended():
    f = np.zeros((20, 3))
    f[2:5, 0] = 1.0            # rows 2, 3, 4
    f[8:9, 1] = -0.5           # row 8
    f[15:, 2] = 2.0            # still on at the end: not ended, left out
    assert gust_windows(f) == [(2, 5), (8, 9)]
    assert gust_windows(f, ended=False) == [(2, 5), (8, 9), (15, 20)]
    assert gust_windows(np.zeros((5, 3))) == []
    f = np.zeros((4, 3))
    f[0] = 1.0                 # from the first row
    assert gust_windows(f) == [(0, 1)]


def test_a_gust_is_a_norm_strictly_above_the_tolerance():
    """gust_windows counts the rows whose norm exceeds tol: with tol = 1, a row of norm 1.5
    (0.9, 1.2, 0) is a gust, one of norm exactly 1 (0.6, 0.8, 0) or 0.5 is not."""
    f = np.zeros((10, 3))
    f[2] = (0.9, 1.2, 0.0)
    f[5] = (0.6, 0.8, 0.0)
    f[7] = (0.0, 0.0, 0.5)
    assert np.linalg.norm(f[5]) == 1.0
    assert gust_windows(f, tol=1.0) == [(2, 3)]
    assert gust_windows(f) == [(2, 3), (5, 6), (7, 8)]


def test_an_error_of_exactly_the_radius_is_not_yet_recovered():
    """Recovered means the error stays below the radius: an error equal to it (0.25 m, radius
    0.25 m) at row 22 is still outside, so after a gust on rows [10, 20) (0.1 s rows) the
    vehicle recovers at row 23, 0.3 s after the gust's end."""
    n = 40
    t = np.arange(n) * 0.1
    f = np.zeros((n, 3))
    f[10:20, 0] = 1.0
    d = np.full(n, 0.01)
    d[22] = 0.25
    out = gust_recovery(t, d, f, radius=0.25)
    assert out["recovery_max_s"] == pytest.approx(0.3, abs=1e-12)


def test_recovery_is_the_last_exit_from_the_radius_before_the_next_gust():
    """Gust 1 on rows [10, 20) (t 1.0-2.0 s at 0.1 s); error 0.2 m until row 25, 0.01 m after
    but for one excursion at row 30 -> recovered at row 31: 1.1 s after t_e = 2.0 s. Gust 2
    on [50, 60); error below 5 cm from row 60 on: 0 s. Max 1.1, mean 0.55."""
    n = 100
    t = np.arange(n) * 0.1
    f = np.zeros((n, 3))
    f[10:20, 0] = 1.0
    f[50:60, 0] = 1.0
    d = np.full(n, 0.01)
    d[10:25] = 0.2
    d[30] = 0.06
    d[50:60] = 0.3
    out = gust_recovery(t, d, f)
    assert out["gusts"] == 2
    assert out["recovery_max_s"] == pytest.approx(1.1, abs=1e-12)
    assert out["recovery_mean_s"] == pytest.approx(0.55, abs=1e-12)



def test_three_gusts_each_span_ends_at_the_next_gusts_start():
    """Three ended gusts on rows [10, 20), [40, 50), [70, 80) (0.1 s rows). The error is
    0.2 m on [20, 25) (gust 1 recovered 0.5 s after its end at t = 2.0 s), on [50, 53)
    (gust 2: 0.3 s) and never after gust 3 (0 s). Each gust's span runs from its end to the
    next gust's start, so all three recover: max 0.5 s, mean 0.8 / 3 s."""
    n = 100
    t = np.arange(n) * 0.1
    f = np.zeros((n, 3))
    for a in (10, 40, 70):
        f[a:a + 10, 0] = 1.0
    d = np.full(n, 0.01)
    d[20:25] = 0.2
    d[50:53] = 0.2
    out = gust_recovery(t, d, f)
    assert out["gusts"] == 3
    assert out["recovery_max_s"] == pytest.approx(0.5, abs=1e-12)
    assert out["recovery_mean_s"] == pytest.approx(0.8 / 3, abs=1e-12)


def test_the_recovery_radius_is_five_centimetres():
    """Recovered = back within 5 cm (the scorecard's definition): a gust on rows [10, 20)
    (0.1 s rows), then errors of 4.9 cm (inside) on [20, 25) and 5.1 cm (outside) at row 25:
    recovered at row 26, 0.6 s after the gust's end."""
    n = 60
    t = np.arange(n) * 0.1
    f = np.zeros((n, 3))
    f[10:20, 0] = 1.0
    d = np.full(n, 0.01)
    d[20:25] = 0.049
    d[25] = 0.051
    assert gust_recovery(t, d, f)["recovery_max_s"] == pytest.approx(0.6, abs=1e-12)

def test_a_gust_still_on_at_the_end_bounds_the_span_of_the_one_before():
    """Gust A on rows [100, 200) (0.01 s rows) ends; gust B from row 600 is still on at the
    end. The error is 0.08 m over rows [200, 250) and again from row 650 (B's doing): A
    recovered at row 250, 0.5 s after its end, and only A is reported (B has not ended).
    Before, A's span ran to the end of the run, through B, and A was never recovered from."""
    n = 1000
    t = np.arange(n) * 0.01
    f = np.zeros((n, 3))
    f[100:200, 0] = 1.0
    f[600:, 0] = 1.0
    d = np.full(n, 0.01)
    d[200:250] = 0.08
    d[650:] = 0.08
    assert gust_recovery(t, d, f) == pytest.approx(
        {"gusts": 1, "recovery_max_s": 0.5, "recovery_mean_s": 0.5}, abs=1e-12)


def test_recovery_never_reached_is_nan_and_no_gust_gives_nothing():
    n = 50
    t = np.arange(n) * 0.1
    f = np.zeros((n, 3))
    f[10:20, 0] = 1.0
    f[30:35, 0] = 1.0
    d = np.full(n, 0.01)
    d[10:31] = 0.2             # still outside when gust 2 starts at row 30: gust 1 never
    out = gust_recovery(t, d, f)
    assert math.isnan(out["recovery_max_s"]) and math.isnan(out["recovery_mean_s"])
    d[:] = 0.01
    d[40:] = 1.0               # outside from row 40 to the end: gust 2 never
    assert math.isnan(gust_recovery(t, d, f)["recovery_max_s"])
    d[:] = 0.01
    assert gust_recovery(t, d, f) == {"gusts": 2, "recovery_max_s": 0.0, "recovery_mean_s": 0.0}
    assert gust_recovery(t, d, np.zeros((n, 3))) == {}


def test_compute_metrics_reports_recovery_from_the_recorded_force():
    """A 1 N gust on rows [100, 200); x error 0.1 m until row 300, then 0: recovered 0.1 s
    (100 rows at H) after the gust ends."""
    n = 500
    force = np.zeros(n)
    force[100:200] = 1.0
    ex = np.where(np.arange(n) < 300, 0.1, 0.0)
    m = compute_metrics(table(n, disturbance__fx=force, state__x=ex), H)
    assert m["gusts"] == 1
    assert m["recovery_max_s"] == pytest.approx(100 * H, rel=1e-9)
