"""Short failure clips for the benchmark report: a run re-flown and the last seconds before its
failure rendered offscreen (EGL) into a small H.264 MP4, returned as bytes."""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

#: Seconds of flight a clip shows, ending at the failure (or at the end of the run).
CLIP_S = 3.0
#: Frame size (px) and rate (frames per simulated second) of a clip.
CLIP_WIDTH, CLIP_HEIGHT, CLIP_FPS = 320, 240, 15


def failure_clip(scenario: str | os.PathLike[str], overrides: Sequence[str],
                 failure_s: float = math.inf, *, seconds: float = CLIP_S) -> bytes:
    """Re-fly ``scenario`` with ``overrides`` (no log) and render the ``seconds`` s before
    ``failure_s`` (s of simulated time; inf: the end of the run).

    Args:
        scenario: the scenario file. overrides: ``--set`` overrides (a benchmark member's).
        failure_s: when the run failed, s. seconds: length of the clip, s.

    Returns:
        The MP4 file's bytes (CLIP_WIDTH x CLIP_HEIGHT, CLIP_FPS, the chase camera).

    Raises:
        RenderError: no GL context (MUJOCO_GL), no encoder.
    """
    from quad_vtol.viz.render import Recording, VideoOptions, render_video, simulate

    source = simulate(scenario, overrides)
    rec = source.recording
    end = min(failure_s, float(rec.time_s[-1]))
    keep = np.flatnonzero(rec.time_s >= end - seconds)
    source.recording = Recording(**{name: np.ascontiguousarray(getattr(rec, name)[keep])
                                    for name in ("time_s", "position_m", "quat_wxyz",
                                                 "reference_m", "rotor_force_n",
                                                 "wind_force_n")})
    options = VideoOptions(width=CLIP_WIDTH, height=CLIP_HEIGHT, fps=CLIP_FPS, camera="chase",
                           quality="draft")
    with tempfile.TemporaryDirectory(prefix="quad-vtol-clip-") as folder:
        path = Path(folder) / "clip.mp4"
        render_video(source, path, options)
        return path.read_bytes()
