"""The physics floor of a benchmark suite: every member's model rolled out open loop in C.

    python benchmarks/bench_suite_floor.py [--suite scenarios/suites/robust.toml] [--quick]

The same floor as ``bench_rollout_floor.py`` (each member's own model, its physics steps,
constant hover controls from its start raised 1 m, batches of 128 per call on one thread
per core), summed over the suite's tasks. Compare ``quad-vtol benchmark SUITE --out DIR``'s
wall time (its runs, not the report) with it, measured in the same sitting.
"""

from __future__ import annotations

import argparse
import os
import time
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
    args = parser.parse_args()
    suite = load_suite(args.suite)
    threads = os.cpu_count() or 1
    total, steps_total = 0.0, 0
    for task, members in expand(suite):
        scenarios = [load_scenario(task.scenario, member.overrides) for member in members]
        models, states, hover, steps = member_models(scenarios)
        start = time.perf_counter()
        roll_out(models, states, hover, steps, args.batch, threads)
        elapsed = time.perf_counter() - start
        total += elapsed
        steps_total += steps * len(models)
        print(f"{task.name}: {len(models)} members x {steps} steps: {elapsed:.1f} s", flush=True)
    print(f"{args.suite.name}: {steps_total:,} quad-steps on {threads} threads: floor "
          f"{total:.1f} s ({steps_total / total:,.0f} quad-steps/s)")


if __name__ == "__main__":
    main()
