"""The folders shipped beside the package: ``models/`` (MJCF) and ``scenarios/`` (TOML).

A checkout or an editable install reads the repository's folders; ``pip install .`` copies
them to ``<prefix>/share/quad-vtol/`` (``[tool.setuptools.data-files]`` in pyproject.toml).
"""

from __future__ import annotations

import sys
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[1]


def shipped_dir(folder: str, probe: str) -> Path:
    """The shipped ``folder`` (``models`` or ``scenarios``): the repository's when it holds
    the file ``probe``, else the installed copy under ``sys.prefix``."""
    repository = REPOSITORY / folder
    if (repository / probe).is_file():
        return repository
    return Path(sys.prefix) / "share" / "quad-vtol" / folder


def models_dir() -> Path:
    """The folder holding the shipped MJCF files."""
    return shipped_dir("models", "quadrotor.xml")


def scenarios_dir() -> Path:
    """The folder holding the shipped scenario files (reproduce reads Case 1 and 2 here)."""
    return shipped_dir("scenarios", "case2_vtol.toml")
