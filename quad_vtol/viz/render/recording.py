"""The rows a video shows (:class:`Recording`, from a fresh simulation or a run log) and which
row each frame shows (:class:`FramePlan`: frame k at t_0 + k / fps, the row held then).

Frames: world z up; body FLU at the centre of mass; quaternions (w, x, y, z).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from quad_vtol.log.schemas import (
    CONTROL_TOPIC,
    DISTURBANCE_TOPIC,
    REFERENCE_TOPIC,
    STATE_TOPIC,
    TF_TOPIC,
)
from quad_vtol.sim.table import Trajectory

from .gl import RenderError


@dataclass(frozen=True)
class Recording:
    """The rows a video shows, one per control period, in time order.

    Attributes:
        time_s: (n,) simulation time, s.
        position_m: (n, 3) CoM position, world frame, m.
        quat_wxyz: (n, 4) attitude, body (FLU) to world, (w, x, y, z).
        reference_m: (n, 3) reference position, world frame, m.
        rotor_force_n: (n, 4) applied rotor forces f1..f4 (after limits and lag), N, along
            body z at the thrust sites.
        wind_force_n: (n, 3) disturbance force on the body, world frame, N.
    """

    time_s: np.ndarray
    position_m: np.ndarray
    quat_wxyz: np.ndarray
    reference_m: np.ndarray
    rotor_force_n: np.ndarray
    wind_force_n: np.ndarray

    @classmethod
    def from_trajectory(cls, traj: Trajectory) -> Recording:
        """The recorded rows of a run (``Flight.run().trajectory``)."""
        n = traj.n
        if n == 0:
            raise RenderError("the run recorded no control period: nothing to render")
        col = traj.column
        return cls(
            time_s=traj.time.copy(),
            position_m=np.column_stack([col("state", k) for k in ("x", "y", "z")]),
            quat_wxyz=traj.block("quat").copy(),
            reference_m=np.column_stack([col("reference", k) for k in ("x", "y", "z")]),
            rotor_force_n=np.column_stack([col("control", f"f{i}_applied") for i in range(1, 5)]),
            wind_force_n=np.column_stack([col("disturbance", k) for k in ("fx", "fy", "fz")]),
        )

    @classmethod
    def from_log(cls, topics: dict[str, dict[str, np.ndarray]], source: str = "") -> Recording:
        """The rows of a run log (``read_log(path).topics``), on /quad/state's time stamps.

        Each other topic is matched by ``log_time_ns`` (the row held at that time), so a log
        cut short mid-batch still replays; the attitude comes from /tf.
        """
        state = topics[STATE_TOPIC]
        stamps = state["log_time_ns"]
        if len(stamps) == 0:
            raise RenderError(f"{source}: the log has no {STATE_TOPIC} message: nothing to render")

        def held(topic: str, names: Sequence[str]) -> np.ndarray:
            rows = topics[topic]
            if len(rows["log_time_ns"]) == 0:
                raise RenderError(f"{source}: the log has no {topic} message")
            idx = _held_rows(rows["log_time_ns"], stamps)
            return np.column_stack([rows[name][idx] for name in names])

        return cls(
            time_s=state["t"].copy(),
            position_m=np.column_stack([state[k] for k in ("x", "y", "z")]),
            quat_wxyz=held(TF_TOPIC, ("qw", "qx", "qy", "qz")),
            reference_m=held(REFERENCE_TOPIC, ("x", "y", "z")),
            rotor_force_n=held(CONTROL_TOPIC, [f"f{i}_applied" for i in range(1, 5)]),
            wind_force_n=held(DISTURBANCE_TOPIC, ("fx", "fy", "fz")),
        )

    @property
    def span_s(self) -> float:
        """Time the rows cover, s: first to last row plus one row period (a 30 s run at
        1 kHz records t = 0 .. 29.999 s and covers 30 s)."""
        n = len(self.time_s)
        period = (self.time_s[-1] - self.time_s[0]) / (n - 1) if n > 1 else 0.0
        return float(self.time_s[-1] - self.time_s[0] + period)


def _held_rows(times: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Index of the last row with ``times <= at`` (zero-order hold; row 0 before the start)."""
    return np.clip(np.searchsorted(times, at, side="right") - 1, 0, len(times) - 1)


#: Frame times are compared with recorded times to this tolerance, s (summed 1 ms steps
#: drift by ~1e-11 s over a run).
TIME_TOL_S = 1e-9


@dataclass(frozen=True)
class FramePlan:
    """Which rows each frame shows: frame k is at t_0 + k / fps.

    Attributes:
        time_s: (n_frames,) frame times, s.
        rows: (n_frames,) the row held at each frame time.
        rotor_force_n: (n_frames, 4) mean applied rotor force over the rows since the
            previous frame, N (the rotors of the paper's Case 2 chatter at the control rate;
            the mean is the force that moves the vehicle over a frame); a frame with no new
            row since the previous one (frames faster than the control rate) shows its held
            row's force.
    """

    time_s: np.ndarray
    rows: np.ndarray
    rotor_force_n: np.ndarray

    @classmethod
    def make(cls, rec: Recording, fps: int, duration: float | None = None) -> FramePlan:
        """``round(duration * fps)`` frames, duration clamped to what was recorded."""
        span = rec.span_s if duration is None else min(duration, rec.span_s)
        n_frames = max(1, round(span * fps + TIME_TOL_S))
        t = rec.time_s[0] + np.arange(n_frames) / fps
        rows = _held_rows(rec.time_s, t + TIME_TOL_S)
        sums = np.vstack([np.zeros(4), np.cumsum(rec.rotor_force_n, axis=0)])
        start = np.minimum(np.concatenate([[-1], rows[:-1]]) + 1, rows)   # >= 1 row each
        mean = (sums[rows + 1] - sums[start]) / (rows + 1 - start)[:, None]
        return cls(time_s=t, rows=rows, rotor_force_n=mean)

    @property
    def n(self) -> int:
        return len(self.rows)
