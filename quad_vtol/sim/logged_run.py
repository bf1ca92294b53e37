"""A whole run as the CLI does it: scenario -> MuJoCo flight -> finished MCAP log.

The log is finished with ``/run/summary`` whatever ends the run: completion, divergence,
an exception or Ctrl-C.
"""

from __future__ import annotations

import json
import signal
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import mujoco
import tomli_w

from quad_vtol import __version__
from quad_vtol.log import RunLogWriter
from quad_vtol.scenario.params import Scenario, to_dict
from quad_vtol.sim.flight import Flight
from quad_vtol.sim.loop import Progress, RunResult
from quad_vtol.vehicle.model import Vehicle


def resolved_scenario(scenario: Scenario, vehicle: Vehicle) -> dict[str, Any]:
    """The scenario with every vehicle value the model actually used filled in."""
    data = to_dict(scenario)
    data["vehicle"].update(
        mass=vehicle.mass, inertia=vehicle.inertia.tolist(), arm=vehicle.arm,
        yaw_moment_coeff=vehicle.yaw_moment_coeff,
        translational_drag=vehicle.translational_drag.tolist(),
        rotational_drag=vehicle.rotational_drag.tolist())
    return data


def log_metadata(scenario: Scenario, vehicle: Vehicle,
                 overrides: Sequence[str] = ()) -> dict[str, str]:
    """The MCAP ``scenario`` metadata record.

    Args:
        scenario: the scenario that flew.
        vehicle: the compiled vehicle (its values fill in the resolved TOML).
        overrides: the ``KEY=VALUE`` overrides given on top of the scenario file, in order
            (``--set``, and ``--duration D`` as ``sim.duration=D``).

    Returns:
        ``name`` (the scenario name), ``overrides`` (a JSON list of the override strings),
        ``toml`` (the resolved scenario), ``quad_vtol_version`` and ``mujoco_version``.
    """
    return {"name": scenario.name, "overrides": json.dumps(list(overrides)),
            "toml": tomli_w.dumps(resolved_scenario(scenario, vehicle)),
            "quad_vtol_version": __version__, "mujoco_version": mujoco.__version__}


def summary_record(result: RunResult) -> dict[str, Any]:
    """The /run/summary message: status, reason and every metric (names carry units)."""
    return {"status": result.status, "reason": result.reason, "metrics": dict(result.metrics)}


class _TerminateAsInterrupt:
    """Within the block, SIGTERM ends the run like Ctrl-C (log finished, status interrupted)."""

    def __enter__(self) -> None:
        try:
            self._previous = signal.signal(signal.SIGTERM, self._raise)
        except ValueError:  # not in the main thread
            self._previous = None

    @staticmethod
    def _raise(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    def __exit__(self, *exc: object) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._previous)


def run_with_log(runner: Flight, out: str | Path, *,
                 progress: Progress | None = None, duration: float | None = None,
                 overrides: Sequence[str] = ()) -> RunResult:
    """Run ``runner`` logging to ``out``; the log is finished whatever ends the run. A run
    too long for memory is refused (ScenarioError) before anything is written.
    ``overrides`` are recorded in the log's metadata (see :func:`log_metadata`)."""
    scenario = runner.scenario
    runner.periods(duration)
    with _TerminateAsInterrupt():
        writer = RunLogWriter(out, log_metadata(scenario, runner.vehicle, overrides),
                              flush_interval_s=scenario.log.flush_interval)
        result: RunResult | None = None
        try:
            result = runner.run(writer=writer, progress=progress, duration=duration)
        finally:
            # also when a second Ctrl-C arrives outside the loop's own handler
            writer.finish(summary_record(result) if result is not None else
                          {"status": "interrupted", "reason": "interrupted"})
    return result


def run_scenario(scenario: Scenario, out: str | Path | None, *, duration: float | None = None,
                 progress: Progress | None = None, overrides: Sequence[str] = ()) -> RunResult:
    """Fly ``scenario`` in MuJoCo, logging to ``out`` (None: no log); ``overrides`` (the
    ``KEY=VALUE`` strings that made it from its file) go into the log's metadata."""
    if duration is not None:
        scenario = replace(scenario, sim=replace(scenario.sim, duration=duration))
    runner = Flight.mujoco(scenario)
    if out is None:
        return runner.run(progress=progress)
    return run_with_log(runner, out, progress=progress, overrides=overrides)
