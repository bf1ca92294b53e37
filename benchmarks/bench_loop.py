"""Closed-loop speed against the bare MuJoCo loop, all measured in this one process.

    python benchmarks/bench_loop.py [--scenario scenarios/case2_vtol.toml] [--repeats 5]
                                    [--duration 30] [--json out.json]

Rows (medians of ``--repeats``; each repeat builds its own model):
  bare mj_step     the scenario's model, integrator and step; constant hover ctrl, no Python
                   work besides the loop calling mujoco.mj_step
  closed loop      Flight.run without a log (controller, mixer, disturbances, checks,
                   recording)
  closed loop+log  the same writing the full-rate MCAP log (quad_vtol.sim.logged_run.run_with_log)
  analytic model   Flight.analytic(...).run without a log (the paper's eq. 1-2, RK4)
  batch, per member  the batch plant flying --batch-members copies of the scenario (mass spread
                   +-20 % so the controller's arrays differ) flown --batch-duration seconds,
                   wall time / members, scaled to --duration: what one run costs inside the
                   sweep executor's batches
Ratios are against the bare loop of the same run of this script; the machine is printed.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

import mujoco

from quad_vtol.scenario.params import load_scenario
from quad_vtol.sim.flight import Flight
from quad_vtol.sim.logged_run import run_with_log

ROOT = Path(__file__).resolve().parent.parent


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def bare_loop(scenario, steps: int) -> float:
    flight = Flight.mujoco(scenario)
    model, data = flight.plant.model, flight.plant.data
    data.ctrl[:] = flight.vehicle.mass * flight.vehicle.gravity / 4.0
    data.qpos[flight.plant.handles.qpos_adr + 2] += 1.0  # clear of the ground, like the flight
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return time.perf_counter() - start


def batch_per_member(path: str, members: int, duration: float) -> float:
    """Wall seconds per member of a batch (the batch plant) flying ``members`` variants for
    ``duration`` (building the members' models not included)."""
    masses = [1.5 * (0.8 + 0.4 * i / max(members - 1, 1)) for i in range(members)]
    scenarios = [load_scenario(path, [f"sim.duration={duration!r}", f"vehicle.mass={m!r}"])
                 for m in masses]
    from quad_vtol.sim.batch import fly_group

    flights = [Flight.mujoco(s) for s in scenarios]
    return timed(lambda: fly_group(flights)) / members


def timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "case2_vtol.toml"))
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--json", help="write the results here")
    parser.add_argument("--batch-members", type=int, default=64)
    parser.add_argument("--batch-duration", type=float, default=3.0)
    args = parser.parse_args()
    scenario = load_scenario(args.scenario, [f"sim.duration={args.duration!r}"])
    steps = round(args.duration / scenario.sim.timestep)
    tmp = Path(tempfile.mkdtemp())
    rows: dict[str, list[float]] = {"bare mj_step": [], "closed loop": [],
                                    "closed loop + MCAP log": [], "analytic model": [],
                                    f"batch of {args.batch_members}, per member": []}
    for i in range(args.repeats):
        rows["bare mj_step"].append(bare_loop(scenario, steps))
        runner = Flight.mujoco(scenario)
        rows["closed loop"].append(timed(runner.run))
        runner = Flight.mujoco(scenario)
        rows["closed loop + MCAP log"].append(
            timed(lambda runner=runner, i=i: run_with_log(runner, tmp / f"run{i}.mcap")))
        analytic = Flight.analytic(scenario)
        rows["analytic model"].append(timed(analytic.run))
        rows[f"batch of {args.batch_members}, per member"].append(
            batch_per_member(args.scenario, args.batch_members, args.batch_duration)
            * args.duration / args.batch_duration)
    bare = statistics.median(rows["bare mj_step"])
    result = {
        "machine": {"cpu": cpu_model(), "cores": os.cpu_count(),
                    "python": platform.python_version(), "mujoco": mujoco.__version__},
        "scenario": Path(args.scenario).name, "simulated_s": args.duration, "physics_steps": steps,
        "integrator": scenario.sim.integrator, "timestep_s": scenario.sim.timestep,
        "repeats": args.repeats,
        "rows": {name: {"median_s": statistics.median(v), "min_s": min(v), "max_s": max(v),
                        "us_per_step": 1e6 * statistics.median(v) / steps,
                        "ratio_to_bare": statistics.median(v) / bare,
                        "real_time_factor": args.duration / statistics.median(v)}
                 for name, v in rows.items()},
    }
    print(f"{result['machine']['cpu']}, {result['machine']['cores']} cores, Python "
          f"{result['machine']['python']}, MuJoCo {result['machine']['mujoco']}")
    print(f"{result['scenario']}: {args.duration:g} s simulated, {steps} {scenario.sim.integrator} "
          f"steps of {scenario.sim.timestep:g} s, median of {args.repeats}")
    print(f"{'':<24}{'median s':>10}{'µs/step':>10}{'x bare':>8}{'x real time':>13}")
    for name, r in result["rows"].items():
        print(f"{name:<24}{r['median_s']:>10.3f}{r['us_per_step']:>10.1f}"
              f"{r['ratio_to_bare']:>8.2f}{r['real_time_factor']:>13.1f}")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
