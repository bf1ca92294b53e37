"""The controller protocol every controller of the closed loop implements.

A controller is a pure step: ``initial_state(obs, ref)`` gives its state at the start of a
run, and ``step(t, state, obs, ref)`` returns the command to hold for one control period and
the next state. It keeps no hidden state between calls, so the same object can fly many runs
and a batch of runs is the same controller on arrays (:mod:`quad_vtol.control.signals`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from quad_vtol.control.signals import ControlOutput, Observation, ReferenceSample


@runtime_checkable
class Controller(Protocol):
    """A pure controller: ``kind`` names it (the log topic ``/quad/controller/<kind>``)."""

    kind: str

    def initial_state(self, obs: Observation, ref: ReferenceSample) -> Any:
        """The controller's state at the start of a run (a pytree of floats or arrays)."""
        ...

    def step(self, t: float, state: Any, obs: Observation, ref: ReferenceSample
             ) -> tuple[ControlOutput, Any]:
        """One control period at time ``t`` (s): the command to hold and the next state."""
        ...


def internal_names(controller: Any) -> tuple[str, ...]:
    """The names of the internals a controller (or controller class) logs: its
    ``internal_names``; none declared: none logged."""
    return tuple(getattr(controller, "internal_names", ()))


@runtime_checkable
class BatchableController(Controller, Protocol):
    """A controller that also flies a batch: its laws are elementwise, so the members'
    controllers stack into one whose per-member numbers are arrays."""

    def batch_key(self) -> tuple:
        """What members of one batch must share (everything that is not a number)."""
        ...

    @classmethod
    def stacked(cls, members: Sequence[Any]) -> Any:
        """One controller that flies every member (their numbers stacked, member axis last)."""
        ...

    def take(self, keep: np.ndarray) -> Any:
        """The stacked controller restricted to the members ``keep``."""
        ...
