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

from collections.abc import Sequence
from dataclasses import replace

from quad_vtol.control.registry import batchable
from quad_vtol.control.stacking import stack_fields, stack_values
from quad_vtol.scenario.params import Scenario
from quad_vtol.sim.batch_plant import BatchPlant
from quad_vtol.sim.disturbances import batch_key as disturbance_key
from quad_vtol.sim.disturbances import stack_disturbances
from quad_vtol.sim.flight import Flight
from quad_vtol.sim.forcing import Forcing
from quad_vtol.sim.loop import RunResult, check_row_memory, control_periods, fly
from quad_vtol.sim.wind import batch_key as wind_key


def group_key(scenario: Scenario) -> tuple:
    """Scenarios with equal keys can usually share a batch (a cheap first grouping, before
    anything is built): the clock, the duration, the reference and start, the [sim]
    switches and the controller's settings. :func:`member_key` decides on the built flights."""
    c, sim = scenario.controller, scenario.sim
    return (sim.timestep, sim.duration, sim.tilt_limit, sim.integrator, sim.contacts,
            sim.rotational_drag_frame, sim.gyroscopic, c.rate, c.switching, c.estimator,
            c.estimator_start, c.position_loop, c.p, c.q, c.filter_frequency,
            c.filter_damping, scenario.reference, scenario.initial)


def member_key(flight: Flight) -> tuple:
    """What the members of one batch must share, from their built flights: the controller's
    structure, the disturbances' kinds, the mixer, the start (hence the reference), the
    plant's clock, rotor model and forcing switches."""
    plant = flight.plant
    forcing = plant.forcing
    m = flight.mixer
    return (flight.controller.batch_key(), disturbance_key(flight.disturbance),
            (m.arm, m.yaw_moment_coeff, m.thrust_min, m.thrust_max),
            tuple(flight.start_position.tolist()), plant.substeps, plant.timestep,
            flight.scenario.sensors.enabled and sensors_key(flight),
            plant.tilt_limit, plant.rotors, forcing.euler_damping is None, wind_key(forcing.wind),
            forcing.aero is None,
            forcing.inertia is None, flight.scenario.reference, flight.scenario.sim.duration)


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


def fly_group(flights: Sequence[Flight], duration: float | None = None) -> list[RunResult]:
    """Fly flights that share :func:`member_key` as one batch."""
    if len({member_key(f) for f in flights}) != 1:
        raise ValueError("the flights of one batch must share member_key()")
    first = flights[0]
    duration = first.scenario.sim.duration if duration is None else duration
    n_periods = control_periods(duration, first.period)
    check_row_memory(n_periods, duration, runs=len(flights))
    plant = BatchPlant([f.plant for f in flights], stack_forcing(flights))
    controller = type(first.controller).stacked([f.controller for f in flights])
    sensors = [f.sensors(n_periods) for f in flights]
    if any(s is None for s in sensors) and any(s is not None for s in sensors):
        raise ValueError("the flights of one batch must all have sensors or none")
    stacked = None if sensors[0] is None else type(sensors[0]).stacked(sensors)
    return fly(plant, controller, first.mixer, first.reference, n_periods, sensors=stacked)


def fly_batch(scenarios: Sequence[Scenario], duration: float | None = None
              ) -> list[RunResult]:
    """Fly every scenario on MuJoCo, compatible ones together; results in order."""
    flights = [Flight.mujoco(s) for s in scenarios]
    groups: dict[tuple, list[int]] = {}
    results: list[RunResult | None] = [None] * len(flights)
    for i, flight in enumerate(flights):
        if batchable(flight.controller):
            groups.setdefault(member_key(flight), []).append(i)
        else:                     # a user controller whose numbers do not stack: alone
            results[i] = replace(flight.run(duration=duration), batched=False)
    for members in groups.values():
        for i, result in zip(members, fly_group([flights[i] for i in members], duration),
                             strict=True):
            results[i] = result
    return [r for r in results if r is not None]


__all__ = ["fly_batch", "fly_group", "group_key", "member_key", "stack_forcing"]
