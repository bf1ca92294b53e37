"""A sweep end to end against its physics floor, measured in the same sitting.

    python benchmarks/bench_sweep.py [--sweep scenarios/sweeps/case2_256.toml]
                                     [--workers 2] [--repeats 3] [--json out.json]

Each repeat runs ``quad-vtol sweep SWEEP --out TMP --workers N`` as a user would (a fresh
process: start-up, imports, building every member's model, flying, runs.csv, summary.json,
plots) and times it; then the floor: the same members' models and physics steps rolled out
open loop in C (``bench_rollout_floor.sweep_floor``). Prints the medians and their ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
from bench_loop import cpu_model
from bench_rollout_floor import sweep_floor

ROOT = Path(__file__).resolve().parent.parent


def timed_sweep(sweep: Path, workers: int, executor: str) -> float:
    """Wall seconds of one ``quad-vtol sweep`` in a fresh process."""
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "quad_vtol.cli", "sweep", str(sweep), "--out",
                        str(Path(tmp) / "out"), "--workers", str(workers), "--executor",
                        executor], check=True, stdout=subprocess.DEVNULL)
        return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweep", type=Path,
                        default=ROOT / "scenarios" / "sweeps" / "case2_256.toml")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--executor", default="batch")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", type=Path, help="write the results here")
    args = parser.parse_args()
    walls = [timed_sweep(args.sweep, args.workers, args.executor) for _ in range(args.repeats)]
    floor = sweep_floor(args.sweep, repeats=args.repeats)
    wall = statistics.median(walls)
    result = {"sweep": args.sweep.name, "executor": args.executor, "workers": args.workers,
              "machine": {"cores": os.cpu_count(), "python": platform.python_version(),
                          "mujoco": mujoco.__version__, "cpu": cpu_model()},
              "sweep_s": walls, "sweep_median_s": wall, **floor,
              "ratio": wall / floor["floor_s"]}
    print(f"{args.sweep.name}, {args.executor} executor, {args.workers} workers: sweep median "
          f"{wall:.1f} s ({', '.join(f'{w:.1f}' for w in walls)}); floor "
          f"{floor['floor_s']:.1f} s ({floor['quad_steps_per_s']:,.0f} quad-steps/s); "
          f"ratio {result['ratio']:.2f}")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
