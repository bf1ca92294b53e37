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


class Trajectory:
    """Rows k = 0..n-1, one per control period, in the field order of the log topics.

    state: STATE_FIELDS (t, position, velocity, Euler angles, body rates);
    quat: (w, x, y, z); reference: REFERENCE_FIELDS; control: CONTROL_FIELDS without
    'saturated'; saturated: bool; disturbance: DISTURBANCE_FIELDS (world force, body torque).
    """

    def __init__(self, capacity: int) -> None:
        self.n = 0
        self.state = np.zeros((capacity, len(STATE_FIELDS)))
        self.quat = np.zeros((capacity, 4))
        self.reference = np.zeros((capacity, len(REFERENCE_FIELDS)))
        self.control = np.zeros((capacity, N_CONTROL))
        self.saturated = np.zeros(capacity, dtype=bool)
        self.disturbance = np.zeros((capacity, len(DISTURBANCE_FIELDS)))

    @property
    def capacity(self) -> int:
        return len(self.state)

    def column(self, topic: str, name: str) -> np.ndarray:
        """The recorded rows of one field, e.g. column('state', 'z')."""
        table = {"state": (self.state, STATE_FIELDS), "reference": (self.reference,
                 REFERENCE_FIELDS), "control": (self.control, CONTROL_FIELDS),
                 "disturbance": (self.disturbance, DISTURBANCE_FIELDS)}[topic]
        return table[0][: self.n, table[1].index(name)]

    @property
    def time(self) -> np.ndarray:
        return self.state[: self.n, 0]
