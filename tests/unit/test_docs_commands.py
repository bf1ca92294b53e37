"""Documented commands paste into any shell: every ``--set`` value in README.md and docs/ is
quoted (zsh expands an unquoted ``controller.ks=[0.5,0.5,0.1]``: "no matches found")."""

from __future__ import annotations

import re

from ..conftest import ROOT

#: ``--set`` followed by a concrete key (lower case: not a KEY=VALUE placeholder).
SET = re.compile(r"--set\s+([^\s`]+)")


def test_every_documented_set_value_is_quoted():
    unquoted = []
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for number, line in enumerate(doc.read_text().splitlines(), start=1):
            for value in SET.findall(line):
                if "=" in value and value[0] not in "'\"" and not value.startswith("KEY="):
                    unquoted.append(f"{doc.relative_to(ROOT)}:{number}: --set {value}")
    assert not unquoted, "quote these --set values:\n" + "\n".join(unquoted)
