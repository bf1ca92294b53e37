"""Vehicle variants: changed VehicleParams, validated like a scenario's ``[vehicle]`` table.

:func:`variant` is the one way to derive a vehicle (for sweeps and for the environment's
episode randomisation); :mod:`quad_vtol.vehicle.model` turns it into MJCF through ``MjSpec``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from quad_vtol.errors import ScenarioError
from quad_vtol.scenario.checks import triangle_breach
from quad_vtol.scenario.params import VehicleParams, from_mapping, to_dict

#: VehicleParams fields an episode may draw (the physics eq. 1-4 and the rotors depend on).
RANDOMIZABLE = ("mass", "inertia", "arm", "yaw_moment_coeff", "thrust_max",
                "motor_time_constant")

#: Fields that only act on real rotors (ignored by ideal ones, so drawing them is an error).
REAL_ROTOR_ONLY = ("thrust_max", "motor_time_constant")

Range = tuple[Any, Any]


def _as_toml(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, tuple):
        return [_as_toml(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def variant(base: VehicleParams, **changes: Any) -> VehicleParams:
    """``base`` with ``changes`` (VehicleParams field names, SI units as in the scenario
    file: mass kg, inertia kg m^2 (a scalar stands for all three axes), arm m,
    yaw_moment_coeff m, thrust_max N, motor_time_constant s).

    Every change is validated as the scenario loader validates ``[vehicle]``; an unknown or
    invalid field raises ScenarioError (source 'variant').
    """
    data = to_dict(base)
    data.update({key: _as_toml(value) for key, value in changes.items()})
    return from_mapping(VehicleParams, data, "variant", "vehicle.")


def _check_inertia_box(lo: np.ndarray, hi: np.ndarray) -> None:
    """ScenarioError unless every per-axis draw in [lo, hi] (kg m^2, (3,) each) is a rigid
    body's principal inertia: for each axis, its largest value at most the others'
    smallest sum (the corners where the triangle inequality is tightest)."""
    breach = triangle_breach(hi, lo)
    if breach is not None:
        axis, others = breach
        raise ScenarioError("randomize", "inertia", f"a draw can break a rigid body's "
                            f"I_a + I_b >= I_c: I_{'xyz'[axis]} up to {hi[axis]:g} against "
                            f"the other two from {others:g}; narrow the ranges")


@dataclasses.dataclass(frozen=True)
class Randomization:
    """Uniform draws of vehicle fields per episode: ``ranges[field] = (lo, hi)``.

    lo and hi are numbers in the field's unit; for ``inertia`` numbers (one draw used on all
    three axes) or 3-sequences (one independent draw per axis). Both ends are validated at
    construction, and for per-axis inertia the box's worst corners too (each moment at most
    the sum of the other two: its largest against their smallest), so every draw is a valid
    vehicle.
    """

    base: VehicleParams
    ranges: Mapping[str, Range]

    def __post_init__(self) -> None:
        for key, bounds in self.ranges.items():
            if key not in RANDOMIZABLE:
                raise ScenarioError("randomize", key, "cannot be randomised; choose from "
                                    + ", ".join(RANDOMIZABLE))
            if key in REAL_ROTOR_ONLY and self.base.rotor != "lagged":
                raise ScenarioError("randomize", key, "acts on lagged rotors only, but "
                                    f"vehicle.rotor = '{self.base.rotor}' (set vehicle.rotor "
                                    "= 'lagged')")
            if not isinstance(bounds, Sequence) or len(bounds) != 2:
                raise ScenarioError("randomize", key, f"expected (lo, hi), found {bounds!r}")
            lo, hi = (np.asarray(b, dtype=float) for b in bounds)
            if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo <= hi)):
                raise ScenarioError("randomize", key,
                                    f"expected finite lo <= hi, found {bounds!r}")
            for end in bounds:
                try:
                    variant(self.base, **{key: end})
                except ScenarioError as exc:
                    raise ScenarioError("randomize", key, exc.problem) from None
            if key == "inertia" and (lo.ndim or hi.ndim):
                _check_inertia_box(*np.broadcast_arrays(lo, hi))

    def draw(self, rng: np.random.Generator) -> VehicleParams:
        """One variant, each field uniform in its [lo, hi] (in the order of ``ranges``)."""
        changes: dict[str, Any] = {}
        for key, (lo, hi) in self.ranges.items():
            lo_a, hi_a = np.broadcast_arrays(np.asarray(lo, float), np.asarray(hi, float))
            value = rng.uniform(lo_a, hi_a)
            changes[key] = np.asarray(value).tolist()
        return variant(self.base, **changes)

    def upper(self, key: str, nominal: float) -> float:
        """The largest value ``key`` can take (``nominal`` when it is not randomised)."""
        if key not in self.ranges:
            return nominal
        return float(np.max(self.ranges[key][1]))
