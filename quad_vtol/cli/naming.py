"""Default names of run logs: variants of a scenario do not overwrite each other's log.

``quad-vtol run S.toml`` logs to ``runs/<name>.mcap``; with ``--set`` overrides or
``--duration`` the name gets a short suffix derived from them,
``runs/<name>-<8 hex digits>.mcap``, the same for the same overrides in any order or
spelling (``controller.ks=[0.5,0.5,0.1]`` and ``controller.ks = [0.5, 0.5, 0.1]``; a whole
number written ``1`` or ``1.0``, so ``--duration 1`` and ``--set sim.duration=1``).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from pathlib import Path

from quad_vtol.scenario.params import parse_override

#: Folder of default run logs, relative to the working directory.
RUNS_DIR = Path("runs")


def overrides_of(overrides: Sequence[str], duration: float | None) -> list[str]:
    """The ``KEY=VALUE`` overrides a run was given: ``--set`` in order, then ``--duration D``
    as ``sim.duration=D`` (s)."""
    return [*overrides, *([f"sim.duration={duration!r}"] if duration is not None else [])]


def overrides_digest(overrides: Sequence[str]) -> str:
    """8 hex digits of a SHA-256 of the overrides' effect: the last value of each key, keys
    sorted, values as parsed TOML (so spacing and order do not matter)."""
    values = {key: value if _in_free_table(key) else _as_float(value)
              for key, value in map(parse_override, overrides)}
    canonical = json.dumps(sorted(values.items()), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()[:8]


#: Keys below which values are a user's own (``controller.params``: a user controller may
#: tell 2 from 2.0), so they are hashed as they are given.
FREE_TABLES = ("controller.params",)


def _in_free_table(key: str) -> bool:
    """Whether dotted ``key`` is a free table of :data:`FREE_TABLES` or a key in one."""
    return any(key == table or key.startswith(table + ".") for table in FREE_TABLES)


def _as_float(value: object) -> object:
    """``value`` with every integer (not a bool) of at most 2**53 in size as a float, in
    lists and tables too: 1 and 1.0 are one value to the scenario's number keys (an integer
    key refuses 1.0 when the run loads, so no two valid runs share a name by this; the free
    tables' values, which may be either, are not passed here)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) <= 2**53:
        return float(value)
    if isinstance(value, list):
        return [_as_float(v) for v in value]
    if isinstance(value, dict):
        return {k: _as_float(v) for k, v in value.items()}
    return value


def default_log_path(name: str, overrides: Sequence[str]) -> Path:
    """``runs/<name>.mcap``, or ``runs/<name>-<digest>.mcap`` when there are overrides.

    Args:
        name: the scenario name.
        overrides: every ``KEY=VALUE`` override of the run (see :func:`overrides_of`).

    Returns:
        The log path, relative to the working directory.
    """
    suffix = f"-{overrides_digest(overrides)}" if overrides else ""
    return RUNS_DIR / f"{name}{suffix}.mcap"
