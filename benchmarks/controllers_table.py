"""The five built-in controllers side by side: the table of docs/controllers.md.

    python benchmarks/controllers_table.py [--scenario scenarios/case2_vtol.toml ...]
                                           [--kind intsm ...] [--duration S]

Flies every built-in kind (``controller.kind='<kind>'``, everything else the scenario's) on
each scenario with ``Flight.mujoco(load_scenario(path, overrides)).run()`` (no log) and prints
one markdown table per scenario. Columns (sim/metrics.py, over the whole run, or up to the
divergence for a run that did not complete):

  status          completed / diverged (with the time and the reason)
  max |e_z|       largest |z - z_d|, m
  max lateral     largest |(x, y) - (x_d, y_d)|, m
  RMS att. err.   sqrt(mean |(phi, theta, psi) - desired|^2), rad, against the desired attitude
                  the controller logs (the sliding controllers': the command filter's output)
  max tilt        largest arccos(cos phi cos theta), rad
  saturated       fraction of control periods in which the mixer clipped a rotor
  chattering      RMS of the torque command's rate of change, sqrt(mean |d tau/dt|^2), N m/s
  effort          sum of |f_i applied| times the period over the run, N s
  wall            seconds this machine took for the run

A scenario whose reference is step waypoints (lateral_steps.toml) gets a second table, per
hold (from one waypoint time to the next), against the raw step reference, the worst over the
holds. Position steps: the settling time (the last time the position error exceeds 10 cm,
after the step, s), the overshoot (the travel along the step's direction beyond the step, m)
and the wrong-way start (the travel against the step's direction, m). Yaw steps: the
settling time (yaw error above 0.1 rad) and the largest position error meanwhile, m. Every
hold: the error at its end, position m and yaw rad (the target of
tests/integration/test_controller_target.py: < 0.1 m and < 0.1 rad).

The machine (CPU, cores) is printed under the tables.
"""

from __future__ import annotations

import argparse
import itertools
import os
import platform
import time
from pathlib import Path

import numpy as np
from bench_loop import cpu_model

from quad_vtol.control.intsm import wrap_angle
from quad_vtol.scenario.params import Scenario, load_scenario
from quad_vtol.sim.flight import Flight
from quad_vtol.sim.loop import RunResult

ROOT = Path(__file__).resolve().parent.parent
KINDS = ("intsm", "ntsm", "smc", "pid", "se3")
SCENARIOS = ("case2_vtol.toml", "case2_vtol_realistic.toml", "lateral_steps.toml")
#: A hold is settled within this position error, m, and this yaw error, rad.
SETTLED_M, SETTLED_RAD = 0.10, 0.10
HOLD_HEADER = ("controller", "position step: settling (s)", "overshoot (m)", "wrong way (m)",
               "yaw step: settling (s)", "position excursion (m)", "end of hold: position (m)",
               "end of hold: yaw (rad)")
HEADER = ("controller", "status", "max \\|e_z\\| (m)", "max lateral (m)",
          "RMS att. err. (rad)", "max tilt (rad)", "saturated", "chattering (N m/s)",
          "effort (N s)", "wall (s)")


def fly(path: Path, kind: str, duration: float | None) -> tuple[Scenario, RunResult, float]:
    """Fly ``kind`` on the scenario at ``path`` (``duration`` s, None: the scenario's):
    the scenario flown, the result and the wall time, s."""
    overrides = [f"controller.kind='{kind}'"]
    if duration is not None:
        overrides.append(f"sim.duration={duration!r}")
    scenario = load_scenario(path, overrides)
    start = time.perf_counter()
    result = Flight.mujoco(scenario).run()
    return scenario, result, time.perf_counter() - start


def row(kind: str, result: RunResult, wall: float) -> list[str]:
    """One row of the main table: ``result``'s metrics (wall: the run's wall time, s)."""
    m = result.metrics
    status = result.status
    if status != "completed":
        status = f"{status}: {result.reason}"
    return [kind, status, f"{m.get('max_ez_m', float('nan')):.4f}",
            f"{m.get('max_lateral_m', float('nan')):.4f}",
            f"{m.get('rms_attitude_error_rad', float('nan')):.4f}",
            f"{m.get('max_tilt_rad', float('nan')):.3f}",
            f"{100 * m.get('saturation_fraction', float('nan')):.1f} %",
            f"{m.get('chattering_Nm_per_s', float('nan')):.3g}",
            f"{m.get('effort_Ns', float('nan')):.1f}", f"{wall:.0f}"]


def settling_time(t: np.ndarray, error: np.ndarray, limit: float) -> float:
    """Time from ``t[0]`` (s) to the last sample at which ``error`` exceeds ``limit`` (0 when
    it never does), s."""
    out = np.flatnonzero(error > limit)
    return float(t[out[-1]] - t[0]) if len(out) else 0.0


def holds(scenario: Scenario, result: RunResult) -> list[str] | None:
    """The per-hold values of a step-waypoint run (module docstring), or None for another
    reference. Times in s, positions in m, yaw in rad."""
    ref = scenario.reference
    if ref.kind != "waypoints" or ref.interpolation != "step":
        return None
    traj = result.trajectory
    t = traj.time
    pos = traj.columns("state", "x", "y", "z")
    target = traj.columns("reference", "x", "y", "z")
    psi_d = traj.column("reference", "psi")
    yaw_err = np.abs(wrap_angle(traj.column("state", "psi") - psi_d))
    worst = dict.fromkeys(("settle_p", "overshoot", "wrong_way", "settle_y", "excursion",
                           "end_p", "end_y"), 0.0)
    for start, end in itertools.pairwise((*ref.times, scenario.sim.duration)):
        inside = np.flatnonzero((t >= start) & (t < end - 1e-9))
        if len(inside) < 2:
            continue
        before = max(inside[0] - 1, 0)
        error = np.linalg.norm(pos[inside] - target[inside], axis=1)
        step = target[inside[0]] - pos[before]
        if np.linalg.norm(step) > SETTLED_M:            # a position step
            direction = step / np.linalg.norm(step)
            travel = (pos[inside] - pos[before]) @ direction
            worst["settle_p"] = max(worst["settle_p"], settling_time(t[inside], error, SETTLED_M))
            worst["overshoot"] = max(worst["overshoot"],
                                     float(np.max(travel) - np.linalg.norm(step)))
            worst["wrong_way"] = max(worst["wrong_way"], float(-np.min(travel)))
        if abs(wrap_angle(psi_d[inside[0]] - psi_d[before])) > SETTLED_RAD:   # a yaw step
            worst["settle_y"] = max(worst["settle_y"],
                                    settling_time(t[inside], yaw_err[inside], SETTLED_RAD))
            worst["excursion"] = max(worst["excursion"], float(np.max(error)))
        worst["end_p"] = max(worst["end_p"], float(error[-1]))
        worst["end_y"] = max(worst["end_y"], float(yaw_err[inside[-1]]))
    return [f"{worst[k]:.2f}" if k.startswith("settle") else
            f"{worst[k]:.4f}" if k.startswith("end") else f"{worst[k]:.3f}" for k in worst]


def markdown(header: tuple[str, ...], rows: list[list[str]]) -> str:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join([*lines, *("| " + " | ".join(r) + " |" for r in rows)])


def tables(path: Path, kinds: tuple[str, ...], duration: float | None) -> str:
    """The markdown table(s) of ``kinds`` on the scenario at ``path``."""
    main_rows, hold_rows = [], []
    for kind in kinds:
        scenario, result, wall = fly(path, kind, duration)
        main_rows.append(row(kind, result, wall))
        per_hold = holds(scenario, result)
        if per_hold is not None:
            hold_rows.append([kind, *per_hold])
    text = markdown(HEADER, main_rows)
    if hold_rows:
        text += "\n\nPer hold (worst over the holds):\n\n" + markdown(HOLD_HEADER, hold_rows)
    return text


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", action="append", type=Path,
                        help="scenario TOML (repeatable; default: Case 2 ideal and realistic, "
                             "lateral_steps)")
    parser.add_argument("--kind", action="append", choices=KINDS,
                        help="controller kind (repeatable; default: all five)")
    parser.add_argument("--duration", type=float, help="simulated seconds (default: each "
                                                       "scenario's)")
    args = parser.parse_args(argv)
    paths = args.scenario or [ROOT / "scenarios" / name for name in SCENARIOS]
    for path in paths:      # a bad path is the script's usage error, not a traceback
        if not path.is_file():
            parser.error(f"--scenario {path}: no such file (a scenario's path, e.g. "
                         "scenarios/case2_vtol.toml)")
    kinds = tuple(args.kind or KINDS)
    for path in paths:
        print(f"### {path.stem}\n", flush=True)
        print(tables(path, kinds, args.duration), flush=True)
        print(flush=True)
    print(f"machine: {cpu_model()}, {os.cpu_count()} cores, Python {platform.python_version()}")


if __name__ == "__main__":
    main()
