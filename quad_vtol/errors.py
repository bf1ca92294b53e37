"""Typed errors raised by the library; only the CLI turns them into messages and exit codes."""

from __future__ import annotations


class QuadVtolError(Exception):
    """Base class of every error the library raises on purpose."""


class ScenarioError(QuadVtolError):
    """A scenario file, a ``--set`` override or another input is invalid.

    The message is one line naming the source (file), the dotted key path, what was
    expected and what was found.
    """

    def __init__(self, source: str, key: str, problem: str) -> None:
        self.source = source
        self.key = key
        self.problem = problem
        where = f"{source}: " if source else ""
        at = f"{key}: " if key else ""
        super().__init__(f"{where}{at}{problem}")


class ModelError(QuadVtolError):
    """The MJCF model cannot be loaded or lacks a named element the testbed needs."""


class SimulationDivergedError(QuadVtolError):
    """The simulated state left the physically meaningful region (reason and time given)."""

    def __init__(self, reason: str, time_s: float) -> None:
        self.reason = reason
        self.time_s = time_s
        super().__init__(f"diverged at t = {time_s:.4f} s: {reason}")
