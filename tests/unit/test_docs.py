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
