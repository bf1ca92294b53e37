"""Stacking per-member numbers into a batch, and taking members out of one.

Per-member parameters are frozen dataclasses whose fields are numbers (floats) or per-axis
tuples of floats. :func:`stack_fields` turns n of them into one of the same class whose
fields are arrays with the member axis last: a number becomes shape ``(n,)``, a per-axis
tuple ``(3, n)``. It goes through :func:`dataclasses.fields`, so a field added to the class is
stacked with no list to keep. :func:`take_members` selects members of any stacked value
(arrays, tuples of them, dataclasses); floats shared by every member stay as they are.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any, TypeVar

import numpy as np

T = TypeVar("T")


def stack_values(values: Sequence[Any]) -> np.ndarray:
    """One value per member -> an array with the member axis last: numbers (n,), per-axis
    tuples (3, n)."""
    return np.moveaxis(np.asarray(values, dtype=float), 0, -1).copy()


def stack_fields(members: Sequence[T]) -> T:
    """n frozen dataclasses of one class -> one whose every field is stacked
    (:func:`stack_values`)."""
    first = members[0]
    if any(type(m) is not type(first) for m in members):
        raise TypeError("only instances of one dataclass stack")
    return dataclasses.replace(first, **{
        f.name: stack_values([getattr(m, f.name) for m in members])
        for f in dataclasses.fields(first)})


def take_members(value: Any, keep: np.ndarray) -> Any:
    """The members ``keep`` of a stacked value: arrays are indexed on their last axis,
    tuples and dataclasses member by member, anything else (shared floats) is kept."""
    if isinstance(value, np.ndarray):
        return value[..., keep]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.replace(value, **{
            f.name: take_members(getattr(value, f.name), keep)
            for f in dataclasses.fields(value)})
    if isinstance(value, tuple):
        items = [take_members(v, keep) for v in value]
        return type(value)(*items) if hasattr(value, "_fields") else tuple(items)
    return value
