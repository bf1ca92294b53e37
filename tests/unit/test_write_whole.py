"""Results written whole or not at all (quad_vtol.paths.write_whole): an earlier file stays
intact when writing fails part way, and nothing temporary is left."""

from __future__ import annotations

import os

import pytest

from quad_vtol.paths import write_bytes_whole, write_text_whole, write_whole


def test_a_failure_part_way_leaves_the_earlier_file_whole(tmp_path):
    target = tmp_path / "runs.csv"
    target.write_text("the earlier, complete table\n")

    def half_then_fail(fh):
        fh.write("index,seed\n0,1\n")
        raise KeyboardInterrupt                 # as a signal in the middle of the rows

    with pytest.raises(KeyboardInterrupt):
        write_whole(target, half_then_fail, newline="")
    assert target.read_text() == "the earlier, complete table\n"
    assert os.listdir(tmp_path) == ["runs.csv"]


def test_a_finished_write_replaces_the_file_with_the_usual_mode(tmp_path):
    target = tmp_path / "summary.json"
    target.write_text("old")
    assert write_text_whole(target, "{}\n") == target
    assert target.read_text() == "{}\n"
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask
    write_bytes_whole(tmp_path / "plot.png", b"\x89PNG")
    assert (tmp_path / "plot.png").read_bytes() == b"\x89PNG"
    assert sorted(os.listdir(tmp_path)) == ["plot.png", "summary.json"]


def test_a_full_disk_is_named_with_the_file_it_was_writing(tmp_path):
    """write() on a full disk raises OSError(ENOSPC) naming no file: the error must name the
    output (the CLI printed a bare "No space left on device"), keep its errno (exit 1, a
    machine failure) and leave the earlier file whole."""
    import errno

    target = tmp_path / "figure.png"
    target.write_bytes(b"earlier")

    def disk_full(fh):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with pytest.raises(OSError) as info:
        write_whole(target, disk_full, binary=True)
    assert info.value.errno == errno.ENOSPC and info.value.filename == str(target)
    assert str(target) in str(info.value)
    assert target.read_bytes() == b"earlier" and os.listdir(tmp_path) == ["figure.png"]


def test_an_oserror_without_an_errno_keeps_its_message(tmp_path):
    with pytest.raises(OSError, match="cannot write mode RGBA as JPEG"):
        write_whole(tmp_path / "x.jpg", lambda fh: (_ for _ in ()).throw(
            OSError("cannot write mode RGBA as JPEG")), binary=True)
    assert os.listdir(tmp_path) == []


def test_a_staged_result_is_moved_over_its_namesakes_with_its_marker_last(tmp_path, monkeypatch):
    """adopt_staged: every file of the staging folder replaces its namesake at the same place
    (subfolders' first), a file of the user's beside them stays, the marker is moved last
    (so a result whose marker is new is whole), and the staging folder is gone."""
    import os

    from quad_vtol.paths import adopt_staged, staging_folder

    out = tmp_path / "out"
    (out / "plots").mkdir(parents=True)
    for name, text in (("runs.csv", "old"), ("summary.json", "old"), ("notes.txt", "mine"),
                       ("plots/a.png", "old")):
        (out / name).write_text(text)
    made = staging_folder(out, ".new-")
    (made / "plots").mkdir()
    for name in ("runs.csv", "summary.json", "plots/a.png", "plots/b.png"):
        (made / name).write_text("new")
    moved: list[str] = []
    replace = os.replace

    def recording(src, dst):
        moved.append(os.path.relpath(dst, out))
        replace(src, dst)

    monkeypatch.setattr(os, "replace", recording)
    files = adopt_staged(made, out, [made / "runs.csv", made / "plots" / "b.png"],
                         last=("summary.json",))
    assert files == [out / "runs.csv", out / "plots" / "b.png"]
    assert moved[-1] == "summary.json" and set(moved[:2]) == {"plots/a.png", "plots/b.png"}
    assert not made.exists() and (out / "notes.txt").read_text() == "mine"
    assert all((out / name).read_text() == "new"
               for name in ("runs.csv", "summary.json", "plots/a.png", "plots/b.png"))


def test_the_marker_is_moved_last_whatever_its_name_sorts_to(tmp_path, monkeypatch):
    """The benchmark's marker, benchmark.json, sorts before its other files (report.html,
    runs.csv): it is still moved after them all; a marker the result does not hold is
    skipped (the rest still moved)."""
    from quad_vtol.paths import adopt_staged, staging_folder

    out = tmp_path / "out"
    out.mkdir()
    made = staging_folder(out, ".new-")
    for name in ("benchmark.json", "report.html", "runs.csv"):
        (made / name).write_text("new")
    moved: list[str] = []
    replace = os.replace

    def recording(src, dst):
        moved.append(os.path.basename(dst))
        replace(src, dst)

    monkeypatch.setattr(os, "replace", recording)
    adopt_staged(made, out, [], last=("benchmark.json",))
    assert moved == ["report.html", "runs.csv", "benchmark.json"]
    made = staging_folder(out, ".new-")
    (made / "runs.csv").write_text("newer")
    assert adopt_staged(made, out, [made / "runs.csv"], last=("summary.json",)) == [
        out / "runs.csv"]
    assert (out / "runs.csv").read_text() == "newer" and not made.exists()


def test_a_staging_folder_has_the_mode_of_a_plain_mkdir(tmp_path):
    """0777 less the umask (what is kept beside, interrupted or unfinished, is readable as
    any folder the user makes), not mkdtemp's 0700; hidden, inside the output folder."""
    from quad_vtol.paths import staging_folder

    umask = os.umask(0o022)
    try:
        folder = staging_folder(tmp_path, ".sweep-")
    finally:
        os.umask(umask)
    assert folder.parent == tmp_path and folder.name.startswith(".sweep-")
    assert folder.is_dir() and folder.stat().st_mode & 0o777 == 0o755


def test_a_failed_staging_folder_is_kept_as_unfinished_unless_empty(tmp_path):
    """keep_unless_empty: an empty staging folder is removed (nothing left behind); one that
    holds anything becomes out/unfinished, then unfinished-1 (never over the earlier), and
    the failure's note says where."""
    from quad_vtol.paths import keep_unless_empty, staging_folder

    empty = staging_folder(tmp_path, ".x-")
    assert keep_unless_empty(empty, tmp_path, RuntimeError("full")) is None
    assert os.listdir(tmp_path) == []
    for expected in ("unfinished", "unfinished-1"):
        made = staging_folder(tmp_path, ".x-")
        (made / "runs.csv").write_text("rows")
        failure = RuntimeError("disk full")
        kept = keep_unless_empty(made, tmp_path, failure)
        assert kept == tmp_path / expected and (kept / "runs.csv").read_text() == "rows"
        assert failure.__notes__ == [f"what was made is kept in {kept}"]
        assert not made.exists()
    assert sorted(os.listdir(tmp_path)) == ["unfinished", "unfinished-1"]


def test_rename_no_clobber_without_hard_links_never_replaces_a_file(tmp_path, monkeypatch):
    """On a file system without hard links (os.link refused) the rename falls back to
    os.rename, which would replace an existing file: the existing name is skipped all the
    same (-1), and the earlier file stays whole."""
    import errno

    from quad_vtol.paths import rename_no_clobber

    def no_links(src, dst):
        raise OSError(errno.EPERM, os.strerror(errno.EPERM))

    monkeypatch.setattr(os, "link", no_links)
    target = tmp_path / "case2.interrupted.mp4"
    target.write_bytes(b"earlier")
    source = tmp_path / "partial"
    source.write_bytes(b"new")
    kept = rename_no_clobber(source, target)
    assert kept == tmp_path / "case2.interrupted-1.mp4" and kept.read_bytes() == b"new"
    assert target.read_bytes() == b"earlier" and not source.exists()


def test_stale_staging_finds_the_folders_staging_folder_makes_and_nothing_else(tmp_path):
    """Each prefix's folder as staging_folder makes it is found; a user's file or folder of a
    like name, a staging name of another length, or a link to a folder is not."""
    from quad_vtol.paths import STAGING_PREFIXES, staging_folder, stale_staging

    made = [staging_folder(tmp_path, prefix) for prefix in STAGING_PREFIXES]
    (tmp_path / ".new-notes").mkdir()                 # 5 characters after the dash
    (tmp_path / ".newsletter").mkdir()
    (tmp_path / ".new-abcdefgh.txt").write_text("mine")
    (tmp_path / ".new-linkdir1").symlink_to(made[0])
    (tmp_path / "new-abcdefgh").mkdir()               # not hidden: not a staging name
    assert stale_staging(tmp_path) == sorted(made)
    assert stale_staging(tmp_path / "missing") == []
