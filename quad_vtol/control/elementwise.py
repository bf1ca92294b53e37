"""Elementwise math for the control laws, for Python floats and numpy arrays alike.

Every law in :mod:`quad_vtol.control` is written once, on per-axis values that are either
Python floats (one run: a few dozen numbers per control period, where float arithmetic costs
tens of nanoseconds and a numpy call on a 3-element array about a microsecond, see
``docs/performance.md``) or numpy arrays (a test's vector of axes, a stack of runs). The
operators ``+ - * / abs`` and comparisons already work on both; for the rest a law asks
:func:`ops` for the namespace that matches its operand: :data:`FLOAT_OPS` (``math``) or
:data:`ARRAY_OPS` (``numpy``), which have the same functions under the same names.

Both give the same bits for the same numbers: +, -, *, /, sqrt, abs and comparisons are exact
in IEEE arithmetic either way; numpy's float64 sin and cos give the C library's bits (tested on
12 M values of every magnitude, and in tests/unit/test_controller.py); the other
transcendental functions and powers of ARRAY_OPS call the C library's, as :mod:`math` and
Python's ``**`` do, element by element (numpy's own vectorised tan, arcsin, arctan2, power ...
differ from the C library's in the last bit on AVX-512 CPUs).
So a run flown as one member of a stack of runs gives exactly the numbers of the run flown
alone. Laws therefore write powers as ``ops(x).power(a, b)``, not ``a ** b``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from types import SimpleNamespace

import numpy as np

Value = float | np.ndarray


def _sign(x: float) -> float:
    """-1.0, 0.0 or +1.0 (numpy's ``sign``; 0 at 0)."""
    return float((x > 0.0) - (x < 0.0))


def _clip(x: float, lo: float, hi: float) -> float:
    """x limited to [lo, hi]."""
    return lo if x < lo else hi if x > hi else x


def _floor(x: float) -> float:
    """The largest whole number <= x, as a float (numpy's ``floor``: NaN and +-inf stay as
    they are, where math.floor raises): x - (x mod 1), exact in IEEE arithmetic."""
    return x - x % 1.0 if -math.inf < x < math.inf else x


def _where(condition: bool, a: float, b: float) -> float:
    """a where ``condition`` holds, else b (numpy's ``where`` on floats)."""
    return a if condition else b


def _clip_array(x: np.ndarray, lo: Value, hi: Value) -> np.ndarray:
    """x limited to [lo, hi] elementwise, as :func:`_clip` (NaN stays NaN): numpy's
    maximum then minimum, a fifth of ``np.clip``'s call overhead on small arrays."""
    return np.minimum(np.maximum(x, lo), hi)


def _libm(fn: object, nin: int) -> object:
    """``fn`` (a :mod:`math` function) applied element by element to arrays, float result."""
    ufunc = np.frompyfunc(fn, nin, 1)

    def apply(*args: np.ndarray) -> np.ndarray:
        return np.asarray(ufunc(*args), dtype=float)

    apply.__doc__ = f"math.{fn.__name__} elementwise (the C library's, bit for bit)."
    return apply


#: Functions on Python floats: sqrt, sin, cos, tan, arcsin, arccos, arctan2 (rad), power,
#: sign, clip, minimum, maximum, floor, where.
FLOAT_OPS = SimpleNamespace(sqrt=math.sqrt, sin=math.sin, cos=math.cos, tan=math.tan,
                            arcsin=math.asin, arccos=math.acos, arctan2=math.atan2,
                            power=math.pow, sign=_sign, clip=_clip, minimum=min,
                            maximum=max, floor=_floor, where=_where)
#: The same functions on numpy arrays (elementwise, broadcasting), with the same results.
ARRAY_OPS = SimpleNamespace(sqrt=np.sqrt, sin=np.sin, cos=np.cos,
                            tan=_libm(math.tan, 1), arcsin=_libm(math.asin, 1),
                            arccos=_libm(math.acos, 1), arctan2=_libm(math.atan2, 2),
                            power=_libm(math.pow, 2), sign=np.sign, clip=_clip_array,
                            minimum=np.minimum, maximum=np.maximum, floor=np.floor,
                            where=np.where)


def ops(x: Value) -> SimpleNamespace:
    """The namespace for operands of the kind of ``x``: ARRAY_OPS for an ndarray, else
    FLOAT_OPS (Python floats and numpy scalars)."""
    return ARRAY_OPS if isinstance(x, np.ndarray) else FLOAT_OPS


# ----------------------------------------------------------------------------- stacks of runs
def stack(values: Sequence[float]) -> Value:
    """One member value per run, stacked: the float itself if every run has the same one
    (floats broadcast), else an array with one entry per run."""
    first = values[0]
    return first if all(v == first for v in values) else np.array(values)


def stack_axes(per_run: Sequence[Sequence[float]]) -> tuple[Value, ...]:
    """Per-axis values of every run (each a tuple of floats), stacked axis by axis."""
    return tuple(stack([values[axis] for values in per_run]) for axis in range(len(per_run[0])))


def take(value: Value | tuple, keep: np.ndarray) -> Value | tuple:
    """The runs ``keep`` of a stacked value (or of a tuple of them); shared floats stay."""
    if isinstance(value, tuple):
        return tuple(take(v, keep) for v in value)
    return value[keep] if isinstance(value, np.ndarray) else value
