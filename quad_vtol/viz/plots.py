"""The paper's figures from any run log, and MuJoCo-vs-analytic overlays (PNG, matplotlib).

Figures (file names): ``fig3_attitude_errors.png`` (Fig. 3: e_phi, e_theta, e_psi),
``fig4_position_response.png`` (Fig. 4: x, y and the height above the start against the
reference), ``fig7_position_errors.png`` (Fig. 7: position tracking errors),
``rotor_forces.png`` (commanded and applied: min/max band and mean per window, a zoom on
the raw samples, saturation shaded), ``sliding_and_estimate.png`` (s of eq. 24 and D-hat of
eq. 32, from the controller's own topic ``/quad/controller/KIND``: a panel for each of the two
the controller logs, and no file when it logs neither, e.g. PID or SE(3)). Every figure's
title names the run (scenario and overrides, from the log's metadata); Fig. 4 and 7 shade
the intervals in which the logged wind force is not zero.

Figures are drawn on :class:`matplotlib.figure.Figure` objects, not through pyplot, so no
backend is chosen at import or at use: PNGs are written by Agg whatever backend the caller
(a notebook, a GUI) has selected, and that selection is left as it was.
"""

from __future__ import annotations

import io
import itertools
import tomllib
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from quad_vtol.control.intsm import wrap_angle
from quad_vtol.log import RunLog
from quad_vtol.log.identity import run_identity

FIGSIZE = (10.0, 6.5)   # inches; at DPI this is 1000 x 650 px
DPI = 100
AXES = ("phi", "theta", "psi")
AXIS_LABELS = {"phi": "roll φ", "theta": "pitch θ", "psi": "yaw ψ"}
#: Windows of the rotor-force envelope over a whole run (one per ~1.5 px at FIGSIZE).
ENVELOPE_WINDOWS = 500
#: Length of the rotor-force zoom on the raw samples, s.
ZOOM_S = 0.05
GUST_COLOUR = "tab:orange"
#: Longest line of the run's name and overrides in a figure title, characters.
TITLE_CHARS = 110


class Envelope(NamedTuple):
    """A signal reduced to consecutive windows of samples (all arrays of shape (nwindow,)).

    ``t``: each window's first sample time (s); ``lo``, ``hi``, ``mean``: the minimum,
    maximum and mean of the window's samples, in the signal's unit.
    """

    t: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    mean: np.ndarray


def envelope(t: np.ndarray, y: np.ndarray, windows: int = ENVELOPE_WINDOWS) -> Envelope:
    """Min/max/mean of ``y`` over at most ``windows`` windows of equal sample count.

    Args:
        t: sample times, s, shape (n,), increasing.
        y: samples, shape (n,).
        windows: the most windows to return (>= 1).

    Returns:
        The :class:`Envelope`; with ``n <= windows`` every window is one sample.
    """
    size = max(1, -(-len(y) // max(1, windows)))  # ceil: samples per window
    starts = np.arange(0, len(y), size)
    counts = np.diff(np.append(starts, len(y)))
    return Envelope(t=t[starts], lo=np.minimum.reduceat(y, starts),
                    hi=np.maximum.reduceat(y, starts),
                    mean=np.add.reduceat(y, starts) / counts)


def wind_intervals(log: RunLog) -> list[tuple[float, float]]:
    """The intervals in which the logged wind force (``/quad/disturbance`` fx, fy, fz) is
    not zero, as (start, end) times in s; a force still on at the log's end ends there."""
    d = log.topics["/quad/disturbance"]
    t = d["log_time_ns"] / 1e9
    if not len(t):
        return []
    on = (d["fx"] != 0) | (d["fy"] != 0) | (d["fz"] != 0)
    edges = np.flatnonzero(np.diff(on.astype(np.int8))) + 1
    bounds = np.concatenate(([0], edges, [len(t)]))
    return [(float(t[a]), float(t[b] if b < len(t) else t[-1]))
            for a, b in itertools.pairwise(bounds) if on[a]]


def _wind_label(log: RunLog, intervals: Sequence[tuple[float, float]]) -> str:
    """``wind force (1, 1, 0) N``: the largest logged force vector during the intervals."""
    d = log.topics["/quad/disturbance"]
    force = np.stack([d["fx"], d["fy"], d["fz"]], axis=1)
    peak = force[np.argmax(np.linalg.norm(force, axis=1))]
    return ("wind force (" + ", ".join(f"{v:.3g}" for v in peak) + ") N"
            if len(intervals) else "")


def _mark_wind(axes: Sequence[Axes], log: RunLog) -> None:
    """Shade every interval of :func:`wind_intervals` on each of ``axes`` (labelled once
    per panel, so each panel's legend names it)."""
    intervals = wind_intervals(log)
    label = _wind_label(log, intervals)
    for ax in axes:
        for i, (a, b) in enumerate(intervals):
            ax.axvspan(a, b, color=GUST_COLOUR, alpha=0.15, linewidth=0,
                       label=label if i == 0 else None)


def run_title(log: RunLog, width: int = TITLE_CHARS) -> str:
    """The run's name and overrides (``case2_vtol --set vehicle.rotor=real``), broken
    between options into lines of at most ``width`` characters; ``""`` when unknown."""
    lines: list[str] = []
    for word in run_identity(log.metadata).words:
        if lines and len(lines[-1]) + 1 + len(word) <= width:
            lines[-1] += " " + word
        else:
            lines.append(word)
    return "\n".join(lines)


def _estimator_start(log: RunLog) -> float | None:
    """Time the estimator is switched on, from the log's scenario metadata (or None)."""
    text = log.metadata.get("scenario", {}).get("toml")
    if not text:
        return None
    controller = tomllib.loads(text).get("controller", {})
    return float(controller.get("estimator_start", 0.0)) if controller.get("estimator") else None


def _mark_estimator(ax: Axes, t_on: float | None) -> None:
    if t_on is not None and t_on > 0:
        ax.axvline(t_on, color="0.3", linestyle="--", linewidth=1.0, label="estimator on")


def _figure(figsize: tuple[float, float] = FIGSIZE) -> Figure:
    """An empty figure laid out by constrained layout (legends outside the axes fit)."""
    return Figure(figsize=figsize, layout="constrained")


def _panels(rows: int, figsize: tuple[float, float] = FIGSIZE) -> tuple[Figure, list[Axes]]:
    """A figure of ``rows`` panels in one column sharing the time axis."""
    fig = _figure(figsize)
    return fig, list(fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0])


def _style(ax: Axes, ylabel: str, **legend: object) -> None:
    """Label, grid and legend of one panel; the legend stands outside the panel, to its right,
    so it covers neither the data nor the shading."""
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(**{"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0,
                 "fontsize": "small", **legend})


def _finish(fig: Figure, axes: Sequence[Axes], title: str, log: RunLog | None = None
            ) -> Figure:
    """Time axis under the last panel of a column; the title, and the run it shows, on top."""
    axes[-1].set_xlabel("time (s)")
    run = run_title(log) if log is not None else ""
    fig.suptitle(f"{title}\n{run}" if run else title)
    return fig


def _save(fig: Figure, path: Path) -> Path:
    """The figure as a PNG at ``path``, stamped as quad_vtol's (``paths.PNG_METADATA``) and
    written whole; an existing file there that is not a figure quad_vtol drew (a user's file
    or image that happens to have the name) is refused, never replaced."""
    from quad_vtol.paths import PNG_METADATA, PNG_OUTPUT, check_output_file, write_bytes_whole

    check_output_file(path, replaces=PNG_OUTPUT)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI, metadata=PNG_METADATA)
    write_bytes_whole(path, buffer.getvalue())
    return path


def attitude_errors(log: RunLog) -> Figure:
    """Fig. 3: attitude tracking errors e = angle - filtered desired angle (rad)."""
    s, c = log.topics["/quad/state"], log.topics["/quad/control"]
    t_on = _estimator_start(log)
    fig, axes = _panels(3)
    for ax, name in zip(axes, AXES, strict=True):
        ax.plot(s["t"], wrap_angle(s[name] - c[f"{name}_d"]), linewidth=0.8,
                label=f"e_{name} = {name} − {name}_d")
        _mark_estimator(ax, t_on)
        _style(ax, f"{AXIS_LABELS[name]} error (rad)")
    return _finish(fig, axes, "Attitude tracking errors (paper Fig. 3)", log)


def position_response(log: RunLog) -> Figure:
    """Fig. 4: x, y (m) and the height above the start z - z(0) (m, as the paper plots it,
    from 0 to the hover height) against their references; wind intervals shaded."""
    s, r = log.topics["/quad/state"], log.topics["/quad/reference"]
    fig, axes = _panels(3)
    _mark_wind(axes, log)
    z0 = float(s["z"][0]) if len(s["z"]) else 0.0
    for ax, name in zip(axes, "xyz", strict=True):
        origin = z0 if name == "z" else 0.0
        shown = "z − z(0)" if name == "z" else name
        ax.plot(s["t"], r[name] - origin, "k--", linewidth=1.0, label=f"{shown} reference")
        ax.plot(s["t"], s[name] - origin, linewidth=1.0, label=shown)
        _style(ax, f"{name} (m)" if name != "z" else "height above start (m)")
    axes[-1].annotate(f"z(0) = {z0:.3f} m (CoM height at the start)", xy=(0.01, 0.95),
                      xycoords="axes fraction", va="top", fontsize="small", color="0.3")
    return _finish(fig, axes, "Position tracking response (paper Fig. 4)", log)


def position_errors(log: RunLog) -> Figure:
    """Fig. 7: position tracking errors (m); wind intervals shaded."""
    s, r = log.topics["/quad/state"], log.topics["/quad/reference"]
    fig, axes = _panels(3)
    _mark_wind(axes, log)
    for ax, name in zip(axes, "xyz", strict=True):
        ax.plot(s["t"], s[name] - r[name], linewidth=1.0, label=f"e_{name} = {name} − {name}_d")
        _style(ax, f"e_{name} (m)")
    return _finish(fig, axes, "Position tracking errors (paper Fig. 7)", log)


def _zoom_start(log: RunLog, t: np.ndarray) -> float:
    """Where the rotor-force zoom starts, s: the first wind interval, else mid-run."""
    intervals = wind_intervals(log)
    start = intervals[0][0] if intervals else float(t[len(t) // 2])
    return max(float(t[0]), min(start, float(t[-1]) - ZOOM_S))


def rotor_forces(log: RunLog) -> Figure:
    """Rotor forces f1..f4 (N), commanded (mixer output) and applied (MuJoCo).

    Left, the whole run: per window of samples the band between the commanded force's
    minimum and maximum and the means of the commanded and applied forces (a force
    chattering at the control rate reads as a band, not a solid block); mixer saturation
    as a red strip along the top. Right, the first :data:`ZOOM_S` s of the first wind
    interval (or of mid-run): every sample.
    """
    c = log.topics["/quad/control"]
    t = log.topics["/quad/state"]["t"]
    fig = _figure((12.0, 7.0))
    grid = fig.add_gridspec(4, 2, width_ratios=(3.0, 1.2))
    left = [fig.add_subplot(grid[0, 0])]
    left += [fig.add_subplot(grid[i, 0], sharex=left[0]) for i in range(1, 4)]
    right = [fig.add_subplot(grid[0, 1])]
    right += [fig.add_subplot(grid[i, 1], sharex=right[0]) for i in range(1, 4)]
    saturated = c["saturated"].astype(bool)
    z0 = _zoom_start(log, t) if len(t) else 0.0
    zoom = (t >= z0) & (t <= z0 + ZOOM_S)
    for i, (ax, ax_zoom) in enumerate(zip(left, right, strict=True), start=1):
        if saturated.any():
            ax.fill_between(t, 0.92, 1, where=saturated, transform=ax.get_xaxis_transform(),
                            color="tab:red", alpha=0.7, step="post", linewidth=0,
                            label="mixer saturated (strip on top)", zorder=3)
        commanded = envelope(t, c[f"f{i}"])
        applied = envelope(t, c[f"f{i}_applied"])
        ax.fill_between(commanded.t, commanded.lo, commanded.hi, color="tab:blue", alpha=0.25,
                        step="post", linewidth=0, label="commanded, min..max per window")
        ax.step(commanded.t, commanded.mean, where="post", color="navy", linewidth=1.1,
                label="commanded, window mean")
        ax.step(applied.t, applied.mean, where="post", color="tab:orange", linewidth=0.9,
                linestyle="--", label="applied, window mean")
        ax.axvline(z0 + ZOOM_S / 2, color="tab:green", linewidth=2.0, alpha=0.7,
                   label="zoom (right)")
        ax.set_ylabel(f"f{i} (N)")
        ax.grid(True, alpha=0.3)
        ax_zoom.plot(t[zoom], c[f"f{i}"][zoom], ".-", color="tab:blue", markersize=2.5,
                     linewidth=0.6)
        ax_zoom.plot(t[zoom], c[f"f{i}_applied"][zoom], color="tab:orange", linewidth=0.9,
                     linestyle="--")
        ax_zoom.grid(True, alpha=0.3)
    for ax in (*left[:-1], *right[:-1]):
        ax.tick_params(labelbottom=False)
    right[0].set_title(f"zoom: every sample, {z0:.3f} .. {z0 + ZOOM_S:.3f} s",
                       fontsize="medium")
    right[-1].set_xlabel("time (s)")
    window_s = float(commanded.t[1] - commanded.t[0]) if len(commanded.t) > 1 else 0.0
    left[0].set_title(f"whole run, windows of {1e3 * window_s:.3g} ms", fontsize="medium")
    fig.legend(*left[0].get_legend_handles_labels(), loc="outside lower center", ncols=5,
               fontsize="small")
    return _finish(fig, left, "Rotor forces", log)


def sliding_and_estimate(log: RunLog) -> Figure | None:
    """Sliding variables s (eq. 24, rad) and disturbance estimates D-hat (eq. 32, N m).

    Args:
        log: the run log; the values are read from its controller topic
            (:attr:`RunLog.controller_topic`): ``s_phi, s_theta, s_psi`` and
            ``dhat_phi, dhat_theta, dhat_psi``.

    Returns:
        A figure with a panel for each of the two sets the controller logs (intsm: both;
        ntsm, smc: s only), or None when the log has neither (no controller topic, or a
        controller with other internals).
    """
    topic = log.controller_topic
    c = log.topics[topic] if topic is not None else {}
    sets = [(prefix, ylabel) for prefix, ylabel in (("s", "s (eq. 24, rad)"),
                                                     ("dhat", "D̂ (eq. 32, N m)"))
            if all(f"{prefix}_{name}" in c for name in AXES)]
    if not sets:
        return None
    t = c["log_time_ns"] * 1e-9   # the simulation time, s
    fig, axes = _panels(len(sets))
    for ax, (prefix, ylabel) in zip(axes, sets, strict=True):
        for name in AXES:
            if prefix == "s":
                ax.plot(t, c[f"s_{name}"], linewidth=0.7, label=f"s_{name}")
            else:
                ax.plot(t, c[f"dhat_{name}"], linewidth=1.0, label=f"D̂_{name}")
        if prefix == "dhat":
            _mark_estimator(ax, _estimator_start(log))
        _style(ax, ylabel)
    title = ("Sliding variables and disturbance estimates" if len(sets) == 2 else
             "Sliding variables" if sets[0][0] == "s" else "Disturbance estimates")
    return _finish(fig, axes, title, log)


#: File name -> the function that draws that figure of a run log (None: the log has nothing
#: for that figure, and no file is written).
FIGURES: dict[str, Callable[[RunLog], Figure | None]] = {
    "fig3_attitude_errors.png": attitude_errors,
    "fig4_position_response.png": position_response,
    "fig7_position_errors.png": position_errors,
    "rotor_forces.png": rotor_forces,
    "sliding_and_estimate.png": sliding_and_estimate,
}


def plot_log(log: RunLog, out_dir: Path) -> list[Path]:
    """Write every figure of :data:`FIGURES` for ``log`` into ``out_dir``.

    Args:
        log: the run log.
        out_dir: folder for the PNGs (created if missing).

    Returns:
        The paths written, in :data:`FIGURES` order; a figure the log has nothing for (e.g.
        ``sliding_and_estimate.png`` of a PID run) is left out.
    """
    figures = {name: fig for name, draw in FIGURES.items() if (fig := draw(log)) is not None}
    return save_figures(figures, out_dir, family=FIGURES)


def save_figures(figures: dict[str, Figure], out_dir: Path,
                 family: Iterable[str] = ()) -> list[Path]:
    """Every figure as ``out_dir/NAME`` (the folder created if missing), in order, once
    every path has been checked (:func:`_save`'s check): a refused path writes none.
    ``family``: every name this kind of plot writes; an earlier run's PNG under one of them
    is removed first (not a link), so that the folder never shows another run's figure
    beside these (one this log has nothing for, or one not yet redrawn when interrupted)."""
    from quad_vtol.paths import PNG_OUTPUT, check_output_file, remove_earlier_output

    for name in figures:
        check_output_file(out_dir / name, replaces=PNG_OUTPUT)
    for name in family:
        remove_earlier_output(out_dir / name, PNG_OUTPUT)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [_save(fig, out_dir / name) for name, fig in figures.items()]


def overlay(logs: dict[str, RunLog], out_dir: Path) -> list[Path]:
    """MuJoCo-vs-analytic overlays of position and attitude, and their differences."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    names = list(logs)
    fig = _figure((12.0, 7.5))
    axes = fig.subplots(3, 2, sharex=True)
    for row, (pos, ang) in enumerate(zip("xyz", AXES, strict=True)):
        for label in names:
            s = logs[label].topics["/quad/state"]
            axes[row, 0].plot(s["t"], s[pos], linewidth=0.9, label=label)
            axes[row, 1].plot(s["t"], s[ang], linewidth=0.9, label=label)
        for ax, label in ((axes[row, 0], f"{pos} (m)"), (axes[row, 1],
                                                          f"{AXIS_LABELS[ang]} (rad)")):
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    axes[0, 0].set_title("Position")
    axes[0, 1].set_title("Attitude")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center",
               ncols=len(names), fontsize="small")  # one legend: the same lines in every panel
    paths.append(_save(fig, out_dir / "overlay.png"))
    if len(names) == 2:
        a, b = (logs[n].topics["/quad/state"] for n in names)
        n = min(len(a["t"]), len(b["t"]))
        fig, axes = _panels(2)
        for pos in "xyz":
            axes[0].plot(a["t"][:n], a[pos][:n] - b[pos][:n], linewidth=0.8, label=f"Δ{pos}")
        for ang in AXES:
            axes[1].plot(a["t"][:n], wrap_angle(a[ang][:n] - b[ang][:n]), linewidth=0.8,
                         label=f"Δ{ang}")
        _style(axes[0], f"position {names[0]} − {names[1]} (m)")
        _style(axes[1], f"attitude {names[0]} − {names[1]} (rad)")
        paths.append(_save(_finish(fig, axes, "Difference between the two models"),
                           out_dir / "difference.png"))
    return paths
