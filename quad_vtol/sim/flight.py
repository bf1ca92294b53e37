"""A flight: a scenario assembled into plant, controller, mixer and reference for the loop.

:meth:`Flight.mujoco` and :meth:`Flight.analytic` build the same controller, mixer,
reference and disturbances from a scenario onto either plant; :meth:`Flight.run` flies it
through the one closed loop (:func:`quad_vtol.sim.loop.fly`). ``quad-vtol run``, ``compare``,
``sweep`` and the dm_env environment all build their flights here.
"""

from __future__ import annotations

import functools
import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from quad_vtol.control.protocol import Controller, internal_names
from quad_vtol.control.registry import build_controller, declared_kind, load_class
from quad_vtol.errors import ModelError, ScenarioError
from quad_vtol.log.schemas import controller_spec
from quad_vtol.scenario.checks import control_periods
from quad_vtol.scenario.loading import sourced
from quad_vtol.scenario.params import (
    ControllerParams,
    Scenario,
    SimParams,
    VehicleParams,
    load_scenario,
    validate,
)
from quad_vtol.sim.aero import make_aero
from quad_vtol.sim.analytic import AnalyticPlant
from quad_vtol.sim.disturbances import Combined, make_disturbances
from quad_vtol.sim.forcing import Forcing
from quad_vtol.sim.loop import (
    Progress,
    RunResult,
    check_row_memory,
    fly,
)
from quad_vtol.sim.mujoco_plant import MujocoPlant, check_start_clear, initial_com_position
from quad_vtol.sim.plant import Plant
from quad_vtol.sim.references import make_reference
from quad_vtol.sim.wind import make_wind
from quad_vtol.vehicle import presets
from quad_vtol.vehicle.airframe import Airframe
from quad_vtol.vehicle.mixer import Mixer
from quad_vtol.vehicle.model import Vehicle, build, resolve_model_path


def check_controller(params: ControllerParams) -> None:
    """A user controller's class imported and checked without building it: its methods'
    signatures and kind (:func:`~quad_vtol.control.registry.load_class`) and its internals'
    names, which must be fields the log can hold (:func:`~quad_vtol.log.schemas.
    controller_spec`). ScenarioError naming controller.path; built-in kinds pass."""
    if params.kind != "python":
        return
    cls = load_class(params.path)
    names = internal_names(cls)
    if names:
        try:
            controller_spec(declared_kind(cls), names)
        except (ValueError, TypeError) as exc:
            raise ScenarioError("", "controller.path", f"{params.path}: {cls.__name__}."
                                f"internal_names: {exc}") from None


def load_flight_scenario(path: str | Path, overrides: Sequence[str] = ()) -> Scenario:
    """:func:`~quad_vtol.scenario.params.load_scenario`, its MJCF found and its controller
    checked (:func:`check_controller`), so that a missing model file or a bad user
    controller is bad input, refused before anything runs or is written; its ScenarioError
    names the file or the ``--set`` that gave the path."""
    scenario = load_scenario(path, overrides)
    try:
        resolve_model_path(presets.resolve(scenario.vehicle).model)   # the MJCF is there
        check_controller(scenario.controller)
        check_start(scenario)
    except ScenarioError as exc:
        raise sourced(exc, path, overrides) from None
    return scenario


def check_start(scenario: Scenario) -> None:
    """Refuse a start with a part of the airframe in the ground
    (:func:`~quad_vtol.sim.mujoco_plant.check_start_clear`), on the model's geometry only:
    compiled once for the flights that differ in nothing else (mass, inertia, the seed and
    the duration do not move a part), so a sweep's or benchmark's members cost one compile.

    Raises:
        ScenarioError: naming ``initial.attitude``. An MJCF that does not build is left to the
        flight's own build, which reports it (a sweep's member: its error row).
    """
    shape = replace(scenario.vehicle, mass=None, inertia=None)
    try:
        model, _, handles = compiled(shape, replace(scenario.sim, seed=0, duration=1.0))
    except ModelError:
        return
    attitude = scenario.initial.attitude
    start = initial_com_position(model, handles, scenario.initial.position, attitude)
    check_start_clear(Airframe.of(model), start, attitude)


def known_vehicle(scenario: Scenario, vehicle: Vehicle) -> Vehicle:
    """The vehicle the controller is designed for (``controller.plant_model``): the simulated
    one (exact), or the MJCF's nominal values with the scenario's rotor type and limits."""
    if scenario.controller.plant_model == "exact":
        return vehicle
    v = scenario.vehicle
    nominal = presets.nominal(v)
    if nominal == v:
        return vehicle  # nothing changed from the MJCF: the same values, no second compile
    # the seed and the duration do not enter the model: members differing in them share it
    return nominal_vehicle(nominal, replace(scenario.sim, seed=0, duration=1.0))


@functools.lru_cache(maxsize=16)
def nominal_vehicle(nominal: VehicleParams, sim: SimParams) -> Vehicle:
    """The compiled values of the MJCF's nominal vehicle (one compile per process for the
    many members of a sweep that share it)."""
    return build(nominal, sim)[1]


@functools.lru_cache(maxsize=64)
def compiled(vehicle: VehicleParams, sim: SimParams) -> tuple:
    """:func:`~quad_vtol.vehicle.model.build` once per process for the flights that share a
    vehicle and physics options (a sweep's or benchmark's seeds: compiling took 16 ms of a
    member's 23 ms set-up); the model is shared read-only (each plant has its own MjData)."""
    return build(vehicle, sim)


def make_controller(scenario: Scenario, vehicle: Vehicle) -> Controller:
    """The scenario's controller (``controller.kind``) with ``vehicle``'s physical values as
    its design model."""
    return build_controller(
        scenario.controller, mass=vehicle.mass, inertia=vehicle.inertia,
        translational_drag=vehicle.translational_drag,
        angular_damping=vehicle.angular_damping, gravity=vehicle.gravity)


def make_mixer(vehicle: Vehicle) -> Mixer:
    """The eq. 4 mixer of ``vehicle`` (arm, c, rotor limits)."""
    return Mixer(vehicle.arm, vehicle.yaw_moment_coeff, vehicle.thrust_min, vehicle.thrust_max)


def steps_per_period(scenario: Scenario) -> int:
    """Physics steps per control period (validated to be a whole number)."""
    return round(1.0 / (scenario.controller.rate * scenario.sim.timestep))


def make_forcing(scenario: Scenario, vehicle: Vehicle, disturbance: Combined) -> Forcing:
    """The disturbances, the wind and drag, and the paper-model switches of [sim] for the
    MuJoCo plant."""
    sim = scenario.sim
    wind = make_wind(scenario.disturbance.wind, sim.timestep, sim.duration, sim.seed)
    aero = make_aero(presets.resolve(scenario.vehicle).aero,
                     float(vehicle.mass * vehicle.gravity))
    return Forcing(disturbance, wind=wind, aero=aero,
                   euler_damping=(tuple(vehicle.angular_damping.tolist())
                                  if sim.rotational_drag_frame == "euler" else None),
                   inertia=None if sim.gyroscopic else tuple(vehicle.inertia.tolist()))


#: The [sensors] keys whose values scale draws from ``sim.seed`` (quad_vtol.sim.sensors).
SEEDED_SENSOR_KEYS = ("position_noise", "velocity_noise", "attitude_noise", "rate_noise",
                      "position_bias_walk", "velocity_bias_walk", "attitude_bias_walk",
                      "rate_bias_walk")


def seed_sources(scenario: Scenario) -> tuple[str, ...]:
    """The tables of ``scenario`` whose flight depends on ``sim.seed``: "disturbance.wind"
    (Dryden turbulence: its noise, :func:`~quad_vtol.sim.wind.make_wind`) and "sensors" (on,
    with a noise or a bias random walk, :mod:`quad_vtol.sim.sensors`). Empty: every seed flies
    the same flight. Controllers see no seed (the protocol's ``step`` is pure)."""
    out = []
    wind = scenario.disturbance.wind
    if wind.kind == "dryden" and wind.scale != 0.0 and (
            wind.intensity != "explicit" or any(s != 0.0 for s in wind.sigma)):
        out.append("disturbance.wind")             # explicit sigmas of 0: no noise acts
    sensors = scenario.sensors
    if sensors.enabled and any(any(v != 0.0 for v in getattr(sensors, key))
                               for key in SEEDED_SENSOR_KEYS):
        out.append("sensors")
    return tuple(out)


def periods_in(duration: float, period: float) -> int:
    """Whole control periods of ``period`` s in a flight of ``duration`` s.

    Raises:
        ScenarioError: ``duration`` (key "duration") is not a finite number of seconds
            holding at least one control period.
    """
    number = isinstance(duration, numbers.Real) and not isinstance(duration, bool)
    n = control_periods(duration, period) if number and math.isfinite(duration) else 0
    if n < 1:
        raise ScenarioError("", "duration", "expected a finite number of seconds holding at "
                            f"least one control period ({period:g} s), found {duration!r}")
    return n


def _source(scenario: Any) -> str:
    """What a problem of a scenario given in Python names as its source: its name."""
    name = getattr(scenario, "name", None)
    return f"scenario {name!r}" if isinstance(name, str) else "scenario"


@dataclass
class Flight:
    """One scenario ready to fly.

    Attributes: scenario; vehicle (the simulated one); known (the one the controller is
    designed for, :func:`known_vehicle`); controller; mixer; reference (t -> ReferenceSample);
    disturbance; plant; start_position (world CoM at t = 0, m).
    """

    scenario: Scenario
    vehicle: Vehicle
    known: Vehicle
    controller: Controller
    mixer: Mixer
    reference: Any
    disturbance: Combined
    plant: Plant
    start_position: np.ndarray

    @classmethod
    def mujoco(cls, scenario: Scenario) -> Flight:
        """The scenario on the MJCF vehicle stepped by MuJoCo (checked whole first,
        :func:`~quad_vtol.scenario.params.validate`: ScenarioError names the key)."""
        scenario = validate(scenario, _source(scenario))
        # the seed and the duration do not enter the model: flights differing in them share it
        model, vehicle, handles = compiled(
            scenario.vehicle, replace(scenario.sim, seed=0, duration=1.0))
        attitude = scenario.initial.attitude
        start = initial_com_position(model, handles, scenario.initial.position, attitude)
        disturbance = make_disturbances(scenario.disturbance, vehicle)
        plant = MujocoPlant(model, vehicle, handles, start, attitude,
                            make_forcing(scenario, vehicle, disturbance),
                            steps_per_period(scenario), scenario.sim.tilt_limit)
        check_start_clear(plant.airframe, start, attitude)
        return cls._assemble(scenario, vehicle, disturbance, plant, start)

    @classmethod
    def analytic(cls, scenario: Scenario) -> Flight:
        """The scenario on the paper's ideal eq. 1-2 (the MJCF's numbers, no ground: it
        starts where MuJoCo's vehicle stands; checked whole first, as :meth:`mujoco`)."""
        scenario = validate(scenario, _source(scenario))
        model, vehicle, handles = build(scenario.vehicle, scenario.sim)
        attitude = scenario.initial.attitude
        start = initial_com_position(model, handles, scenario.initial.position, attitude)
        disturbance = make_disturbances(scenario.disturbance, vehicle)
        plant = AnalyticPlant(vehicle, start, attitude, disturbance,
                              steps_per_period(scenario), scenario.sim.timestep,
                              scenario.sim.tilt_limit)
        return cls._assemble(scenario, vehicle, disturbance, plant, start)

    @classmethod
    def _assemble(cls, scenario: Scenario, vehicle: Vehicle, disturbance: Combined,
                  plant: Plant, start: np.ndarray) -> Flight:
        known = known_vehicle(scenario, vehicle)
        return cls(scenario=scenario, vehicle=vehicle, known=known,
                   controller=make_controller(scenario, known), mixer=make_mixer(known),
                   reference=make_reference(scenario.reference, start),
                   disturbance=disturbance, plant=plant, start_position=start)

    @property
    def period(self) -> float:
        """Control period, s."""
        return self.plant.period

    def periods(self, duration: float | None = None) -> int:
        """Control periods in ``duration`` s (default sim.duration); ScenarioError if their
        rows would not fit in memory."""
        duration = self.scenario.sim.duration if duration is None else duration
        n_periods = periods_in(duration, self.period)
        check_row_memory(n_periods, duration)
        return n_periods

    def sensors(self, n_periods: int) -> Any:
        """The sensor model for ``n_periods`` control periods, or None (perfect state
        feedback: [sensors] off, as in the paper)."""
        if not self.scenario.sensors.enabled:
            return None
        from quad_vtol.sim.sensors import SensorModel

        model = SensorModel.from_scenario(self.scenario, n_periods)
        return None if model.ideal else model

    def run(self, writer: Any = None, progress: Progress | None = None,
            duration: float | None = None) -> RunResult:
        """Fly from the plant's current state (see :func:`quad_vtol.sim.loop.fly`): its
        initial state for a new flight. A second ``run`` continues from where the first
        left the vehicle, with the time and the reference from 0 again; to fly the same
        flight again from its start, call ``flight.plant.reset()`` first (the rerun is then
        bit-identical) or build a new Flight.

        Raises:
            ScenarioError: ``duration`` holds no control period (:func:`periods_in`), or the
                run's rows would not fit in memory.
        """
        n_periods = self.periods(duration)
        return fly(self.plant, self.controller, self.mixer, self.reference, n_periods,
                   sensors=self.sensors(n_periods), writer=writer, progress=progress)[0]
