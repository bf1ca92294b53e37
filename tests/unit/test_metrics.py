"""compute_metrics on run tables built by hand: each metric against its closed form.

The tables are filled through the column layout of ``quad_vtol.sim.table.BLOCKS`` (block by
block, in row order), not through the Trajectory's own readers, so a reader and a metric
that agreed on a wrong column would still be caught.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from quad_vtol.sim.metrics import compute_metrics
from quad_vtol.sim.table import BLOCKS, Trajectory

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
