"""A whole run as the CLI does it: scenario -> MuJoCo flight -> finished MCAP log.

The log is finished with ``/run/summary`` whatever ends the run: completion, divergence,
an exception or Ctrl-C.
"""

from __future__ import annotations

import json
import signal
from collections.abc import Sequence
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

import mujoco
import tomli_w

from quad_vtol import __version__
from quad_vtol.control.design import NumericController
from quad_vtol.control.registry import provenance
from quad_vtol.errors import INTERRUPT_REASON
from quad_vtol.log import LogError, RunLogWriter
from quad_vtol.log.files import MCAP_OUTPUT
from quad_vtol.paths import check_output_file
from quad_vtol.scenario.params import Scenario, to_dict
from quad_vtol.signals import signals_deferred
from quad_vtol.sim.flight import Flight
from quad_vtol.sim.loop import Progress, RunResult, internal_names
from quad_vtol.sim.plant import failure_kind
from quad_vtol.vehicle import presets
from quad_vtol.vehicle.model import Vehicle


def resolved_scenario(scenario: Scenario, vehicle: Vehicle,
                      controller: object | None = None) -> dict[str, Any]:
    """The scenario with every vehicle value the model actually used filled in, and the
    controller's gains that the scenario left unset (se3's, from its design rule) as they
    flew (``controller``'s ``gains``, per-axis floats)."""
    data = to_dict(scenario)
    if isinstance(controller, NumericController):      # a built-in kind (a user's: its own)
        gains = controller.gains
        for f in fields(gains):
            if getattr(scenario.controller, f.name, False) is None:
                value = getattr(gains, f.name)        # per-axis (se3's), or one number
                data["controller"][f.name] = ([float(v) for v in value]
                                              if isinstance(value, tuple) else float(value))
    data["vehicle"].update(
        mass=vehicle.mass, inertia=vehicle.inertia.tolist(), arm=vehicle.arm,
        yaw_moment_coeff=vehicle.yaw_moment_coeff,
        translational_drag=vehicle.translational_drag.tolist(),
        rotational_drag=vehicle.rotational_drag.tolist())
    aero = presets.resolve(scenario.vehicle).aero      # the preset's drag where unset
    if aero.enabled:
        data["vehicle"].setdefault("aero", {}).update(
            drag_area=list(aero.drag_area), rotor_drag=aero.rotor_drag)
    return data


def log_metadata(scenario: Scenario, vehicle: Vehicle,
                 overrides: Sequence[str] = (), controller: object | None = None
                 ) -> dict[str, str]:
    """The MCAP ``scenario`` metadata record.

    Args:
        scenario: the scenario that flew.
        vehicle: the compiled vehicle (its values fill in the resolved TOML).
        overrides: the ``KEY=VALUE`` overrides given on top of the scenario file, in order
            (``--set``, and ``--duration D`` as ``sim.duration=D``).
        controller: the controller that flew (its gains fill in the ones the scenario left
            unset).

    Returns:
        ``name`` (the scenario name), ``overrides`` (a JSON list of the override strings),
        ``toml`` (the resolved scenario: its [controller] table holds the kind and the gains
        that flew), ``controller`` (JSON: the kind, and for a user controller its path and
        the SHA-256 of its file), ``quad_vtol_version`` and ``mujoco_version``.
    """
    return {"name": scenario.name, "overrides": json.dumps(list(overrides)),
            "toml": tomli_w.dumps(resolved_scenario(scenario, vehicle, controller)),
            "controller": json.dumps(provenance(scenario.controller)),
            "quad_vtol_version": __version__, "mujoco_version": mujoco.__version__}


def summary_record(result: RunResult) -> dict[str, Any]:
    """The /run/summary message: status, reason, the failure's kind
    (:func:`~quad_vtol.sim.plant.failure_kind`: '' where the run did not fail) and every
    metric (names carry units)."""
    return {"status": result.status, "reason": result.reason,
            "failure": failure_kind(result.status, result.reason),
            "metrics": dict(result.metrics)}


class _LogFailureGuard:
    """The run's log writer, where the first failure to write (disk full, an I/O error) is
    kept instead of raised, and later rows are dropped: the flight goes on, so its metrics
    are still computed and reported (the caller marks the run ``error``)."""

    def __init__(self, writer: RunLogWriter) -> None:
        self.writer = writer
        self.failure: LogError | None = None

    def write_periods(self, *args: Any, **kwargs: Any) -> None:
        """:meth:`RunLogWriter.write_periods` until the first failure, nothing after."""
        if self.failure is None:
            try:
                self.writer.write_periods(*args, **kwargs)
            except LogError as exc:
                self.failure = exc

    def __getattr__(self, name: str) -> Any:
        return getattr(self.writer, name)


def _log_failed(result: RunResult, failure: LogError, finished: bool) -> RunResult:
    """``result`` as an ``error`` (the machine failed, not the flight), its metrics kept."""
    state = ("the log holds what was written before and is finished" if finished else
             "the log could not be finished; what was flushed before is in its partial file")
    return replace(result, status="error", reason=f"{failure} ({state})", error=failure)


_terminated = False


def terminated() -> bool:
    """Whether a SIGTERM has ended a logged run in this process: a sweep's worker, told to
    stop, then flies no further member (it would leave an unfinished log when it is killed
    after its grace period)."""
    return _terminated


class _TerminateAsInterrupt:
    """Within the block, SIGTERM ends the run like Ctrl-C (log finished, status interrupted)."""

    def __enter__(self) -> None:
        try:
            self._previous = signal.signal(signal.SIGTERM, self._raise)
        except ValueError:  # not in the main thread
            self._previous = None

    @staticmethod
    def _raise(signum: int, frame: Any) -> None:
        global _terminated
        _terminated = True
        raise KeyboardInterrupt

    def __exit__(self, *exc: object) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._previous)


def run_with_log(runner: Flight, out: str | Path, *,
                 progress: Progress | None = None, duration: float | None = None,
                 overrides: Sequence[str] = ()) -> RunResult:
    """Run ``runner`` logging to ``out``; the log is finished whatever ends the run.
    ``overrides`` are recorded in the log's metadata (see :func:`log_metadata`).

    Raises:
        ScenarioError: before anything is flown or written, naming ``out``: it is a folder,
            a device or another non-regular file, or an existing file that is not a
            finished run log of this package (a user's file, a scenario, a model, a killed
            run's partial: never replaced; ``paths.check_output_file``); or the run is too
            long for memory.
    """
    check_output_file(out, option="out", replaces=MCAP_OUTPUT)
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    scenario = runner.scenario
    runner.periods(duration)
    with _TerminateAsInterrupt():
        names = internal_names(runner.controller)
        writer: RunLogWriter | None = None
        guard: _LogFailureGuard | None = None
        result: RunResult | None = None
        try:
            with signals_deferred():   # one that lands while the file is begun: acted on
                writer = RunLogWriter(     # here, inside the try that finishes the log
                    out, log_metadata(scenario, runner.vehicle, overrides, runner.controller),
                    flush_interval_s=scenario.log.flush_interval,
                    controller=(runner.controller.kind, names) if names else None,
                    measured=runner.sensors(1) is not None)
            guard = _LogFailureGuard(writer)
            result = runner.run(writer=guard, progress=progress, duration=duration)
            if guard.failure is not None:  # e.g. the disk is full: flown, not logged
                result = _log_failed(result, guard.failure, finished=False)
        finally:
            # also when a second Ctrl-C arrives outside the loop's own handler
            if writer is not None:         # None: the file could not be begun (LogError)
                result = _finish(writer, guard, result)
    return result


def _finish(writer: RunLogWriter, guard: _LogFailureGuard | None,
            result: RunResult | None) -> RunResult | None:
    """Finish the log with ``result``'s summary (None: interrupted before the run ended);
    a failure to write (``guard``'s, None before it existed, or finishing's own) makes the
    result an ``error``."""
    summary = (summary_record(result) if result is not None else
               {"status": "interrupted", "reason": INTERRUPT_REASON})
    failure = guard.failure if guard is not None else None
    try:
        with signals_deferred():   # the summary, footer, fsync and rename, whole: a signal
            writer.finish(summary)  # is acted on once the log has its name
    except LogError as exc:
        if result is None:  # nothing to report the metrics of: the error is it
            raise
        return _log_failed(result, failure or exc, finished=False)
    if result is not None:
        result.log_path = writer.kept_at
    if failure is not None and result is not None:
        return _log_failed(result, failure, finished=True)
    return result


def run_scenario(scenario: Scenario, out: str | Path | None, *, duration: float | None = None,
                 progress: Progress | None = None, overrides: Sequence[str] = ()) -> RunResult:
    """Fly ``scenario`` in MuJoCo, logging to ``out`` (None: no log); ``overrides`` (the
    ``KEY=VALUE`` strings that made it from its file) go into the log's metadata. An ``out``
    that may not be replaced is refused first (ScenarioError, :func:`run_with_log`)."""
    if duration is not None:
        scenario = replace(scenario, sim=replace(scenario.sim, duration=duration))
    runner = Flight.mujoco(scenario)
    if out is None:
        return runner.run(progress=progress)
    return run_with_log(runner, out, progress=progress, overrides=overrides)  # checks out
