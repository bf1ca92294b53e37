"""Preallocated per-control-period record of a run (the rows the log and the metrics use)."""

from __future__ import annotations

import numpy as np

from quad_vtol.log.schemas import (
    CONTROL_FIELDS,
    DISTURBANCE_FIELDS,
    REFERENCE_FIELDS,
    STATE_FIELDS,
)

N_CONTROL = len(CONTROL_FIELDS) - 1  # all but the boolean 'saturated'

#: Column blocks of one row of :attr:`Trajectory.table`, in this order.
BLOCKS = (("state", len(STATE_FIELDS)), ("quat", 4), ("reference", len(REFERENCE_FIELDS)),
          ("control", N_CONTROL), ("saturated", 1), ("disturbance", len(DISTURBANCE_FIELDS)))
#: Columns of one row: everything recorded in one control period.
ROW_WIDTH = sum(width for _, width in BLOCKS)


def _block_slices() -> dict[str, slice]:
    out, start = {}, 0
    for name, width in BLOCKS:
        out[name] = slice(start, start + width)
        start += width
    return out


_SLICES = _block_slices()
#: The column of :attr:`Trajectory.table` holding 'saturated' (1.0 or 0.0).
SATURATED_COLUMN = _SLICES["saturated"].start


class Trajectory:
    """Rows k = 0..n-1, one per control period, in the field order of the log topics.

    All rows live in one float array ``table`` (capacity, ROW_WIDTH) so that a period is
    recorded with one assignment; the named blocks are views into it:
    state: STATE_FIELDS (t, position, velocity, Euler angles, body rates);
    quat: (w, x, y, z); reference: REFERENCE_FIELDS; control: CONTROL_FIELDS without
    'saturated'; saturated: 1.0 where the mixer saturated, else 0.0; disturbance:
    DISTURBANCE_FIELDS (world force, body torque).
    """

    def __init__(self, capacity: int, table: np.ndarray | None = None) -> None:
        self.n = 0
        self.table = np.zeros((capacity, ROW_WIDTH)) if table is None else table
        if self.table.ndim != 2 or self.table.shape[1] != ROW_WIDTH:
            raise ValueError(f"a trajectory table has {ROW_WIDTH} columns")
        t = self.table
        self.state = t[:, _SLICES["state"]]
        self.quat = t[:, _SLICES["quat"]]
        self.reference = t[:, _SLICES["reference"]]
        self.control = t[:, _SLICES["control"]]
        self.saturated = t[:, SATURATED_COLUMN]
        self.disturbance = t[:, _SLICES["disturbance"]]

    @property
    def capacity(self) -> int:
        return len(self.table)

    def column(self, topic: str, name: str) -> np.ndarray:
        """The recorded rows of one field, e.g. column('state', 'z')."""
        table = {"state": (self.state, STATE_FIELDS), "reference": (self.reference,
                 REFERENCE_FIELDS), "control": (self.control, CONTROL_FIELDS),
                 "disturbance": (self.disturbance, DISTURBANCE_FIELDS)}[topic]
        return table[0][: self.n, table[1].index(name)]

    @property
    def time(self) -> np.ndarray:
        return self.state[: self.n, 0]
