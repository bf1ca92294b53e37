"""Many runs flown together through the one closed loop on the batch plant.

:func:`fly_batch` builds each member's :class:`~quad_vtol.sim.flight.Flight` (its own
vehicle, controller numbers, disturbance numbers, seed), groups the members that can share a
batch (:func:`member_key`), stacks their controllers, disturbances and plants, and flies each
group with :func:`quad_vtol.sim.loop.fly` on a :class:`~quad_vtol.sim.batch_plant.BatchPlant`.
Every member's result equals ``quad-vtol run`` of its scenario, bit for bit (tested): the
laws are elementwise, the batch plant keeps one MjData per member, and nothing in the period
is per member.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

from quad_vtol.control.groups import ControllerGroups
from quad_vtol.control.registry import batchable
from quad_vtol.control.stacking import stack_fields, stack_values
from quad_vtol.scenario.params import Scenario
from quad_vtol.sim.batch_plant import BatchPlant
from quad_vtol.sim.disturbances import batch_key as disturbance_key
from quad_vtol.sim.disturbances import stack_disturbances
from quad_vtol.sim.flight import Flight, periods_in
from quad_vtol.sim.forcing import Forcing
from quad_vtol.sim.loop import RowMemory, RunResult, check_row_memory, fly
from quad_vtol.sim.wind import batch_key as wind_key


def group_key(scenario: Scenario) -> tuple:
    """Scenarios with equal keys can usually share a batch (a cheap first grouping, before
    anything is built): the clock (physics step, control rate), the duration, the reference
    and start, the [sim] switches, the vehicle but for its mass and inertia, the kinds of
    disturbance and the sensors. The controllers may differ (each flies its own members,
    :class:`~quad_vtol.control.groups.ControllerGroups`); :func:`plant_key` decides on the
    built flights."""
    sim, wind = scenario.sim, scenario.disturbance.wind
    return (sim.timestep, sim.duration, sim.tilt_limit, sim.integrator, sim.contacts,
            sim.rotational_drag_frame, sim.gyroscopic, scenario.controller.rate,
            scenario.reference, scenario.initial,
            replace(scenario.vehicle, mass=None, inertia=None),   # members' own models
            scenario.disturbance.torque.kind, wind.kind, len(wind.gust_times),
            scenario.sensors)


def plant_key(flight: Flight) -> tuple:
    """What the members of one batch plant must share, from their built flights: the
    disturbances' kinds, the mixer, the start (hence the reference), the plant's clock,
    rotor model, airframe and forcing switches, the sensors' structure and the control
    period."""
    plant = flight.plant
    forcing = plant.forcing
    m = flight.mixer
    return (disturbance_key(flight.disturbance),
            (m.arm, m.yaw_moment_coeff, m.thrust_min, m.thrust_max),
            tuple(flight.start_position.tolist()), plant.substeps, plant.timestep,
            flight.scenario.sensors.enabled and sensors_key(flight),
            plant.tilt_limit, plant.rotors, plant.airframe, forcing.euler_damping is None,
            wind_key(forcing.wind), forcing.aero is None,
            forcing.inertia is None, flight.scenario.reference, flight.scenario.sim.duration)


def member_key(flight: Flight) -> tuple:
    """What the members of one stacked controller must share as well: :func:`plant_key` and
    the controller's structure (its ``batch_key``)."""
    return (flight.controller.batch_key(), plant_key(flight))


def sensors_key(flight: Flight) -> tuple:
    """What the members' sensor models must share (their structure: latency, rates)."""
    model = flight.sensors(1)
    return () if model is None else model.batch_key()


def stack_forcing(flights: Sequence[Flight]) -> Forcing:
    """The members' forcings as one (numbers stacked, member axis last)."""
    forcings = [f.plant.forcing for f in flights]
    first = forcings[0]
    return Forcing(
        stack_disturbances([f.disturbance for f in forcings]),
        wind=None if first.wind is None else stack_fields([f.wind for f in forcings]),
        aero=None if first.aero is None else stack_fields([f.aero for f in forcings]),
        euler_damping=(None if first.euler_damping is None
                       else stack_values([f.euler_damping for f in forcings])),
        inertia=None if first.inertia is None else stack_values([f.inertia for f in forcings]))


def fly_group(flights: Sequence[Flight], duration: float | None = None,
              memory: RowMemory | None = None) -> list[RunResult]:
    """Fly flights that share :func:`plant_key` as one batch plant: the members of each
    controller structure (:func:`member_key`) stacked into one controller, the groups side
    by side (:class:`~quad_vtol.control.groups.ControllerGroups`). Results in order; their
    rows on ``memory`` (:class:`~quad_vtol.sim.loop.RowMemory`, valid until its next
    flight) or on fresh memory."""
    if len({plant_key(f) for f in flights}) != 1:
        raise ValueError("the flights of one batch must share plant_key()")
    groups: dict[tuple, list[int]] = {}
    for i, flight in enumerate(flights):
        groups.setdefault(flight.controller.batch_key(), []).append(i)
    stacked = [type(flights[members[0]].controller).stacked(
        [flights[i].controller for i in members]) for members in groups.values()]
    order = [i for members in groups.values() for i in members]   # each group contiguous
    flights = [flights[i] for i in order]
    first = flights[0]
    duration = first.scenario.sim.duration if duration is None else duration
    n_periods = periods_in(duration, first.period)
    check_row_memory(n_periods, duration, runs=len(flights))
    plant = BatchPlant([f.plant for f in flights], stack_forcing(flights))
    if len(stacked) == 1:
        controller, own = stacked[0], None
    else:
        controller = ControllerGroups(stacked, [len(m) for m in groups.values()])
        own = controller.member_internals()
    sensors = [f.sensors(n_periods) for f in flights]
    if any(s is None for s in sensors) and any(s is not None for s in sensors):
        raise ValueError("the flights of one batch must all have sensors or none")
    model = None if sensors[0] is None else type(sensors[0]).stacked(sensors)
    results = fly(plant, controller, first.mixer, first.reference, n_periods, sensors=model,
                  member_internals=own, memory=memory)
    return [result for _, result in sorted(zip(order, results, strict=True),
                                           key=lambda pair: pair[0])]   # back in given order


def fly_batch(scenarios: Sequence[Scenario], duration: float | None = None,
              memory: RowMemory | None = None,
              finish: Callable[[int, RunResult], Any] | None = None) -> list[Any]:
    """Fly every scenario on MuJoCo, compatible ones together (:func:`plant_key`, whatever
    their controllers); results in order. With ``memory`` (a
    :class:`~quad_vtol.sim.loop.RowMemory`) the batches record on it one after the other, so
    only the last batch's trajectories stay valid: for callers that keep the metrics, or that
    take what they need from each trajectory with ``finish``.

    Args:
        finish: ``finish(i, result)`` of scenario ``i``'s result, called as soon as its batch
            is flown (its trajectory still valid); its return value replaces the result in
            the returned list. None: the results themselves.
    """
    def done(i: int, result: RunResult) -> Any:
        return result if finish is None else finish(i, result)

    flights = [Flight.mujoco(s) for s in scenarios]
    groups: dict[tuple, list[int]] = {}
    results: list[Any] = [None] * len(flights)
    for i, flight in enumerate(flights):
        if batchable(flight.controller):
            groups.setdefault(plant_key(flight), []).append(i)
        else:                     # a user controller whose numbers do not stack: alone
            results[i] = done(i, replace(flight.run(duration=duration), batched=False))
    for members in groups.values():
        for i, result in zip(members, fly_group([flights[i] for i in members], duration,
                                                memory), strict=True):
            results[i] = done(i, result)
    return results


__all__ = ["fly_batch", "fly_group", "group_key", "member_key", "plant_key", "stack_forcing"]
