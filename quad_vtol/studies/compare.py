"""MuJoCo against the paper's ideal analytic model on the same work, and what the
difference is made of.

Both plants run the same controller, reference and disturbances (quad_vtol.sim.loop); the
deviation is measured per control period. Attribution: MuJoCo is switched to each of the
paper's assumptions (no ground, drag on Euler rates, no gyroscopic torque, rotors without
limits and without lag: the "ideal rotors"), all
at once ("paper-matched"), and then each effect is put back alone: the deviation that run
shows is the deviation that effect causes.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quad_vtol.control.intsm import wrap_angle
from quad_vtol.errors import ScenarioError
from quad_vtol.log.errors import LogError
from quad_vtol.log.files import MCAP_OUTPUT
from quad_vtol.paths import (
    PNG_OUTPUT,
    Replaceable,
    check_output_file,
    folder_held,
    is_output_of_kind,
    keep_beside,
    keep_unless_empty,
    staging_folder,
    write_text_whole,
)
from quad_vtol.scenario.params import Scenario
from quad_vtol.signals import signals_deferred
from quad_vtol.sim.flight import Flight
from quad_vtol.sim.logged_run import run_with_log
from quad_vtol.sim.loop import RunResult
from quad_vtol.sim.metrics import APPLIED
from quad_vtol.sim.table import Trajectory
from quad_vtol.vehicle.presets import resolve

Notify = Callable[[str], None]


def deviations(a: Trajectory, b: Trajectory) -> dict[str, float]:
    """How far trajectory b is from a, over their common control periods.

    max_position_deviation_m: max over time of |p_a - p_b| (Euclidean); max_attitude_deviation_rad:
    max over time of the largest Euler-angle difference; per axis max and RMS; rotor forces
    (applied) max and RMS difference over the four rotors.
    """
    n = min(a.n, b.n)
    xyz, euler = ("x", "y", "z"), ("phi", "theta", "psi")
    dp = a.columns("state", *xyz)[:n] - b.columns("state", *xyz)[:n]
    de = wrap_angle(a.columns("state", *euler)[:n] - b.columns("state", *euler)[:n])
    df = a.columns("control", *APPLIED)[:n] - b.columns("control", *APPLIED)[:n]
    out: dict[str, float] = {
        "compared_s": float(n and a.time[n - 1]),
        "max_position_deviation_m": float(np.max(np.linalg.norm(dp, axis=1))) if n else 0.0,
        "max_attitude_deviation_rad": float(np.max(np.abs(de))) if n else 0.0,
    }
    for i, axis in enumerate("xyz"):
        out[f"max_d{axis}_m"] = float(np.max(np.abs(dp[:, i]))) if n else 0.0
        out[f"rms_d{axis}_m"] = float(np.sqrt(np.mean(dp[:, i] ** 2))) if n else 0.0
    for i, axis in enumerate(("phi", "theta", "psi")):
        out[f"max_d{axis}_rad"] = float(np.max(np.abs(de[:, i]))) if n else 0.0
        out[f"rms_d{axis}_rad"] = float(np.sqrt(np.mean(de[:, i] ** 2))) if n else 0.0
    out["max_rotor_force_deviation_N"] = float(np.max(np.abs(df))) if n else 0.0
    out["rms_rotor_force_deviation_N"] = float(np.sqrt(np.mean(df**2))) if n else 0.0
    return out


@dataclass(frozen=True)
class Effect:
    """One physical effect MuJoCo has and the paper's eq. 1-2 lack."""

    name: str
    description: str
    present: Callable[[Scenario], bool]      # does the scenario's MuJoCo run have it?
    remove: Callable[[Scenario], Scenario]   # MuJoCo switched to the paper's assumption


def _sim(scenario: Scenario, **changes: Any) -> Scenario:
    return dataclasses.replace(scenario, sim=dataclasses.replace(scenario.sim, **changes))


def _vehicle(scenario: Scenario, **changes: Any) -> Scenario:
    return dataclasses.replace(scenario, vehicle=dataclasses.replace(scenario.vehicle, **changes))


EFFECTS = (
    Effect("ground contact", "landing gear on a ground plane (eq. 1-2 have no ground)",
           lambda s: s.sim.contacts, lambda s: _sim(s, contacts=False)),
    Effect("drag on body rates", "rigid-body damping of (p, q, r) instead of eq. 2's Euler "
           "rates", lambda s: s.sim.rotational_drag_frame == "body",
           lambda s: _sim(s, rotational_drag_frame="euler")),
    Effect("gyroscopic coupling", "omega x I omega of the rigid body (absent in eq. 2)",
           lambda s: s.sim.gyroscopic, lambda s: _sim(s, gyroscopic=False)),
    Effect("rotor limits", "actuators clamp the force to [0, f_max] (the paper's rotors have no "
           "limit; the mixer keeps to it in both models)",
           lambda s: s.vehicle.rotor in ("lagged", "speed") and s.sim.actuator_limits,
           lambda s: _sim(s, actuator_limits=False)),
    Effect("motor lag", "first-order rotor thrust lag, or rotor-speed spin-up/down (the paper "
           "applies u, tau at once)", lambda s: _motor_lag(s), lambda s: _without_lag(s)),
)


def _motor_lag(scenario: Scenario) -> bool:
    """Whether the scenario's rotors lag (lagged: tau > 0; speed: a spin time constant > 0),
    with the preset's values where the scenario sets none."""
    v = resolve(scenario.vehicle)
    if v.rotor == "speed":
        return v.spin_up > 0 or v.spin_down > 0
    return v.rotor == "lagged" and v.motor_time_constant > 0


def _without_lag(scenario: Scenario) -> Scenario:
    """The scenario with its rotors' lag switched off (time constants 0)."""
    if scenario.vehicle.rotor == "speed":
        return _vehicle(scenario, spin_up=0.0, spin_down=0.0)
    return _vehicle(scenario, motor_time_constant=0.0)


def paper_matched(scenario: Scenario) -> Scenario:
    """MuJoCo with every effect of :data:`EFFECTS` switched to the paper's assumption."""
    for effect in EFFECTS:
        if effect.present(scenario):
            scenario = effect.remove(scenario)
    return scenario


def attribution(scenario: Scenario, analytic: Trajectory, notify: Notify | None = None,
                rows: list[dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    """Rows: paper-matched MuJoCo, then each effect put back alone, with its deviation.

    Args:
        rows: the list the rows are appended to as they finish (default: a new one); after
            KeyboardInterrupt (a run ended by Ctrl-C, whose row has status interrupted, is
            the last) it holds the rows so far.

    Returns:
        ``rows``.
    """
    matched = paper_matched(scenario)
    rows = [] if rows is None else rows

    def run(label: str, description: str, sc: Scenario) -> None:
        if notify:
            notify(f"attribution: {label}")
        result = Flight.mujoco(sc).run()
        row = {"effect": label, "description": description, "status": result.status}
        row.update(deviations(analytic, result.trajectory))
        rows.append(row)
        if result.status == "interrupted":  # the run ended by Ctrl-C: stop here
            raise KeyboardInterrupt

    run("none (paper-matched MuJoCo)", "every effect below switched to the paper's assumption",
        matched)
    for effect in EFFECTS:
        if not effect.present(scenario):
            rows.append({"effect": effect.name, "description": effect.description,
                         "status": "not in this scenario"})
            continue
        alone = scenario
        for other in EFFECTS:
            if other is not effect and other.present(scenario):
                alone = other.remove(alone)
        run(effect.name, effect.description, alone)
    return rows


class CompareInterruptedError(KeyboardInterrupt):
    """Ctrl-C or SIGTERM during :func:`compare`; ``path``: the folder holding what was
    compared (``out_dir``, or ``out_dir/interrupted`` beside an earlier comparison)."""

    def __init__(self, path: Path) -> None:
        super().__init__(f"interrupted; what was compared is in {path}")
        self.path = path


@dataclass
class Comparison:
    report: dict[str, Any]
    mujoco: RunResult
    analytic: RunResult


def compare(scenario: Scenario, out_dir: Path, *, with_attribution: bool = True,
            notify: Notify | None = None, overrides: Sequence[str] = ()) -> Comparison:
    """Run both models on ``scenario``, write logs, report.json, report.md and plots;
    ``overrides``: the ``--set`` ones the scenario was loaded with, recorded in both logs.

    On Ctrl-C (or SIGTERM, as the CLI maps it) the comparison stops at once: the logs are
    finished, report.json (and report.md once both models have flown) hold what was
    compared, with ``"interrupted": true``, no plots are drawn, and
    :class:`CompareInterruptedError` (a KeyboardInterrupt) propagates, naming the folder
    that holds them; one while the plots are drawn leaves the whole report,
    ``"interrupted": "plots"``. Into a folder that holds an earlier comparison, this one is
    written to a fresh folder inside it and moved over the earlier files only once both
    models have been compared (an earlier output it does not write again is then removed,
    :func:`drop_stale`); interrupted before that, it is kept whole in ``out_dir/interrupted``
    (``-1``, ``-2`` ...) and the earlier comparison stays as it was. A run whose log cannot
    be written (a full disk) stops the comparison with that LogError, which names the log.
    """
    from quad_vtol.log import read_log
    from quad_vtol.viz.plots import overlay

    check_outputs(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with folder_held(out_dir):
        check_outputs(out_dir)     # again, now that no other command writes here
        earlier = file_identities(out_dir)
        work = staging_folder(out_dir, ".compare-") if earlier else out_dir
        report: dict[str, Any] = {"scenario": scenario.name, "status": {}}
        runs: dict[str, RunResult] = {}
        try:
            # first a report that says the comparison has not finished: a folder this one is
            # killed in (SIGKILL, power loss) holds its logs beside its report, so a rerun may
            # replace them
            _write_report({**report, "unfinished": True}, work)
            for label, runner in (("mujoco", Flight.mujoco), ("analytic", Flight.analytic)):
                if notify:
                    notify(f"{'MuJoCo' if label == 'mujoco' else 'analytic'} run")
                runs[label] = run_with_log(runner(scenario), work / f"{label}.mcap",
                                           overrides=overrides)     # recorded in both logs
                report["status"][label] = runs[label].status
                if runs[label].status == "interrupted":
                    raise KeyboardInterrupt
                if runs[label].status == "error" and isinstance(runs[label].error, LogError):
                    raise runs[label].error       # its log failed (a full disk): stop, name it
            mujoco, analytic = runs["mujoco"], runs["analytic"]
            report.update(deviations(analytic.trajectory, mujoco.trajectory))
            report["metrics"] = {"mujoco": mujoco.metrics, "analytic": analytic.metrics}
            if with_attribution:
                report["attribution"] = []
                attribution(scenario, analytic.trajectory, notify, rows=report["attribution"])
        except KeyboardInterrupt:
            with signals_deferred():                  # this run's report, beside the earlier
                _write_report({**report, "interrupted": True}, work)
                kept = out_dir if work == out_dir else keep_beside(work, out_dir)
            raise CompareInterruptedError(kept) from None
        except BaseException as exc:  # bad input found as a flight is built, or a full disk
            if work != out_dir:    # what was flown is kept; nothing flown, nothing kept
                keep_unless_empty(work, out_dir, exc)
            raise
        with signals_deferred():                      # the report, and the earlier plots gone
            _write_report(report, work)
            if work != out_dir:
                for name in os.listdir(work):
                    os.replace(work / name, out_dir / name)
                work.rmdir()
            drop_stale(out_dir, earlier)
        try:
            overlay({"mujoco": read_log(out_dir / "mujoco.mcap"),
                     "analytic": read_log(out_dir / "analytic.mcap")}, out_dir)
        except KeyboardInterrupt:         # everything compared; the plots may be missing
            _write_report({**report, "interrupted": "plots"}, out_dir)
            raise
        return Comparison(report=report, mujoco=mujoco, analytic=analytic)


#: What compare writes into its folder, and the kind of file each may replace there.
OUTPUTS: dict[str, Replaceable] = {
    "mujoco.mcap": MCAP_OUTPUT, "analytic.mcap": MCAP_OUTPUT,
    "report.json": Replaceable("a comparison report", lambda head: head.startswith(tuple(
        b'{\n  "' + key for key in (b'_kind": "quad-vtol compare', b'attribution": [',
                                     b'compared_s": ', b'interrupted": ')))),
    "report.md": Replaceable("a comparison report",
                             lambda head: head.startswith(b"# MuJoCo vs the ")),
    "overlay.png": PNG_OUTPUT, "difference.png": PNG_OUTPUT}


def check_outputs(out_dir: Path) -> None:
    """Refuse (ScenarioError naming --out) a folder where compare would replace a file that
    is not its own kind of output, before anything runs."""
    for name, kind in OUTPUTS.items():
        check_output_file(out_dir / name, replaces=kind)
    # a run log is a comparison's only beside its report: a user's own log copied in under
    # one of these names is not replaced
    logs = [name for name in ("mujoco.mcap", "analytic.mcap") if (out_dir / name).exists()]
    if logs and not is_output_of_kind(out_dir / "report.json", OUTPUTS["report.json"]):
        raise ScenarioError("", "--out", f"{str(out_dir / logs[0])!r} exists, and "
                            f"{str(out_dir)!r} holds no earlier comparison (a compare "
                            "report.json): compare replaces only its own logs; remove it "
                            "or choose another folder")


def file_identities(out_dir: Path) -> dict[str, tuple[int, int]]:
    """(device, inode) of each output of :data:`OUTPUTS` that exists in ``out_dir`` now, not
    through a link: an earlier comparison's files, as they are before this one writes."""
    found = {}
    for name in OUTPUTS:
        path = out_dir / name
        if path.is_file() and not path.is_symlink():
            info = path.stat()
            found[name] = (info.st_dev, info.st_ino)
    return found


def drop_stale(out_dir: Path, earlier: dict[str, tuple[int, int]]) -> None:
    """Remove the earlier comparison's outputs (``earlier``: :func:`file_identities` taken
    before this one began) that this one has not written again, so that an interrupted
    comparison's folder shows this run only: its report next to no other run's logs or plots.
    A file this run wrote is a new file renamed over the name (a new inode), so it stays,
    whenever it was finished; the earlier ones were found to be compare's own kind of file
    (:func:`check_outputs`); links are left alone."""
    for name, identity in earlier.items():
        path = out_dir / name
        try:
            info = path.lstat()
        except FileNotFoundError:
            continue
        if (info.st_dev, info.st_ino) == identity and path.is_file() and not path.is_symlink():
            path.unlink(missing_ok=True)


def _write_report(report: dict[str, Any], out_dir: Path) -> None:
    """report.json (first key ``_kind``, by which a later compare knows its own file; reports
    written before it began with one of their own first keys) and, when both models have been
    compared, report.md (each whole, a signal held until both are)."""
    with signals_deferred():
        write_text_whole(out_dir / "report.json", json.dumps(
            {"_kind": "quad-vtol compare report", **report}, indent=2, sort_keys=True) + "\n")
        if "compared_s" in report:
            write_text_whole(out_dir / "report.md", report_markdown(report))


def report_markdown(report: dict[str, Any]) -> str:
    """The report as Markdown tables."""
    lines = [f"# MuJoCo vs the paper's analytic model: {report['scenario']}", "",
             f"Runs: MuJoCo {report['status']['mujoco']}, analytic "
             f"{report['status']['analytic']}; compared over {report['compared_s']:.3f} s.", "",
             "| deviation (analytic − MuJoCo) | max | RMS |", "|---|---|---|"]
    if report.get("interrupted"):
        lines[2:2] = ["**Interrupted**: what follows is what was compared before it stopped.",
                      ""]
    for axis in "xyz":
        lines.append(f"| {axis} (m) | {report[f'max_d{axis}_m']:.3g} | "
                     f"{report[f'rms_d{axis}_m']:.3g} |")
    for axis in ("phi", "theta", "psi"):
        lines.append(f"| {axis} (rad) | {report[f'max_d{axis}_rad']:.3g} | "
                     f"{report[f'rms_d{axis}_rad']:.3g} |")
    lines += [f"| rotor force, applied (N) | {report['max_rotor_force_deviation_N']:.3g} | "
              f"{report['rms_rotor_force_deviation_N']:.3g} |", "",
              f"Max position deviation (Euclidean): **{report['max_position_deviation_m']:.3g} m**;"
              f" max attitude deviation (largest Euler angle): "
              f"**{report['max_attitude_deviation_rad']:.3g} rad**.", ""]
    if "attribution" in report:
        lines += ["## Attribution", "",
                  "Each row: MuJoCo with every effect switched to the paper's assumption except "
                  "the one named, against the analytic model.", "",
                  "| effect present | max position deviation (m) | max attitude deviation (rad) |"
                  " what it is |", "|---|---|---|---|"]
        for row in report["attribution"]:
            if "max_position_deviation_m" not in row:
                lines.append(f"| {row['effect']} | n/a | n/a | {row['status']} |")
                continue
            lines.append(f"| {row['effect']} | {row['max_position_deviation_m']:.3g} | "
                         f"{row['max_attitude_deviation_rad']:.3g} | {row['description']} |")
        lines.append("")
    return "\n".join(lines)


__all__ = ["EFFECTS", "Comparison", "attribution", "compare", "deviations",
           "paper_matched", "report_markdown"]
