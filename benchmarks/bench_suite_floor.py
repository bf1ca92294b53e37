"""The physics floor of a benchmark suite: every member's model rolled out open loop in C.

    python benchmarks/bench_suite_floor.py [--suite scenarios/suites/robust.toml]
                                           [--against runs/robust]

The same floor as ``bench_rollout_floor.py`` (each member's own model, its physics steps,
constant hover controls from its start raised 1 m, batches of 128 per call on one thread
per core), summed over the suite's tasks. Compare ``quad-vtol benchmark SUITE --out DIR``'s
wall time with it, measured in the same sitting: with ``--against DIR`` (that benchmark's
``--out``) each task's floor is scaled to the physics steps its runs flew (``runs.csv``: a
failed run stops early) and the ratio of ``benchmark.json``'s ``wall_s`` (the runs) to their
sum is printed, and of ``wall_s + report_s`` (runs and report) where the report was made.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import time
from collections import Counter
from pathlib import Path

from bench_rollout_floor import member_models, roll_out

from quad_vtol.scenario.params import load_scenario
from quad_vtol.studies.benchmark.suite import expand, load_suite

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", type=Path,
                        default=ROOT / "scenarios" / "suites" / "robust.toml")
    parser.add_argument("--batch", type=int, default=128)
    parser.add_argument("--against", type=Path, default=None,
                        help="a benchmark's output folder: the floor of the steps it flew")
    args = parser.parse_args()
    if args.against is not None and not all((args.against / name).is_file()
                                            for name in ("runs.csv", "benchmark.json")):
        parser.error(f"--against {args.against}: expected a benchmark's output folder "
                     "(runs.csv and benchmark.json)")
    suite = load_suite(args.suite)
    threads = os.cpu_count() or 1
    flown = None if args.against is None else flown_steps(args.against / "runs.csv")
    total, steps_total, flown_floor = 0.0, 0, 0.0
    for task, members in expand(suite):
        scenarios = [load_scenario(task.scenario, member.overrides) for member in members]
        models, states, hover, steps = member_models(scenarios)
        start = time.perf_counter()
        roll_out(models, states, hover, steps, args.batch, threads)
        elapsed = time.perf_counter() - start
        total += elapsed
        steps_total += steps * len(models)
        line = f"{task.name}: {len(models)} members x {steps} steps: {elapsed:.1f} s"
        if flown is not None:
            share = flown[task.name] / (steps * len(models))
            flown_floor += elapsed * share
            line += f"; flown {share:.1%} of them: {elapsed * share:.1f} s"
        print(line, flush=True)
    print(f"{args.suite.name}: {steps_total:,} quad-steps on {threads} threads: floor "
          f"{total:.1f} s ({steps_total / total:,.0f} quad-steps/s)")
    if flown is not None:
        summary = json.loads((args.against / "benchmark.json").read_text())
        wall = summary["wall_s"]
        print(f"{args.against}: {sum(flown.values()):,} quad-steps flown, floor "
              f"{flown_floor:.1f} s; its runs took {wall:.1f} s: {wall / flown_floor:.2f}x "
              "the floor")
        if "report_s" in summary:          # benchmark.json records it since 2026-12-18
            both = wall + summary["report_s"]
            print(f"  with the report ({summary['report_s']:.1f} s): {both:.1f} s, "
                  f"{both / flown_floor:.2f}x the floor")


def flown_steps(runs_csv: Path) -> Counter:
    """The physics steps a benchmark's runs flew, per task (its ``runs.csv``)."""
    steps: Counter = Counter()
    with open(runs_csv, newline="") as file:
        for row in csv.DictReader(file):
            steps[row["task"]] += int(float(row["physics_steps"] or 0))
    return steps


if __name__ == "__main__":
    main()
