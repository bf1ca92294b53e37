"""docs/scenarios.md documents every scenario key (generated from the dataclasses)."""

from __future__ import annotations

import re

from quad_vtol.scenario.params import scenario_key_table

from ..conftest import ROOT


def test_scenarios_doc_lists_every_key():
    text = (ROOT / "docs" / "scenarios.md").read_text()
    marker = "keeps it true -->\n"
    assert text.split(marker, 1)[1].strip() == scenario_key_table().strip(), (
        "docs/scenarios.md is stale: regenerate its table with "
        "quad_vtol.scenario.params.scenario_key_table()")


def test_a_key_without_a_default_must_say_what_unset_means():
    """The table cannot invent a default: a None default without its meaning is refused."""
    import dataclasses

    import pytest

    from quad_vtol.scenario.checks import _doc
    from quad_vtol.scenario.keytable import _default_text

    @dataclasses.dataclass
    class Table:
        said: float | None = dataclasses.field(default=None, metadata=_doc("m", unset="off"))
        silent: float | None = dataclasses.field(default=None, metadata=_doc("m"))

    said, silent = dataclasses.fields(Table)
    assert _default_text(said) == "off"
    with pytest.raises(ValueError, match="'silent'"):
        _default_text(silent)


def _cells(row: str) -> int:
    """The cells of a GFM table row: split at every unescaped ``|`` (code spans too)."""
    return row.strip().replace("\\|", "").strip("|").count("|") + 1


def test_every_markdown_table_row_has_its_header_s_cells():
    """A bare ``|`` in a cell (``|e_z|``, also inside backticks) splits it in GFM and the row
    no longer renders: every row of every table in README.md and docs/ has as many cells
    as its delimiter row (an empty header row, ``| | |``, counts as its delimiter's)."""
    broken = []
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        lines = path.read_text().splitlines()
        for i, line in enumerate(lines):
            if i == 0 or not re.fullmatch(r"\|(\s*:?-+:?\s*\|)+", line.strip()):
                continue
            width = _cells(line)
            k = i + 1
            while k < len(lines) and lines[k].startswith("|"):
                k += 1
            for j in [i - 1, *range(i + 1, k)]:
                empty_header = j == i - 1 and not lines[j].replace("|", "").strip()
                if _cells(lines[j]) != width and not empty_header:
                    broken.append(f"{path.name}:{j + 1}")
    assert not broken, broken
