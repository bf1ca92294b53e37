"""The MuJoCo runner: observe -> control -> mix -> actuate -> step (x n) -> record -> log.

The runner owns the loop. The controller is called once per control period and its output
is held for ``period / timestep`` physics steps (zero-order hold), so its internal state
advances once per period whatever the integrator (no ``mjcb_control``, which MuJoCo calls
once per integrator stage). Disturbances are written to ``xfrc_applied`` before every
physics step; nothing else touches MuJoCo's inputs.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from quad_vtol.control.controller import (
    ControllerState,
    ControlOutput,
    Observation,
    PaperController,
    ReferenceSample,
)
from quad_vtol.disturbances import make_disturbances
from quad_vtol.errors import SimulationDivergedError
from quad_vtol.kinematics import (
    body_rates_to_euler_rates,
    euler_to_quat_wxyz,
    tilt,
)
from quad_vtol.kinematics import quat_wxyz_to_euler as _quat_to_euler
from quad_vtol.metrics import compute_metrics
from quad_vtol.mixer import Mixer
from quad_vtol.model import FEET, Handles, Vehicle, build
from quad_vtol.params import Scenario
from quad_vtol.references import make_reference
from quad_vtol.trajectory import Trajectory

Progress = Callable[[float], None]

#: How many control periods are recorded between two hand-overs to the log writer.
LOG_BATCH = 250

#: Below this height (m) of the CoM under the ground the vehicle has fallen through it.
GROUND_PENETRATION_LIMIT = 0.05

#: MuJoCo's warning counters are read every this many control periods.
WARNING_CHECK_EVERY = 50


@dataclass
class RunResult:
    """Outcome of a run: status (completed, diverged, interrupted, error), metrics, rows."""

    status: str
    metrics: dict[str, Any]
    trajectory: Trajectory
    reason: str = ""
    error: BaseException | None = field(default=None, repr=False)


def make_controller(scenario: Scenario, vehicle: Vehicle) -> PaperController:
    """The paper's controller with the vehicle's physical values as its model."""
    return PaperController(scenario.controller, mass=vehicle.mass, inertia=vehicle.inertia,
                           translational_drag=vehicle.translational_drag,
                           angular_damping=vehicle.angular_damping, gravity=vehicle.gravity)


def steps_per_period(scenario: Scenario) -> int:
    """Physics steps per control period (validated to be a whole number)."""
    return round(1.0 / (scenario.controller.rate * scenario.sim.timestep))


class MujocoRunner:
    """Flies one scenario in MuJoCo."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.model, self.vehicle, self.handles = build(scenario.vehicle, scenario.sim)
        self.data = mujoco.MjData(self.model)
        self.controller = make_controller(scenario, self.vehicle)
        self.mixer = Mixer(self.vehicle.arm, self.vehicle.yaw_moment_coeff,
                           self.vehicle.thrust_min, self.vehicle.thrust_max)
        self.disturbance = make_disturbances(scenario.disturbance)
        self.substeps = steps_per_period(scenario)
        self.period = self.substeps * scenario.sim.timestep
        self.start_position = initial_com_position(self.model, self.handles, scenario)
        self.reference = make_reference(scenario.reference, self.start_position)
        self._h: Handles = self.handles
        self._cos_tilt_limit = math.cos(scenario.sim.tilt_limit)
        self.reset()

    # -------------------------------------------------------------- crossing points
    def reset(self) -> None:
        """Initial state of the scenario: at rest at ``initial`` (position and attitude)."""
        mujoco.mj_resetData(self.model, self.data)
        adr = self._h.qpos_adr
        self.data.qpos[adr:adr + 3] = self.start_position
        self.data.qpos[adr + 3:adr + 7] = euler_to_quat_wxyz(
            np.asarray(self.scenario.initial.attitude))
        mujoco.mj_forward(self.model, self.data)

    def observe(self) -> tuple[Observation, np.ndarray, np.ndarray]:
        """The controller's observation, the quaternion (w, x, y, z) and body rates (rad/s)."""
        adr, vadr = self._h.qpos_adr, self._h.qvel_adr
        qpos, qvel = self.data.qpos, self.data.qvel
        quat = qpos[adr + 3:adr + 7].copy()
        omega = qvel[vadr + 3:vadr + 6].copy()
        euler = _quat_to_euler(quat)
        obs = Observation(position=qpos[adr:adr + 3].copy(), velocity=qvel[vadr:vadr + 3].copy(),
                          euler=euler, euler_rate=body_rates_to_euler_rates(euler, omega))
        return obs, quat, omega

    def apply_disturbance(self, t: float, quat: np.ndarray) -> np.ndarray:
        """Write force (world) and torque (body, rotated to world) into xfrc_applied."""
        force, torque_body = self.disturbance(t)
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, quat)
        self.data.xfrc_applied[self._h.body, :3] = force
        self.data.xfrc_applied[self._h.body, 3:] = rot.reshape(3, 3) @ torque_body
        return np.concatenate([force, torque_body])

    def actuate(self, forces: np.ndarray) -> None:
        """Rotor force commands (N) into ctrl; MuJoCo applies limits and motor lag."""
        self.data.ctrl[self._h.actuators] = forces

    # -------------------------------------------------------------- loop
    def run(self, writer: Any = None, progress: Progress | None = None,
            duration: float | None = None) -> RunResult:
        """Fly the scenario; rows go to ``writer`` (a RunLogWriter) in batches if given.

        KeyboardInterrupt ends the run with status 'interrupted'; divergence with
        'diverged'; any other exception with 'error'. In every case the writer receives the
        rows recorded so far and is *not* finished here (the caller adds the summary).
        """
        duration = self.scenario.sim.duration if duration is None else duration
        n_periods = math.floor(duration / self.period + 1e-9)
        traj = Trajectory(n_periods)
        status, reason, error = "completed", "", None
        wall0 = time.perf_counter()
        logged = 0
        try:
            obs, _, _ = self.observe()
            cstate = self.controller.initial_state(obs, self.reference(self.data.time))
            warnings0 = int(np.sum(self.data.warning.number))
            for k in range(n_periods):
                cstate = self._period(k, traj, cstate)
                if writer is not None and traj.n - logged >= LOG_BATCH:
                    logged = write_rows(writer, traj, logged)
                if progress is not None and k % 100 == 0:
                    progress(self.data.time)
                self._check(k, warnings0)
        except SimulationDivergedError as exc:
            status, reason = "diverged", str(exc)
        except KeyboardInterrupt:
            status, reason = "interrupted", "interrupted by the user"
        except Exception as exc:  # recorded in the log; the caller reports it
            status, reason, error = "error", f"{type(exc).__name__}: {exc}", exc
        wall = time.perf_counter() - wall0
        if writer is not None:
            write_rows(writer, traj, logged)
        metrics = compute_metrics(traj, self.period)
        sim_time = traj.n * self.period
        metrics.update(wall_s=wall, sim_time_s=sim_time,
                       real_time_factor=sim_time / wall if wall > 0 else 0.0)
        return RunResult(status=status, metrics=metrics, trajectory=traj, reason=reason,
                         error=error)

    def hold_and_step(self, forces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Hold rotor commands ``forces`` (N) for one control period of physics steps, with
        the disturbance rewritten before each step. Returns the rotor forces MuJoCo applied
        (N, first step) and the disturbance [force world N, torque body N m] at the start."""
        data, adr = self.data, self._h.qpos_adr
        self.actuate(forces)
        dist = self.apply_disturbance(data.time, data.qpos[adr + 3:adr + 7])
        mujoco.mj_step(self.model, data)
        applied = data.actuator_force[self._h.actuators].copy()
        for _ in range(self.substeps - 1):
            self.apply_disturbance(data.time, data.qpos[adr + 3:adr + 7])
            mujoco.mj_step(self.model, data)
        return applied, dist

    def _period(self, k: int, traj: Trajectory, cstate: ControllerState) -> ControllerState:
        """One control period: record the state at t, command, hold it for the substeps."""
        t = self.data.time
        obs, quat, omega = self.observe()
        ref = self.reference(t)
        out, cstate = self.controller.step(t, cstate, obs, ref)
        forces, saturated = self.mixer.forces(out.wrench)
        applied, dist = self.hold_and_step(forces)
        _record(traj, k, t, obs, quat, omega, ref, out, forces, applied, saturated, dist)
        return cstate

    def _check(self, k: int, warnings0: int) -> None:
        """Raise SimulationDivergedError on a non-finite state, excessive tilt, falling through
        the ground or a MuJoCo warning (checked every WARNING_CHECK_EVERY periods; a
        warning that made MuJoCo reset the data shows at once as time running backwards)."""
        data = self.data
        t = data.time
        if not math.isfinite(float(data.qpos.sum() + data.qvel.sum())):
            raise SimulationDivergedError("non-finite state", t)
        if t < (k + 0.5) * self.period or k % WARNING_CHECK_EVERY == 0:
            warnings = int(np.sum(data.warning.number))
            if warnings > warnings0:
                kinds = [mujoco.mjtWarning(i).name for i, w in enumerate(data.warning)
                         if w.number > 0]
                raise SimulationDivergedError(f"MuJoCo warning {', '.join(kinds)}", t)
        adr = self._h.qpos_adr
        qx, qy = data.qpos[adr + 4], data.qpos[adr + 5]
        if 1.0 - 2.0 * (qx * qx + qy * qy) < self._cos_tilt_limit:
            angle = tilt(_quat_to_euler(data.qpos[adr + 3:adr + 7]))
            raise SimulationDivergedError(
                f"tilt {angle:.3f} rad beyond sim.tilt_limit = {self.scenario.sim.tilt_limit} rad",
                t)
        if data.qpos[adr + 2] < -GROUND_PENETRATION_LIMIT:
            raise SimulationDivergedError(
                f"fell through the ground (z = {data.qpos[adr + 2]:.3f} m)", t)


def initial_com_position(model: mujoco.MjModel, handles: Handles, scenario: Scenario
                         ) -> np.ndarray:
    """World CoM position at the start. initial.position's z is the height of the lowest
    landing-gear point above the ground (0: touching it), at the initial attitude."""
    data = mujoco.MjData(model)
    adr = handles.qpos_adr
    data.qpos[adr + 3:adr + 7] = euler_to_quat_wxyz(np.asarray(scenario.initial.attitude))
    mujoco.mj_kinematics(model, data)
    feet = [model.geom(name).id for name in FEET]
    lowest = min(data.geom_xpos[g, 2] - model.geom_size[g, 0] for g in feet)
    x, y, z = scenario.initial.position
    return np.array([x, y, data.qpos[adr + 2] + z - lowest])


def _record(traj: Trajectory, k: int, t: float, obs: Observation, quat: np.ndarray,
            omega: np.ndarray, ref: ReferenceSample, out: ControlOutput, forces: np.ndarray,
            applied: np.ndarray, saturated: bool, dist: np.ndarray) -> None:
    s = traj.state[k]
    s[0] = t
    s[1:4] = obs.position
    s[4:7] = obs.velocity
    s[7:10] = obs.euler
    s[10:13] = omega
    traj.quat[k] = quat
    r = traj.reference[k]
    r[0:3] = ref.position
    r[3:6] = ref.velocity
    r[6:9] = ref.acceleration
    r[9] = ref.psi
    c = traj.control[k]
    c[0] = out.thrust
    c[1:4] = out.torque
    c[4:7] = out.attitude_d
    c[7:10] = out.sliding
    c[10:13] = out.d_hat
    c[13:17] = forces
    c[17:21] = applied
    traj.saturated[k] = saturated
    traj.disturbance[k] = dist
    traj.n = k + 1


def write_rows(writer: Any, traj: Trajectory, start: int) -> int:
    """Hand rows [start, traj.n) to the log writer; returns the new start."""
    for k in range(start, traj.n):
        t_ns = round(traj.state[k, 0] * 1e9)
        writer.write_state(t_ns, traj.state[k])
        writer.write_reference(t_ns, traj.reference[k])
        writer.write_control(t_ns, traj.control[k], bool(traj.saturated[k]))
        writer.write_disturbance(t_ns, traj.disturbance[k])
        writer.write_tf(t_ns, traj.state[k, 1:4], traj.quat[k])
    return traj.n
