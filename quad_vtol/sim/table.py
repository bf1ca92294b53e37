"""The run table: one row per control period, named columns shared with the log topics.

The columns are the log's field tables (:mod:`quad_vtol.log.fields`) block by block, so a
topic and the columns it is written from cannot drift apart. Read them by name:
``traj.column("state", "z")``, ``traj.columns("state", "phi", "theta", "psi")``, or a whole
block, ``traj.block("reference")``. No module but this one knows a column's position.

Blocks, in row order: ``state`` (STATE_FIELDS: t, position, velocity, Euler angles, body
rates), ``quat`` (w, x, y, z), ``reference`` (REFERENCE_FIELDS), ``control`` (what every
controller has: wrench, desired attitude, rotor forces commanded and applied), ``saturated``
(1.0 where the mixer saturated, else 0.0), ``disturbance`` (DISTURBANCE_FIELDS: world force,
body torque), then ``internals``: the controller's own values (its ``internal_names``, the
fields of its ``/quad/controller/KIND`` topic), which differ from controller to controller,
and, when [sensors] is on, ``measured``: what the controller saw (STATE_FIELDS, /quad/measured).
All rows live in one float array ``table`` (capacity, width), so a period is recorded with
one assignment.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np

from quad_vtol.log.fields import (
    CONTROL_FLOAT_FIELDS,
    DISTURBANCE_FIELDS,
    REFERENCE_FIELDS,
    STATE_FIELDS,
)

#: /quad/control's float fields: what every controller has (its own values are internals).
CONTROL_COLUMNS: tuple[str, ...] = CONTROL_FLOAT_FIELDS

#: Column names of each fixed block, in row order (``internals`` follows them).
BLOCKS: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "state": STATE_FIELDS,
    "quat": ("w", "x", "y", "z"),
    "reference": REFERENCE_FIELDS,
    "control": CONTROL_COLUMNS,
    "saturated": ("saturated",),
    "disturbance": DISTURBANCE_FIELDS,
})
#: Columns of the fixed blocks of one row.
ROW_WIDTH = sum(len(names) for names in BLOCKS.values())


def _slices() -> dict[str, slice]:
    out, start = {}, 0
    for name, names in BLOCKS.items():
        out[name] = slice(start, start + len(names))
        start += len(names)
    return out


_SLICES = _slices()


def _check_layout() -> None:
    """The control block must be wrench, desired attitude, forces, applied, in this order:
    :func:`period_values` writes it so."""
    expected = ("thrust", "tau_phi", "tau_theta", "tau_psi", "phi_d", "theta_d", "psi_d",
                "f1", "f2", "f3", "f4", "f1_applied", "f2_applied", "f3_applied", "f4_applied")
    if BLOCKS["control"] != expected:
        raise RuntimeError("the /quad/control fields changed: update sim.table.period_values")


_check_layout()


def row_width(internals: Sequence[str] = (), measured: bool = False) -> int:
    """Columns of one row with the controller internals ``internals`` (and the measured
    state)."""
    return ROW_WIDTH + len(internals) + (len(STATE_FIELDS) if measured else 0)


def period_values(t: float, position: Any, velocity: Any, euler: Any, omega: Any, quat: Any,
                  ref: Any, wrench: Any, attitude_d: Any, forces: Any, applied: Any,
                  saturated: Any, disturbance: Any, internals: Mapping[str, Any],
                  names: Sequence[str], seen: Any = None) -> tuple:
    """The values of one period's row, in column order: floats for one run, or floats and
    (n,) arrays for a batch (the blocks' per-axis values are iterated).

    Args:
        t: time at the period's start, s. position, velocity (world, m, m/s), euler (ZYX,
        rad), omega (body rates, rad/s), quat (w, x, y, z): the state at t. ref: the
        ReferenceSample. wrench (T N, tau N m), attitude_d (rad): the ControlOutput.
        forces, applied: rotor forces commanded and applied at t (N). saturated: the
        mixer's flag. disturbance: force world N then torque body N m. internals: the
        ControlOutput's named internals, recorded in the order ``names`` (NaN if missing).
        seen: the sensors' Measurement (observation and body rates) when [sensors] is on.
    """
    row = (t, *position, *velocity, *euler, *omega, *quat, *ref.position, *ref.velocity,
           *ref.acceleration, ref.psi, *wrench, *attitude_d, *forces, *applied,
           saturated * 1.0, *disturbance, *[internals.get(name, math.nan) for name in names])
    if seen is None:
        return row
    m = seen.observation
    return (*row, t, *m.position, *m.velocity, *m.euler, *seen.body_rate)


class Trajectory:
    """Rows k = 0..n-1 of one run, one per control period (see the module docstring).

    Args:
        capacity: rows to allocate (ignored when ``table`` is given).
        table: an existing (rows, row_width(internals, measured)) array to wrap.
        internals: the controller's internal value names (the ``internals`` block).
        measured: whether the rows end with the ``measured`` block.
    """

    def __init__(self, capacity: int, table: np.ndarray | None = None,
                 internals: Sequence[str] = (), measured: bool = False) -> None:
        self.n = 0
        self.internals = tuple(internals)
        self.measured = measured
        width = row_width(self.internals, measured)
        self.table = np.zeros((capacity, width)) if table is None else table
        if self.table.ndim != 2 or self.table.shape[1] != width:
            raise ValueError(f"this run table has {width} columns")

    @property
    def capacity(self) -> int:
        return len(self.table)

    def _layout(self, block: str) -> tuple[int, tuple[str, ...]]:
        if block == "internals":
            return ROW_WIDTH, self.internals
        if block == "measured":
            return ROW_WIDTH + len(self.internals), STATE_FIELDS if self.measured else ()
        return _SLICES[block].start, BLOCKS[block]

    def has(self, block: str, name: str) -> bool:
        """Whether this run has the column ``name`` in ``block``."""
        return name in self._layout(block)[1]

    def block(self, name: str) -> np.ndarray:
        """The recorded rows of one block, (n, block width): e.g. block('reference')."""
        start, fields = self._layout(name)
        return self.table[: self.n, start:start + len(fields)]

    def _index(self, block: str, name: str) -> int:
        """The table column of ``name`` in ``block`` (ValueError if this run has none)."""
        start, fields = self._layout(block)
        if name not in fields:
            raise ValueError(f"this run has no {block} column {name!r}")
        return start + fields.index(name)

    def column(self, block: str, name: str) -> np.ndarray:
        """The recorded rows of one field, (n,): e.g. column('state', 'z')."""
        return self.table[: self.n, self._index(block, name)]

    def columns(self, block: str, *names: str) -> np.ndarray:
        """The recorded rows of several fields of one block, (n, len(names))."""
        index = [self._index(block, name) for name in names]
        if index == list(range(index[0], index[0] + len(index))):
            return self.table[: self.n, index[0]:index[0] + len(index)]   # a view
        return self.table[: self.n, index]

    @property
    def time(self) -> np.ndarray:
        """Time at each period's start, s, (n,)."""
        return self.column("state", "t")

    @property
    def saturated(self) -> np.ndarray:
        """1.0 where the mixer saturated, else 0.0, (n,)."""
        return self.column("saturated", "saturated")
