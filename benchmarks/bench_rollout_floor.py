"""The physics floor of a batched sweep: the members' models rolled out open loop in C.

    python benchmarks/bench_rollout_floor.py [--sweep scenarios/sweeps/case2_256.toml]
                                             [--batch 128] [--repeats 3]

The floor of a sweep is the time MuJoCo alone takes for the same physics steps: every
member's own model (its vehicle variant), the sweep's integrator, step and duration, rolled
out by ``mujoco.rollout`` with constant hover controls from its start position raised 1 m
clear of the ground, level, no controller, no Python per step. Hover: every rotor gives
m g / 4 (its command m g / (4 gain), a weak rotor's too) and a lagged rotor starts at that
force, so the vehicle stays where it is and there is no contact to solve: the floor is, if
anything, low. (Until 2026-12-15 a lagged rotor started at zero force: those vehicles fell to the
ground, tipped over and rolled out in contact, ~1.5x dearer per step, which made the floor
of the realistic-vehicle tasks too high; :func:`roll_out` now reports such members.)

Each batch of members (the sweep executor's batch size) is rolled out by one call per 1000
steps on a persistent pool of one thread per core, the steps of all its members spread over
both cores.

Prints the floor in seconds and quad-steps per second. :func:`sweep_floor` is what
``bench_sweep.py`` measures beside the sweep itself.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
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


def member_models(scenarios: list) -> tuple[list[mujoco.MjModel], list[np.ndarray],
                                            list[np.ndarray], int]:
    """:func:`sweep_models` for any list of scenarios of one duration and step: each
    member's model, its full-physics start state (1 m up, level, a lagged rotor's force
    already at hover), its hover command per actuator (N, (nu,)) and the physics steps."""
    models, states, hover = [], [], []
    steps = 0
    for scenario in scenarios:
        flight = Flight.mujoco(scenario)
        plant = flight.plant
        model, data = plant.model, plant.data
        adr = plant.handles.qpos_adr
        data.qpos[adr + 2] += 1.0
        data.qpos[adr + 3:adr + 7] = (1.0, 0.0, 0.0, 0.0)   # level (a start tilt drifts off)
        command = np.zeros(model.nu)
        weight_share = flight.vehicle.mass * flight.vehicle.gravity / 4.0
        for actuator, gain in zip(plant.handles.actuators, plant.rotors.gain, strict=True):
            command[int(actuator)] = weight_share / gain        # every rotor gives m g / 4
            act = int(model.actuator_actadr[int(actuator)])
            if act >= 0:
                data.act[act] = command[int(actuator)]           # a lagged rotor: at hover
        mujoco.mj_forward(model, data)
        spec_bits = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state = np.empty(mujoco.mj_stateSize(model, spec_bits))
        mujoco.mj_getState(model, data, state, spec_bits)
        models.append(model)
        states.append(state)
        hover.append(command)
        steps = round(flight.scenario.sim.duration / plant.timestep)
    return models, states, hover, steps


#: A member of the floor whose body ends lower than this (m) fell, so it rolled out partly
#: in contact (reported: the floor is then not the free-flight one).
FALLEN_Z_M = 0.5


def body_pose_index(model: mujoco.MjModel) -> int:
    """Where the free body's qpos (position m, then quaternion) starts in a full-physics
    state vector (after the time)."""
    free = list(model.jnt_type).index(mujoco.mjtJoint.mjJNT_FREE)
    return 1 + int(model.jnt_qposadr[free])


def roll_out(models: list[mujoco.MjModel], states: list[np.ndarray], hover: list[np.ndarray],
             steps: int, batch: int, threads: int) -> float:
    """Wall seconds to roll every member out ``steps`` physics steps, ``batch`` at a time
    (a warning on stderr for members that fell, see FALLEN_Z_M)."""
    datas = [mujoco.MjData(models[0]) for _ in range(threads)]
    z = body_pose_index(models[0]) + 2               # the body's height in the state
    fallen = 0
    start = time.perf_counter()
    for lo in range(0, len(models), batch):
        group = models[lo:lo + batch]
        n = len(group)
        state = np.array(states[lo:lo + batch])
        control = np.array(hover[lo:lo + batch])[:, None, :]
        out = np.empty((n, CHUNK_STEPS, state.shape[1]))
        done = 0
        while done < steps:
            k = min(CHUNK_STEPS, steps - done)
            buf = out if k == CHUNK_STEPS else np.empty((n, k, state.shape[1]))
            rollout.rollout(group, datas, state, control, nstep=k, state=buf,
                            persistent_pool=True)
            state = buf[:, k - 1].copy()
            done += k
        fallen += int(np.count_nonzero(state[:, z] < FALLEN_Z_M))
    elapsed = time.perf_counter() - start
    rollout.shutdown_persistent_pool()
    if fallen:
        print(f"warning: {fallen} of {len(models)} members fell during the floor's roll-out "
              "(in contact: the floor is too high)", file=sys.stderr)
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
