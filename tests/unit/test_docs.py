"""docs/scenarios.md documents every scenario key (generated from the dataclasses)."""

from __future__ import annotations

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
