"""Several run logs on one figure set (``quad-vtol plot A.mcap B.mcap ... --out DIR``).

Figures (file names): ``runs_position.png`` (x, y and the height above each run's start
against the reference), ``runs_attitude.png`` (phi, theta, psi and the desired attitude each
controller logs), ``runs_rotor_forces.png`` (per rotor, each run's commanded force as a
min..max band per window and its applied window mean), ``runs_position_errors.png``
(e_x, e_y, e_z and |e|). Each run has its own colour (matplotlib's ``C0``, ``C1``, ...) and
the one legend, under the panels, names each run by its controller and scenario
(:func:`run_label`); the wind intervals of ``/quad/disturbance`` are shaded (once, grey, when
every run has the same, else in each run's colour). A reference the runs share is drawn
once, black and dashed; otherwise each run's is dashed in its colour.

One log is not overlaid: :func:`plot_runs` then writes :func:`~quad_vtol.viz.plots.plot_log`'s
figures, exactly as ``quad-vtol plot A.mcap`` always has.
"""

from __future__ import annotations

import json
import tomllib
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from quad_vtol.control.intsm import wrap_angle
from quad_vtol.log import RunLog
from quad_vtol.viz.plots import (
    AXES,
    AXIS_LABELS,
    _panels,
    envelope,
    plot_log,
    save_figures,
    wind_intervals,
)

#: Shading of the wind intervals every run shares (grey: plots.GUST_COLOUR, orange, is C1).
WIND_COLOUR = "0.45"
#: Wind intervals of two runs are the same when their ends differ by less than this, s.
SAME_INTERVAL_S = 1e-6


def controller_kind(log: RunLog) -> str:
    """The controller that flew ``log``: the metadata's resolved kind (``intsm``, ``pid``,
    ...; a user controller as ``python:PATH``), else the TOML's ``[controller] kind``, else
    ``"?"``."""
    record = log.metadata.get("scenario", {})
    try:
        controller = json.loads(record.get("controller", ""))
    except ValueError:
        controller = None
    if not isinstance(controller, dict):
        try:
            controller = tomllib.loads(record.get("toml", "")).get("controller", {})
        except tomllib.TOMLDecodeError:
            controller = {}
        if "kind" not in controller and record.get("toml"):
            controller = {**controller, "kind": "intsm"}     # the schema's default
    kind = str(controller.get("kind", "?"))
    return f"python:{controller['path']}" if kind == "python" and "path" in controller else kind


def run_label(log: RunLog) -> str:
    """``pid · case2_vtol_realistic``: the controller and the scenario name of a run."""
    name = log.metadata.get("scenario", {}).get("name") or "?"
    return f"{controller_kind(log)} · {name}"


def run_labels(logs: Sequence[RunLog], files: Sequence[str] | None = None) -> list[str]:
    """:func:`run_label` of each log; labels that two runs share get the log's file name
    (``files``, in the order of ``logs``) or its position (``#2``) after them."""
    labels = [run_label(log) for log in logs]
    return [f"{label} ({files[i] if files is not None else f'#{i + 1}'})"
            if labels.count(label) > 1 else label for i, label in enumerate(labels)]


def _colour(i: int) -> str:
    return f"C{i % 10}"


def _same_intervals(runs: Sequence[list[tuple[float, float]]]) -> bool:
    first = runs[0]
    return all(len(r) == len(first) and all(abs(a - c) < SAME_INTERVAL_S and
                                            abs(b - d) < SAME_INTERVAL_S
                                            for (a, b), (c, d) in zip(r, first, strict=True))
               for r in runs[1:])


def mark_wind(axes: Sequence[Axes], logs: Sequence[RunLog], labels: Sequence[str]) -> None:
    """Shade each run's wind intervals (:func:`~quad_vtol.viz.plots.wind_intervals`) on every
    panel of ``axes``: once in grey when all runs share them, else in each run's colour;
    the shading is labelled on the first panel only (for the figure's legend)."""
    runs = [wind_intervals(log) for log in logs]
    if not any(runs):
        return
    if _same_intervals(runs):
        shades = [(runs[0], WIND_COLOUR, 0.15, "wind (every run)")]
    else:
        shades = [(r, _colour(i), 0.10, f"wind: {labels[i]}") for i, r in enumerate(runs) if r]
    for k, ax in enumerate(axes):
        for intervals, colour, alpha, label in shades:
            for j, (a, b) in enumerate(intervals):
                ax.axvspan(a, b, color=colour, alpha=alpha, linewidth=0,
                           label=label if k == 0 and j == 0 else None)


def _shared_reference(logs: Sequence[RunLog], z0s: Sequence[float]) -> bool:
    """Whether every log has the same reference samples (x, y, z, m) and start height (m)."""
    first = logs[0].topics["/quad/reference"]
    return all(all(np.array_equal(log.topics["/quad/reference"][n], first[n]) for n in "xyz")
               for log in logs[1:]) and max(z0s) - min(z0s) < 1e-9


def _finish(fig: Figure, axes: Sequence[Axes], title: str, count: int) -> Figure:
    """Time axis, the title and the one legend (under the panels) of an overlay figure."""
    axes[-1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{title}: {count} runs")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(3, len(labels)),
               fontsize="small")
    return fig


def position_response(logs: Sequence[RunLog], labels: Sequence[str]) -> Figure:
    """x, y (m) and the height above each run's start z - z(0) (m) against the reference;
    wind intervals shaded."""
    fig, axes = _panels(3)
    mark_wind(axes, logs, labels)
    z0s = [float(log.topics["/quad/state"]["z"][0]) if len(log.topics["/quad/state"]["z"])
           else 0.0 for log in logs]
    shared = _shared_reference(logs, z0s)
    for ax, name in zip(axes, "xyz", strict=True):
        for i, (log, label) in enumerate(zip(logs, labels, strict=True)):
            s, r = log.topics["/quad/state"], log.topics["/quad/reference"]
            origin = z0s[i] if name == "z" else 0.0
            if not shared or i == 0:
                ax.plot(s["t"], r[name] - origin, "--", linewidth=1.0,
                        color="k" if shared else _colour(i),
                        label=("reference" if shared else f"reference: {label}"))
            ax.plot(s["t"], s[name] - origin, color=_colour(i), linewidth=1.0, label=label)
        ax.set_ylabel(f"{name} (m)" if name != "z" else "height above start (m)")
    return _finish(fig, axes, "Position against the reference", len(logs))


def attitude(logs: Sequence[RunLog], labels: Sequence[str]) -> Figure:
    """phi, theta, psi (rad), solid, and the desired attitude each controller logs
    (``/quad/control`` phi_d, theta_d, psi_d), dashed, in the run's colour; wind shaded."""
    fig, axes = _panels(3)
    mark_wind(axes, logs, labels)
    for ax, name in zip(axes, AXES, strict=True):
        for i, (log, label) in enumerate(zip(logs, labels, strict=True)):
            s, c = log.topics["/quad/state"], log.topics["/quad/control"]
            ax.plot(s["t"], s[name], color=_colour(i), linewidth=1.0, label=label)
            ax.plot(s["t"], c[f"{name}_d"], "--", color=_colour(i), linewidth=0.8, alpha=0.7)
        ax.plot([], [], "--", color="0.4", linewidth=0.8, label="desired (dashed, run's colour)")
        ax.set_ylabel(f"{AXIS_LABELS[name]} (rad)")
    return _finish(fig, axes, "Attitude", len(logs))


def rotor_forces(logs: Sequence[RunLog], labels: Sequence[str]) -> Figure:
    """Rotor forces f1..f4 (N): per run the commanded force's min..max band per window
    (:func:`~quad_vtol.viz.plots.envelope`) and the applied force's window mean; the
    legend gives each run's fraction of saturated control periods."""
    fig, axes = _panels(4, (10.0, 8.0))
    mark_wind(axes, logs, labels)
    for k, ax in enumerate(axes, start=1):
        for i, (log, label) in enumerate(zip(logs, labels, strict=True)):
            c, t = log.topics["/quad/control"], log.topics["/quad/state"]["t"]
            commanded = envelope(t, c[f"f{k}"])
            applied = envelope(t, c[f"f{k}_applied"])
            saturated = float(np.mean(c["saturated"])) if len(c["saturated"]) else 0.0
            ax.fill_between(commanded.t, commanded.lo, commanded.hi, color=_colour(i),
                            alpha=0.25, step="post", linewidth=0)
            ax.step(applied.t, applied.mean, where="post", color=_colour(i), linewidth=1.0,
                    label=f"{label} (saturated {100 * saturated:.1f} %)")
        ax.set_ylabel(f"f{k} (N)")
    axes[0].set_title("band: commanded min..max per window; line: applied, window mean",
                      fontsize="medium")
    return _finish(fig, axes, "Rotor forces", len(logs))


def position_errors(logs: Sequence[RunLog], labels: Sequence[str]) -> Figure:
    """Position tracking errors e = p - p_d per axis and their norm |e| (m); wind shaded."""
    fig, axes = _panels(4, (10.0, 8.0))
    mark_wind(axes, logs, labels)
    for i, (log, label) in enumerate(zip(logs, labels, strict=True)):
        s, r = log.topics["/quad/state"], log.topics["/quad/reference"]
        errors = [s[name] - r[name] for name in "xyz"]
        for ax, error in zip(axes, [*errors, np.sqrt(sum(e * e for e in errors))],
                             strict=True):
            ax.plot(s["t"], error, color=_colour(i), linewidth=1.0, label=label)
    for ax, name in zip(axes, ("e_x (m)", "e_y (m)", "e_z (m)", "|e| (m)"), strict=True):
        ax.set_ylabel(name)
    return _finish(fig, axes, "Position tracking errors", len(logs))


def attitude_errors(logs: Sequence[RunLog], labels: Sequence[str]) -> Figure:
    """Attitude errors against each controller's desired attitude, wrapped (rad)."""
    fig, axes = _panels(3)
    mark_wind(axes, logs, labels)
    for ax, name in zip(axes, AXES, strict=True):
        for i, (log, label) in enumerate(zip(logs, labels, strict=True)):
            s, c = log.topics["/quad/state"], log.topics["/quad/control"]
            ax.plot(s["t"], wrap_angle(s[name] - c[f"{name}_d"]), color=_colour(i),
                    linewidth=0.8, label=label)
        ax.set_ylabel(f"e_{name} (rad)")
    return _finish(fig, axes, "Attitude tracking errors", len(logs))


#: File name -> the function that draws that overlay of several runs.
OVERLAYS = {
    "runs_position.png": position_response,
    "runs_attitude.png": attitude,
    "runs_rotor_forces.png": rotor_forces,
    "runs_position_errors.png": position_errors,
    "runs_attitude_errors.png": attitude_errors,
}


def overlay_figures(logs: Sequence[RunLog], labels: Sequence[str] | None = None
                    ) -> dict[str, Figure]:
    """Every figure of :data:`OVERLAYS` for ``logs`` (labels: :func:`run_labels`'s)."""
    labels = list(labels) if labels is not None else run_labels(logs)
    return {name: draw(logs, labels) for name, draw in OVERLAYS.items()}


def plot_runs(logs: Sequence[RunLog], out_dir: Path, *, files: Sequence[str] | None = None
              ) -> list[Path]:
    """The figures of ``logs`` in ``out_dir`` (created if missing).

    Args:
        logs: one log (then :func:`~quad_vtol.viz.plots.plot_log`'s figures, unchanged) or
            several (the overlays of :data:`OVERLAYS`).
        out_dir: folder for the PNGs.
        files: each log's file name, to tell apart runs of the same controller and scenario.

    Returns:
        The paths written.
    """
    if len(logs) == 1:
        return plot_log(logs[0], out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return save_figures(overlay_figures(logs, run_labels(logs, files)), out_dir,
                        family=OVERLAYS)


__all__ = ["OVERLAYS", "attitude", "attitude_errors", "controller_kind", "mark_wind",
           "overlay_figures", "plot_runs", "position_errors", "position_response",
           "rotor_forces", "run_label", "run_labels"]
