"""The controller protocol every controller of the closed loop implements.

A controller is a pure step: ``initial_state(obs, ref)`` gives its state at the start of a
run, and ``step(t, state, obs, ref)`` returns the command to hold for one control period and
the next state. It keeps no hidden state between calls, so the same object can fly many runs
and a batch of runs is the same controller on arrays (:mod:`quad_vtol.control.signals`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from quad_vtol.control.signals import ControlOutput, Observation, ReferenceSample
from quad_vtol.errors import ControllerOutputError

#: What ``step`` returns, as its error messages say it.
STEP_RESULT = ("(ControlOutput(wrench=(T, tau_1, tau_2, tau_3), attitude_d=(phi, theta, psi), "
               "internals={name: number}), next_state)")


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


def checked_step_result(result: Any, kind: str, names: Sequence[str] = ()
                        ) -> tuple[ControlOutput, Any]:
    """``step``'s result, unpacked, once its shape is checked: a pair whose first item is a
    :class:`ControlOutput` with 4 wrench values, 3 desired angles (numbers, or arrays in a
    batch) and a mapping of internals whose logged ``names`` (the controller's
    ``internal_names``) are numbers; an internal it does not declare is not logged, so it
    may be anything. The loop checks the first period's (a user controller's mistake then
    names what was expected instead of failing deep in the mixer or the log).

    Raises:
        ControllerOutputError: naming ``kind`` and what it returned.
    """
    if isinstance(result, ControlOutput) or not (isinstance(result, tuple)
                                                 and len(result) == 2):
        got = ("a ControlOutput alone" if isinstance(result, ControlOutput)   # a 3-field tuple
               else f"a {len(result)}-tuple" if isinstance(result, tuple)
               else f"a {type(result).__name__}")
        raise ControllerOutputError(f"{kind}.step returned {got}; expected {STEP_RESULT}")
    out = result[0]
    problem = ""
    if not isinstance(out, ControlOutput):
        problem = f"its output is a {type(out).__name__}, not a ControlOutput"
    elif not _numbers(out.wrench, 4):
        problem = "its wrench is not 4 numbers (T N, tau_1, tau_2, tau_3 N m)"
    elif not _numbers(out.attitude_d, 3):
        problem = "its attitude_d is not 3 numbers (phi_d, theta_d, psi_d rad)"
    elif not isinstance(out.internals, Mapping):
        problem = f"its internals are a {type(out.internals).__name__}, not a mapping"
    else:
        bad = [name for name in names
               if name in out.internals and not _numbers((out.internals[name],), 1)]
        if bad:
            problem = f"its internal {bad[0]!r} is not a number"
    if problem:
        raise ControllerOutputError(f"{kind}.step: {problem}; expected {STEP_RESULT}")
    return result


def _numbers(values: Any, count: int) -> bool:
    """Whether ``values`` holds ``count`` real numbers (floats, ints, numpy scalars or
    numeric arrays of a batch)."""
    try:
        if len(values) != count:
            return False
        return all(np.asarray(v).dtype.kind in "fiub" for v in values)
    except TypeError:
        return False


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
