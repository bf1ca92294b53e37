"""Limits, value checks and key metadata of the scenario schema: what a key may hold,
its meaning and unit, and which kinds of its table it applies to.
"""

from __future__ import annotations

import dataclasses
import math
import re
import typing
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

#: Three per-axis numbers (x, y, z) or (roll, pitch, yaw).
Vec3 = tuple[float, float, float]
#: A value of a free-form table (``[controller.params]``, a user controller's own settings):
#: an integer, a number, true or false, a string or a list of numbers.
UserValue = int | float | bool | str | tuple[float, ...]
USER_VALUE_TEXT = "a number, true or false, a string or a list of numbers"
#: The names a free-form table may hold: one scenario key's last part each (so
#: ``controller.params.NAME`` can be set, swept and given as a suite's gains).
USER_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


class FreeTable(Mapping[str, Any]):
    """A free-form table of the schema (``[controller.params]``): names to values, read-only
    and hashable like the frozen dataclasses around it (values: :data:`UserValue`)."""

    __slots__ = ("_items",)

    def __init__(self, items: Mapping[str, Any] | None = None) -> None:
        self._items = dict(items or {})

    def __getitem__(self, name: str) -> Any:
        return self._items[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __hash__(self) -> int:
        return hash(frozenset(self._items.items()))     # order-free, as __eq__

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Mapping) and self._items == dict(other.items())

    def __repr__(self) -> str:
        return f"FreeTable({self._items!r})"

    def __reduce__(self) -> tuple:
        return FreeTable, (self._items,)


#: A key's check: None when the value is fine, else what was expected.
Check = typing.Callable[[Any], str | None]


# ----------------------------------------------------------------------------- limits
#: Largest magnitude of any number in a scenario. No physical value of this testbed comes near
#: it, and products of a few such numbers stay far from float overflow (1.8e308).
MAX_MAGNITUDE = 1e12

#: Shortest physics step, s (1 MHz). The vehicle's fastest time constants (motor lag, ground
#: contact) are milliseconds; a shorter step resolves nothing more and only multiplies the
#: steps (``sim.timestep = 1e-300`` would never finish).
MIN_TIMESTEP = 1e-6

#: Most physics steps of one run (sim.duration / sim.timestep): 1e8 is 27 h of flight at the
#: default 1 ms step, or about an hour of wall time on one core.
MAX_PHYSICS_STEPS = 100_000_000

#: Largest scenario or sweep file read, bytes (1 MiB; the shipped ones are under 4 KiB).
MAX_INPUT_BYTES = 1 << 20


# ----------------------------------------------------------------------------- checks
def positive(value: Any) -> str | None:
    """Every component strictly positive."""
    values = value if isinstance(value, tuple) else (value,)
    return None if all(v > 0 for v in values) else "expected a positive value"


def non_negative(value: Any) -> str | None:
    """Every component zero or positive."""
    values = value if isinstance(value, tuple) else (value,)
    return None if all(v >= 0 for v in values) else "expected a value >= 0"


def control_periods(duration: float, period: float) -> int:
    """Whole control periods of ``period`` s in ``duration`` s (a run's number of rows)."""
    return math.floor(duration / period + 1e-9)


def triangle_breach(largest: Sequence[float], others_least: Sequence[float]
                    ) -> tuple[int, float] | None:
    """The first axis c whose moment breaks a rigid body's I_a + I_b >= I_c
    (I_a + I_b - I_c = 2 int c^2 dm >= 0 over the body's mass, c the coordinate along axis
    c; MuJoCo's compiler refuses the others), with I_a + I_b there; None when none does.

    Args:
        largest: (I_x, I_y, I_z) to test as the I_c of each axis, kg m^2.
        others_least: (I_x, I_y, I_z) to sum as the other two (the same moments for one
            body; for a box of draws, its smallest, against ``largest`` its largest).
    """
    for axis in range(3):
        a, b = (others_least[j] for j in range(3) if j != axis)
        if a + b < largest[axis]:
            return axis, a + b
    return None


def principal_inertia(value: Any) -> str | None:
    """Positive principal moments of inertia of a rigid body, which satisfy the triangle
    inequality I_a + I_b >= I_c for every axis c (:func:`triangle_breach`)."""
    problem = positive(value)
    if problem is not None or not isinstance(value, tuple):
        return problem
    breach = triangle_breach(value, value)
    if breach is None:
        return None
    axis = breach[0]
    pair = " + ".join("I_" + "xyz"[j] for j in range(3) if j != axis)
    return (f"expected a rigid body's principal moments, each at most the sum of the "
            f"other two (here I_{'xyz'[axis]} > {pair})")


def positive_odd(value: Any) -> str | None:
    """A positive odd integer (eq. 25: p and q positive odd, so e^(p/q) is real)."""
    return None if value > 0 and value % 2 == 1 else "expected a positive odd integer (eq. 25)"


def tilt_angle(value: Any) -> str | None:
    """An angle from the vertical in (0, pi] rad (beyond pi every attitude is within it)."""
    return None if 0 < value <= math.pi else "expected an angle in (0, pi] rad"


def physics_step(value: Any) -> str | None:
    """A physics step of at least :data:`MIN_TIMESTEP` s."""
    if value >= MIN_TIMESTEP:
        return None
    return (f"expected a positive physics step of at least {MIN_TIMESTEP:g} s (1 MHz; the "
            "vehicle's fastest time constants are milliseconds, so a shorter step resolves "
            "nothing more and only multiplies the steps)")


def within_magnitude(value: Any) -> str | None:
    """Every number (of a value, a list or a table of rows) within +-:data:`MAX_MAGNITUDE`."""
    if isinstance(value, tuple):
        return next((p for p in map(within_magnitude, value) if p), None)
    if isinstance(value, (int, float)) and not isinstance(value, bool) \
            and abs(value) > MAX_MAGNITUDE:
        return (f"expected a number within +-{MAX_MAGNITUDE:g} (larger ones overflow the "
                "arithmetic; no physical value here comes near)")
    return None


#: Longest run name, bytes of UTF-8: it becomes a file name with a suffix added
#: (``-<8 hex digits>.mcap``, ``.mcap.<random>.partial``) and file names stop at 255 bytes.
NAME_MAX_BYTES = 200


def file_stem(value: Any) -> str | None:
    """A name usable as one file name (the default log is runs/<name>.mcap): not empty, no
    path separator, NUL or other control character, not '.' or '..', at most
    :data:`NAME_MAX_BYTES` bytes."""
    if not value:
        return "expected a non-empty name (it names the log file)"
    if value in (".", ".."):
        return "expected a file name, not '.' or '..'"
    if "/" in value or "\\" in value:
        return "expected a file name without '/' or '\\' (it names runs/<name>.mcap)"
    if not value.isprintable():
        return "expected a file name without NUL or other control characters"
    size = len(value.encode("utf-8", "surrogateescape"))
    if size > NAME_MAX_BYTES:
        return f"expected at most {NAME_MAX_BYTES} bytes (a file name), this one has {size}"
    return None


def file_path(value: Any) -> str | None:
    """A path the system can name (no NUL, no component over 255 bytes); empty is allowed."""
    from quad_vtol.paths import path_problem

    problem = path_problem(value) if value else None
    return None if problem is None else f"expected a file path: {problem}"


def _doc(text: str, check: Check | None = None, kinds: tuple[str, ...] | None = None,
         when: dict[str, tuple[Any, ...]] | None = None, unset: str | None = None
         ) -> dict[str, Any]:
    """A key's metadata: its meaning (with its unit), its check, and where it applies.

    Args:
        text: the meaning, with the unit.
        check: a range check (None: any value of the type).
        kinds: for a key that only one or some kinds of its table use (``[controller]
            kind``), those kinds; short for ``when={"kind": kinds}``.
        when: for a key that applies only at some values of other fields of its table, field
            name -> those values (``[vehicle] thrust_max``: ``{"rotor": LAGGED}``). A key
            given where it does not apply is an error (:func:`_check_kind_keys`).
        unset: for a key whose default is None, what it means then (the key table's default
            column: "the preset's", "none (off)", ...).
    """
    meta = {"doc": text, "check": check, "kinds": kinds, "when": when}
    return meta if unset is None else {**meta, "unset": unset}


def _conditions(f: dataclasses.Field) -> dict[str, tuple[Any, ...]]:
    """Where key ``f`` applies: field name of its table -> the values at which it does
    (``kind`` first; empty for a key that always applies)."""
    kinds = f.metadata.get("kinds")
    return {**({"kind": kinds} if kinds else {}), **(f.metadata.get("when") or {})}


#: Controller kinds (``[controller] kind``) and the kinds that fly the backstepping outer loop
#: with a sliding-mode attitude loop (and so share its keys).
CONTROLLER_KINDS = ("intsm", "ntsm", "smc", "pid", "se3", "python")
SLIDING = ("intsm", "ntsm", "smc")

#: ``[vehicle] rotor`` values of the lagged rotor (``real`` is its former name).
LAGGED = ("lagged", "real")

#: Reference kinds flown round a closed path at an angular rate (``[reference] kind``).
PERIODIC_PATHS = ("circle", "lemniscate")


