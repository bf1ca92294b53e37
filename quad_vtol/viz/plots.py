"""The paper's figures from any run log, and MuJoCo-vs-analytic overlays (PNG, matplotlib).

Figures (file names): ``fig3_attitude_errors.png`` (Fig. 3: e_phi, e_theta, e_psi),
``fig4_position_response.png`` (Fig. 4: x, y, z against the reference),
``fig7_position_errors.png`` (Fig. 7: position tracking errors),
``rotor_forces.png`` (commanded vs applied, saturation shaded),
``sliding_and_estimate.png`` (s of eq. 24 and D-hat of eq. 32).
"""

from __future__ import annotations

import os
import tomllib
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from quad_vtol.control.intsm import wrap_angle
from quad_vtol.log import RunLog

os.environ.setdefault("MPLBACKEND", "Agg")

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

FIGSIZE = (10.0, 6.5)   # inches; at DPI this is 1000 x 650 px
DPI = 100
AXES = ("phi", "theta", "psi")
AXIS_LABELS = {"phi": "roll φ", "theta": "pitch θ", "psi": "yaw ψ"}


def _estimator_start(log: RunLog) -> float | None:
    """Time the estimator is switched on, from the log's scenario metadata (or None)."""
    text = log.metadata.get("scenario", {}).get("toml")
    if not text:
        return None
    controller = tomllib.loads(text).get("controller", {})
    return float(controller.get("estimator_start", 0.0)) if controller.get("estimator") else None


def _mark_estimator(ax: plt.Axes, t_on: float | None) -> None:
    if t_on is not None and t_on > 0:
        ax.axvline(t_on, color="0.3", linestyle="--", linewidth=1.0, label="estimator on")


def _style(ax: plt.Axes, ylabel: str, **legend: object) -> None:
    """Label, grid and legend (upper right unless ``loc`` is given) of one panel."""
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(**{"loc": "upper right", **legend})


def _finish(fig: plt.Figure, axes: Sequence[plt.Axes], title: str, path: Path) -> Path:
    """Time axis under the last panel of a column, the title over the first, saved."""
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title(title)
    return _save(fig, path)


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def attitude_errors(log: RunLog, path: Path) -> Path:
    """Fig. 3: attitude tracking errors e = angle - filtered desired angle (rad)."""
    s, c = log.topics["/quad/state"], log.topics["/quad/control"]
    t_on = _estimator_start(log)
    fig, axes = plt.subplots(3, 1, figsize=FIGSIZE, sharex=True)
    for ax, name in zip(axes, AXES, strict=True):
        ax.plot(s["t"], wrap_angle(s[name] - c[f"{name}_d"]), linewidth=0.8,
                label=f"e_{name} = {name} − {name}_d")
        _mark_estimator(ax, t_on)
        _style(ax, f"{AXIS_LABELS[name]} error (rad)")
    return _finish(fig, axes, "Attitude tracking errors (paper Fig. 3)", path)


def position_response(log: RunLog, path: Path) -> Path:
    """Fig. 4: x, y, z and their references (m)."""
    s, r = log.topics["/quad/state"], log.topics["/quad/reference"]
    fig, axes = plt.subplots(3, 1, figsize=FIGSIZE, sharex=True)
    for ax, name in zip(axes, "xyz", strict=True):
        ax.plot(s["t"], r[name], "k--", linewidth=1.0, label=f"{name}_d (reference)")
        ax.plot(s["t"], s[name], linewidth=1.0, label=name)
        _style(ax, f"{name} (m)")
    return _finish(fig, axes, "Position tracking response (paper Fig. 4)", path)


def position_errors(log: RunLog, path: Path) -> Path:
    """Fig. 7: position tracking errors (m), with disturbance force on a twin axis."""
    s, r = log.topics["/quad/state"], log.topics["/quad/reference"]
    d = log.topics["/quad/disturbance"]
    fig, axes = plt.subplots(3, 1, figsize=FIGSIZE, sharex=True)
    for ax, name in zip(axes, "xyz", strict=True):
        ax.plot(s["t"], s[name] - r[name], linewidth=1.0, label=f"e_{name} = {name} − {name}_d")
        force = d[f"f{name}"]
        if np.any(force != 0):
            twin = ax.twinx()
            twin.fill_between(s["t"], 0, force, color="tab:orange", alpha=0.15, step="post",
                              label=f"wind F_{name}")
            twin.set_ylabel(f"F_{name} (N)")
            twin.legend(loc="lower right")
        _style(ax, f"e_{name} (m)")
    return _finish(fig, axes, "Position tracking errors (paper Fig. 7)", path)


def rotor_forces(log: RunLog, path: Path) -> Path:
    """Rotor forces f1..f4 commanded (mixer output) and applied (MuJoCo), N."""
    c = log.topics["/quad/control"]
    t = log.topics["/quad/state"]["t"]
    fig, axes = plt.subplots(4, 1, figsize=FIGSIZE, sharex=True)
    saturated = c["saturated"].astype(bool)
    for i, ax in enumerate(axes, start=1):
        if saturated.any():
            ax.fill_between(t, 0, 1, where=saturated, transform=ax.get_xaxis_transform(),
                            color="tab:red", alpha=0.12, step="post", label="mixer saturated")
        ax.plot(t, c[f"f{i}"], linewidth=0.6, label=f"f{i} commanded")
        ax.plot(t, c[f"f{i}_applied"], linewidth=0.9, label=f"f{i} applied")
        _style(ax, f"f{i} (N)", fontsize="small")
    return _finish(fig, axes, "Rotor forces", path)


def sliding_and_estimate(log: RunLog, path: Path) -> Path:
    """Sliding variables s (eq. 24) and disturbance estimates D-hat (eq. 32, N m)."""
    c = log.topics["/quad/control"]
    t = log.topics["/quad/state"]["t"]
    t_on = _estimator_start(log)
    fig, (ax_s, ax_d) = plt.subplots(2, 1, figsize=FIGSIZE, sharex=True)
    for name in AXES:
        ax_s.plot(t, c[f"s_{name}"], linewidth=0.7, label=f"s_{name}")
        ax_d.plot(t, c[f"dhat_{name}"], linewidth=1.0, label=f"D̂_{name}")
    _mark_estimator(ax_d, t_on)
    _style(ax_s, "s (eq. 24, rad)")
    _style(ax_d, "D̂ (eq. 32, N m)")
    return _finish(fig, (ax_s, ax_d), "Sliding variables and disturbance estimates", path)


FIGURES = {
    "fig3_attitude_errors.png": attitude_errors,
    "fig4_position_response.png": position_response,
    "fig7_position_errors.png": position_errors,
    "rotor_forces.png": rotor_forces,
    "sliding_and_estimate.png": sliding_and_estimate,
}


def plot_log(log: RunLog, out_dir: Path) -> list[Path]:
    """Write every figure of :data:`FIGURES` for ``log`` into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return [draw(log, out_dir / name) for name, draw in FIGURES.items()]


def overlay(logs: dict[str, RunLog], out_dir: Path) -> list[Path]:
    """MuJoCo-vs-analytic overlays of position and attitude, and their differences."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    names = list(logs)
    fig, axes = plt.subplots(3, 2, figsize=(12.0, 7.5), sharex=True)
    for row, (pos, ang) in enumerate(zip("xyz", AXES, strict=True)):
        for label in names:
            s = logs[label].topics["/quad/state"]
            axes[row, 0].plot(s["t"], s[pos], linewidth=0.9, label=label)
            axes[row, 1].plot(s["t"], s[ang], linewidth=0.9, label=label)
        _style(axes[row, 0], f"{pos} (m)", fontsize="small")
        _style(axes[row, 1], f"{AXIS_LABELS[ang]} (rad)", fontsize="small")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    axes[0, 0].set_title("Position")
    axes[0, 1].set_title("Attitude")
    paths.append(_save(fig, out_dir / "overlay.png"))
    if len(names) == 2:
        a, b = (logs[n].topics["/quad/state"] for n in names)
        n = min(len(a["t"]), len(b["t"]))
        fig, axes = plt.subplots(2, 1, figsize=FIGSIZE, sharex=True)
        for pos in "xyz":
            axes[0].plot(a["t"][:n], a[pos][:n] - b[pos][:n], linewidth=0.8, label=f"Δ{pos}")
        for ang in AXES:
            axes[1].plot(a["t"][:n], wrap_angle(a[ang][:n] - b[ang][:n]), linewidth=0.8,
                         label=f"Δ{ang}")
        _style(axes[0], f"position {names[0]} − {names[1]} (m)")
        _style(axes[1], f"attitude {names[0]} − {names[1]} (rad)")
        paths.append(_finish(fig, axes, "Difference between the two models",
                             out_dir / "difference.png"))
    return paths
