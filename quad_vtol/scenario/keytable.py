"""The key table of docs/scenarios.md, generated from the schema.
"""

from __future__ import annotations

import dataclasses
import re
import typing
from collections.abc import Mapping

from quad_vtol.scenario.checks import (
    _conditions,
)
from quad_vtol.scenario.conversion import (
    _type_name,
)
from quad_vtol.scenario.schema import (
    Scenario,
)


# ----------------------------------------------------------------------------- docs
def _first_paragraph(doc: str) -> str:
    """A docstring's first paragraph (up to its first blank line) on one line, its reST
    literals and roles (````x````, ``:mod:`x```) as Markdown code."""
    text = " ".join(doc.strip().split("\n\n")[0].split())
    return re.sub(r"(?::\w+:)?``?([^`]+)``?", r"`\1`", text)


def _default_text(f: dataclasses.Field) -> str:
    if f.default is not dataclasses.MISSING:
        value = f.default
    elif f.default_factory is not dataclasses.MISSING:
        return "{}" if isinstance(f.default_factory(), Mapping) else ""
    else:
        return ""
    if value is None:
        if "unset" not in f.metadata:
            raise ValueError(f"key {f.name!r}: a None default needs its meaning (_doc unset=)")
        return f.metadata["unset"]
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, tuple):
        return "[" + ", ".join(str(list(v)) if isinstance(v, tuple) else f"{v:g}"
                               for v in value) + "]"
    return f"{value:g}" if isinstance(value, float) else str(value)


def _cell(text: str) -> str:
    """A table cell's text with its pipes escaped (GFM splits cells at a bare ``|``, also
    inside a code span)."""
    return text.replace("|", "\\|")


def scenario_key_table() -> str:
    """Markdown tables of every scenario key (the body of docs/scenarios.md)."""
    lines: list[str] = []

    def walk(cls: type, prefix: str) -> None:
        hints = typing.get_type_hints(cls)
        rows = []
        nested = []
        for f in dataclasses.fields(cls):
            if dataclasses.is_dataclass(hints[f.name]):
                nested.append((hints[f.name], f"{prefix}{f.name}."))
                continue
            only = "; ".join(f"{n} {', '.join(map(str, v))}" for n, v in _conditions(f).items())
            only = f" ({only})" if only else ""
            cells = (f"`{prefix}{f.name}`", _type_name(hints[f.name]), _default_text(f),
                     f"{f.metadata.get('doc', '')}{only}")
            rows.append("| " + " | ".join(_cell(c) for c in cells) + " |")
        if rows:
            title = prefix.rstrip(".") or "top level"
            lines.extend([f"### `[{title}]`" if prefix else "### top level", "",
                          _first_paragraph(cls.__doc__ or ""),
                          "", "| key | type | default | meaning |", "|---|---|---|---|",
                          *rows, ""])
        for sub, sub_prefix in nested:
            walk(sub, sub_prefix)

    walk(Scenario, "")
    return "\n".join(lines)
