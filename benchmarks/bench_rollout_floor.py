"""The physics floor of a batched sweep: the members' models rolled out open loop in C.

    python benchmarks/bench_rollout_floor.py [--sweep scenarios/sweeps/case2_256.toml]
                                             [--batch 128] [--repeats 3]

The floor of a sweep is the time MuJoCo alone takes for the same physics steps: every
member's own model (its vehicle variant), the sweep's integrator, step and duration, rolled
out by ``mujoco.rollout`` with constant hover controls (the member's m g / 4 per rotor) from
its start state raised 1 m clear of the ground (no contact to solve, so the floor is, if
anything, low), no controller, no Python per step. Each batch of members (the sweep
executor's batch size) is rolled out by one call per 1000 steps on a persistent pool of one
thread per core, the steps of all its members spread over both cores.

Prints the floor in seconds and quad-steps per second. :func:`sweep_floor` is what
``bench_sweep.py`` measures beside the sweep itself.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

from quad_vtol.scenario.params import load_scenario
from quad_vtol.sim.flight import Flight
from quad_vtol.studies.sweep import expand, load_sweep

ROOT = Path(__file__).resolve().parent.parent
CHUNK_STEPS = 1000


def sweep_models(sweep: Path) -> tuple[list[mujoco.MjModel], list[np.ndarray], list[float], int]:
    """Every member's compiled model, initial full-physics state (raised 1 m), hover force
    per rotor (N), and the sweep's number of physics steps."""
    spec = load_sweep(sweep)
    return member_models([load_scenario(spec.base, task.overrides) for task in expand(spec)])


def member_models(scenarios: list) -> tuple[list[mujoco.MjModel], list[np.ndarray], list[float],
                                            int]:
    """:func:`sweep_models` for any list of scenarios of one duration and step."""
    models, states, hover = [], [], []
    steps = 0
    for scenario in scenarios:
        flight = Flight.mujoco(scenario)
        plant = flight.plant
        plant.data.qpos[plant.handles.qpos_adr + 2] += 1.0
        mujoco.mj_forward(plant.model, plant.data)
        spec_bits = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state = np.empty(mujoco.mj_stateSize(plant.model, spec_bits))
        mujoco.mj_getState(plant.model, plant.data, state, spec_bits)
        models.append(plant.model)
        states.append(state)
        hover.append(flight.vehicle.mass * flight.vehicle.gravity / 4.0)
        steps = round(flight.scenario.sim.duration / plant.timestep)
    return models, states, hover, steps


def roll_out(models: list[mujoco.MjModel], states: list[np.ndarray], hover: list[float],
             steps: int, batch: int, threads: int) -> float:
    """Wall seconds to roll every member out ``steps`` physics steps, ``batch`` at a time."""
    datas = [mujoco.MjData(models[0]) for _ in range(threads)]
    nu = models[0].nu
    start = time.perf_counter()
    for lo in range(0, len(models), batch):
        group = models[lo:lo + batch]
        n = len(group)
        state = np.array(states[lo:lo + batch])
        control = np.repeat(np.array(hover[lo:lo + batch])[:, None, None], nu, axis=2)
        out = np.empty((n, CHUNK_STEPS, state.shape[1]))
        done = 0
        while done < steps:
            k = min(CHUNK_STEPS, steps - done)
            buf = out if k == CHUNK_STEPS else np.empty((n, k, state.shape[1]))
            rollout.rollout(group, datas, state, control, nstep=k, state=buf,
                            persistent_pool=True)
            state = buf[:, k - 1].copy()
            done += k
    elapsed = time.perf_counter() - start
    rollout.shutdown_persistent_pool()
    return elapsed


def sweep_floor(sweep: Path, batch: int = 128, repeats: int = 3,
                threads: int | None = None) -> dict[str, float]:
    """Median floor (s) of ``repeats`` and the quad-steps per second it stands for."""
    models, states, hover, steps = sweep_models(sweep)
    threads = threads or os.cpu_count() or 1
    times = [roll_out(models, states, hover, steps, batch, threads) for _ in range(repeats)]
    floor = statistics.median(times)
    return {"floor_s": floor, "runs_s": times, "quad_steps": len(models) * steps,
            "quad_steps_per_s": len(models) * steps / floor, "threads": threads}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweep", type=Path,
                        default=ROOT / "scenarios" / "sweeps" / "case2_256.toml")
    parser.add_argument("--batch", type=int, default=128)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    floor = sweep_floor(args.sweep, args.batch, args.repeats)
    print(f"{args.sweep.name}: {floor['quad_steps']:,} quad-steps on {floor['threads']} threads: "
          f"floor {floor['floor_s']:.1f} s (median of {args.repeats}: "
          f"{', '.join(f'{t:.1f}' for t in floor['runs_s'])}), "
          f"{floor['quad_steps_per_s']:,.0f} quad-steps/s")


if __name__ == "__main__":
    main()
