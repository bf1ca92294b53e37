"""Several controllers flying one batch: each owns a contiguous range of its members.

A benchmark flies every controller on the same tasks; the members of one task differ only in
their controller, so they can share one batch plant (one ``Batch.step``, one observation, one
check per period for all of them) if the controllers split the member axis between them.
:class:`ControllerGroups` is that split, itself a :class:`~quad_vtol.control.protocol.
Controller`: group g's stacked controller steps the members ``[start_g, end_g)`` on views of
the observation (basic slices, no copies), and the outputs are joined along the member axis.
Every member's numbers are its own controller's, so each equals its single run bit for bit.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from quad_vtol.control.protocol import internal_names
from quad_vtol.control.signals import ControlOutput, Observation, ReferenceSample
from quad_vtol.control.stacking import take_members


class ControllerGroups:
    """Stacked controllers over consecutive member ranges of one batch.

    Args:
        controllers: one stacked (batchable) controller per group, in member order.
        sizes: the members of each group (positive), in the same order.

    ``internal_names`` is the union of the groups' names (first seen first), NaN where a
    group lacks one; a member's own are :meth:`member_internals`', and its recorded table
    keeps only those (:func:`quad_vtol.sim.loop.fly`).
    """

    kind = "groups"

    def __init__(self, controllers: Sequence[Any], sizes: Sequence[int]) -> None:
        if len(controllers) != len(sizes) or not controllers or min(sizes) < 1:
            raise ValueError("one positive size per controller")
        self.controllers = tuple(controllers)
        self.sizes = tuple(int(n) for n in sizes)
        ends = np.cumsum(self.sizes)
        self.slices = tuple(slice(int(e - n), int(e)) for e, n in zip(ends, self.sizes,
                                                                        strict=True))
        names: list[str] = []
        for controller in self.controllers:
            names += [n for n in internal_names(controller) if n not in names]
        self.internal_names = tuple(names)
        self._rows = {name: i for i, name in enumerate(names)}

    def member_internals(self) -> list[tuple[str, ...]]:
        """Each member's own internal names, in member order."""
        return [internal_names(c) for c, n in zip(self.controllers, self.sizes, strict=True)
                for _ in range(n)]

    @staticmethod
    def _part(obs: Observation, members: slice) -> Observation:
        return Observation(*(block[:, members] for block in obs))

    def initial_state(self, obs: Observation, ref: ReferenceSample) -> tuple:
        """Each group's initial state, in group order."""
        return tuple(c.initial_state(self._part(obs, s), ref)
                     for c, s in zip(self.controllers, self.slices, strict=True))

    def step(self, t: float, state: tuple, obs: Observation, ref: ReferenceSample
             ) -> tuple[ControlOutput, tuple]:
        """Every group's step on its members; the outputs joined in member order (an
        internal a group lacks is NaN for its members)."""
        outs, states = [], []
        for controller, members, group_state in zip(self.controllers, self.slices, state,
                                                    strict=True):
            out, next_state = controller.step(t, group_state, self._part(obs, members), ref)
            outs.append(out)
            states.append(next_state)
        if len(outs) == 1:
            return outs[0], tuple(states)
        m = self.slices[-1].stop
        wrench, attitude = np.empty((4, m)), np.empty((3, m))
        internals = np.full((len(self.internal_names), m), np.nan)
        row = self._rows
        for out, members in zip(outs, self.slices, strict=True):   # slice assignments
            for i in range(4):                                      # broadcast floats
                wrench[i, members] = out.wrench[i]
            for i in range(3):
                attitude[i, members] = out.attitude_d[i]
            for name, value in out.internals.items():
                internals[row[name], members] = value
        return (ControlOutput(wrench=tuple(wrench), attitude_d=attitude,
                              internals=dict(zip(self.internal_names, internals,
                                                 strict=True))),
                tuple(states))

    def _split(self, keep: np.ndarray) -> list[np.ndarray]:
        """``keep`` (positions among the members, ascending) as positions within each
        group."""
        return [keep[(keep >= s.start) & (keep < s.stop)] - s.start for s in self.slices]

    def take(self, keep: np.ndarray) -> ControllerGroups:
        """The groups restricted to the members ``keep``; emptied groups leave."""
        parts = [(c.take(local), len(local))
                 for c, local in zip(self.controllers, self._split(keep), strict=True)
                 if len(local)]
        return ControllerGroups([c for c, _ in parts], [n for _, n in parts])

    def take_state(self, state: tuple, keep: np.ndarray) -> tuple:
        """The state of :meth:`take`'s groups: each group's state restricted to its kept
        members."""
        return tuple(take_members(s, local)
                     for s, local in zip(state, self._split(keep), strict=True) if len(local))


def take_state(controller: Any, state: Any, keep: np.ndarray) -> Any:
    """A controller's state restricted to the members ``keep``: its own ``take_state`` where
    it has one (:class:`ControllerGroups`), else member by member
    (:func:`~quad_vtol.control.stacking.take_members`)."""
    own = getattr(controller, "take_state", None)
    return own(state, keep) if own is not None else take_members(state, keep)


__all__ = ["ControllerGroups", "take_state"]
