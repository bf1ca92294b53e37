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
from pathlib import Path

import numpy as np

from quad_vtol.log import RunLog

os.environ.setdefault("MPLBACKEND", "Agg")

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

FIGSIZE = (10.0, 6.5)   # inches; at DPI this is 1000 x 650 px
DPI = 100
AXES = ("phi", "theta", "psi")
AXIS_LABELS = {"phi": "roll φ", "theta": "pitch θ", "psi": "yaw ψ"}


def _wrap(x: np.ndarray) -> np.ndarray:
    return (x + np.pi) % (2.0 * np.pi) - np.pi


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
        ax.plot(s["t"], _wrap(s[name] - c[f"{name}_d"]), linewidth=0.8,
                label=f"e_{name} = {name} − {name}_d")
        _mark_estimator(ax, t_on)
        ax.set_ylabel(f"{AXIS_LABELS[name]} error (rad)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right")
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title("Attitude tracking errors (paper Fig. 3)")
    return _save(fig, path)


def position_response(log: RunLog, path: Path) -> Path:
    """Fig. 4: x, y, z and their references (m)."""
    s, r = log.topics["/quad/state"], log.topics["/quad/reference"]
    fig, axes = plt.subplots(3, 1, figsize=FIGSIZE, sharex=True)
    for ax, name in zip(axes, "xyz", strict=True):
        ax.plot(s["t"], r[name], "k--", linewidth=1.0, label=f"{name}_d (reference)")
        ax.plot(s["t"], s[name], linewidth=1.0, label=name)
        ax.set_ylabel(f"{name} (m)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right")
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title("Position tracking response (paper Fig. 4)")
    return _save(fig, path)


def position_errors(log: RunLog, path: Path) -> Path:
    """Fig. 7: position tracking errors (m), with disturbance force on a twin axis."""
    s, r = log.topics["/quad/state"], log.topics["/quad/reference"]
    d = log.topics["/quad/disturbance"]
    fig, axes = plt.subplots(3, 1, figsize=FIGSIZE, sharex=True)
    for ax, name in zip(axes, "xyz", strict=True):
        ax.plot(s["t"], s[name] - r[name], linewidth=1.0, label=f"e_{name} = {name} − {name}_d")
        ax.set_ylabel(f"e_{name} (m)")
        ax.grid(True, alpha=0.3)
        force = d[f"f{name}"]
        if np.any(force != 0):
            twin = ax.twinx()
            twin.fill_between(s["t"], 0, force, color="tab:orange", alpha=0.15, step="post",
                              label=f"wind F_{name}")
            twin.set_ylabel(f"F_{name} (N)")
            twin.legend(loc="lower right")
        ax.legend(loc="upper right")
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title("Position tracking errors (paper Fig. 7)")
    return _save(fig, path)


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
        ax.set_ylabel(f"f{i} (N)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="small")
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title("Rotor forces")
    return _save(fig, path)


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
    ax_s.set_ylabel("s (eq. 24, rad)")
    ax_d.set_ylabel("D̂ (eq. 32, N m)")
    ax_d.set_xlabel("time (s)")
    ax_s.set_title("Sliding variables and disturbance estimates")
    for ax in (ax_s, ax_d):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right")
    return _save(fig, path)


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
        axes[row, 0].set_ylabel(f"{pos} (m)")
        axes[row, 1].set_ylabel(f"{AXIS_LABELS[ang]} (rad)")
        for ax in axes[row]:
            ax.grid(True, alpha=0.3)
            ax.legend(loc="upper right", fontsize="small")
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
            axes[1].plot(a["t"][:n], _wrap(a[ang][:n] - b[ang][:n]), linewidth=0.8,
                         label=f"Δ{ang}")
        axes[0].set_ylabel(f"position {names[0]} − {names[1]} (m)")
        axes[1].set_ylabel(f"attitude {names[0]} − {names[1]} (rad)")
        axes[1].set_xlabel("time (s)")
        axes[0].set_title("Difference between the two models")
        for ax in axes:
            ax.grid(True, alpha=0.3)
            ax.legend(loc="upper right")
        paths.append(_save(fig, out_dir / "difference.png"))
    return paths
