"""The closed loop shared by every plant: observe -> control -> mix -> hold -> record -> log.

:class:`ClosedLoopRunner` owns the loop; a subclass supplies the plant (MuJoCo in
:mod:`quad_vtol.sim.mujoco_plant`, the paper's ideal model in
:mod:`quad_vtol.sim.analytic`) through five methods: ``reset``, ``observe``, ``hold_and_step``, ``check`` and the ``time`` property. The
controller is called once per control period and its output is held for ``substeps``
physics steps (zero-order hold), so its internal state advances once per period whatever
the integrator.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quad_vtol.control.controller import (
    ControllerState,
    ControlOutput,
    Observation,
    PaperController,
    ReferenceSample,
)
from quad_vtol.control.elementwise import Value
from quad_vtol.errors import ScenarioError, SimulationDivergedError
from quad_vtol.scenario.params import Scenario, VehicleParams
from quad_vtol.sim.disturbances import make_disturbances
from quad_vtol.sim.metrics import compute_metrics
from quad_vtol.sim.references import make_reference
from quad_vtol.sim.table import ROW_WIDTH, Trajectory
from quad_vtol.vehicle.mixer import Mixer
from quad_vtol.vehicle.model import Vehicle, build

Progress = Callable[[float], None]

#: How many control periods are recorded between two hand-overs to the log writer.
LOG_BATCH = 250


@dataclass
class RunResult:
    """Outcome of a run: status (completed, diverged, interrupted, error), metrics, rows."""

    status: str
    metrics: dict[str, Any]
    trajectory: Trajectory
    reason: str = ""
    error: BaseException | None = field(default=None, repr=False)


def known_vehicle(scenario: Scenario, vehicle: Vehicle) -> Vehicle:
    """The vehicle the controller is designed for (``controller.plant_model``): the simulated
    one (exact), or the MJCF's nominal values with the scenario's rotor type and limits."""
    if scenario.controller.plant_model == "exact":
        return vehicle
    v = scenario.vehicle
    nominal = VehicleParams(model=v.model, rotor=v.rotor, thrust_max=v.thrust_max,
                            motor_time_constant=v.motor_time_constant)
    if nominal == v:
        return vehicle  # nothing changed from the MJCF: the same values, no second compile
    return build(nominal, scenario.sim)[1]


def make_controller(scenario: Scenario, vehicle: Vehicle) -> PaperController:
    """The paper's controller with the vehicle's physical values as its model."""
    return PaperController(scenario.controller, mass=vehicle.mass, inertia=vehicle.inertia,
                           translational_drag=vehicle.translational_drag,
                           angular_damping=vehicle.angular_damping, gravity=vehicle.gravity)


def control_periods(duration: float, period: float) -> int:
    """Whole control periods of ``period`` s in ``duration`` s (a run's number of rows)."""
    return math.floor(duration / period + 1e-9)


def row_bytes(n_periods: int) -> int:
    """Memory the recorded rows of one run of ``n_periods`` control periods take, bytes."""
    return n_periods * ROW_WIDTH * 8


def physical_memory() -> int | None:
    """This machine's physical memory, bytes (None where the OS does not say)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def check_row_memory(n_periods: int, duration: float, runs: int = 1) -> None:
    """Raise ScenarioError if the rows of ``runs`` runs of ``n_periods`` control periods
    (recorded in memory for the metrics and the log) would not fit in half of this
    machine's physical memory."""
    needed = runs * row_bytes(n_periods)
    available = physical_memory()
    if available is not None and needed > available / 2:   # not POSIX: let numpy decide
        raise ScenarioError("", "sim.duration", f"{duration:g} s is {n_periods} control "
                            f"periods, whose recorded rows need {needed / 1e9:.3g} GB "
                            f"(this machine has {available / 1e9:.3g} GB); shorten the run")


def steps_per_period(scenario: Scenario) -> int:
    """Physics steps per control period (validated to be a whole number)."""
    return round(1.0 / (scenario.controller.rate * scenario.sim.timestep))


def cos_tilt(qx: Value, qy: Value) -> Value:
    """cos(tilt) = R_33 = c phi c theta (eq. 16's third column, z entry) = 1 - 2 (q_x^2 + q_y^2)
    for a unit quaternion (w, x, y, z); elementwise."""
    return 1.0 - 2.0 * (qx * qx + qy * qy)


def tilt_divergence(quat_wxyz: Sequence[float], cos_limit: float) -> float | None:
    """The tilt (rad) if it is beyond the limit whose cosine is ``cos_limit``, else None."""
    r33 = cos_tilt(quat_wxyz[1], quat_wxyz[2])
    return math.acos(max(-1.0, min(1.0, r33))) if r33 < cos_limit else None


class ClosedLoopRunner:
    """Flies one scenario on a plant supplied by a subclass.

    Attributes set here: scenario, vehicle (the simulated one), known (the one the controller
    is designed for, see :func:`known_vehicle`), controller, mixer, disturbance, reference,
    substeps, period (s), start_position (world CoM, m).
    """

    def __init__(self, scenario: Scenario, vehicle: Vehicle, start_position: np.ndarray
                 ) -> None:
        self.scenario = scenario
        self.vehicle = vehicle
        self.known = known_vehicle(scenario, vehicle)
        self.controller = make_controller(scenario, self.known)
        self.mixer = Mixer(self.known.arm, self.known.yaw_moment_coeff, self.known.thrust_min,
                           self.known.thrust_max)
        self.disturbance = make_disturbances(scenario.disturbance)
        self.substeps = steps_per_period(scenario)
        self.period = self.substeps * scenario.sim.timestep
        self.start_position = np.asarray(start_position, dtype=float)
        self.reference = make_reference(scenario.reference, self.start_position)
        self._cos_tilt_limit = math.cos(scenario.sim.tilt_limit)

    # -------------------------------------------------------------- the plant (subclass)
    @property
    def time(self) -> float:
        """Simulation time, s."""
        raise NotImplementedError

    def reset(self) -> None:
        """Put the plant in the scenario's initial state."""
        raise NotImplementedError

    def observe(self) -> tuple[Observation, np.ndarray, np.ndarray]:
        """(controller observation, quaternion (w, x, y, z), body rates (rad/s))."""
        raise NotImplementedError

    def hold_and_step(self, forces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Hold rotor commands (N) for one period; return (applied forces at the start (N),
        disturbance [force world N, torque body N m] at the start)."""
        raise NotImplementedError

    def check(self, k: int) -> None:
        """Raise SimulationDivergedError if the state after period k is not physical."""
        raise NotImplementedError

    # -------------------------------------------------------------- the loop
    def periods(self, duration: float | None = None) -> int:
        """Control periods in ``duration`` s (default sim.duration); ScenarioError if their
        rows would not fit in memory (:func:`check_row_memory`)."""
        duration = self.scenario.sim.duration if duration is None else duration
        n_periods = control_periods(duration, self.period)
        check_row_memory(n_periods, duration)
        return n_periods

    def run(self, writer: Any = None, progress: Progress | None = None,
            duration: float | None = None) -> RunResult:
        """Fly the scenario from the current (initial) state; rows go to ``writer`` (a
        RunLogWriter) in batches if given.

        KeyboardInterrupt ends the run with status 'interrupted'; divergence with
        'diverged'; any other exception with 'error'. In every case the writer receives the
        rows recorded so far and is *not* finished here (the caller adds the summary).
        """
        n_periods = self.periods(duration)
        traj = Trajectory(n_periods)
        status, reason, error = "completed", "", None
        diverged_at: float | None = None
        wall0 = time.perf_counter()
        logged = 0
        try:
            obs, _, _ = self.observe()
            cstate = self.controller.initial_state(obs, self.reference(self.time))
            for k in range(n_periods):
                cstate = self._period(k, traj, cstate)
                if writer is not None and traj.n - logged >= LOG_BATCH:
                    logged = write_rows(writer, traj, logged)
                if progress is not None and k % 100 == 0:
                    progress(self.time)
                self.check(k)
        except SimulationDivergedError as exc:
            status, reason, diverged_at = "diverged", str(exc), exc.time_s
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
        if diverged_at is not None:
            metrics["diverged_at_s"] = diverged_at  # simulation time of the failed check
        return RunResult(status=status, metrics=metrics, trajectory=traj, reason=reason,
                         error=error)

    def _period(self, k: int, traj: Trajectory, cstate: ControllerState) -> ControllerState:
        """One control period: record the state at t, command, hold it for the substeps."""
        t = self.time
        obs, quat, omega = self.observe()
        ref = self.reference(t)
        out, cstate = self.controller.step(t, cstate, obs, ref)
        forces, saturated = self.mixer.forces(out.wrench)
        applied, dist = self.hold_and_step(forces)
        traj.table[k] = period_row(t, obs, quat, omega, ref, out, forces, applied, saturated,
                                   dist)
        traj.n = k + 1
        return cstate

    def check_pose(self, quat: np.ndarray) -> None:
        """The divergence checks every plant shares (tilt beyond sim.tilt_limit)."""
        angle = tilt_divergence(quat, self._cos_tilt_limit)
        if angle is not None:
            raise SimulationDivergedError(
                f"tilt {angle:.3f} rad beyond sim.tilt_limit = {self.scenario.sim.tilt_limit} rad",
                self.time)


def period_row(t: float, obs: Observation, quat: Sequence[float], omega: Sequence[float],
               ref: ReferenceSample, out: ControlOutput, forces: Sequence[float],
               applied: Sequence[float], saturated: bool, dist: Sequence[float]) -> tuple:
    """One period as one row of :attr:`Trajectory.table` (the BLOCKS order: state, quat,
    reference, control, saturated, disturbance; each block in its log topic's field order).
    Per-axis values that are arrays (a stack of runs) give a row of arrays."""
    return (t, *obs.position, *obs.velocity, *obs.euler, *omega, *quat,
            *ref.position, *ref.velocity, *ref.acceleration, ref.psi,
            *out.wrench, *out.attitude_d, *out.sliding, *out.d_hat, *forces, *applied,
            1.0 if saturated else 0.0, *dist)


def write_rows(writer: Any, traj: Trajectory, start: int) -> int:
    """Hand rows [start, traj.n) to the log writer (one block); returns the new start."""
    end = traj.n
    if end > start:
        rows = slice(start, end)
        t_ns = np.rint(traj.state[rows, 0] * 1e9)   # round(t * 1e9), as sim_time_to_ns
        writer.write_periods(t_ns, traj.state[rows], traj.reference[rows], traj.control[rows],
                             traj.saturated[rows] != 0.0, traj.disturbance[rows],
                             traj.quat[rows])
    return end
