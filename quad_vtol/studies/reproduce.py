"""The paper's claims, measured: the studies behind docs/reproduction.md.

``quad-vtol reproduce --out DIR`` runs every study and writes ``DIR/reproduction.json`` and
``DIR/reproduction.md`` (the tables quoted in docs/reproduction.md).
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from quad_vtol.control import intsm
from quad_vtol.errors import KeptInterrupt, ScenarioError
from quad_vtol.paths import (
    HEAD_BYTES,
    Replaceable,
    check_output_file,
    folder_held,
    keep_beside,
    keep_unless_empty,
    remove_earlier_output,
    staging_folder,
    write_text_whole,
)
from quad_vtol.scenario.params import load_scenario
from quad_vtol.shipped import scenarios_dir
from quad_vtol.signals import signals_deferred
from quad_vtol.sim.flight import Flight
from quad_vtol.sim.loop import RunResult
from quad_vtol.sim.table import Trajectory
from quad_vtol.studies.sweep.outputs import JOURNAL_NAME, TABLE_OUTPUTS

SCENARIOS = scenarios_dir()
Notify = Callable[[str], None]


def _flown(result: RunResult) -> RunResult:
    """``result``, or KeyboardInterrupt if Ctrl-C (or SIGTERM) ended that run: the study
    stops there instead of going on with the next run."""
    if result.status == "interrupted":
        raise KeyboardInterrupt
    return result


def _attitude_error(traj: Trajectory) -> np.ndarray:
    return intsm.wrap_angle(traj.columns("state", "phi", "theta", "psi")
                            - traj.columns("control", "phi_d", "theta_d", "psi_d"))


def _window_stats(t: np.ndarray, e: np.ndarray, lo: float, hi: float) -> dict[str, list[float]]:
    mask = (t >= lo) & (t < hi)
    return {"rms_rad": np.sqrt(np.mean(e[mask] ** 2, axis=0)).tolist(),
            "max_rad": np.max(np.abs(e[mask]), axis=0).tolist()}


def case1_study(gains: Sequence[float] = (1.0, 100.0, 1e4)) -> dict[str, Any]:
    """Case 1 attitude errors before (10-40 s) and after (50-60 s) the estimator is switched
    on at 40 s, for the paper's adaptation gain (1) and larger ones."""
    base = SCENARIOS / "case1_attitude.toml"
    rows = []
    for gain in gains:
        sc = load_scenario(base, [f"controller.adaptation_gain={gain!r}"])
        result = _flown(Flight.mujoco(sc).run())
        traj = result.trajectory
        t, e = traj.time, _attitude_error(traj)
        before = _window_stats(t, e, 10.0, 40.0)
        after = _window_stats(t, e, 50.0, 60.0)
        rows.append({"adaptation_gain": gain, "status": result.status, "before": before,
                     "after": after,
                     "reduction": (np.array(before["rms_rad"]) / np.array(after["rms_rad"])
                                   ).tolist(),
                     "dhat_final_Nm": traj.columns(
                         "internals", "dhat_phi", "dhat_theta", "dhat_psi")[-1].tolist()})
    return {"rows": rows}


def case2_study() -> dict[str, Any]:
    """Case 2 static errors (hover away from gusts) and errors during and after each gust."""
    sc = load_scenario(SCENARIOS / "case2_vtol.toml")
    result = _flown(Flight.mujoco(sc).run())
    traj = result.trajectory
    t = traj.time
    err = traj.columns("state", "x", "y", "z") - traj.columns("reference", "x", "y", "z")
    lateral = np.hypot(err[:, 0], err[:, 1])
    calm_hover = (t >= 15.0) & (t < 20.0)   # hover, 2 s after the 12-13 s gust
    out: dict[str, Any] = {
        "status": result.status,
        "hover_static_error_m": {"x": float(np.max(np.abs(err[calm_hover, 0]))),
                                 "y": float(np.max(np.abs(err[calm_hover, 1]))),
                                 "z": float(np.max(np.abs(err[calm_hover, 2])))},
        "hover_height_m": sc.reference.hover_height,
        "gusts": [],
        "metrics": result.metrics,
    }
    wind = sc.disturbance.wind
    for start in wind.gust_times:
        during = (t >= start) & (t < start + wind.gust_duration)
        after = (t >= start + wind.gust_duration + 2.0) & (t < start + wind.gust_duration + 3.0)
        out["gusts"].append({"start_s": start,
                             "max_lateral_during_m": float(lateral[during].max()),
                             "max_abs_ez_during_m": float(np.abs(err[during, 2]).max()),
                             "max_lateral_2_to_3s_after_m": float(lateral[after].max())
                             if after.any() else None})
    return out


def first_sign_change(values: np.ndarray) -> int:
    """Index of the first sample of ``values`` (n,) whose sign differs from that of the first
    sample: where a sliding variable has reached zero (eq. 31's reaching time); the last
    index when none does."""
    crossing = np.nonzero(np.sign(values[1:]) != np.sign(values[0]))[0]
    return int(crossing[0]) + 1 if len(crossing) else len(values) - 1


def eq31_study(initial_errors: Sequence[float] = (0.005, 0.01, 0.05, 0.1, 0.3),
               rate: float = 10000.0, fraction: float = 0.01, duration: float = 4.0
               ) -> list[dict[str, float]]:
    """Eq. 31 on the analytic nominal attitude system (no disturbance, desired attitude 0,
    the paper's gains), at ``rate`` Hz control and physics.

    For each initial error e0 (all three angles, zero rates): the reaching time t_r (first
    sign change of s_phi), e1 at t_r, the time at which |e_phi| first falls below
    eps = fraction * e0, and eq. 31's bound on the sliding phase from e1(t_r) down to eps:
    T(e1(t_r)) - T(eps) with T(e) the right side of eq. 31 (the same integral, stopped at eps).
    Also T(e0), the bound as the paper states it."""
    base = SCENARIOS / "case1_attitude.toml"
    q, p = 3, 5
    rows = []
    for e0 in initial_errors:
        sc = load_scenario(base, [
            "disturbance.torque.kind=none", "controller.estimator=false",
            f"initial.attitude=[{e0!r},{e0!r},{e0!r}]", f"controller.rate={rate!r}",
            f"sim.timestep={1.0 / rate!r}", f"sim.duration={duration!r}"])
        traj = _flown(Flight.analytic(sc).run()).trajectory
        t = traj.time
        s = traj.column("internals", "s_phi")
        e1 = _attitude_error(traj)[:, 0]
        k_r = first_sign_change(s)
        eps = fraction * e0
        below = np.nonzero(np.abs(e1) <= eps)[0]
        t_conv = float(t[below[0]]) if len(below) else float("nan")
        beta = sc.controller.beta[0]

        def bound(e: float, beta: float = beta) -> float:
            return float(intsm.sliding_time_bound(np.array(e), beta, p, q))

        rows.append({"e0_rad": e0, "eps_rad": eps, "reaching_time_s": float(t[k_r]),
                     "e1_at_reaching_rad": float(e1[k_r]),
                     "convergence_time_s": t_conv,
                     "sliding_time_s": t_conv - float(t[k_r]),
                     "bound_from_e0_s": bound(e0),
                     "bound_sliding_to_eps_s": bound(float(e1[k_r])) - bound(eps)})
    return rows


def real_rotor_study(duration: float = 30.0) -> dict[str, Any]:
    """The paper's gains on one-sided, limited, lagged rotors vs the realistic scenario."""
    out = {}
    for label, path, overrides in (
            ("paper gains, ideal rotors", "case2_vtol.toml", []),
            ("paper gains, real rotors", "case2_vtol.toml", ["vehicle.rotor=real"]),
            ("paper gains + sat law, real rotors", "case2_vtol.toml",
             ["vehicle.rotor=real", "controller.switching=sat"]),
            ("realistic scenario", "case2_vtol_realistic.toml", [])):
        sc = load_scenario(SCENARIOS / path, [*overrides, f"sim.duration={duration!r}"])
        result = _flown(Flight.mujoco(sc).run())
        m = result.metrics
        out[label] = {"status": result.status, "reason": result.reason,
                      "flown_s": m["sim_time_s"], "saturation_fraction": m["saturation_fraction"],
                      "max_tilt_rad": m["max_tilt_rad"], "max_lateral_m": m["max_lateral_m"],
                      "max_ez_m": m["max_ez_m"],
                      "max_rotor_force_N": float(np.max(np.abs(
                          result.trajectory.columns("control", "f1", "f2", "f3", "f4")))),
                      "chattering_Nm_per_s": m.get("chattering_Nm_per_s", 0.0)}
    return out


#: What "copes" means in the robustness tables: the Case 2 acceptance numbers.
COPES = {"max_lateral_m": 0.10, "max_ez_m": 0.10, "max_tilt_rad": 0.5}
ROBUSTNESS_FACTORS = ("mass", "inertia", "gust", "torque", "rotor")
ROBUSTNESS_CONFIGS = ("ideal", "realistic")
#: The robustness study's sweeps go to OUT/robustness/<config>_<factor>/.
ROBUSTNESS_DIR = "robustness"


def robustness_study(out_dir: Path, configs: Sequence[str] = ROBUSTNESS_CONFIGS,
                     factors: Sequence[str] = ROBUSTNESS_FACTORS, workers: int | None = None
                     ) -> dict[str, Any]:
    """One-factor-at-a-time sweeps of scenarios/sweeps/robustness/<config>_<factor>.toml:
    per member the status, the tracking metrics and whether it copes (:data:`COPES`)."""
    from quad_vtol.studies.sweep import load_sweep, run_sweep

    out: dict[str, Any] = {"copes_if": COPES, "tables": {}}
    for config in configs:
        for factor in factors:
            name = f"{config}_{factor}"
            spec = load_sweep(SCENARIOS / "sweeps" / "robustness" / f"{name}.toml")
            result = run_sweep(spec, out_dir / name, workers=workers, force=True, plots=False)
            rows = []
            for row in result.rows:
                copes = row["status"] == "completed" and all(
                    row.get(k, float("inf")) < v for k, v in COPES.items())
                rows.append({"value": row[spec.varied[0]], "status": row["status"],
                             "copes": copes, **{k: row.get(k) for k in (
                                 "max_lateral_m", "max_ez_m", "max_tilt_rad",
                                 "saturation_fraction", "diverged_at_s")}})
            out["tables"][name] = rows
    return out


STUDIES: dict[str, Callable[..., Any]] = {
    "case1": case1_study, "case2": case2_study, "eq31": eq31_study,
    "real_rotors": real_rotor_study, "robustness": robustness_study,
}


def run_studies(names: Sequence[str], out_dir: Path, notify: Notify | None = None,
                results: dict[str, Any] | None = None) -> dict[str, Any]:
    """Each study of ``names`` in turn: name -> its results. With ``results`` given (a dict)
    the studies are added to it as they finish, so that after KeyboardInterrupt it holds the
    finished ones."""
    results = {} if results is None else results
    for name in names:
        if notify:
            notify(name)
        study = STUDIES[name]
        results[name] = study(out_dir / ROBUSTNESS_DIR) if name == "robustness" else study()
    return results


def _fmt(values: Sequence[float]) -> str:
    return ", ".join(f"{v:.3g}" for v in values)


def markdown(results: dict[str, Any]) -> str:
    """The studies' tables as Markdown."""
    lines: list[str] = []
    if "case1" in results:
        lines += ["### Case 1: attitude error before / after the estimator (on at 40 s)", "",
                  "| γ (eq. 32) | RMS e (φ, θ, ψ), 10–40 s (rad) | RMS e, 50–60 s (rad) | "
                  "reduction | D̂ at 60 s (N m) |", "|---|---|---|---|---|"]
        for row in results["case1"]["rows"]:
            lines.append(f"| {row['adaptation_gain']:g} | {_fmt(row['before']['rms_rad'])} | "
                         f"{_fmt(row['after']['rms_rad'])} | {_fmt(row['reduction'])} | "
                         f"{_fmt(row['dhat_final_Nm'])} |")
        lines.append("")
    if "case2" in results:
        r = results["case2"]
        st = r["hover_static_error_m"]
        lines += ["### Case 2: static and gust errors", "",
                  f"Hover (15–20 s, no gust): max |e_x| = {st['x']:.3g} m, max |e_y| = "
                  f"{st['y']:.3g} m, max |e_z| = {st['z']:.3g} m "
                  f"({100 * st['z'] / r['hover_height_m']:.3g} % of the 1 m hover height).", "",
                  "| gust start (s) | max lateral error during (m) | max \\|e_z\\| during (m) | "
                  "max lateral error 2–3 s after (m) |", "|---|---|---|---|"]
        for g in r["gusts"]:
            after = "n/a" if g["max_lateral_2_to_3s_after_m"] is None else (
                f"{g['max_lateral_2_to_3s_after_m']:.3g}")
            lines.append(f"| {g['start_s']:g} | {g['max_lateral_during_m']:.3g} | "
                         f"{g['max_abs_ez_during_m']:.3g} | {after} |")
        lines.append("")
    if "eq31" in results:
        lines += ["### Eq. 31 on the nominal analytic system (10 kHz)", "",
                  "| e0 (rad) | reaching time t_r (s) | e1(t_r) (rad) | "
                  "time to \\|e1\\| < e0/100 (s) | sliding time (s) | "
                  "eq. 31 bound, e1(t_r) to e0/100 (s) | eq. 31 at e0 (s) |",
                  "|---|---|---|---|---|---|---|"]
        for row in results["eq31"]:
            lines.append(f"| {row['e0_rad']:g} | {row['reaching_time_s']:.4g} | "
                         f"{row['e1_at_reaching_rad']:.3g} | {row['convergence_time_s']:.4g} | "
                         f"{row['sliding_time_s']:.4g} | {row['bound_sliding_to_eps_s']:.4g} | "
                         f"{row['bound_from_e0_s']:.4g} |")
        lines.append("")
    if "robustness" in results:
        r = results["robustness"]
        crit = ", ".join(f"{k} < {v:g}" for k, v in r["copes_if"].items())
        lines += ["### Robustness (one factor at a time)", "",
                  f"Copes = completed and {crit}.", "",
                  "| sweep | value | status | max lateral (m) | max \\|e_z\\| (m) | max tilt (rad) "
                  "| time saturated | copes |", "|---|---|---|---|---|---|---|---|"]
        for name, rows in r["tables"].items():
            for row in rows:
                def num(key: str, row: dict = row) -> str:
                    value = row.get(key)
                    return "n/a" if value is None or value == "" else f"{float(value):.3g}"
                lines.append(f"| {name} | {row['value']} | {row['status']} | "
                             f"{num('max_lateral_m')} | {num('max_ez_m')} | "
                             f"{num('max_tilt_rad')} | {num('saturation_fraction')} | "
                             f"{'yes' if row['copes'] else 'NO'} |")
        lines.append("")
    if "real_rotors" in results:
        lines += ["### The paper's gains on rotors that only push and saturate", "",
                  "| configuration | status | flown (s) | time saturated | max tilt (rad) | "
                  "max lateral (m) | max \\|f_i\\| commanded (N) |",
                  "|---|---|---|---|---|---|---|"]
        for label, r in results["real_rotors"].items():
            lines.append(f"| {label} | {r['status']} | {r['flown_s']:.3g} | "
                         f"{100 * r['saturation_fraction']:.3g} % | {r['max_tilt_rad']:.3g} | "
                         f"{r['max_lateral_m']:.3g} | {r['max_rotor_force_N']:.3g} |")
        lines.append("")
    return "\n".join(lines)


#: The first line of reproduction.md, by which a later reproduce knows its own file.
HEADING = "# quad-vtol reproduce: the paper's claims, measured"

#: What reproduce writes into its folder, and the kind of file each may replace there: its
#: own earlier reports (also those written before HEADING, which began with a study's table
#: or the interrupted note).
OUTPUTS: dict[str, Replaceable] = {
    "reproduction.json": Replaceable("a reproduce report", lambda head: head.startswith(tuple(
        b'{\n  "' + key for key in (b'_kind": "quad-vtol reproduce', b'case1": {',
                                     b'case2": {', b'eq31": [', b'interrupted": "',
                                     b'real_rotors": {', b'robustness": {')))),
    "reproduction.md": Replaceable("a reproduce report", lambda head: head.startswith(tuple(
        start.encode()[:HEAD_BYTES] for start in (
            HEADING, "**Interrupted** during `", "### Case 1: attitude", "### Case 2: static",
            "### Eq. 31 on the", "### Robustness (one", "### The paper's gains"))))}

#: What a robustness sweep leaves in its folder (``run_sweep``), by name: a folder holding
#: anything else, or these of another kind, is not an earlier reproduce's.
SWEEP_OUTPUTS: dict[str, Replaceable] = TABLE_OUTPUTS


#: The fresh file ``paths.write_whole`` leaves beside a sweep output when its process is
#: killed outright (``.runs.csv.0123abcd.tmp``): an earlier reproduce's, not a user's.
LEFT_BY_A_KILLED_WRITE = re.compile(r"\.(runs\.csv|summary\.json)\.[0-9a-f]{8}\.tmp")


def check_outputs(out_dir: Path, names: Sequence[str]) -> None:
    """Before any study runs: every file reproduce would write into ``out_dir`` (its reports
    and, for the robustness study, a sweep folder per table) is new or its own earlier
    output. Raises ScenarioError naming --out."""
    for name, kind in OUTPUTS.items():
        check_output_file(out_dir / name, replaces=kind)
    if "robustness" not in names:
        return
    root = out_dir / ROBUSTNESS_DIR
    for folder in [root, *(root / f"{config}_{factor}" for config in ROBUSTNESS_CONFIGS
                           for factor in ROBUSTNESS_FACTORS)]:
        if folder.is_symlink() or (folder.exists() and not folder.is_dir()):
            raise ScenarioError("", "--out", f"{str(folder)!r} is a link or a file; "
                                "reproduce writes a folder of its own there")
        if folder == root or not folder.is_dir():
            continue
        for entry in folder.iterdir():
            if LEFT_BY_A_KILLED_WRITE.fullmatch(entry.name) or JOURNAL_NAME.fullmatch(
                    entry.name):                       # an earlier reproduce's too
                continue
            if entry.name not in SWEEP_OUTPUTS:
                raise ScenarioError("", "--out", f"{str(folder)!r} holds {entry.name!r}, "
                                    "which is not an earlier reproduce's; choose another --out")
            check_output_file(entry, replaces=SWEEP_OUTPUTS[entry.name])


def _drop_sweep_outputs(folder: Path) -> None:
    """Remove from one robustness sweep folder the files that are a sweep's own (its tables,
    the fresh files a killed write leaves, a killed sweep's row journal); anything else, and
    links, stay."""
    for entry in folder.iterdir():
        if entry.name in SWEEP_OUTPUTS:
            remove_earlier_output(entry, SWEEP_OUTPUTS[entry.name])
        elif ((LEFT_BY_A_KILLED_WRITE.fullmatch(entry.name)
               or JOURNAL_NAME.fullmatch(entry.name)) and not entry.is_symlink()):
            entry.unlink(missing_ok=True)


def robustness_sweeps(out_dir: Path) -> list[Path]:
    """The robustness study's sweep folders in ``out_dir`` that exist,
    ``robustness/<config>_<factor>/`` (not links, nor under a linked ``robustness``)."""
    root = out_dir / ROBUSTNESS_DIR
    if root.is_symlink() or not root.is_dir():
        return []
    folders = (root / f"{config}_{factor}" for config in ROBUSTNESS_CONFIGS
               for factor in ROBUSTNESS_FACTORS)
    return [f for f in folders if f.is_dir() and not f.is_symlink()]


def drop_earlier_robustness(out_dir: Path) -> None:
    """Remove an earlier reproduce's robustness sweeps from ``out_dir`` (a run whose
    ``--only`` leaves the study out writes a report without them): in each
    ``robustness/<config>_<factor>/`` folder the sweep tables that are a sweep's own and the
    fresh files a killed write leaves, then the folders left empty. Anything else, and links,
    stay where they are."""
    root = out_dir / ROBUSTNESS_DIR
    if root.is_symlink() or not root.is_dir():
        return
    for folder in robustness_sweeps(out_dir):
        _drop_sweep_outputs(folder)
        with contextlib.suppress(OSError):              # not empty: something of yours
            folder.rmdir()
    with contextlib.suppress(OSError):
        root.rmdir()


def reproduce(out_dir: Path, names: Sequence[str] = tuple(STUDIES),
              notify: Notify | None = None) -> dict[str, Any]:
    """Run the studies; write reproduction.json and reproduction.md into ``out_dir``, each
    whole. Files of other kinds where they would go are refused first (:func:`check_outputs`).

    On Ctrl-C (or SIGTERM, as the CLI maps it) the study in progress stops, both files are
    written with the studies finished before (reproduction.json adds ``"interrupted"``: the
    study that was stopped) and KeyboardInterrupt propagates. A run without the robustness
    study that finishes removes an earlier one's sweeps as it writes the reports
    (:func:`drop_earlier_robustness`): the folder then holds one reproduce's output. An
    interrupted run removes nothing: its report says which studies it holds, and an earlier
    study's sweeps (hours of work, perhaps) stay. Into a folder that holds an earlier
    reproduce (its reports, or its robustness sweeps), the studies are made in a fresh folder
    inside it and moved over the earlier outputs only when every study has finished;
    interrupted before, that folder is kept whole as ``out_dir/interrupted`` (``-1``, ...),
    its reports and sweeps together, and the earlier reproduce stays as it was.
    """
    check_outputs(out_dir, names)
    out_dir.mkdir(parents=True, exist_ok=True)
    with folder_held(out_dir), contextlib.ExitStack() as sweeps:
        check_outputs(out_dir, names)     # again, now that no other command writes here
        for folder in robustness_sweeps(out_dir):   # removed or replaced at the end: never
            sweeps.enter_context(folder_held(folder))   # while a sweep is writing into one
        earlier = any((out_dir / name).is_file() for name in OUTPUTS) or (
            out_dir / ROBUSTNESS_DIR).is_dir()
        work = staging_folder(out_dir, ".reproduce-") if earlier else out_dir
        results: dict[str, Any] = {}
        try:
            run_studies(names, work, notify, results)
        except KeyboardInterrupt:
            stopped = next((name for name in names if name not in results), "")
            with signals_deferred():        # a second Ctrl-C does not cut the reports short
                _write(work, results, {"interrupted": stopped}, drop_robustness=False)
                kept = keep_beside(work, out_dir) if work != out_dir else out_dir
            raise KeptInterrupt(kept) from None      # the reports' folder, not a study's inside
        except BaseException as exc:
            if work != out_dir:
                keep_unless_empty(work, out_dir, exc)
            raise
        if work != out_dir:
            with signals_deferred():                 # the finished sweeps over the earlier ones
                _adopt_robustness(work / ROBUSTNESS_DIR, out_dir / ROBUSTNESS_DIR)
                shutil.rmtree(work, ignore_errors=True)
        _write(out_dir, results, {}, drop_robustness="robustness" not in names)
        return results


def _adopt_robustness(made: Path, root: Path) -> None:
    """Move each finished sweep folder of ``made`` over its earlier namesake in ``root``:
    the earlier one's own files removed first (:func:`drop_earlier_robustness`'s rule; a
    user's file there stays, the new files then moved in beside it)."""
    if not made.is_dir():
        return
    root.mkdir(exist_ok=True)
    for folder in made.iterdir():
        earlier = root / folder.name
        if earlier.is_dir() and not earlier.is_symlink():
            _drop_sweep_outputs(earlier)
            with contextlib.suppress(OSError):
                earlier.rmdir()
        if not os.path.lexists(earlier):
            os.rename(folder, earlier)
            continue
        for entry in folder.iterdir():
            os.replace(entry, earlier / entry.name)


def _write(out_dir: Path, results: dict[str, Any], extra: dict[str, Any], *,
           drop_robustness: bool) -> None:
    """reproduction.json (results and ``extra``) and reproduction.md; with
    ``drop_robustness`` an earlier robustness study's sweeps removed."""
    with signals_deferred():                      # both reports whole, a signal or not
        if drop_robustness:
            drop_earlier_robustness(out_dir)
        write_text_whole(out_dir / "reproduction.json", json.dumps(
            {"_kind": "quad-vtol reproduce report", **results, **extra}, indent=2,
            sort_keys=True, default=float) + "\n")
        note = ([f"**Interrupted** during `{extra['interrupted']}`: the studies before it "
                 "only.", ""] if extra.get("interrupted") else [])
        write_text_whole(out_dir / "reproduction.md",
                         "\n".join([HEADING, "", *note, markdown(results)]))
