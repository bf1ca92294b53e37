"""A member whose controller returns a non-finite command or desired attitude is found the
same way in a batch as alone, and its rotor forces are zeroed before MuJoCo sees them, the
other members' left as they were (quad_vtol.sim.loop)."""

from __future__ import annotations

import math

import numpy as np

from quad_vtol.sim.loop import nonfinite, without_members


def test_a_batch_finds_exactly_the_members_a_single_run_would():
    wrench = (np.array([15.0, 15.0, math.inf, 15.0]), np.zeros(4), np.zeros(4), np.zeros(4))
    attitude = (np.array([0.0, math.nan, 0.0, 0.0]), np.zeros(4), np.zeros(4))
    assert nonfinite(wrench, attitude) == [1, 2]
    for j in range(4):                       # each member flown alone, as floats
        alone = nonfinite(tuple(float(w[j]) for w in wrench),
                          tuple(float(a[j]) for a in attitude))
        assert alone == ([0] if j in (1, 2) else [])


def test_only_the_bad_members_forces_are_zeroed_and_the_input_is_kept():
    forces = tuple(np.array([1.0, 2.0, 3.0]) + k for k in range(4))
    kept = [f.copy() for f in forces]
    zeroed = without_members(forces, [1])
    for k in range(4):
        assert zeroed[k].tolist() == [1.0 + k, 0.0, 3.0 + k]
        assert np.array_equal(forces[k], kept[k])
    assert without_members((1.0, math.nan, 2.0, 3.0), [0]) == (0.0, 0.0, 0.0, 0.0)
