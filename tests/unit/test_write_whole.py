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
