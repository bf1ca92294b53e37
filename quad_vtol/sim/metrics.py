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


def compute_metrics(traj: Trajectory, control_period: float,
                    scheduled_force: np.ndarray | None = None, *,
                    air_acts: bool = False) -> dict[str, float]:
    """Per-axis max and RMS tracking error, final error, attitude error, tilt, saturation,
    control effort, a chattering index and the time to recover after each gust.

    Args:
        traj: the run's rows. control_period: s.
        scheduled_force: (n, 3) world force of the scenario's disturbances at the rows'
            times without any drag (:meth:`~quad_vtol.sim.plant.Plant.scheduled_force`), N;
            None: the recorded disturbance force (the same where no drag is modelled).
        air_acts: the air velocity pushes the vehicle (``[vehicle.aero]`` on): a wind gust
            (the recorded air velocity) is then a gust too; without the drag the air moves
            nothing and is no gust.
    """
    n = traj.n
    out: dict[str, float] = {"samples": n}            # counts are ints (as recover writes)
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
    force = (traj.columns("disturbance", "fx", "fy", "fz") if scheduled_force is None
             else scheduled_force)
    if air_acts:
        force = np.hstack([force, traj.columns("disturbance", "wind_x", "wind_y", "wind_z")])
    out.update(gust_recovery(traj.time, distance, force))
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
#: A gust signal (force N, air velocity m/s) of at most this norm is no gust.
GUST_TOL = 1e-9


def gust_windows(gust: np.ndarray, tol: float = GUST_TOL, *, ended: bool = True
                 ) -> list[tuple[int, int]]:
    """The gusts in a recorded run: maximal runs of rows in which the gust signal's norm
    exceeds ``tol``.

    Args:
        gust: (n, k) per row: the scheduled disturbance force (N, world; a force gust) and
            the air velocity (m/s, world; a wind gust, which acts through the drag), side by
            side (:func:`compute_metrics`); any (n, k) whose rows are zero outside gusts.
        tol: largest norm that is no gust.
        ended: leave out a gust still on at the last row (it has not ended; its window
            then ends at n).

    Returns:
        (first row, first row after) of each gust, in time order.
    """
    active = np.linalg.norm(gust, axis=1) > tol
    edges = np.flatnonzero(np.diff(np.concatenate([[0], active.astype(np.int8), [0]])))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)
            if b < len(active) or not ended]


def gust_recovery(t: np.ndarray, distance: np.ndarray, gust: np.ndarray,
                  radius: float = RECOVERY_RADIUS_M) -> dict[str, float]:
    """Time to recover after each gust: from the gust's end t_e (its first row without it)
    to the first time after which the position error stays below ``radius`` until the next
    gust starts (or the run ends); NaN for a gust never recovered from in that span. A gust
    still on at the last row is not reported, but its start ends the span of the one before.

    Args:
        t: (n,) row times, s. distance: (n,) position error |p - p_d|, m.
        gust: (n, k) gust signal, zero outside gusts (:func:`gust_windows`).
        radius: the recovery radius, m.

    Returns:
        ``gusts`` (ended gusts), ``recovery_max_s`` and ``recovery_mean_s`` over them (NaN
        when any was never recovered from); empty when no gust ended.
    """
    windows = gust_windows(gust, ended=False)
    times = []
    for j, (_, end) in enumerate(windows):
        if end == len(t):            # still on at the last row: it has not ended
            break
        stop = windows[j + 1][0] if j + 1 < len(windows) else len(t)
        outside = np.flatnonzero(distance[end:stop] >= radius)
        first = end if len(outside) == 0 else end + int(outside[-1]) + 1
        times.append(float(t[first] - t[end]) if first < stop else math.nan)
    if not times:
        return {}
    return {"gusts": len(times), "recovery_max_s": float(np.max(times)),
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
