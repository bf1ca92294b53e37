"""Elementwise math for the control laws, for Python floats and numpy arrays alike.

Every law in :mod:`quad_vtol.control` is written once, on per-axis values that are either
Python floats (one run: a few dozen numbers per control period, where float arithmetic costs
tens of nanoseconds and a numpy call on a 3-element array about a microsecond, see
``docs/performance.md``) or numpy arrays (a test's vector of axes, a stack of runs). The
operators ``+ - * / ** abs`` and comparisons already work on both; for the rest a law asks
:func:`ops` for the namespace that matches its operand: :data:`FLOAT_OPS` (``math``) or
:data:`ARRAY_OPS` (``numpy``), which have the same functions under the same names.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

Value = float | np.ndarray


def _sign(x: float) -> float:
    """-1.0, 0.0 or +1.0 (numpy's ``sign``; 0 at 0)."""
    return float((x > 0.0) - (x < 0.0))


def _clip(x: float, lo: float, hi: float) -> float:
    """x limited to [lo, hi]."""
    return lo if x < lo else hi if x > hi else x


#: Functions on Python floats: sqrt, sin, cos, arcsin, arctan2 (rad), sign, clip.
FLOAT_OPS = SimpleNamespace(sqrt=math.sqrt, sin=math.sin, cos=math.cos, arcsin=math.asin,
                            arctan2=math.atan2, sign=_sign, clip=_clip)
#: The same functions on numpy arrays (elementwise, broadcasting).
ARRAY_OPS = SimpleNamespace(sqrt=np.sqrt, sin=np.sin, cos=np.cos, arcsin=np.arcsin,
                            arctan2=np.arctan2, sign=np.sign, clip=np.clip)


def ops(x: Value) -> SimpleNamespace:
    """The namespace for operands of the kind of ``x``: ARRAY_OPS for an ndarray, else
    FLOAT_OPS (Python floats and numpy scalars)."""
    return ARRAY_OPS if isinstance(x, np.ndarray) else FLOAT_OPS
