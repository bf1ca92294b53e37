"""Output paths checked before any work is done, so a long run never fails at its end.

Each check raises :class:`~quad_vtol.errors.ScenarioError` (bad input: exit code 2) with
one line naming the option, the path and the fix.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from quad_vtol.errors import ScenarioError


def _probe_writable(folder: Path, option: str, path: Path) -> None:
    """Create and delete a file in ``folder``: the only check that also holds for root
    and read-only mounts (``os.access`` is not enough)."""
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise ScenarioError("", option, f"cannot write {str(path)!r}: folder {str(folder)!r} "
                            f"is not writable ({exc.strerror})") from None


def _nearest_existing(path: Path) -> Path:
    """``path`` itself or its closest existing ancestor (``.`` for a relative path)."""
    for candidate in (path, *path.parents):
        if candidate.exists():
            return candidate
    return Path(".")


def check_output_file(path: str | os.PathLike[str], *, option: str = "--out",
                      create_parents: bool = False) -> Path:
    """Check that a file can be written at ``path`` and return it as a Path.

    :param option: the CLI option (or key) that named the path, for the message.
    :param create_parents: the caller creates missing folders itself; then the closest
        existing ancestor must be a writable folder. Otherwise the folder must exist.
    :raises ScenarioError: ``path`` is a folder, its folder is missing, is a file or is
        not writable.
    """
    p = Path(path)
    if p.is_dir():
        raise ScenarioError("", option, f"{str(p)!r} is a folder, expected a file path")
    folder = p.parent
    if create_parents:
        folder = _nearest_existing(folder)
    elif not folder.exists():
        raise ScenarioError("", option, f"cannot write {str(p)!r}: folder {str(folder)!r} "
                            "does not exist (create it first)")
    if not folder.is_dir():
        raise ScenarioError("", option, f"cannot write {str(p)!r}: {str(folder)!r} is a "
                            "file, not a folder")
    _probe_writable(folder, option, p)
    return p


def check_output_dir(path: str | os.PathLike[str], *, option: str = "--out") -> Path:
    """Check that ``path`` is, or can be created as, a writable folder; return it.

    Missing folders are fine (the commands create them with their parents); the closest
    existing one must be a writable folder.

    :raises ScenarioError: ``path`` or an ancestor is a file, or it is not writable.
    """
    p = Path(path)
    existing = _nearest_existing(p)
    if not existing.is_dir():
        raise ScenarioError("", option, f"cannot create folder {str(p)!r}: {str(existing)!r} "
                            "is a file")
    _probe_writable(existing, option, p)
    return p
