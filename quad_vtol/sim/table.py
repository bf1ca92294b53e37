"""The run table: one row per control period, named columns shared with the log topics.

The columns are the log's field tables (:mod:`quad_vtol.log.fields`) block by block, so a
topic and the columns it is written from cannot drift apart. Read them by name:
``traj.column("state", "z")``, ``traj.columns("state", "phi", "theta", "psi")``, or a whole
block, ``traj.block("reference")``. No module but this one knows a column's position.

Blocks, in row order: ``state`` (STATE_FIELDS: t, position, velocity, Euler angles, body
rates), ``quat`` (w, x, y, z), ``reference`` (REFERENCE_FIELDS), ``control`` (CONTROL_FIELDS
without 'saturated'), ``saturated`` (1.0 where the mixer saturated, else 0.0),
``disturbance`` (DISTURBANCE_FIELDS: world force, body torque). All rows live in one float
array ``table`` (capacity, ROW_WIDTH), so a period is recorded with one assignment.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from quad_vtol.log.fields import (
    CONTROL_FLOAT_FIELDS,
    DISTURBANCE_FIELDS,
    REFERENCE_FIELDS,
    STATE_FIELDS,
)

#: Column names of each block, in row order.
BLOCKS: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "state": STATE_FIELDS,
    "quat": ("w", "x", "y", "z"),
    "reference": REFERENCE_FIELDS,
    "control": CONTROL_FLOAT_FIELDS,
    "saturated": ("saturated",),
    "disturbance": DISTURBANCE_FIELDS,
})
#: Columns of one row: everything recorded in one control period.
ROW_WIDTH = sum(len(names) for names in BLOCKS.values())

#: /quad/control fields that come from a controller's internals (by name; NaN if it has none).
INTERNAL_FIELDS: tuple[str, ...] = tuple(
    name for name in CONTROL_FLOAT_FIELDS if name.startswith(("s_", "dhat_")))


def _slices() -> dict[str, slice]:
    out, start = {}, 0
    for name, names in BLOCKS.items():
        out[name] = slice(start, start + len(names))
        start += len(names)
    return out


_SLICES = _slices()


def _check_layout() -> None:
    """The control block must be wrench, desired attitude, internals, forces, applied, in
    this order: :func:`period_values` writes it so."""
    expected = ("thrust", "tau_phi", "tau_theta", "tau_psi", "phi_d", "theta_d", "psi_d",
                *INTERNAL_FIELDS, "f1", "f2", "f3", "f4",
                "f1_applied", "f2_applied", "f3_applied", "f4_applied")
    if BLOCKS["control"] != expected:
        raise RuntimeError("the /quad/control fields changed: update sim.table.period_values")


_check_layout()


def period_values(t: float, position: Any, velocity: Any, euler: Any, omega: Any, quat: Any,
                  ref: Any, wrench: Any, attitude_d: Any, internals: Mapping[str, Any],
                  forces: Any, applied: Any, saturated: Any, disturbance: Any) -> tuple:
    """The values of one period's row, in column order: floats for one run, or floats and
    (n,) arrays for a batch (the blocks' per-axis values are iterated).

    Args:
        t: time at the period's start, s. position, velocity (world, m, m/s), euler (ZYX,
        rad), omega (body rates, rad/s), quat (w, x, y, z): the state at t. ref: the
        ReferenceSample. wrench (T N, tau N m), attitude_d (rad), internals: the
        ControlOutput. forces, applied: rotor forces commanded and applied at t (N).
        saturated: the mixer's flag. disturbance: force world N then torque body N m.
    """
    return (t, *position, *velocity, *euler, *omega, *quat, *ref.position, *ref.velocity,
            *ref.acceleration, ref.psi, *wrench, *attitude_d,
            *[internals.get(name, math.nan) for name in INTERNAL_FIELDS], *forces, *applied,
            saturated * 1.0, *disturbance)


class Trajectory:
    """Rows k = 0..n-1 of one run, one per control period (see the module docstring).

    Args:
        capacity: rows to allocate (ignored when ``table`` is given).
        table: an existing (rows, ROW_WIDTH) array to wrap.
    """

    def __init__(self, capacity: int, table: np.ndarray | None = None) -> None:
        self.n = 0
        self.table = np.zeros((capacity, ROW_WIDTH)) if table is None else table
        if self.table.ndim != 2 or self.table.shape[1] != ROW_WIDTH:
            raise ValueError(f"a run table has {ROW_WIDTH} columns")

    @property
    def capacity(self) -> int:
        return len(self.table)

    def block(self, name: str) -> np.ndarray:
        """The recorded rows of one block, (n, block width): e.g. block('reference')."""
        return self.table[: self.n, _SLICES[name]]

    def column(self, block: str, name: str) -> np.ndarray:
        """The recorded rows of one field, (n,): e.g. column('state', 'z')."""
        return self.table[: self.n, _SLICES[block].start + BLOCKS[block].index(name)]

    def columns(self, block: str, *names: str) -> np.ndarray:
        """The recorded rows of several fields of one block, (n, len(names))."""
        start, fields = _SLICES[block].start, BLOCKS[block]
        index = [start + fields.index(name) for name in names]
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
