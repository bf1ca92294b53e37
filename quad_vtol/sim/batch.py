"""Many runs of one scenario family flown together in one process, each bit-identical to
flying it alone.

Why: per control period a single run spends about three physics steps' worth of Python on
the controller, the mixer, the observation and the recording (docs/performance.md). The
control laws are elementwise (:mod:`quad_vtol.control.elementwise`), so :class:`BatchRunner`
calls them once per period on arrays with one entry per member, which costs a fraction of a
step per member; what stays per member is its own MuJoCo data: writing ctrl and
``xfrc_applied``, ``mj_step`` and reading the state back. Sweeps run one batch per worker
process (``mj_step`` holds the GIL, so threads would not add cores; ``mujoco.rollout`` would,
but it does not keep each member's constraint-solver warm start and so is not bit-identical).

Exactness: each member keeps its own MjData, elementwise IEEE arithmetic gives the same bits
on arrays as on floats, and the transcendental functions of ARRAY_OPS are the C library's,
as in a single run; disturbances, saturated mixer requests and divergence checks go through
the single-run code member by member. So every member's rows, hence metrics, equal
``quad-vtol run`` of its scenario exactly (tested).

Members must share what is not a number of the controller or the vehicle: control period and
physics step, duration, reference, start, the controller's switching law, estimator switch-on,
position loop, p/q and command filter, and the mixer. :func:`group_key` says which members can
share a batch.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import mujoco
import numpy as np

from quad_vtol.control.controller import ControllerState, PaperController
from quad_vtol.control.elementwise import stack, stack_axes, take
from quad_vtol.errors import SimulationDivergedError
from quad_vtol.scenario.params import Scenario
from quad_vtol.sim.disturbances import stack_disturbances, take_disturbance
from quad_vtol.sim.loop import (
    RunResult,
    check_row_memory,
    control_periods,
    cos_tilt,
    period_row,
)
from quad_vtol.sim.metrics import compute_metrics
from quad_vtol.sim.mujoco_plant import (
    GROUND_PENETRATION_LIMIT,
    WARNING_CHECK_EVERY,
    MujocoRunner,
    observation,
)
from quad_vtol.sim.table import ROW_WIDTH, SATURATED_COLUMN, Trajectory
from quad_vtol.vehicle.kinematics import rotate

#: PaperController attributes that may differ between members (per-axis tuples; mass a number).
_PER_AXIS = ("k1", "k2", "alpha", "r", "beta", "ks", "width", "gain", "inertia",
             "angular_damping", "drag_per_mass", "gravity_up")


def group_key(scenario: Scenario) -> tuple:
    """Members with equal keys can be flown in one batch: what the batch shares (the clock,
    the reference and start, the structure of the controller). Everything else, the seed and
    the [sim] switches included, belongs to each member's own MujocoRunner; the mixers are
    compared when the batch is formed."""
    c, sim = scenario.controller, scenario.sim
    return (sim.timestep, sim.duration, sim.tilt_limit, c.rate, c.switching, c.estimator,
            c.estimator_start, c.position_loop, c.p, c.q, c.filter_frequency,
            c.filter_damping, scenario.reference, scenario.initial)


def stack_controllers(controllers: Sequence[PaperController]) -> PaperController:
    """One controller whose per-axis gains and vehicle values hold every member's (arrays
    where members differ)."""
    stacked = object.__new__(PaperController)
    stacked.__dict__.update(controllers[0].__dict__)
    for name in _PER_AXIS:
        setattr(stacked, name, stack_axes([getattr(c, name) for c in controllers]))
    stacked.mass = stack([c.mass for c in controllers])
    return stacked


def subset_controller(controller: PaperController, keep: np.ndarray) -> PaperController:
    """The stacked controller restricted to the members ``keep``."""
    sub = object.__new__(PaperController)
    sub.__dict__.update(controller.__dict__)
    for name in (*_PER_AXIS, "mass"):
        setattr(sub, name, take(getattr(controller, name), keep))
    return sub


def _mixer_numbers(runner: MujocoRunner) -> tuple[float, ...]:
    m = runner.mixer
    return (m.arm, m.yaw_moment_coeff, m.thrust_min, m.thrust_max)


class BatchRunner:
    """Flies n compatible scenarios (equal :func:`group_key`, equal mixers) together."""

    def __init__(self, scenarios: Sequence[Scenario]) -> None:
        if len({group_key(s) for s in scenarios}) != 1:
            raise ValueError("the scenarios of one batch must share group_key()")
        self.runners = [MujocoRunner(s) for s in scenarios]
        first = self.runners[0]
        if any(not np.array_equal(r.start_position, first.start_position)
               or _mixer_numbers(r) != _mixer_numbers(first) for r in self.runners):
            raise ValueError("the scenarios of one batch must share start position and mixer")
        self.n = len(self.runners)
        self.period = first.period
        self.substeps = first.substeps
        self.reference = first.reference
        self.controller = stack_controllers([r.controller for r in self.runners])
        self.mixer = first.mixer
        self._cos_tilt_limit = first._cos_tilt_limit
        self._plain = self.substeps == 1 and not any(
            r._euler_drag or r._cancel_gyroscopic for r in self.runners)
        self.disturbance = stack_disturbances([r.disturbance for r in self.runners])
        self._disturbance = self.disturbance   # the live members' (members drop out)

    def _state(self, live: Sequence[MujocoRunner]) -> tuple[np.ndarray, np.ndarray]:
        """(qpos, qvel) of the vehicle body of every live member: (m, 7) and (m, 6)."""
        return (np.array([r._body_qpos for r in live]), np.array([r._body_qvel for r in live]))

    def _hold_and_step(self, runners: Sequence[MujocoRunner], t: float, forces: np.ndarray,
                       quat: tuple) -> tuple[np.ndarray, np.ndarray]:
        """MujocoRunner.hold_and_step of every member: applied forces (m, 4) and disturbances
        (m, 6). With one physics step per period and none of the [sim] switches that add
        torques, the body-to-world rotation of the disturbance torque is done for all members
        at once (the same arithmetic); otherwise member by member."""
        if not self._plain:
            pairs = [r.hold_and_step(f) for r, f in zip(runners, forces, strict=True)]
            return np.array([a for a, _ in pairs]), np.array([d for _, d in pairs])
        if self._disturbance is not None:     # every member's disturbance in one call
            force, torque = self._disturbance(t)
            dist = np.empty((len(runners), 6))
            for c, value in enumerate((*force, *torque)):
                dist[:, c] = value
        else:
            dist = np.array([(*f, *tau) for f, tau in (r.disturbance(t) for r in runners)])
        world = rotate(quat, (dist[:, 3], dist[:, 4], dist[:, 5]))
        xfrc = np.column_stack((dist[:, :3], *world))
        applied = np.empty_like(forces)
        for j, r in enumerate(runners):
            r.actuate(forces[j])
            r._xfrc[:] = xfrc[j]
            mujoco.mj_step(r.model, r.data)
            applied[j] = r.applied_forces()
        return applied, dist

    def run(self, duration: float | None = None) -> list[RunResult]:
        """Fly every member; one RunResult per member, in order."""
        first = self.runners[0]
        duration = first.scenario.sim.duration if duration is None else duration
        n_periods = control_periods(duration, self.period)
        check_row_memory(n_periods, duration, runs=self.n)
        table = np.zeros((self.n, n_periods, ROW_WIDTH))
        count = np.zeros(self.n, dtype=int)
        status, reasons = ["completed"] * self.n, [""] * self.n
        diverged_at: list[float | None] = [None] * self.n
        live = np.arange(self.n)
        runners = list(self.runners)
        controller, self._disturbance = self.controller, self.disturbance
        wall0 = time.perf_counter()
        qpos, qvel = self._state(runners)
        obs, _, _ = observation(qpos.T, qvel.T)
        cstate = controller.initial_state(obs, self.reference(first.time))
        row = np.empty((self.n, ROW_WIDTH))
        for k in range(n_periods):
            t = runners[0].time
            obs, quat, omega = observation(qpos.T, qvel.T)
            ref = self.reference(t)
            out, cstate = controller.step(t, cstate, obs, ref)
            forces, saturated = self.mixer.forces_batch(out.wrench, len(runners))
            applied, dist = self._hold_and_step(runners, t, forces, quat)
            values = period_row(t, obs, quat, omega, ref, out, forces.T, applied.T, False,
                                dist.T)
            m = len(runners)
            for c, value in enumerate(values):
                row[:m, c] = value
            row[:m, SATURATED_COLUMN] = saturated
            table[live, k] = row[:m]
            count[live] = k + 1
            qpos, qvel = self._state(runners)
            failed = self._check(runners, live, k, qpos, qvel, status, reasons, diverged_at)
            if failed:
                keep = np.setdiff1d(np.arange(m), failed)
                live, runners = live[keep], [runners[j] for j in keep]
                if not runners:
                    break
                qpos, qvel = qpos[keep], qvel[keep]
                cstate = ControllerState(filter=take(cstate.filter, keep),
                                         d_hat=take(cstate.d_hat, keep))
                controller = subset_controller(self.controller, live)
                if self.disturbance is not None:
                    self._disturbance = take_disturbance(self.disturbance, live)
        wall = time.perf_counter() - wall0
        results = []
        for i in range(self.n):
            traj = Trajectory(0, table=table[i])
            traj.n = int(count[i])
            metrics = compute_metrics(traj, self.period)
            sim_time = traj.n * self.period
            metrics.update(wall_s=wall, sim_time_s=sim_time,
                           real_time_factor=sim_time / wall if wall > 0 else 0.0)
            if diverged_at[i] is not None:
                metrics["diverged_at_s"] = diverged_at[i]
            results.append(RunResult(status=status[i], metrics=metrics, trajectory=traj,
                                     reason=reasons[i]))
        return results

    def _check(self, runners: list[MujocoRunner], live: np.ndarray, k: int, qpos: np.ndarray,
               qvel: np.ndarray, status: list[str], reasons: list[str],
               diverged_at: list[float | None]) -> list[int]:
        """MujocoRunner.check for the members that may have failed after period k (all of
        them on the periods that read MuJoCo's warning counters; otherwise those a vectorised
        screen of the same conditions flags). Returns the positions (in ``runners``) of the
        members that diverged, recording their status."""
        if k % WARNING_CHECK_EVERY == 0:
            suspects = range(len(runners))
        else:
            r33 = cos_tilt(qpos[:, 4], qpos[:, 5])      # as loop.tilt_divergence
            times = np.array([r.time for r in runners])
            bad = (~np.isfinite(qpos.sum(axis=1) + qvel.sum(axis=1))
                   | (r33 < self._cos_tilt_limit) | (qpos[:, 2] < -GROUND_PENETRATION_LIMIT)
                   | (times < (k + 0.5) * self.period))
            suspects = np.nonzero(bad)[0]
        failed = []
        for j in suspects:
            try:
                runners[j].check(k)
            except SimulationDivergedError as exc:
                i = live[j]
                status[i], reasons[i], diverged_at[i] = "diverged", str(exc), exc.time_s
                failed.append(int(j))
        return failed
