"""The physics floor of a batched sweep: N vehicles stepped in C by ``mujoco.rollout``.

    python benchmarks/bench_rollout_floor.py [--runs 256] [--periods 1000] [--repeats 3]

Each call steps every vehicle one 1 ms RK4 step from the previous state with constant hover
controls (what a batched closed loop would do once per control period, with no controller
cost at all), on a persistent pool of one thread per core. Prints quad-steps per second;
a 256-run, 30 s sweep needs 7.68 M quad-steps, so its time is at least 7.68e6 / that.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import mujoco
import numpy as np
from mujoco import rollout

from quad_vtol.scenario.params import VehicleParams
from quad_vtol.vehicle.model import build


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=256)
    parser.add_argument("--periods", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    n = args.runs
    models = [build(VehicleParams(mass=1.2 + 0.6 * i / max(n - 1, 1)))[0] for i in range(n)]
    threads = os.cpu_count() or 1
    datas = [mujoco.MjData(models[0]) for _ in range(threads)]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    control_spec = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED
    start = mujoco.MjData(models[0])
    start.qpos[2] = 1.0
    s0 = np.empty(mujoco.mj_stateSize(models[0], spec))
    mujoco.mj_getState(models[0], start, s0, spec)
    control = np.zeros((n, 1, mujoco.mj_stateSize(models[0], control_spec)))
    control[:, 0, :4] = 1.5 * 9.81 / 4.0
    out = np.empty((n, 1, len(s0)))
    sensors = np.empty((n, 1, models[0].nsensordata))
    rates = []
    for _ in range(args.repeats):
        state = np.tile(s0, (n, 1))
        t0 = time.perf_counter()
        for _ in range(args.periods):
            rollout.rollout(models, datas, state, control, control_spec=control_spec,
                            skip_checks=True, nstep=1, state=out, sensordata=sensors,
                            persistent_pool=True)
            state = out[:, 0, :]
        rates.append(n * args.periods / (time.perf_counter() - t0))
    rollout.shutdown_persistent_pool()
    rate = statistics.median(rates)
    print(f"{n} vehicles x {args.periods} periods, {threads} threads: median "
          f"{rate:,.0f} quad-steps/s (runs: {', '.join(f'{r:,.0f}' for r in rates)}); "
          f"a 256 x 30 s sweep needs >= {7.68e6 / rate:.0f} s")


if __name__ == "__main__":
    main()
