"""Run metrics, computed from a :class:`~quad_vtol.sim.table.Trajectory` after the run.

Names carry their unit. Tracking errors are position - reference (world frame); attitude
errors are the Euler angles minus the filtered desired angles the inner loop tracks.
"""

from __future__ import annotations

import math

import numpy as np

from quad_vtol.control.intsm import wrap_angle
from quad_vtol.sim.table import Trajectory
from quad_vtol.vehicle.kinematics import tilt

#: The rotor forces applied, /quad/control.
APPLIED = ("f1_applied", "f2_applied", "f3_applied", "f4_applied")


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x))) if len(x) else 0.0


def _max_abs(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if len(x) else 0.0


def compute_metrics(traj: Trajectory, control_period: float) -> dict[str, float]:
    """Per-axis max and RMS tracking error, final error, attitude error, tilt, saturation,
    control effort and a chattering index."""
    n = traj.n
    out: dict[str, float] = {"samples": float(n)}
    if n == 0:
        return out
    pos = traj.columns("state", "x", "y", "z")
    ref = traj.columns("reference", "x", "y", "z")
    err = pos - ref
    for i, axis in enumerate("xyz"):
        out[f"max_e{axis}_m"] = _max_abs(err[:, i])
        out[f"rms_e{axis}_m"] = _rms(err[:, i])
    out["max_lateral_m"] = float(np.max(np.hypot(err[:, 0], err[:, 1])))
    distance = np.linalg.norm(err, axis=1)
    out["rms_position_error_m"] = _rms(distance)            # 3D: sqrt(mean |p - p_d|^2)
    out["max_position_error_m"] = float(np.max(distance))
    out.update(gust_recovery(traj.time, distance, traj.columns("disturbance", "fx", "fy", "fz")))
    out["final_error_m"] = float(np.linalg.norm(err[-1]))
    euler = traj.columns("state", "phi", "theta", "psi")
    att_d = traj.columns("control", "phi_d", "theta_d", "psi_d")
    att_err = wrap_angle(euler - att_d)
    for i, axis in enumerate(("phi", "theta", "psi")):
        out[f"rms_e{axis}_rad"] = _rms(att_err[:, i])
        out[f"max_e{axis}_rad"] = _max_abs(att_err[:, i])
    out["rms_attitude_error_rad"] = float(np.sqrt(np.mean(np.sum(att_err**2, axis=1))))
    # tilt = arccos(c phi c theta) falls as c phi c theta grows: the largest is at its least
    worst = int(np.argmin(np.cos(euler[:, 0]) * np.cos(euler[:, 1])))
    out["max_tilt_rad"] = float(tilt(float(euler[worst, 0]), float(euler[worst, 1])))
    out["saturation_fraction"] = float(np.mean(traj.saturated[:n]))
    out["saturated_time_s"] = float(np.sum(traj.saturated[:n]) * control_period)
    applied = traj.columns("control", *APPLIED)
    out["effort_Ns"] = float(np.sum(np.abs(applied)) * control_period)
    torque = traj.columns("control", "tau_phi", "tau_theta", "tau_psi")
    if n > 1:
        rate = np.diff(torque, axis=0) / control_period
        out["chattering_Nm_per_s"] = float(np.sqrt(np.mean(np.sum(rate**2, axis=1))))
    out.update(estimator_convergence(traj, control_period))
    return out


#: Position error within which a vehicle has recovered from a gust, m.
RECOVERY_RADIUS_M = 0.05
#: A disturbance force of at most this norm is no gust, N.
GUST_FORCE_TOL_N = 1e-9


def gust_windows(force: np.ndarray, tol: float = GUST_FORCE_TOL_N) -> list[tuple[int, int]]:
    """The gusts in a recorded disturbance force: maximal runs of rows with ``|f| > tol``.

    Args:
        force: (n, 3) world disturbance force per row, N.
        tol: largest norm that is no gust, N.

    Returns:
        (first row, first row after) of each gust, in time order; a gust still on at the
        last row is left out (it has not ended).
    """
    active = np.linalg.norm(force, axis=1) > tol
    edges = np.flatnonzero(np.diff(np.concatenate([[0], active.astype(np.int8), [0]])))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)
            if b < len(active)]


def gust_recovery(t: np.ndarray, distance: np.ndarray, force: np.ndarray,
                  radius: float = RECOVERY_RADIUS_M) -> dict[str, float]:
    """Time to recover after each gust: from the gust's end t_e (its first row without force)
    to the first time after which the position error stays below ``radius`` until the next
    gust starts (or the run ends); NaN for a gust never recovered from in that span.

    Args:
        t: (n,) row times, s. distance: (n,) position error |p - p_d|, m.
        force: (n, 3) world disturbance force, N (:func:`gust_windows`).
        radius: the recovery radius, m.

    Returns:
        ``gusts`` (ended gusts), ``recovery_max_s`` and ``recovery_mean_s`` over them (NaN
        when any was never recovered from); empty when no gust ended.
    """
    windows = gust_windows(force)
    times = []
    for j, (_, end) in enumerate(windows):
        stop = windows[j + 1][0] if j + 1 < len(windows) else len(t)
        outside = np.flatnonzero(distance[end:stop] >= radius)
        first = end if len(outside) == 0 else end + int(outside[-1]) + 1
        times.append(float(t[first] - t[end]) if first < stop else math.nan)
    if not times:
        return {}
    return {"gusts": float(len(times)), "recovery_max_s": float(np.max(times)),
            "recovery_mean_s": float(np.mean(times))}   # NaN if any is NaN


def estimator_convergence(traj: Trajectory, control_period: float,
                          window_s: float = 1.0) -> dict[str, float]:
    """D-hat (eq. 32) against the true torque disturbance over the last ``window_s``:
    the mean of each per axis (N m) and the largest gap |mean D-hat - mean d|."""
    n = traj.n
    k = max(1, min(n, round(window_s / control_period)))
    if not traj.has("internals", "dhat_phi"):
        return {}                       # a controller without a disturbance estimate
    d_hat = traj.columns("internals", "dhat_phi", "dhat_theta", "dhat_psi")[n - k:].mean(axis=0)
    d_true = traj.columns("disturbance", "tx", "ty", "tz")[n - k:].mean(axis=0)
    out = {f"dhat_final_{a}_Nm": float(v) for a, v in zip(("phi", "theta", "psi"), d_hat,
                                                          strict=True)}
    out["disturbance_mean_final_Nm"] = float(np.mean(d_true))
    out["dhat_gap_Nm"] = float(np.max(np.abs(d_hat - d_true)))
    return out
