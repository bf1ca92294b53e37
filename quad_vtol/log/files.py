"""Output files of a run log: the writer's exclusive partial file, its link, the commit.

:class:`~quad_vtol.log.writer.RunLogWriter` writes to its own file
``<path>.<random>.partial`` in the folder of ``path``, created exclusively (so two runs with
the same output never share a file, and a link left at any name is never written through),
with ``<path>.partial`` a symbolic link to it (:func:`partial_path`); the file is renamed
over ``path`` (:func:`os.replace`, atomic) only when the footer is written
(:func:`_commit_output`). :mod:`quad_vtol.log.writer` re-exports every name.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import IO

from mcap.opcode import Opcode

from quad_vtol.paths import Replaceable, create_exclusive, interrupted_path, rename_no_clobber

from .errors import LogError
from .scan import MCAP_MAGIC, parse_record

#: Suffix of the file a log is written to until it is finished.
PARTIAL_SUFFIX = ".partial"

def is_run_log_head(head: bytes) -> bool:
    """Whether a file's first bytes are those of a run log as this package writes it: the
    MCAP magic, then a Header record (parsed as the scan parses every record) with an empty
    profile and the ``mcap`` Python library's name (:class:`~quad_vtol.log.container.
    McapContainer`). Another tool's MCAP file (a ROS 2 bag: profile ``ros2``; rosbag2 or
    Foxglove's writers: their own library) is not, and is never replaced."""
    rest = head[len(MCAP_MAGIC):]
    if not head.startswith(MCAP_MAGIC) or len(rest) < 9 or rest[0] != Opcode.HEADER:
        return False
    length = int.from_bytes(rest[1:9], "little")
    try:
        header = parse_record(Opcode.HEADER, rest[9:9 + length])
    except (ValueError, EOFError):       # cut off by the head: a long profile or library
        return False
    return header.profile == "" and header.library.startswith("mcap-python/")


#: What a run may replace at its output: an earlier, finished run log (closed by the MCAP
#: magic; an empty file too; anything else is refused, :func:`quad_vtol.paths.
#: check_output_file`, a killed run's unfinished partial included: its flight is in no other
#: file until ``recover`` copies it).
MCAP_OUTPUT = Replaceable("a finished quad-vtol run log (MCAP)", is_run_log_head,
                          ends_with=MCAP_MAGIC)


def partial_path(path: str | os.PathLike[str]) -> Path:
    """The stable name of the log for ``path`` while it is written: ``<path>.partial``, a
    symbolic link to the writer's own file ``<path>.<random>.partial``
    (:func:`partial_name_of`). Read, inspect or recover either name."""
    p = Path(path)
    return p.with_name(p.name + PARTIAL_SUFFIX)


def partial_files(path: str | os.PathLike[str]) -> list[Path]:
    """The unfinished logs for ``path`` in its folder (``<path>.<random>.partial``: writers
    running now, or killed), oldest first."""
    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    found = [f for f in folder.glob(glob_escape(p.name) + ".*" + PARTIAL_SUFFIX)
             if not f.is_symlink() and f.is_file()]
    return sorted(found, key=lambda f: f.stat().st_mtime)


def glob_escape(name: str) -> str:
    """``name`` with glob's special characters made literal."""
    return "".join(f"[{c}]" if c in "*?[" else c for c in name)


def _open_output(path: Path, shown: Path | None = None) -> tuple[IO[bytes], Path]:
    """Create this writer's own partial file and point ``<path>.partial`` at it. The one
    place that decides where bytes go; ``shown``: the name its errors give (default
    ``path``).

    The file, ``<path>.<random>.partial`` in the folder of ``path``, is created exclusively
    (:func:`quad_vtol.paths.create_exclusive`: never an existing file, never through a link
    left at that name, never shared with another writer; mode 0666 less the umask).
    :meth:`~quad_vtol.log.writer.RunLogWriter.finish` renames it over ``path``
    (:func:`_commit_output`).
    """
    try:
        fd, own = create_exclusive(path.parent, path.name + ".", PARTIAL_SUFFIX)
    except OSError as exc:
        raise LogError(f"cannot create run log {str(shown or path)!r}: {exc}") from exc
    _point_partial(path, own)
    return os.fdopen(fd, "wb"), own  # closed by RunLogWriter.finish


def _point_partial(path: Path, own: Path) -> None:
    """Make ``<path>.partial`` a symbolic link to ``own`` (best effort), so the unfinished log
    has a name that does not change: created beside it and renamed over it, so an earlier
    link there is replaced, never written through; a regular file there is left alone."""
    pointer = partial_path(path)
    try:
        if os.path.lexists(pointer) and not os.path.islink(pointer):
            return  # not ours to replace (e.g. an older run's regular .partial)
        link = own.with_name(own.name + ".link")
        os.symlink(own.name, link)
        os.replace(link, pointer)
    except OSError:  # no symlinks on this file system: the random name still works
        with contextlib.suppress(OSError):
            os.unlink(own.with_name(own.name + ".link"))


def _unpoint_partial(path: Path, own: Path) -> None:
    """Remove ``<path>.partial`` if it still points at ``own`` (another writer may have
    pointed it at its own file since)."""
    pointer = partial_path(path)
    with contextlib.suppress(OSError):
        if os.readlink(pointer) == own.name:
            os.unlink(pointer)


def _commit_output(file: IO[bytes], own: Path, path: Path, beside: bool = False) -> Path:
    """Make the finished file ``own`` durable (fsync), rename it over ``path`` (atomic: a
    reader of ``path`` sees the old log or the new one, never a mix) and drop the link.
    ``beside`` (an interrupted run) with a file at ``path`` already: never over it, but to
    ``<stem>.interrupted<suffix>`` (``-1``, ``-2`` ...: :func:`quad_vtol.paths.
    interrupted_path`), so that a cut-short run cannot replace an earlier finished log.
    Returns where the log is."""
    file.flush()
    os.fsync(file.fileno())
    file.close()
    if beside and os.path.lexists(path):
        kept = rename_no_clobber(own, interrupted_path(path))
    else:
        os.replace(own, path)
        kept = path
    _unpoint_partial(path, own)
    with contextlib.suppress(OSError):  # the rename itself durable
        folder = os.open(path.parent if str(path.parent) else ".", os.O_RDONLY)
        try:
            os.fsync(folder)
        finally:
            os.close(folder)
    return kept
