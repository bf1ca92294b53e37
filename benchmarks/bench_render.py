"""Frames per second of ``quad-vtol render``: raw rendering vs. end to end (render + encode).

    python benchmarks/bench_render.py [--seconds 10] [--width 640] [--height 480] [--repeats 3]

Simulates Case 2 once (timed separately), then, in one process and on the same recording:
raw = render_frames only (pose, scene, draw, read pixels); end to end = render_video
(the same frames encoded to H.264 in the encoder thread, file written). Medians of
``--repeats`` runs; the machine is noisy.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from quad_vtol.viz import render

CASE2 = Path(__file__).resolve().parent.parent / "scenarios" / "case2_vtol.toml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="video length, s")
    parser.add_argument("--fps", type=int, default=30)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--camera", default="chase")
    parser.add_argument("--quality", default="fast")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()

    t0 = time.perf_counter()
    source = render.simulate(CASE2, duration=args.seconds)
    sim_s = time.perf_counter() - t0
    options = render.VideoOptions(width=args.width, height=args.height, fps=args.fps,
                                  camera=args.camera, quality=args.quality,
                                  duration=args.seconds)
    raw, e2e = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            n = sum(1 for _ in render.render_frames(source.model, source.handles,
                                                    source.recording, options))
            raw.append(n / (time.perf_counter() - t0))
            t0 = time.perf_counter()
            stats = render.render_video(source, Path(tmp) / "bench.mp4", options)
            e2e.append(stats.frames / (time.perf_counter() - t0))
            size_kib = stats.path.stat().st_size / 1024
    print(f"{args.width}x{args.height} {args.camera} quality={args.quality}, {n} frames "
          f"({args.seconds:g} s at {args.fps} frames/s), MUJOCO_GL={render.gl_backend()}")
    print(f"  simulation of {args.seconds:g} s     {sim_s:6.2f} s wall")
    print(f"  raw render (median)      {statistics.median(raw):6.1f} frames/s  "
          f"{[round(v, 1) for v in raw]}")
    print(f"  end to end (median)      {statistics.median(e2e):6.1f} frames/s  "
          f"{[round(v, 1) for v in e2e]}  ({size_kib:.0f} KiB)")


if __name__ == "__main__":
    main()
