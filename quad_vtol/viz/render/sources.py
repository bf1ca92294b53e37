"""What to replay: a scenario flown now (no log) or a run log replayed, each as the model it
flew in, its handles and its :class:`~quad_vtol.viz.render.recording.Recording`.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco

from quad_vtol.log.schemas import SCENARIO_METADATA_NAME
from quad_vtol.vehicle.model import Handles

from .gl import RenderError
from .recording import Recording
from .scene import check_camera


@dataclass
class Source:
    """What to replay: the model it flew in, its handles and the recorded rows.

    ``name`` is the scenario's name; ``status`` the run's status (completed, diverged, ...)
    for a fresh simulation, or the log's summary status ('unfinished' if it has none);
    ``damaged``: the log's damaged chunks and records that were skipped (their rows are
    missing from the recording), one line each.
    """

    model: mujoco.MjModel
    handles: Handles
    recording: Recording
    name: str
    status: str
    damaged: tuple[str, ...] = ()
    #: The log it was read from (None: a fresh simulation): what a video may never replace.
    path: Path | None = None


def simulate(path: str | os.PathLike[str], overrides: Sequence[str] = (),
             duration: float | None = None, progress: Callable[[float], None] | None = None,
             camera: str | None = None) -> Source:
    """Fly a scenario file (no log) and return its recording (``camera`` checked first).

    Raises:
        RenderInterruptedError: the flight was interrupted (Ctrl-C, SIGTERM): no frame is
            drawn, so an existing video at the output stays as it was.
    """
    from quad_vtol.scenario.params import load_scenario
    from quad_vtol.sim.flight import Flight

    scenario = load_scenario(path, overrides)
    runner = Flight.mujoco(scenario)
    if camera is not None:
        check_camera(runner.plant.model, camera)
    result = runner.run(progress=progress, duration=duration)
    if result.status == "interrupted":        # Ctrl-C or SIGTERM while flying: no video
        from .video import RenderInterruptedError

        raise RenderInterruptedError(None, 0)
    return Source(runner.plant.model, runner.plant.handles,
                  Recording.from_trajectory(result.trajectory),
                  scenario.name, result.status)


def replay_log(path: str | os.PathLike[str], camera: str | None = None) -> Source:
    """A run log's recording and the model it was flown in (rebuilt from its scenario)."""
    import tomllib

    from quad_vtol.log import read_log
    from quad_vtol.scenario.params import scenario_from_dict
    from quad_vtol.vehicle.model import build

    log = read_log(path)
    toml = log.metadata.get(SCENARIO_METADATA_NAME, {}).get("toml")
    if toml is None:
        raise RenderError(f"{str(path)!r}: no '{SCENARIO_METADATA_NAME}' metadata record with "
                          "the scenario TOML: cannot rebuild the model it was flown in")
    try:
        scenario = scenario_from_dict(tomllib.loads(toml), source=f"{path} (metadata)")
    except tomllib.TOMLDecodeError as exc:
        raise RenderError(f"{str(path)!r}: the scenario metadata is not TOML: {exc}") from exc
    model, _, handles = build(scenario.vehicle, scenario.sim)
    if camera is not None:
        check_camera(model, camera)
    status = (log.summary or {}).get("status", "unfinished")
    return Source(model, handles, Recording.from_log(log.topics, str(path)), scenario.name,
                  status, log.damaged, Path(path))


def load_source(path: str | os.PathLike[str], overrides: Sequence[str] = (),
                duration: float | None = None,
                progress: Callable[[float], None] | None = None,
                camera: str | None = None) -> Source:
    """A scenario (``.toml``: simulated for ``duration`` s) or a run log (anything else).

    ``camera``, if given, is checked against the model before any simulation.
    """
    if Path(path).suffix.lower() == ".toml":
        return simulate(path, overrides, duration, progress, camera)
    if overrides:
        raise RenderError("--set applies to a scenario file, not to a run log")
    return replay_log(path, camera)
