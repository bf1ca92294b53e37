"""``quad-vtol sweep``: many runs of one base scenario (docs/sweeps.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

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


def _progress_bar(total: int):
    """A tqdm bar of finished runs on a terminal, nothing otherwise: (callback, close)."""
    if not sys.stderr.isatty():
        return None, lambda: None
    from tqdm import tqdm

    bar = tqdm(total=total, unit="run", leave=False, dynamic_ncols=True)
    failed = 0

    def update(row: dict[str, Any]) -> None:
        nonlocal failed
        failed += row["status"] != "completed"
        bar.set_postfix_str(f"not completed: {failed}", refresh=False)
        bar.update(1)

    return update, bar.close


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
    from quad_vtol.cli.main import EXIT_OK
    from quad_vtol.studies.sweep import load_sweep, run_sweep

    spec = load_sweep(args.sweep)
    progress, close = _progress_bar(spec.runs)
    try:
        result = run_sweep(spec, Path(args.out), executor=args.executor, workers=args.workers,
                           logs=args.logs, force=args.force, scheduler=args.scheduler,
                           progress=progress, plots=not args.no_plots)
    finally:
        close()
    print(f"{spec.path}: {spec.runs} runs of {spec.base}")
    print(format_summary(result.summary))
    print(f"results: {Path(args.out) / 'runs.csv'}, {Path(args.out) / 'summary.json'}")
    # a member that diverged or failed is a result (a row), not a failure of the sweep
    return EXIT_OK
