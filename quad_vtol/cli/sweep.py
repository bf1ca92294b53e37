"""``quad-vtol sweep``: many runs of one base scenario (docs/sweeps.md)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from quad_vtol.cli.progress import ProgressBar

#: Metrics shown in the summary table after a sweep (quantiles over completed runs).
SUMMARY_METRICS = ("max_ez_m", "max_lateral_m", "max_tilt_rad", "saturation_fraction",
                   "rms_ez_m", "final_error_m")


def register(sub: argparse._SubParsersAction) -> None:
    from quad_vtol.cli.main import add_debug_flag
    from quad_vtol.studies.sweep import EXECUTORS

    sweep = sub.add_parser("sweep", help="many runs of one scenario with varied keys")
    sweep.add_argument("sweep", help="sweep TOML file (docs/sweeps.md)")
    sweep.add_argument("--out", required=True,
                       help="output folder (runs.csv, summary.json, plots/, logs/)")
    sweep.add_argument("--workers", type=int, help="parallel processes (default: CPU count)")
    sweep.add_argument("--executor", choices=sorted(EXECUTORS), default="batch",
                       help="batch (default: compatible members flown together, one batch "
                            "per worker process), local (one process per member at a time) "
                            "or a Dask cluster")
    sweep.add_argument("--scheduler", metavar="ADDR",
                       help="Dask scheduler address, e.g. tcp://HOST:8786 (default: a local "
                            "cluster of --workers processes)")
    sweep.add_argument("--logs", action="store_true",
                       help="write an MCAP log per run to OUT/logs/run_XXXX.mcap")
    sweep.add_argument("--force", action="store_true",
                       help="write into a non-empty --out (overwrites only the sweep's files)")
    sweep.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    add_debug_flag(sweep)
    sweep.set_defaults(func=cmd_sweep)


def _run_counter(bar: ProgressBar) -> Callable[[dict[str, Any]], None] | None:
    """The sweep's progress callback: one step per finished run, with the count of runs
    that did not complete after the bar; None when no bar shows."""
    if not bar.shown:
        return None
    failed = 0

    def update(row: dict[str, Any]) -> None:
        nonlocal failed
        failed += row["status"] != "completed"
        bar.note(f"not completed: {failed}")
        bar.advance()

    return update


def format_summary(summary: dict[str, Any]) -> str:
    """The sweep summary as aligned text: counts, speed, and p50/p95 of a few metrics."""
    statuses = ", ".join(f"{n} {s}" for s, n in sorted(summary["statuses"].items()))
    lines = [f"  runs               {summary['runs']} ({statuses or 'none finished'})",
             f"  success rate       {summary['success_rate']:.3g}",
             f"  wall time          {summary['wall_s']:.4g} s",
             f"  physics steps/s    {summary['quad_steps_per_s']:.4g}"]
    quantiles = summary["quantiles"]
    shown = [m for m in SUMMARY_METRICS if m in quantiles]
    if shown:
        width = max(len(m) for m in shown)
        lines.append(f"  {'metric':<{width}}  {'p5':>10}  {'p50':>10}  {'p95':>10}  "
                     "(completed runs)")
        lines += [f"  {m:<{width}}  {quantiles[m]['p5']:>10.4g}  {quantiles[m]['p50']:>10.4g}  "
                  f"{quantiles[m]['p95']:>10.4g}" for m in shown]
    return "\n".join(lines)


def cmd_sweep(args: argparse.Namespace) -> int:
    from quad_vtol.cli.main import EXIT_OK, warn_stale_staging
    from quad_vtol.paths import check_output_dir
    from quad_vtol.studies.sweep import load_sweep, run_sweep

    spec = load_sweep(args.sweep)
    check_output_dir(args.out)            # a folder that cannot be made: exit 2, one line
    with ProgressBar(spec.runs, "run") as bar:
        result = run_sweep(spec, Path(args.out), executor=args.executor, workers=args.workers,
                           logs=args.logs, force=args.force, scheduler=args.scheduler,
                           progress=_run_counter(bar), plots=not args.no_plots)
    args.finished = f"{args.out} holds the new sweep, whole"
    warn_stale_staging(args.out)           # after: bad input stays one line
    print(f"{spec.path}: {spec.runs} runs of {spec.base}")
    print(format_summary(result.summary))
    print(f"results: {Path(args.out) / 'runs.csv'}, {Path(args.out) / 'summary.json'}")
    # a member that diverged or failed is a result (a row), not a failure of the sweep
    return EXIT_OK
