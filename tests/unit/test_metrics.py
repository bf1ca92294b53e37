"""compute_metrics on run tables built by hand: each metric against its closed form.

The tables are filled through the column layout of ``quad_vtol.sim.table.BLOCKS`` (block by
block, in row order), not through the Trajectory's own readers, so a reader and a metric
that agreed on a wrong column would still be caught.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from quad_vtol.log.fields import STATE_FIELDS
from quad_vtol.sim.metrics import compute_metrics
from quad_vtol.sim.table import BLOCKS, Trajectory, period_values, row_width

H = 0.001                     # control period, s


INTERNALS = ("s_phi", "s_theta", "s_psi", "dhat_phi", "dhat_theta", "dhat_psi")


def column_index(block, name):
    """Position of a named column in a row: the widths of the blocks before it, then the
    field's place in its block (the controller's internals come after the fixed blocks)."""
    start = 0
    for key, names in {**BLOCKS, "internals": INTERNALS}.items():
        if key == block:
            return start + names.index(name)
        start += len(names)
    raise KeyError(block)


def table(n, **columns):
    """A Trajectory of n recorded rows, zero but for ``columns``: {'block__name': values}
    (values broadcast over the rows); the state's t column is k H."""
    traj = Trajectory(n, internals=INTERNALS)
    traj.n = n
    traj.table[:, column_index("state", "t")] = np.arange(n) * H
    for key, values in columns.items():
        block, name = key.split("__")
        traj.table[:, column_index(block, name)] = values
    return traj


def test_tracking_error_of_a_sinusoid_has_rms_amplitude_over_root_two():
    """e_x = A sin(2 pi t / P) over whole periods P sampled 4k times each: max |e| = A (the
    peaks are samples), RMS = A / sqrt(2); a constant e_y = c has max = RMS = c; the error
    is position minus reference (a reference offset cancels)."""
    n, per_period, amp, c = 2000, 400, 0.3, -0.05
    k = np.arange(n)
    ref_x = 2.0 + 0.001 * k                    # a moving reference, followed exactly ...
    err = amp * np.sin(2.0 * np.pi * k / per_period)
    traj = table(n, state__x=ref_x + err, reference__x=ref_x,
                 state__y=1.0 + c, reference__y=1.0, state__z=0.7, reference__z=0.7)
    m = compute_metrics(traj, H)
    assert m["samples"] == n
    assert m["max_ex_m"] == pytest.approx(amp, rel=1e-12)
    assert m["rms_ex_m"] == pytest.approx(amp / math.sqrt(2.0), rel=1e-9)
    assert m["max_ey_m"] == pytest.approx(abs(c), rel=1e-12)
    assert m["rms_ey_m"] == pytest.approx(abs(c), rel=1e-12)
    assert m["max_ez_m"] == 0.0 and m["rms_ez_m"] == 0.0
    # lateral error hypot(e_x, e_y) is largest where |e_x| = A
    assert m["max_lateral_m"] == pytest.approx(math.hypot(amp, c), rel=1e-12)


def test_final_error_is_the_distance_at_the_last_row():
    """final_error_m = |p - p_d| at the last period only: (3, 4, 12) -> 13 m, whatever the
    rows before."""
    n = 50
    x = np.zeros(n)
    y = np.full(n, 100.0)                     # large earlier errors must not enter
    z = np.zeros(n)
    x[-1], y[-1], z[-1] = 3.0, 4.0, 12.0
    m = compute_metrics(table(n, state__x=x, state__y=y, state__z=z), H)
    assert m["final_error_m"] == pytest.approx(13.0, rel=1e-15)


def test_attitude_error_wraps_across_pi():
    """phi = pi - 0.01 against phi_d = -pi + 0.01 is 0.02 rad apart (not 2 pi - 0.02);
    theta 0.03 rad off, psi on target: the total RMS is sqrt(0.02^2 + 0.03^2)."""
    n = 10
    traj = table(n, state__phi=math.pi - 0.01, control__phi_d=-math.pi + 0.01,
                 state__theta=0.13, control__theta_d=0.10, state__psi=-2.0, control__psi_d=-2.0)
    m = compute_metrics(traj, H)
    assert m["max_ephi_rad"] == pytest.approx(0.02, abs=1e-12)
    assert m["rms_ephi_rad"] == pytest.approx(0.02, abs=1e-12)
    assert m["max_etheta_rad"] == pytest.approx(0.03, abs=1e-12)
    assert m["max_epsi_rad"] == 0.0
    assert m["rms_attitude_error_rad"] == pytest.approx(math.hypot(0.02, 0.03), abs=1e-12)


def test_max_tilt_is_the_angle_of_body_z_from_world_z():
    """tilt = arccos(cos phi cos theta): a row with phi = 0.4, theta = 0.35 tilts more than
    one with phi = 0.5 alone (0.5 rad) and one with theta = 0.45 (0.461 rad), though each
    of its angles is smaller (a worst row found from one angle alone is another row); yaw
    does not tilt."""
    phi = np.array([0.0, 0.5, 0.4, -0.1, 0.0])
    theta = np.array([0.0, 0.0, -0.35, 0.45, 0.0])
    psi = np.array([3.0, -3.0, 1.0, 2.0, 3.1])
    m = compute_metrics(table(5, state__phi=phi, state__theta=theta, state__psi=psi), H)
    expected = math.acos(math.cos(0.4) * math.cos(0.35))
    assert expected > 0.5
    assert m["max_tilt_rad"] == pytest.approx(expected, rel=1e-12)


def test_saturation_fraction_and_time():
    """37 saturated periods of 200: fraction 0.185, time 37 h."""
    n = 200
    saturated = np.zeros(n)
    saturated[np.random.default_rng(1).choice(n, 37, replace=False)] = 1.0
    m = compute_metrics(table(n, saturated__saturated=saturated), H)
    assert m["saturation_fraction"] == pytest.approx(37 / 200, rel=1e-15)
    assert m["saturated_time_s"] == pytest.approx(37 * H, rel=1e-12)


def test_effort_is_the_impulse_of_the_applied_rotor_forces():
    """effort = sum over periods and rotors of |f_applied| h: constant (1, -2, 3, -4.5) N
    for n periods is 10.5 n h N s; the commanded forces do not enter."""
    n = 300
    traj = table(n, control__f1_applied=1.0, control__f2_applied=-2.0,
                 control__f3_applied=3.0, control__f4_applied=-4.5,
                 control__f1=50.0, control__f2=50.0, control__f3=50.0, control__f4=50.0)
    m = compute_metrics(traj, H)
    assert m["effort_Ns"] == pytest.approx(10.5 * n * H, rel=1e-12)


def test_chattering_of_a_torque_ramp_is_its_slope():
    """tau_phi = a t: the finite-difference rate is a at every period, so its RMS is a."""
    n, slope = 500, 0.7
    m = compute_metrics(table(n, control__tau_phi=slope * np.arange(n) * H), H)
    assert m["chattering_Nm_per_s"] == pytest.approx(slope, rel=1e-9)


def test_chattering_of_a_square_wave_and_a_ramp_adds_in_quadrature():
    """tau_theta = +-b alternating each period jumps 2 b per period (rate 2 b / h); with a
    ramp of slope a on tau_psi the RMS of the rate vector is sqrt(a^2 + (2 b / h)^2)."""
    n, b, slope = 400, 0.05, 3.0
    k = np.arange(n)
    traj = table(n, control__tau_theta=b * (-1.0) ** k, control__tau_psi=slope * k * H)
    m = compute_metrics(traj, H)
    assert m["chattering_Nm_per_s"] == pytest.approx(math.hypot(slope, 2 * b / H), rel=1e-9)


def test_chattering_of_one_torque_step_is_spread_over_every_difference():
    """tau_phi steps by b once, between rows 0 and 1, then holds: of the n - 1 differences
    only the first is b / h, so the RMS rate is (b / h) / sqrt(n - 1); with two rows (one
    difference) it is b / h itself."""
    n, b = 101, 0.02
    step = np.where(np.arange(n) >= 1, b, 0.0)
    m = compute_metrics(table(n, control__tau_phi=step), H)
    assert m["chattering_Nm_per_s"] == pytest.approx(b / H / math.sqrt(n - 1), rel=1e-12)
    two = compute_metrics(table(2, control__tau_psi=np.array([0.0, -b])), H)
    assert two["chattering_Nm_per_s"] == pytest.approx(b / H, rel=1e-12)


def test_estimator_gap_is_a_magnitude_and_a_short_run_averages_all_its_rows():
    """dhat_gap = max |mean D-hat - mean d| per axis: D-hat_theta = 0.01 N m under a true
    d_y = 0.03 N m is a gap of 0.02 (not -0.02, nor the 0 of the other axes). A run shorter
    than the 1 s window averages every row: D-hat_phi = (4, 0, 0, 0) has mean 1."""
    n = 4
    traj = table(n, internals__dhat_theta=0.01, disturbance__ty=0.03,
                 internals__dhat_phi=np.array([4.0, 0.0, 0.0, 0.0]), disturbance__tx=1.0)
    m = compute_metrics(traj, H)
    assert m["dhat_final_phi_Nm"] == pytest.approx(1.0, rel=1e-15)
    assert m["dhat_final_theta_Nm"] == pytest.approx(0.01, rel=1e-15)
    assert m["dhat_gap_Nm"] == pytest.approx(0.02, rel=1e-12)


def test_estimator_gap_over_the_last_second():
    """Over the last 1 s (1000 periods of 1 ms) D-hat_phi = 0.03 N m against a true
    d_x = 0.02 + 0.05 sin(2 pi t) (mean 0.02 over whole periods): gap 0.01 N m. Earlier
    rows (D-hat = 100, d_x = 5 N m) lie outside the window and must not enter, for either."""
    n, window = 3000, 1000
    k = np.arange(n)
    dhat_phi = np.where(k >= n - window, 0.03, 100.0)
    dhat_psi = np.where(k >= n - window, -0.004, 100.0)
    tx = np.where(k >= n - window, 0.02 + 0.05 * np.sin(2.0 * np.pi * k * H), 5.0)
    traj = table(n, internals__dhat_phi=dhat_phi, internals__dhat_psi=dhat_psi,
                 disturbance__tx=tx)
    m = compute_metrics(traj, H)
    assert m["dhat_final_phi_Nm"] == pytest.approx(0.03, rel=1e-12)
    assert m["dhat_final_theta_Nm"] == 0.0
    assert m["dhat_final_psi_Nm"] == pytest.approx(-0.004, rel=1e-12)
    assert m["disturbance_mean_final_Nm"] == pytest.approx(0.02 / 3, rel=1e-9)
    assert m["dhat_gap_Nm"] == pytest.approx(0.01, rel=1e-9)


def test_empty_run_has_only_its_sample_count():
    """n = 0: no error, tilt or effort is invented; one row: no rate, so no chattering."""
    assert compute_metrics(Trajectory(10), H) == {"samples": 0.0}
    one = compute_metrics(table(1, state__x=0.5), H)
    assert one["samples"] == 1.0 and one["final_error_m"] == 0.5
    assert "chattering_Nm_per_s" not in one


# ----------------------------------------------------------------------------- the run table
def test_readers_see_only_the_recorded_rows():
    """A table of capacity 5 with n = 3 rows recorded: column, columns and block return the
    3 recorded rows (the module docstring's (n,) and (n, width)), never the unwritten ones."""
    traj = table(5, state__z=7.0)
    traj.n = 3
    assert traj.column("state", "z").shape == (3,)
    assert traj.columns("state", "x", "y", "z").shape == (3, 3)
    assert traj.columns("state", "z", "x").shape == (3, 2)      # not adjacent: a copy
    assert traj.block("reference").shape == (3, len(BLOCKS["reference"]))
    assert traj.block("internals").shape == (3, len(INTERNALS))
    assert traj.time.shape == traj.saturated.shape == (3,)


def test_a_table_of_another_width_is_refused():
    """Trajectory wraps only a (rows, row_width) array: one column too many or too few is a
    ValueError naming the width, as is a 1-D array."""
    width = row_width(INTERNALS)
    assert width == sum(len(names) for names in BLOCKS.values()) + len(INTERNALS)
    Trajectory(0, table=np.zeros((4, width)), internals=INTERNALS)
    for bad in (np.zeros((4, width + 1)), np.zeros((4, width - 1)), np.zeros(width)):
        with pytest.raises(ValueError, match=f"{width} columns"):
            Trajectory(0, table=bad, internals=INTERNALS)


def test_the_measured_block_exists_only_when_measured():
    """Without [sensors] a run has no measured columns (has() is False, the block is empty);
    with it the block is STATE_FIELDS, after the internals."""
    plain, seen = Trajectory(2, internals=INTERNALS), Trajectory(2, internals=INTERNALS,
                                                               measured=True)
    plain.n = seen.n = 2
    assert not plain.has("measured", "x") and plain.block("measured").shape == (2, 0)
    assert seen.has("measured", "x")
    assert seen.block("measured").shape == (2, len(STATE_FIELDS))
    assert not plain.has("internals", "nope") and plain.has("internals", "dhat_psi")


def test_period_values_put_nan_for_a_missing_internal_and_the_flag_as_zero_or_one():
    """period_values: an internal the controller did not give is NaN (documented), the given
    one its value; the saturated column is 1.0 where the mixer saturated and 0.0 where not;
    the measured block is t then the sensors' position, velocity, Euler angles, body rates."""
    from types import SimpleNamespace

    from quad_vtol.control.signals import ReferenceSample

    ref = ReferenceSample((1.0, 2.0, 3.0), (0.1, 0.2, 0.3), (0.0, 0.0, -0.5), 0.25)
    seen = SimpleNamespace(observation=SimpleNamespace(position=(11.0, 12.0, 13.0),
                                                       velocity=(14.0, 15.0, 16.0),
                                                       euler=(17.0, 18.0, 19.0)),
                           body_rate=(20.0, 21.0, 22.0))
    traj = Trajectory(2, internals=INTERNALS, measured=True)
    for k, flag in enumerate((False, True)):
        traj.table[k] = period_values(
            0.5 * k, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (1.0, 0.0, 0.0, 0.0), ref,
            (14.7, 0.0, 0.0, 0.0), (0.0,) * 3, (3.0,) * 4, (3.0,) * 4, flag, (0.0,) * 9,
            {"dhat_phi": 0.125}, INTERNALS, seen)
    traj.n = 2
    assert list(traj.saturated) == [0.0, 1.0]
    assert list(traj.column("internals", "dhat_phi")) == [0.125, 0.125]
    assert np.isnan(traj.column("internals", "s_phi")).all()
    assert traj.column("reference", "psi")[0] == 0.25
    np.testing.assert_array_equal(traj.block("measured")[1], [0.5, *range(11, 23)])
