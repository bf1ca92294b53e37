"""Output paths checked before any work is done, so a long run never fails at its end, and
written so that nothing already on disk is lost.

Each check raises :class:`~quad_vtol.errors.ScenarioError` (bad input: exit code 2) with
one line naming the option, the path and the fix. One behaviour for every command that writes
a file: missing parent folders are created (after the checks, by the command), an existing
output is replaced only if it is a regular file that is not one of the command's inputs and
is empty or the command's own kind of output (a run log for ``run``, an MP4
video for ``render``: pointed at a notes file or a model by mistake, a command refuses), and
the bytes go to a fresh file created exclusively in the output's folder
(:func:`create_exclusive`) that is renamed over the output only when finished.
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
import stat
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, BinaryIO, NamedTuple

from quad_vtol.errors import ScenarioError


def _probe_writable(folder: Path, option: str, path: Path) -> None:
    """Create and delete a file in ``folder``: the only check that also holds for root
    and read-only mounts (``os.access`` is not enough). A folder that refuses the file
    (permissions, a read-only file system) is bad input: ScenarioError with no cause (exit
    2); one on a full disk or failing device keeps its OSError as the cause (the machine
    failed: exit 1)."""
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        failure = exc
    else:
        return
    error = ScenarioError("", option, f"cannot write {str(path)!r}: folder {str(folder)!r} "
                          f"is not writable ({failure.strerror})")
    if failure.errno in (errno.ENOSPC, errno.EDQUOT, errno.EIO):
        raise error from failure
    raise error


def _nearest_existing(path: Path, option: str, shown: Path) -> Path:
    """``path`` itself or its closest existing ancestor (``.`` for a relative path).

    Raises:
        ScenarioError: that name is a symbolic link to nothing (a folder cannot be made
            through it; ``shown``: the path the message names).
    """
    for candidate in (path, *path.parents):
        if os.path.lexists(candidate):
            _refuse_dangling_link(candidate, option, shown)
            return candidate
    return Path(".")


def _refuse_dangling_link(path: Path, option: str, shown: Path) -> None:
    """ScenarioError naming ``option`` when ``path`` is a symbolic link to nothing: a file
    cannot be written, nor a folder made, through it, and replacing it would destroy the
    user's link."""
    if path.is_symlink() and not path.exists():
        raise ScenarioError("", option, f"cannot write {str(shown)!r}: {str(path)!r} is a "
                            f"symbolic link to a missing path ({os.readlink(path)!r}); "
                            "choose another path")


#: Longest file-name component most file systems take, bytes (NAME_MAX of ext4, xfs, btrfs).
NAME_MAX_BYTES = 255


def path_problem(path: str | os.PathLike[str]) -> str | None:
    """Why ``path`` cannot name a file on this system (a NUL byte, an empty path, a component
    longer than :data:`NAME_MAX_BYTES`), or None."""
    text = os.fspath(path)
    if not text:
        return "the path is empty"
    if "\0" in text:
        return "the path contains a NUL byte"
    for part in Path(text).parts:
        size = len(os.fsencode(part))
        if size > NAME_MAX_BYTES:
            return (f"a path component is {size} bytes long, more than the "
                    f"{NAME_MAX_BYTES} a file name may have")
    return None


def _input_named(p: Path, inputs: Iterable[str | os.PathLike[str]]) -> str | None:
    """The input that ``p`` is the same file as (same device and inode), or None."""
    for item in inputs:
        try:
            if os.path.samefile(p, item):
                return os.fspath(item)
        except (OSError, ValueError):
            continue
    return None


#: Bytes of an existing output read to tell what it is (enough for a report's fixed first
#: line, e.g. the benchmark page's doctype, html and title tags).
HEAD_BYTES = 128


class Replaceable(NamedTuple):
    """What an existing output may be replaced by a command: the kind of file a command
    writes there, told by the file's first bytes."""

    #: What it is, in words (the refusal's message: "... exists and is not KIND").
    kind: str
    #: Whether the file's first ``head_bytes`` bytes (fewer for a shorter file) are of it.
    test: Callable[[bytes], bool]
    #: How many bytes the test reads.
    head_bytes: int = HEAD_BYTES
    #: The bytes the file must end with, if any (a finished MCAP file's closing magic: an
    #: unfinished log, a killed run's partial, is never replaced).
    ends_with: bytes = b""


def _is_of_kind(file: BinaryIO, replaces: Replaceable) -> tuple[bool, bool]:
    """(whether the file is empty, whether it is of the kind ``replaces`` names), the file
    open for reading at its start."""
    head = file.read(replaces.head_bytes)
    if not head:
        return True, False
    if not replaces.test(head):
        return False, False
    if replaces.ends_with:
        size = file.seek(0, os.SEEK_END)
        if size < len(replaces.ends_with):
            return False, False
        file.seek(size - len(replaces.ends_with))
        return False, file.read() == replaces.ends_with
    return False, True


#: The text chunk every PNG figure quad_vtol writes carries (matplotlib's
#: ``savefig(metadata=PNG_METADATA)``, in place of matplotlib's own "Software" entry): how a
#: command tells its own earlier figure from a user's image that has the same name.
PNG_METADATA = {"Software": "quad_vtol"}
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def is_own_png(head: bytes) -> bool:
    """Whether ``head`` (a file's first bytes) opens a PNG that quad_vtol wrote: the PNG
    signature, then chunks (4-byte big-endian length, 4-byte type, data, 4-byte CRC) among
    which, before the image data, a ``tEXt`` chunk ``Software\\0quad_vtol``
    (:data:`PNG_METADATA`; Pillow writes it right after the 25-byte IHDR chunk)."""
    if not head.startswith(_PNG_SIGNATURE):
        return False
    keyword, text = next(iter(PNG_METADATA.items()))
    stamp = keyword.encode("latin-1") + b"\0" + text.encode("latin-1")
    at = len(_PNG_SIGNATURE)
    while at + 8 <= len(head):
        length = int.from_bytes(head[at:at + 4], "big")
        kind = head[at + 4:at + 8]
        if kind == b"IDAT":
            return False
        if kind == b"tEXt" and head[at + 8:at + 8 + length] == stamp:
            return True
        at += 12 + length
    return False


#: A PNG figure quad_vtol drew (:func:`is_own_png`): what ``plot``, ``compare`` and
#: ``sweep`` replace. A user's image at that name, even a PNG, is never replaced. The stamp
#: lies at byte 33; 4 KiB leave room for chunks a later Pillow might write before it.
PNG_OUTPUT = Replaceable("a PNG figure quad_vtol drew", is_own_png, 4096)


def check_output_file(path: str | os.PathLike[str], *, option: str = "--out",
                      inputs: Iterable[str | os.PathLike[str]] = (),
                      create_parents: bool = True,
                      replaces: Replaceable | None = None) -> Path:
    """Check that a file can be written at ``path`` without destroying anything; return it.

    Args:
        path: the output file.
        option: the CLI option (or key) that named the path, for the message.
        inputs: the files the command reads; the output may be none of them (compared by
            device and inode, so links and other spellings of an input count).
        create_parents: the caller creates missing folders (every command does); then the
            closest existing ancestor must be a writable folder. Otherwise the folder must
            exist.
        replaces: the kind of file an existing, non-empty output must be to be replaced
            (the command's own outputs, e.g. an earlier log); None: any regular file.

    Returns:
        ``path`` as a Path.

    Raises:
        ScenarioError: the path is not a valid file name (NUL byte, a component over 255
            bytes); it is a folder, a device, a FIFO, a socket or another non-regular file;
            it is one of ``inputs``; it exists, is not empty and is not of the kind
            ``replaces`` names; its folder is missing (without ``create_parents``), is a file
            or is not writable.
    """
    text = os.fspath(path)
    if not text:
        raise ScenarioError("", option, "expected a file path, found an empty string")
    problem = path_problem(path)
    if problem is not None:
        raise ScenarioError("", option, f"cannot write {text!r}: {problem}")
    last = os.path.basename(text)      # "" after a trailing separator
    if last in ("", ".", ".."):
        end = last or text[-1]
        raise ScenarioError("", option, f"{text!r} ends in {end!r}, so it names a folder; "
                            "expected a file path")
    p = Path(path)
    try:
        mode = os.stat(p).st_mode  # follows a symlink: what would be written through it
    except (FileNotFoundError, NotADirectoryError):  # the folder checks below say which
        mode = None
        _refuse_dangling_link(p, option, p)   # the rename would replace the user's link
    except OSError as exc:
        raise ScenarioError("", option, f"cannot write {str(p)!r}: {exc.strerror}") from None
    if mode is not None:
        if stat.S_ISDIR(mode):
            raise ScenarioError("", option, f"{str(p)!r} is a folder, expected a file path")
        if not stat.S_ISREG(mode):
            raise ScenarioError("", option, f"{str(p)!r} is {_kind(mode)}, not a regular file: "
                                "it is never replaced; choose a file path")
        same = _input_named(p, inputs)
        if same is not None:
            raise ScenarioError("", option, f"{str(p)!r} is the input file {same!r}: writing it "
                                "would destroy the input; choose another path")
        if replaces is not None:
            _check_replaceable(p, option, replaces)
    folder = p.parent
    if create_parents:
        folder = _nearest_existing(folder, option, p)
    elif not folder.exists():
        raise ScenarioError("", option, f"cannot write {str(p)!r}: folder {str(folder)!r} "
                            "does not exist (create it first)")
    if not folder.is_dir():
        raise ScenarioError("", option, f"cannot write {str(p)!r}: {str(folder)!r} is a "
                            "file, not a folder")
    _probe_writable(folder, option, p)
    return p


def _check_replaceable(p: Path, option: str, replaces: Replaceable) -> None:
    """Refuse an existing, non-empty output that is not the command's kind of file."""
    try:
        with open(p, "rb") as file:
            empty, of_kind = _is_of_kind(file, replaces)
    except OSError as exc:
        raise ScenarioError("", option, f"cannot check {str(p)!r} before replacing it: "
                            f"{exc.strerror}; choose another path") from None
    if not empty and not of_kind:
        raise ScenarioError("", option, f"{str(p)!r} exists and is not {replaces.kind}: it is "
                            "never replaced; remove it or choose another path")


def is_output_of_kind(path: str | os.PathLike[str], kind: Replaceable) -> bool:
    """Whether ``path`` is an earlier output of ``kind``: a regular file, not a link, whose
    first bytes, and last where the kind names them, are that kind's (False where it cannot
    be read)."""
    p = Path(path)
    if p.is_symlink() or not p.is_file():
        return False
    try:
        with open(p, "rb") as file:
            return _is_of_kind(file, kind)[1]
    except OSError:
        return False


def remove_earlier_output(path: str | os.PathLike[str], kind: Replaceable) -> bool:
    """Remove ``path`` if it is an earlier output of ``kind`` (:func:`is_output_of_kind`);
    anything else stays. Returns whether it was removed."""
    p = Path(path)
    if not is_output_of_kind(p, kind):
        return False
    p.unlink(missing_ok=True)
    return True


def non_regular(path: str | os.PathLike[str]) -> str | None:
    """What ``path`` is when it exists but is not a regular file (links followed): "a
    folder", "a FIFO", "a character device" ...; None for a regular or missing file."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return None
    if stat.S_ISREG(mode):
        return None
    return "a folder" if stat.S_ISDIR(mode) else _kind(mode)


def missing_input(path: str | os.PathLike[str]) -> str:
    """Why an input ``path`` that is not a regular file cannot be read, in words: "no such
    file", or what it is instead ("is a folder, expected a file", "is a FIFO, ...")."""
    kind = non_regular(path)
    return "no such file" if kind is None else f"is {kind}, expected a file"


def _kind(mode: int) -> str:
    """What a non-regular file is, in words."""
    for test, name in ((stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def create_exclusive(folder: str | os.PathLike[str], prefix: str,
                     suffix: str) -> tuple[int, Path]:
    """Create a new, empty file ``<folder>/<prefix><random><suffix>`` that did not exist.

    ``O_CREAT | O_EXCL | O_NOFOLLOW``: never an existing file, never through a symlink or a
    hard link left at that name, never shared with another process. The mode is 0666 less the
    umask (0644 with the usual umask 022), as ``open(path, "w")`` gives.

    Args:
        folder: where to create it (the output's folder, so that a rename is atomic).
        prefix, suffix: the name around 8 random hex digits.

    Returns:
        (an open read-write file descriptor, the path).

    Raises:
        OSError: the file cannot be created.
    """
    flags = (os.O_RDWR | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
             | getattr(os, "O_CLOEXEC", 0))
    base = Path(folder if str(folder) else ".")
    for _ in range(100):
        candidate = base / f"{prefix}{secrets.token_hex(4)}{suffix}"
        try:
            return os.open(candidate, flags, 0o666), candidate
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary name {prefix}*{suffix} in {str(base)!r}")


#: Inserted before the suffix of what an interrupted command keeps beside an earlier result
#: (``case2.mp4`` -> ``case2.interrupted.mp4``; ``-1``, ``-2`` ... are added rather than
#: replace one): a video, a run log.
INTERRUPTED_INFIX = ".interrupted"


def interrupted_path(path: Path) -> Path:
    """Where an interrupted command keeps its output instead of ``path``:
    ``<stem>.interrupted<suffix>`` (:func:`rename_no_clobber` adds ``-1``, ``-2`` ...)."""
    return path.with_name(f"{path.stem}{INTERRUPTED_INFIX}{path.suffix}")


def staging_folder(out_dir: Path, prefix: str) -> Path:
    """A fresh folder ``out_dir/<prefix><random>`` for a result to be made in before it
    replaces an earlier one there, with the mode a plain ``mkdir`` gives (0777 less the
    umask; ``tempfile.mkdtemp`` alone makes it 0700)."""
    folder = Path(tempfile.mkdtemp(prefix=prefix, dir=out_dir))
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(folder, 0o777 & ~umask)
    return folder


#: The prefixes of :func:`staging_folder`'s folders (a benchmark's or sweep's new result, an
#: interrupted benchmark's, a comparison's, a reproduction's).
STAGING_PREFIXES = (".new-", ".interrupted-", ".compare-", ".reproduce-")


def stale_staging(out_dir: str | os.PathLike[str]) -> list[Path]:
    """The staging folders (:func:`staging_folder`) in ``out_dir``, by name: a command moves
    or renames its own before it ends, so one found before a command starts was left by a run
    that was killed (SIGKILL, a power cut) or is still running. Sorted; [] where ``out_dir``
    is not a folder."""
    try:
        entries = list(os.scandir(out_dir))
    except OSError:
        return []
    return sorted(Path(e.path) for e in entries
                  if e.name.startswith(STAGING_PREFIXES) and e.is_dir(follow_symlinks=False)
                  and len(e.name.split("-", 1)[1]) == 8)      # mkdtemp's 8 random characters


def keep_beside(folder: Path, out_dir: Path, name: str = "interrupted") -> Path:
    """Rename ``folder`` to ``out_dir/<name>`` (or ``<name>-1``, ``-2`` ...:
    :func:`rename_no_clobber`, never over an existing name): where a command cut short keeps
    its result beside an earlier one. Returns the new name."""
    return rename_no_clobber(folder, out_dir / name)


def adopt_staged(made: Path, out_dir: Path, files: Iterable[Path], last: Iterable[str] = ()
                 ) -> list[Path]:
    """A result finished in the staging folder ``made`` (:func:`staging_folder`) moved into
    ``out_dir``: each file over its namesake at the same place (each an earlier result's own
    output, checked before the work began), subfolders' files first, then the top level's,
    the names in ``last`` (the result's marker) at the very end; ``made`` and its emptied
    subfolders removed. Returns the new paths of ``files`` (paths inside ``made``)."""
    names = list(last)
    for sub in sorted(entry for entry in made.iterdir() if entry.is_dir()):
        (out_dir / sub.name).mkdir(exist_ok=True)
        for path in sub.iterdir():
            os.replace(path, out_dir / sub.name / path.name)
        sub.rmdir()
    first = sorted(path for path in made.iterdir() if path.name not in names)
    for path in first + [made / name for name in names if (made / name).exists()]:
        os.replace(path, out_dir / path.name)
    made.rmdir()
    return [out_dir / path.relative_to(made) for path in files]


def keep_unless_empty(folder: Path, out_dir: Path, failure: BaseException | None = None
                      ) -> Path | None:
    """After a failure (not an interrupt): a staging ``folder`` that holds anything is kept
    beside as ``out_dir/unfinished`` (:func:`keep_beside`: what was made is not lost), and
    ``failure`` gets a note saying where (the CLI prints it on the error's line); an empty
    one is removed. Returns where it was kept, or None."""
    if not any(folder.iterdir()):
        folder.rmdir()
        return None
    kept = keep_beside(folder, out_dir, "unfinished")
    if failure is not None:
        failure.add_note(f"what was made is kept in {kept}")
    return kept


def rename_no_clobber(source: Path, target: Path) -> Path:
    """Rename ``source`` to ``target``, or to ``<stem>-1<suffix>``, ``-2`` ... when that
    exists: never over an existing file. Returns the name used.

    Raises:
        OSError: no rename was possible.
    """
    for k in range(1000):
        candidate = target if k == 0 else target.with_name(f"{target.stem}-{k}{target.suffix}")
        try:
            os.link(source, candidate)  # atomic, fails if the name exists
        except FileExistsError:
            continue
        except OSError:  # no hard links on this file system
            if os.path.lexists(candidate):
                continue
            os.rename(source, candidate)
            return candidate
        os.unlink(source)
        return candidate
    raise FileExistsError(f"no free name like {str(target)!r}")


def check_output_dir(path: str | os.PathLike[str], *, option: str = "--out") -> Path:
    """Check that ``path`` is, or can be created as, a writable folder; return it.

    Missing folders are fine (the commands create them with their parents); the closest
    existing one must be a writable folder.

    Raises:
        ScenarioError: ``path`` is empty (it would be the working folder), holds a NUL byte
            or a component over 255 bytes; it or an ancestor is a file, or it is not
            writable.
    """
    if not os.fspath(path):
        raise ScenarioError("", option, "expected a folder path, found an empty string")
    problem = path_problem(path)
    if problem is not None:
        raise ScenarioError("", option, f"cannot create folder {os.fspath(path)!r}: {problem}")
    p = Path(path)
    existing = _nearest_existing(p, option, p)
    if not existing.is_dir():
        raise ScenarioError("", option, f"cannot create folder {str(p)!r}: {str(existing)!r} "
                            "is a file")
    _probe_writable(existing, option, p)
    return p


@contextlib.contextmanager
def folder_held(folder: str | os.PathLike[str], option: str = "--out") -> Iterator[None]:
    """This process's claim on the output folder ``folder`` (it exists) for the block: an
    exclusive advisory lock (``flock``) on the folder itself, so no file is made for it.

    Two commands writing into one folder at once would mix their files (each replacing the
    other's one by one, a sweep dropping the other's unfinished logs as its own rowless
    ones); the second is refused instead. The kernel lets the lock go when the process
    ends, however it ends (SIGKILL too), and a worker spawned meanwhile does not inherit it
    (the descriptor is not inheritable). Where there is no ``flock`` (Windows) or the file
    system refuses it (some network mounts): no claim, as before.

    Raises:
        ScenarioError: another process holds ``folder`` (exit 2: nothing was written).
    """
    try:
        import fcntl
    except ImportError:
        yield
        return
    fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ScenarioError("", option, f"folder {os.fspath(folder)!r} is in use: another "
                                "command is writing into it now; wait until it ends or "
                                "choose another folder") from None
        except OSError:                     # no locks on this file system: unclaimed
            pass
        yield
    finally:
        os.close(fd)


def refuse_if_held(folder: str | os.PathLike[str], option: str = "--out") -> None:
    """ScenarioError (exit 2) if another process holds ``folder`` (:func:`folder_held`): the
    first check on an existing output folder, so that a command started into one that is
    being written is told so, not what the other command's files there would make of it (a
    sweep's "not empty; pass --force"). A missing folder, or one not held: nothing."""
    if os.path.isdir(folder):
        with folder_held(folder, option):
            pass


def write_whole(path: str | os.PathLike[str], write: Callable[[Any], None],
                *, newline: str | None = None, encoding: str | None = "utf-8",
                binary: bool = False) -> Path:
    """Write a file whole or not at all (text, or bytes with ``binary``): ``write(fh)`` fills
    a fresh file created exclusively beside ``path`` (:func:`create_exclusive`), which is
    flushed to disk and renamed over ``path`` (:func:`os.replace`, atomic) once ``write``
    returns. If ``write`` raises, ``path`` keeps what it held before (an earlier result stays
    whole) and the fresh file is removed; a process killed outright leaves that file, named
    ``.<name>.*.tmp``, and ``path`` as it was. An OSError that names no file (a full disk)
    is raised again naming ``path``.

    Returns:
        ``path``.
    """
    target = Path(path)
    fd, tmp = create_exclusive(target.parent, f".{target.name}.", ".tmp")
    try:
        with (open(fd, "wb") if binary else
              open(fd, "w", newline=newline, encoding=encoding)) as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except OSError as exc:             # a full disk: say which file (write() names none)
        tmp.unlink(missing_ok=True)
        if exc.filename is None and exc.errno is not None:
            raise OSError(exc.errno, exc.strerror, str(target)) from exc
        raise
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target


def write_text_whole(path: str | os.PathLike[str], text: str) -> Path:
    """:func:`write_whole` of ``text``."""
    return write_whole(path, lambda fh: fh.write(text))


def write_bytes_whole(path: str | os.PathLike[str], data: bytes) -> Path:
    """:func:`write_whole` of ``data``."""
    return write_whole(path, lambda fh: fh.write(data), binary=True)
