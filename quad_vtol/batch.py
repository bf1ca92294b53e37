"""Many runs of one scenario family stepped together: one controller call for all of them.

:class:`BatchRunner` keeps one :class:`~quad_vtol.sim.MujocoRunner` (model, data, reference,
disturbances) per member and replaces the per-run Python of the closed loop by arrays with a
leading batch axis: the observation is read from every member's MjData into (n, ...) arrays,
the paper's controller is called once per control period on them (its functions broadcast; the
per-member gains and vehicle values are stacked), the mixer splits all wrenches at once, and
the physics steps of the members run on a thread pool (MuJoCo releases the GIL in mj_step).
The controller state, the zero-order hold and the recorded rows are those of the single-run
loop, so a member's metrics equal ``quad-vtol run`` of its scenario (the arithmetic is the same
elementwise arithmetic, written so that it does not depend on the batch size).

Members must share what is not a number of the controller or the vehicle: control period and
physics step, duration, reference, start position, the controller's switching law, estimator
switch-on, position loop, p/q and command filter, and the mixer. :func:`group_key` says which
members can share a batch.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from quad_vtol.control.controller import ControllerState, Observation, PaperController
from quad_vtol.errors import SimulationDivergedError
from quad_vtol.loop import RunResult, fill_rows
from quad_vtol.metrics import compute_metrics
from quad_vtol.params import Scenario
from quad_vtol.sim import MujocoRunner
from quad_vtol.trajectory import Trajectory

_STACKED = ("k1", "k2", "alpha", "r", "beta", "ks", "width", "gain", "inertia",
            "angular_damping", "drag_per_mass")


def group_key(scenario: Scenario) -> tuple:
    """Members with equal keys can be flown in one batch."""
    c = scenario.controller
    return (scenario.sim.timestep, scenario.sim.integrator, scenario.sim.duration,
            scenario.sim.tilt_limit, c.rate, c.switching, c.estimator, c.estimator_start,
            c.position_loop, c.p, c.q, c.filter_frequency, c.filter_damping, c.plant_model,
            scenario.reference, scenario.initial, scenario.vehicle.model,
            scenario.vehicle.rotor, scenario.vehicle.thrust_max)


def stack_controllers(controllers: Sequence[PaperController]) -> PaperController:
    """One controller whose gains and vehicle values have a leading member axis."""
    first = controllers[0]
    stacked = object.__new__(PaperController)
    stacked.__dict__.update(first.__dict__)
    for name in _STACKED:
        setattr(stacked, name, np.stack([np.broadcast_to(getattr(c, name), (3,))
                                         for c in controllers]))
    stacked.mass = np.array([c.mass for c in controllers])
    stacked._no_estimate = np.zeros((len(controllers), 3))
    return stacked


class BatchRunner:
    """Flies n compatible scenarios (equal :func:`group_key`) together."""

    def __init__(self, scenarios: Sequence[Scenario], threads: int = 2) -> None:
        keys = {group_key(s) for s in scenarios}
        if len(keys) != 1:
            raise ValueError("the scenarios of one batch must share group_key()")
        self.runners = [MujocoRunner(s) for s in scenarios]
        first = self.runners[0]
        if any(not np.array_equal(r.start_position, first.start_position)
               for r in self.runners):
            raise ValueError("the scenarios of one batch must start at the same position")
        self.n = len(self.runners)
        self.period = first.period
        self.reference = first.reference
        self.controller = stack_controllers([r.controller for r in self.runners])
        self.mixer = first.mixer
        self.threads = max(1, min(threads, self.n))

    def _observe(self, live: np.ndarray) -> tuple[Observation, np.ndarray, np.ndarray]:
        """Every live member's MujocoRunner.observe(), stacked along a member axis."""
        views = [self.runners[i].observe() for i in live]
        obs = Observation(*(np.stack(field) for field in zip(*(v[0] for v in views),
                                                               strict=True)))
        return obs, np.stack([v[1] for v in views]), np.stack([v[2] for v in views])

    def run(self, duration: float | None = None) -> list[RunResult]:
        """Fly every member; one RunResult per member, in order."""
        first = self.runners[0]
        duration = first.scenario.sim.duration if duration is None else duration
        n_periods = math.floor(duration / self.period + 1e-9)
        rows = _BatchRows(self.n, n_periods)
        status = ["completed"] * self.n
        reasons = [""] * self.n
        diverged_at: list[float | None] = [None] * self.n
        live = np.arange(self.n)
        wall0 = time.perf_counter()
        obs, _, _ = self._observe(live)
        cstate = self.controller.initial_state(obs, self.reference(first.time))
        controller, groups = self.controller, self._thread_groups(len(live))
        with ThreadPoolExecutor(self.threads) as pool:
            for k in range(n_periods):
                t = self.runners[live[0]].time
                obs, quat, omega = self._observe(live)
                ref = self.reference(t)
                out, cstate = controller.step(t, cstate, obs, ref)
                forces, saturated = self.mixer.forces_batch(out.wrench)
                applied = np.empty_like(forces)
                dist = np.empty((len(live), 6))

                def hold(group: list[int], forces: np.ndarray = forces,
                         applied: np.ndarray = applied, dist: np.ndarray = dist,
                         live: np.ndarray = live) -> None:
                    for j in group:
                        applied[j], dist[j] = self.runners[live[j]].hold_and_step(forces[j])

                list(pool.map(hold, groups))
                rows.record(live, k, t, obs, quat, omega, ref, out, forces, applied,
                            saturated, dist)
                failed = []
                for j in self._suspects(live, k):
                    i = live[j]
                    try:
                        self.runners[i].check(k)
                    except SimulationDivergedError as exc:
                        status[i], reasons[i], diverged_at[i] = "diverged", str(exc), exc.time_s
                        failed.append(j)
                if failed:
                    keep = np.setdiff1d(np.arange(len(live)), failed)
                    live = live[keep]
                    if len(live) == 0:
                        break
                    cstate = ControllerState(filter=cstate.filter[keep], d_hat=cstate.d_hat[keep])
                    controller, groups = self._subset(live), self._thread_groups(len(live))
        wall = time.perf_counter() - wall0
        results = []
        for i in range(self.n):
            traj = rows.trajectory(i)
            metrics = compute_metrics(traj, self.period)
            sim_time = traj.n * self.period
            metrics.update(wall_s=wall, sim_time_s=sim_time,
                           real_time_factor=sim_time / wall if wall > 0 else 0.0)
            if diverged_at[i] is not None:
                metrics["diverged_at_s"] = diverged_at[i]
            results.append(RunResult(status=status[i], metrics=metrics, trajectory=traj,
                                     reason=reasons[i]))
        return results

    def _thread_groups(self, n: int) -> list[list[int]]:
        """Member positions 0..n-1 dealt round-robin to the threads (empty groups dropped)."""
        return [g for g in (list(range(i, n, self.threads)) for i in range(self.threads)) if g]

    def _suspects(self, live: np.ndarray, k: int) -> np.ndarray:
        """Members whose full divergence check (MujocoRunner.check) must run after period k:
        all of them on the periods that read MuJoCo's warning counters, otherwise those whose
        state is non-finite, tilted past the limit or below the ground (vectorised screen of
        the same conditions), or whose time ran backwards (a MuJoCo reset)."""
        from quad_vtol.sim import GROUND_PENETRATION_LIMIT, WARNING_CHECK_EVERY

        if k % WARNING_CHECK_EVERY == 0:
            return np.arange(len(live))
        runners = [self.runners[i] for i in live]
        qpos = np.stack([r._qpos for r in runners])
        qvel = np.stack([r._qvel for r in runners])
        times = np.array([r.time for r in runners])
        quat = np.stack([r._quat for r in runners])
        r33 = 1.0 - 2.0 * (quat[:, 1] ** 2 + quat[:, 2] ** 2)
        bad = (~np.isfinite(qpos.sum(axis=1) + qvel.sum(axis=1))
               | (r33 < runners[0]._cos_tilt_limit)
               | (np.stack([r._pos[2] for r in runners]) < -GROUND_PENETRATION_LIMIT)
               | (times < (k + 0.5) * self.period))
        return np.nonzero(bad)[0]

    def _subset(self, live: np.ndarray) -> PaperController:
        """The stacked controller restricted to the members still flying."""
        if len(live) == self.n:
            return self.controller
        sub = object.__new__(PaperController)
        sub.__dict__.update(self.controller.__dict__)
        for name in (*_STACKED, "mass", "_no_estimate"):
            setattr(sub, name, getattr(self.controller, name)[live])
        return sub


class _BatchRows:
    """Rows of every member, (member, period, field), in the single-run layout."""

    def __init__(self, n: int, periods: int) -> None:
        self.template = Trajectory(0)
        self.state = np.zeros((n, periods, self.template.state.shape[1]))
        self.quat = np.zeros((n, periods, 4))
        self.reference = np.zeros((n, periods, self.template.reference.shape[1]))
        self.control = np.zeros((n, periods, self.template.control.shape[1]))
        self.saturated = np.zeros((n, periods), dtype=bool)
        self.disturbance = np.zeros((n, periods, self.template.disturbance.shape[1]))
        self.count = np.zeros(n, dtype=int)

    def record(self, live: np.ndarray, k: int, t: float, obs: Observation, quat: np.ndarray,
               omega: np.ndarray, ref: Any, out: Any, forces: np.ndarray, applied: np.ndarray,
               saturated: np.ndarray, dist: np.ndarray) -> None:
        m = len(live)
        state = np.empty((m, self.state.shape[2]))
        reference = np.empty((m, self.reference.shape[2]))
        control = np.empty((m, self.control.shape[2]))
        fill_rows(state, reference, control, t, obs, omega, ref, out, forces, applied)
        self.state[live, k] = state
        self.reference[live, k] = reference
        self.control[live, k] = control
        self.quat[live, k] = quat
        self.saturated[live, k] = saturated
        self.disturbance[live, k] = dist
        self.count[live] = k + 1

    def trajectory(self, i: int) -> Trajectory:
        traj = Trajectory(0)
        traj.state, traj.quat = self.state[i], self.quat[i]
        traj.reference, traj.control = self.reference[i], self.control[i]
        traj.saturated, traj.disturbance = self.saturated[i], self.disturbance[i]
        traj.n = int(self.count[i])
        return traj
