"""``quad-vtol render (SCENARIO.toml | RUN.mcap) --out VIDEO.mp4``: offscreen H.264 video.

Thin: parse, call :mod:`quad_vtol.viz.render`, print. Options and defaults: ``docs/render.md``.
"""

from __future__ import annotations

import argparse
import os
import sys

from quad_vtol.cli.main import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    add_debug_flag,
    as_duration_error,
    with_duration,
)
from quad_vtol.cli.progress import ProgressBar
from quad_vtol.errors import ScenarioError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``render`` subcommand."""
    p = subparsers.add_parser("render", help="offscreen H.264 video of a scenario or a run log")
    p.add_argument("input", help="scenario TOML file (simulated first) or MCAP run log (replayed)")
    p.add_argument("--out", required=True, help="MP4 file to write")
    p.add_argument("--duration", type=float, help="seconds of flight to show (default: all; "
                   "for a scenario also the simulated time, default sim.duration)")
    p.add_argument("--fps", type=int, default=30, help="frames per second (default 30)")
    p.add_argument("--width", type=int, default=640, help="frame width, px (even; default 640)")
    p.add_argument("--height", type=int, default=480,
                   help="frame height, px (even; default 480)")
    p.add_argument("--camera", default="chase",
                   help="chase (follows the vehicle), side (fixed) or split (both); default chase")
    p.add_argument("--quality", default="fast", choices=("draft", "fast", "full"),
                   help="draft: no anti-aliasing; fast (default): anti-aliased, no shadows or "
                        "reflections; full: the scene's shadows and floor reflection")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key (TOML value); scenario input only")
    add_debug_flag(p)
    p.set_defaults(func=cmd_render)


def cmd_render(args: argparse.Namespace) -> int:
    from quad_vtol.paths import check_output_file
    from quad_vtol.viz import render

    check_output_file(args.out, inputs=[args.input],     # the video writer creates folders
                      replaces=render.MP4_OUTPUT)
    existed = os.path.lexists(args.out)     # an earlier video there, kept if interrupted
    options = render.VideoOptions(width=args.width, height=args.height, fps=args.fps,
                                  camera=args.camera, duration=args.duration,
                                  quality=args.quality)
    total = 0.0  # a log is read, not simulated: no bar
    overrides, label = list(args.overrides), None
    if args.input.lower().endswith(".toml"):
        from quad_vtol.sim.flight import load_flight_scenario

        overrides, label = with_duration(args.overrides, args.duration)
        try:
            scenario = load_flight_scenario(args.input, overrides)  # bad input: before the run
        except ScenarioError as exc:
            raise as_duration_error(exc, args.duration, label) from None
        total = scenario.sim.duration
    try:
        with ProgressBar(total, "sim s", decimals=1, enabled=bool(total)) as bar:
            source = render.load_source(args.input, overrides, args.duration, bar.to,
                                        options.camera)
        frames = render.FramePlan.make(source.recording, options.fps, options.duration).n
        with ProgressBar(frames, "frame") as bar:
            stats = render.render_video(source, args.out, options, bar.to)
    except ScenarioError as exc:           # the rows' memory of a --duration too long
        raise as_duration_error(exc, args.duration, label) from None
    except render.RenderInterruptedError as exc:
        kept = (f"{exc.frames} frames kept in {exc.path}" if exc.path is not None
                else "no frame written")
        before = f"{args.out} is untouched" if existed else f"nothing written at {args.out}"
        print(f"quad-vtol: render interrupted: {kept}; {before}", file=sys.stderr)
        return EXIT_INTERRUPTED
    args.finished = f"the video {stats.path} is complete"
    note = "" if source.status == "completed" else f" (run {source.status})"
    print(f"{source.name}{note}: {stats.frames} frames, {stats.duration_s:.2f} s at "
          f"{options.fps} frames/s, {stats.width}x{stats.height} {options.camera}, "
          f"{stats.codec} -> {stats.path}")
    for damaged in source.damaged:
        print(f"note: {args.input}: {damaged}: skipped", file=sys.stderr)
    return EXIT_OK
