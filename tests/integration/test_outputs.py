"""Nothing on disk is lost: outputs that are inputs, devices, FIFOs, races on one --out, links
left at the partial name, damaged chunks, impossible records, missing folders (issue 15).

Each test is the reproduction of a case found on main 5132017; each fails on that code.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import stat
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import av
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

from quad_vtol.cli.main import main
from quad_vtol.errors import KeptInterrupt
from quad_vtol.log import RunLogWriter, read_log
from quad_vtol.log.recover import recover_log
from quad_vtol.log.writer import partial_files, partial_path
from quad_vtol.studies.reproduce import STUDIES

from ..conftest import ROOT, SCENARIOS, mp4_head, png_bytes

CASE2 = str(SCENARIOS / "case2_vtol.toml")
FAST = ["--duration", "0.3"]
#: Mode bits of a new file with the process's umask, as ``open(path, "w")`` gives.
UMASK = os.umask(0o022)
os.umask(UMASK)
FILE_MODE = 0o666 & ~UMASK


def synthetic_log(path: Path, n: int, *, chunk_size: int = 4096, t0_ns: int = 0,
                  finish: bool = True) -> RunLogWriter:
    """A log of ``n`` /quad/state messages (1 ms apart from ``t0_ns``) in small chunks."""
    writer = RunLogWriter(path, {"toml": "name = 'synthetic'\n"}, chunk_size=chunk_size)
    for k in range(n):
        writer.write_state(t0_ns + k * 1_000_000, [k * 1e-3] + [float(k)] * 12)
    if finish:
        writer.finish({"status": "completed"})
    return writer


def one_line_error(capsys, *needles: str) -> str:
    """The command's stderr: one line holding every needle, no traceback."""
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, (needle, err)
    return err


def fake_device(folder: Path) -> Path:
    """A character device (as /dev/null: 1, 3) where one can be made (root), else a FIFO."""
    path = folder / "fake"
    try:
        os.mknod(path, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    except (PermissionError, AttributeError):
        os.mkfifo(path)
    return path


# ----------------------------------------------------------------- output = input
def test_run_refuses_to_write_its_own_scenario(tmp_path, capsys):
    scenario = tmp_path / "v.toml"
    scenario.write_bytes(Path(CASE2).read_bytes())
    before = scenario.read_bytes()
    assert main(["run", str(scenario), "--out", str(scenario), *FAST]) == 2
    one_line_error(capsys, "--out", str(scenario), "input")
    assert scenario.read_bytes() == before
    hard = tmp_path / "hard.mcap"  # another name of the same file
    os.link(scenario, hard)
    assert main(["run", str(scenario), "--out", str(hard), *FAST]) == 2
    one_line_error(capsys, "--out", "input")
    assert scenario.read_bytes() == before


@pytest.mark.parametrize("kind", ["mcap", "toml"])
def test_render_refuses_to_write_its_input(tmp_path, capsys, kind):
    source = tmp_path / f"good.{kind}"
    if kind == "mcap":
        synthetic_log(source, 10)
    else:
        source.write_bytes(Path(CASE2).read_bytes())
    before = source.read_bytes()
    assert main(["render", str(source), "--out", str(source), "--duration", "0.1"]) == 2
    one_line_error(capsys, "--out", str(source), "input")
    assert source.read_bytes() == before


def test_recover_refuses_to_write_its_input(tmp_path, capsys):
    log = tmp_path / "run.mcap"
    synthetic_log(log, 10)
    before = log.read_bytes()
    link = tmp_path / "link.mcap"
    link.symlink_to(log)
    assert main(["recover", str(log), "--out", str(link)]) == 2
    one_line_error(capsys, "--out", "input")
    assert log.read_bytes() == before and link.is_symlink()


# ----------------------------------------------------------------- devices, FIFOs, folders
def writing_to(command: str, out: Path, log: Path) -> list[str]:
    """The argv of ``command`` (run, recover or render) writing ``out``; ``log`` is written
    as recover's input (a short synthetic log)."""
    synthetic_log(log, 10)
    return {"run": ["run", CASE2, "--out", str(out), *FAST],
            "recover": ["recover", str(log), "--out", str(out)],
            "render": ["render", CASE2, "--out", str(out), "--duration", "0.1"]}[command]


@pytest.mark.parametrize("command", ["run", "recover", "render"])
@pytest.mark.parametrize("kind", ["device", "fifo", "folder"])
def test_a_non_regular_output_is_never_replaced(tmp_path, capsys, command, kind):
    if kind == "device":
        out = fake_device(tmp_path)
    elif kind == "fifo":
        out = tmp_path / "fifo"
        os.mkfifo(out)
    else:
        out = tmp_path / "folder"
        out.mkdir()
    before = os.lstat(out)
    log = tmp_path / "in.mcap"
    assert main(writing_to(command, out, log)) == 2
    one_line_error(capsys, "--out", str(out))
    after = os.lstat(out)
    assert (after.st_mode, after.st_ino, after.st_rdev) == (
        before.st_mode, before.st_ino, before.st_rdev)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([out.name, log.name])


@pytest.mark.parametrize("command", ["run", "recover", "render"])
@pytest.mark.parametrize("content", [b"my notes\n", b"<mujoco model='quadrotor'/>\n",
                                     mp4_head(None)], ids=["notes", "model", "a user's video"])
def test_an_output_that_is_not_the_commands_kind_of_file_is_never_replaced(
        tmp_path, capsys, command, content):
    """--out pointed by mistake at a notes file, at a model the scene includes (the scene
    itself is an input and refused as one) or at a video of the user's: run replaces only an
    earlier run log, recover only an empty file, render only a video quad_vtol encoded;
    anything else exits 2 with one line and stays as it was.
    (Until 2026-12-15 a run overwrote any regular file at --out with its log; until
    2026-12-25 render any MP4.)"""
    out = tmp_path / "quadrotor.xml"
    out.write_bytes(content)
    log = tmp_path / "in.mcap"
    assert main(writing_to(command, out, log)) == 2
    kind = {"render": "an MP4 video quad_vtol encoded", "recover": "an empty file",
            "run": "a finished quad-vtol run log"}[command]
    one_line_error(capsys, "--out", str(out), f"is not {kind}")
    assert out.read_bytes() == content
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([out.name, log.name])


@pytest.mark.parametrize("command", ["run", "recover", "render"])
def test_a_file_output_ending_in_a_slash_is_refused(tmp_path, capsys, monkeypatch, command):
    """--out newdir/ names a folder: refused (exit 2, one line), and no file named newdir is
    made (until 2026-12-25 the slash was dropped and a file newdir written)."""
    monkeypatch.chdir(tmp_path)
    log = tmp_path / "in.mcap"
    for out, end in (("newdir/", "/"), ("newdir/.", "."), ("nd/..", "..")):
        argv = writing_to(command, Path("newdir"), log)
        argv[argv.index("newdir")] = out                     # Path() would drop the end
        assert main(argv) == 2
        one_line_error(capsys, "--out", f"{out!r} ends in {end!r}", "expected a file path")
        assert sorted(p.name for p in tmp_path.iterdir()) == ["in.mcap"]
    assert not [p for p in tmp_path.parent.iterdir() if p.name.endswith(".partial")]


@pytest.mark.parametrize("command", ["compare", "plot", "reproduce", "sweep", "benchmark"])
def test_an_empty_folder_output_is_refused_not_the_working_folder(tmp_path, capsys,
                                                                   monkeypatch, command):
    """--out '' would be the working folder: refused (exit 2, one line) before anything is
    read or flown (until 2026-12-25 compare, plot and reproduce wrote into it)."""
    monkeypatch.chdir(tmp_path)
    log = tmp_path / "in.mcap"
    synthetic_log(log, 10)
    sweep_file = tmp_path / "s.toml"
    sweep_file.write_text(f'base = "{CASE2}"\n[vary]\n"vehicle.mass" = [1.5]\n')
    suite = SCENARIOS / "suites" / "robust.toml"
    argv = {"compare": ["compare", CASE2, *FAST], "plot": ["plot", str(log)],
            "reproduce": ["reproduce", "--only", "eq31"], "sweep": ["sweep", str(sweep_file)],
            "benchmark": ["benchmark", str(suite), "--quick"]}[command]
    assert main([*argv, "--out", ""]) == 2
    one_line_error(capsys, "--out", "expected a folder path, found an empty string")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.mcap", "s.toml"]


def test_a_log_path_set_on_the_command_line_is_blamed_on_set(tmp_path, capsys, monkeypatch):
    """A log.path from --set that cannot be written names --set log.path, not the scenario
    file (which says nothing of it)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "outdir").mkdir()
    assert main(["run", CASE2, "--set", 'log.path="outdir"', *FAST]) == 2
    err = one_line_error(capsys, "--set log.path", "'outdir' is a folder")
    assert "case2_vtol.toml" not in err


def test_the_library_run_refuses_an_out_it_may_not_replace_before_it_flies(tmp_path):
    """run_scenario (the library, not the CLI) keeps the CLI's rule: a scenario file, a
    user's file, a device or a folder at ``out`` is refused (ScenarioError naming out)
    before anything is flown, each as it was; an earlier log is replaced. (Until 2026-12-25
    only the CLI checked: the library wrote its log over a scenario file.)"""
    from quad_vtol.errors import ScenarioError
    from quad_vtol.scenario.params import load_scenario
    from quad_vtol.sim.logged_run import run_scenario

    scenario_file = tmp_path / "case2.toml"
    scenario_file.write_bytes(Path(CASE2).read_bytes())
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes\n")
    scenario = load_scenario(scenario_file, ["sim.duration=0.05"])
    for out in (scenario_file, notes, Path("/dev/null"), tmp_path):
        before = out.read_bytes() if out.is_file() else None
        with pytest.raises(ScenarioError) as exc:
            run_scenario(scenario, out)
        assert exc.value.key == "out" and str(out) in exc.value.problem
        assert before is None or out.read_bytes() == before
    assert Path("/dev/null").is_char_device()
    log = tmp_path / "run.mcap"
    for _ in range(2):                                      # the second replaces the first
        assert run_scenario(scenario, log).status == "completed"
    assert read_log(log).complete


def test_run_never_replaces_a_killed_runs_unfinished_log(tmp_path, capsys):
    """A killed run's partial (its header, chunks, no footer: the flight is in no other file
    until recover copies it) at --out is refused (exit 2), byte for byte as it was; once
    recovered, the finished copy may be replaced. (Until 2026-12-25 a run replaced the
    partial with its own log: 27 s of flight gone.)"""
    synthetic_log(tmp_path / "run.mcap", 50, finish=False).flush()   # then killed
    (partial,) = partial_files(tmp_path / "run.mcap")           # run.mcap.<random>.partial
    before = partial.read_bytes()
    assert main(["run", CASE2, "--out", str(partial), *FAST]) == 2
    one_line_error(capsys, "--out", "is not a finished quad-vtol run log")
    assert partial.read_bytes() == before
    fixed = tmp_path / "fixed.mcap"
    assert main(["recover", str(partial), "--out", str(fixed)]) == 0
    assert main(["run", CASE2, "--out", str(fixed), *FAST]) == 0
    capsys.readouterr()


def test_a_link_at_out_is_checked_by_its_target_and_replaced_the_target_kept(tmp_path, capsys):
    """--out a symbolic link: to a user's file it is refused (exit 2, both kept); to an earlier
    run log the new log replaces the link, and the log it pointed at stays byte for byte
    (docs/logs.md, "Outputs")."""
    notes, earlier, out = tmp_path / "notes.txt", tmp_path / "earlier.mcap", tmp_path / "l.mcap"
    notes.write_text("my notes\n")
    out.symlink_to(notes)
    assert main(["run", CASE2, "--out", str(out), *FAST]) == 2
    one_line_error(capsys, "--out", "is not a finished quad-vtol run log")
    assert out.is_symlink() and notes.read_text() == "my notes\n"
    synthetic_log(earlier, 3)
    before = earlier.read_bytes()
    out.unlink()
    out.symlink_to(earlier)
    assert main(["run", CASE2, "--out", str(out), *FAST]) == 0
    capsys.readouterr()
    assert not out.is_symlink() and read_log(out).complete
    assert earlier.read_bytes() == before


@pytest.mark.parametrize(("name", "problem"), [
    ("mujoco.mcap", "is never replaced"), ("report.md", "is never replaced"),
    ("report.json", "is never replaced"), ("overlay.png", "is never replaced"),
    ("report.json indented", "is never replaced"),
    # a finished run log of the user's is a log of compare's kind, but not compare's: the
    # folder holds no comparison report (it was replaced, exit 0: an adversarial review)
    ("mujoco.mcap log", "holds no earlier comparison"),
    ("analytic.mcap log", "holds no earlier comparison")])
def test_compare_never_replaces_a_file_of_another_kind_in_its_folder(tmp_path, capsys, name,
                                                                     problem):
    """compare writes six named files into --out: one of those names holding a user's file
    is refused before anything runs, the file as it was; its own earlier outputs are
    replaced, its logs beside its own report. (Until 2026-12-18 compare overwrote them all.)"""
    out = tmp_path / "cmp"
    out.mkdir()
    name, _, form = name.partition(" ")
    if form == "log":
        synthetic_log(out / name, 3)
    else:                                       # a user's JSON written with indent=2, too
        (out / name).write_bytes(b'{\n  "my_experiment": "notes"\n}\n' if form
                                 else b"my notes\n")
    mine = (out / name).read_bytes()
    args = ["compare", str(SCENARIOS / "case2_vtol.toml"), "--out", str(out), "--duration",
            "0.2", "--no-attribution"]
    assert main(args) == 2
    one_line_error(capsys, "--out", str(out / name), problem)
    assert (out / name).read_bytes() == mine and len(list(out.iterdir())) == 1
    (out / name).unlink()
    assert main(args) == 0 and main(args) == 0            # a rerun replaces its own files
    assert len(list(out.iterdir())) == 6


def test_a_rerun_after_a_compare_that_died_midway_replaces_its_logs(tmp_path, capsys,
                                                                    monkeypatch):
    """A compare that dies after its MuJoCo log (a crash here; SIGKILL leaves the same) has
    already written a report.json that says it did not finish, so its log is its own and a
    rerun replaces it (a review found the rerun refused)."""
    import json

    from quad_vtol.studies import compare as compare_module

    out = tmp_path / "cmp"
    fly = compare_module.run_with_log

    def crash_on_the_analytic(runner, path, **kwargs):
        if path.name == "analytic.mcap":
            raise RuntimeError("the machine died")
        return fly(runner, path, **kwargs)

    args = ["compare", str(SCENARIOS / "case2_vtol.toml"), "--out", str(out), "--duration",
            "0.2", "--no-attribution"]
    monkeypatch.setattr(compare_module, "run_with_log", crash_on_the_analytic)
    assert main(args) == 1
    capsys.readouterr()
    assert sorted(p.name for p in out.iterdir()) == ["mujoco.mcap", "report.json"]
    assert json.loads((out / "report.json").read_text())["unfinished"] is True
    monkeypatch.setattr(compare_module, "run_with_log", fly)
    assert main(args) == 0
    assert "unfinished" not in json.loads((out / "report.json").read_text())
    assert len(list(out.iterdir())) == 6


@pytest.mark.parametrize("name", ["reproduction.md", "reproduction.json",
                                  "robustness/ideal_mass/runs.csv",
                                  "robustness/realistic_rotor/notes.txt"])
def test_reproduce_never_replaces_a_file_of_another_kind_in_its_folder(tmp_path, capsys,
                                                                      monkeypatch, name):
    """reproduce's reports, and with the robustness study its sweep folders, replace only its
    own earlier outputs: a user's file where one would go is refused before any study runs
    (exit 2), the file as it was; a rerun replaces its own reports. (Until 2026-12-18 it
    overwrote them.)"""
    out = tmp_path / "rep"
    (out / name).parent.mkdir(parents=True, exist_ok=True)
    mine = b'{\n  "my_notes": "keep"\n}\n' if name.endswith(".json") else b"my notes\n"
    (out / name).write_bytes(mine)
    before = sorted(out.rglob("*"))
    sweep_folder = "/" in name
    only = ["--only", "robustness"] if sweep_folder else ["--only", "eq31"]
    assert main(["reproduce", "--out", str(out), *only]) == 2
    one_line_error(capsys, "--out", str((out / name).parent if sweep_folder else out / name))
    assert (out / name).read_bytes() == mine and sorted(out.rglob("*")) == before
    if name != "reproduction.md":
        return
    monkeypatch.setitem(STUDIES, "real_rotors", dict)         # a study that flies nothing
    (out / name).unlink()
    args = ["reproduce", "--out", str(out), "--only", "real_rotors"]
    assert main(args) == 0 and main(args) == 0           # a rerun replaces its own files
    assert sorted(p.name for p in out.iterdir()) == ["reproduction.json", "reproduction.md"]
    capsys.readouterr()


def test_an_interrupted_reproduce_keeps_the_earlier_one_and_its_own_beside_it(
        tmp_path, capsys, monkeypatch):
    """A finished reproduce is a previous result: a rerun cut short is made in a fresh folder
    and kept whole as rep/interrupted, reports and robustness sweeps together; the earlier
    reports and sweep tables stay byte for byte (until 2026-12-24 the rerun replaced the
    reports, and its sweeps had rewritten the earlier tables as they went). Finished, a
    rerun replaces them and leaves no staging folder."""
    from quad_vtol.studies import reproduce

    out = tmp_path / "rep"
    args = ["reproduce", "--out", str(out), "--only", "real_rotors", "--only", "robustness"]
    tiny = tmp_path / "shipped" / "sweeps" / "robustness"     # one robustness sweep, short
    tiny.mkdir(parents=True)
    (tiny / "ideal_mass.toml").write_text(
        f'base = "{CASE2}"\n[set]\n"sim.duration" = 0.2\n[vary]\n"vehicle.mass" = [1.4, 1.6]\n')
    monkeypatch.setattr(reproduce, "SCENARIOS", tmp_path / "shipped")

    def one_sweep(out_dir):
        return reproduce.robustness_study(out_dir, configs=["ideal"], factors=["mass"],
                                          workers=1)

    monkeypatch.setitem(STUDIES, "real_rotors", dict)         # a study that flies nothing
    monkeypatch.setitem(STUDIES, "robustness", one_sweep)
    assert main(args) == 0
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert any(p.name == "runs.csv" for p in before)

    def stopped(*_args, **_kwargs):     # as a sweep inside the study stops: its own folder
        raise KeptInterrupt(out / "robustness" / "ideal_inertia")

    monkeypatch.setitem(STUDIES, "robustness", lambda out_dir: (one_sweep(out_dir),
                                                                stopped())[0])
    capsys.readouterr()
    assert main(args) == 130
    now = {p.relative_to(out): p.read_bytes() for p in out.rglob("*")
           if p.is_file() and p.relative_to(out).parts[0] != "interrupted"}
    assert now == before
    kept = out / "interrupted"
    # the reproduce's kept folder is named, not the sweep's inside it (found by a user test)
    assert capsys.readouterr().err.strip() == f"quad-vtol: interrupted; what was made is in {kept}"
    assert b'"interrupted": "robustness"' in (kept / "reproduction.json").read_bytes()
    assert (kept / "robustness" / "ideal_mass" / "runs.csv").is_file()
    monkeypatch.setitem(STUDIES, "robustness", one_sweep)
    assert main(args) == 0
    assert not [p for p in out.iterdir() if p.name.startswith(".reproduce-")]
    assert (out / "robustness" / "ideal_mass" / "runs.csv").is_file()
    capsys.readouterr()


def test_reproduce_without_robustness_removes_an_earlier_ones_sweeps_not_a_users_file(
        tmp_path, monkeypatch, capsys):
    """--only eq31 into a folder holding an earlier robustness study writes a report without
    it: the earlier sweeps' own tables (and a killed write's fresh file) go with their empty
    folders, so the folder holds one reproduce's output; a user's file, and its folder, stay.
    (They used to stay beside a report that no longer described them.) An interrupted run
    removes nothing."""
    from quad_vtol.studies.reproduce import STUDIES

    out = tmp_path / "rep"
    sweep = out / "robustness" / "ideal_mass"
    kept = out / "robustness" / "realistic_rotor"
    for folder in (sweep, kept):
        folder.mkdir(parents=True)
        (folder / "runs.csv").write_text("index,seed,status\n")
        (folder / "summary.json").write_text('{\n  "sweep": "x"\n}\n')
    (sweep / ".runs.csv.0123abcd.tmp").write_text("index,se")
    (kept / "notes.txt").write_text("mine")
    def interrupted() -> dict:
        raise KeyboardInterrupt

    monkeypatch.setitem(STUDIES, "eq31", interrupted)          # stopped: nothing removed
    assert main(["reproduce", "--out", str(out), "--only", "eq31"]) == 130
    assert sorted(p.name for p in sweep.iterdir()) == [".runs.csv.0123abcd.tmp", "runs.csv",
                                                        "summary.json"]
    monkeypatch.setitem(STUDIES, "eq31", dict)                 # a study that flies nothing
    assert main(["reproduce", "--out", str(out), "--only", "eq31"]) == 0
    assert not sweep.exists()
    assert sorted(p.name for p in kept.iterdir()) == ["notes.txt"]
    assert (kept / "notes.txt").read_text() == "mine"
    capsys.readouterr()


def test_reproduce_takes_back_a_sweep_folder_a_killed_write_left_a_fresh_file_in(tmp_path):
    """write_whole's fresh file, left beside runs.csv when a reproduce was killed outright,
    is the earlier reproduce's: its folder is still replaced; another hidden file is not."""
    from quad_vtol.errors import ScenarioError
    from quad_vtol.studies.reproduce import check_outputs

    folder = tmp_path / "robustness" / "ideal_mass"
    folder.mkdir(parents=True)
    (folder / "runs.csv").write_text("index,seed,status\n")
    (folder / ".runs.csv.0123abcd.tmp").write_text("index,se")
    check_outputs(tmp_path, ("robustness",))
    (folder / ".notes.0123abcd.tmp").write_text("mine")
    with pytest.raises(ScenarioError, match="not an earlier reproduce's"):
        check_outputs(tmp_path, ("robustness",))


def test_a_compare_whose_first_log_fails_stops_there_naming_that_log(tmp_path, capsys,
                                                                      monkeypatch):
    """The MuJoCo log cannot be written (a full disk): the comparison stops with that
    failure (exit 1, naming mujoco.mcap); it used to fly the analytic model on and name
    only analytic.mcap's failure."""
    import errno

    from quad_vtol.log import LogError
    from quad_vtol.studies import compare
    from quad_vtol.studies.compare import RunResult

    flown: list[str] = []

    def disk_full(runner, path, *a, **k):
        flown.append(path.name)
        failure = LogError(f"cannot write run log {str(path)!r}: [Errno 28] No space left")
        failure.__cause__ = OSError(errno.ENOSPC, "No space left on device")
        return RunResult(status="error", metrics={}, trajectory=None, reason=str(failure),
                         error=failure)

    monkeypatch.setattr(compare, "run_with_log", disk_full)
    args = ["compare", str(SCENARIOS / "case2_vtol.toml"), "--out", str(tmp_path / "c"),
            "--duration", "0.2", "--no-attribution"]
    assert main(args) == 1
    assert flown == ["mujoco.mcap"]
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "mujoco.mcap" in err and "No space left" in err


def test_an_interrupted_compare_keeps_the_earlier_comparison_and_its_own_beside_it(
        tmp_path, capsys, monkeypatch):
    """Into the folder of a finished comparison, a comparison interrupted in its analytic
    run leaves the earlier comparison's six files byte for byte and keeps its own whole in
    cmp/interrupted: report.json ("interrupted") and its finished mujoco.mcap (until
    2026-12-24 it removed the earlier comparison's files, a previous result). Finished, a
    comparison replaces the earlier one."""
    from quad_vtol.studies import compare

    out = tmp_path / "cmp"
    args = ["compare", str(SCENARIOS / "case2_vtol.toml"), "--out", str(out), "--duration",
            "0.2", "--no-attribution"]
    assert main(args) == 0 and len(list(out.iterdir())) == 6
    for log in ("mujoco.mcap", "analytic.mcap"):                 # --duration, recorded
        assert read_log(out / log).metadata["scenario"]["overrides"] == '["sim.duration=0.2"]'
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    flown = compare.run_with_log

    def interrupted_analytic(runner, path, *a, **k):
        if path.name == "analytic.mcap":
            raise KeyboardInterrupt
        return flown(runner, path, *a, **k)

    with monkeypatch.context() as m:
        m.setattr(compare, "run_with_log", interrupted_analytic)
        assert main(args) == 130
    assert "what was compared is in" in capsys.readouterr().err
    kept = out / "interrupted"
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert sorted(p.name for p in kept.iterdir()) == ["mujoco.mcap", "report.json"]
    assert '"interrupted": true' in (kept / "report.json").read_text()
    assert read_log(kept / "mujoco.mcap").summary["status"] == "completed"
    # a Ctrl-C that lands after the flight, as its log is finished: that log is this run's
    from quad_vtol.sim import loop

    def interrupted_after_the_flight(*_args, **_kwargs):
        raise KeyboardInterrupt

    with monkeypatch.context() as m:
        m.setattr(loop, "compute_metrics", interrupted_after_the_flight)
        assert main(args) == 130
    again = out / "interrupted-1"
    assert sorted(p.name for p in again.iterdir()) == ["mujoco.mcap", "report.json"]
    assert read_log(again / "mujoco.mcap").summary["status"] == "interrupted"
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert main(args) == 0                                     # finished: it replaces
    assert sorted(p.name for p in out.iterdir() if p.is_file()) == sorted(before)
    assert not [p for p in out.iterdir() if p.name.startswith(".compare-")]
    capsys.readouterr()


@pytest.mark.parametrize("command", ["inspect", "recover", "plot", "render"])
@pytest.mark.parametrize("kind", ["device", "fifo"])
def test_a_device_or_fifo_given_as_a_log_is_refused_at_once(tmp_path, capsys, command, kind):
    """A FIFO would block the open until a writer came, a device would be read forever or be
    called "no such file": each is one line naming what it is, exit 2, before anything."""
    path = fake_device(tmp_path) if kind == "device" else tmp_path / "pipe.mcap"
    if kind == "fifo":
        os.mkfifo(path)
    what = "a FIFO" if stat.S_ISFIFO(os.stat(path).st_mode) else "a character device"
    out = {"recover": ["--out", str(tmp_path / "r.mcap")], "plot": ["--out", str(tmp_path)],
           "render": ["--out", str(tmp_path / "v.mp4")]}.get(command, [])
    t0 = time.monotonic()
    assert main([command, str(path), *out]) == 2
    assert time.monotonic() - t0 < 10
    one_line_error(capsys, str(path), f"is {what}, expected an MCAP run log")


def test_plot_leaves_no_earlier_runs_figure_beside_its_own(tmp_path, capsys):
    """An INTSM run's figures, then a PID run's into the same folder: the PID log has no
    sliding variables, so its plot has no sliding_and_estimate.png, and the INTSM one is
    gone rather than shown beside the PID figures; a user's file stays."""
    logs = {}
    for kind in ("intsm", "pid"):
        logs[kind] = tmp_path / f"{kind}.mcap"
        assert main(["run", str(SCENARIOS / "case2_vtol.toml"), "--controller", kind,
                     "--duration", "0.2", "--out", str(logs[kind])]) == 0
    figures = tmp_path / "figs"
    assert main(["plot", str(logs["intsm"]), "--out", str(figures)]) == 0
    assert (figures / "sliding_and_estimate.png").exists()
    (figures / "notes.txt").write_text("mine")
    assert main(["plot", str(logs["pid"]), "--out", str(figures)]) == 0
    assert not (figures / "sliding_and_estimate.png").exists()
    assert (figures / "notes.txt").read_text() == "mine"
    capsys.readouterr()


def test_plot_never_replaces_a_file_that_is_not_a_png(tmp_path, capsys):
    log = tmp_path / "in.mcap"
    assert main(["run", str(SCENARIOS / "case2_vtol.toml"), "--out", str(log), "--duration",
                 "0.2"]) == 0
    figure = tmp_path / "fig3_attitude_errors.png"
    figure.write_bytes(b"my notes\n")
    capsys.readouterr()
    before = sorted(tmp_path.iterdir())
    assert main(["plot", str(log), "--out", str(tmp_path)]) == 2
    one_line_error(capsys, "--out", str(figure), "is not a PNG figure quad_vtol drew")
    assert figure.read_bytes() == b"my notes\n"
    figure.rename(tmp_path / "rotor_forces.png")              # the last figure drawn
    assert main(["plot", str(log), "--out", str(tmp_path)]) == 2
    one_line_error(capsys, "--out", "rotor_forces.png", "is not a PNG figure quad_vtol drew")
    assert sorted(tmp_path.iterdir()) == sorted(              # none drawn before it
        p.with_name("rotor_forces.png") if p == figure else p for p in before)
    image = png_bytes(("Software", "my camera"))              # a user's PNG of that name
    (tmp_path / "rotor_forces.png").write_bytes(image)
    assert main(["plot", str(log), "--out", str(tmp_path)]) == 2
    one_line_error(capsys, "--out", "rotor_forces.png", "is not a PNG figure quad_vtol drew")
    assert (tmp_path / "rotor_forces.png").read_bytes() == image
    (tmp_path / "rotor_forces.png").unlink()
    assert main(["plot", str(log), "--out", str(tmp_path)]) == 0
    drawn = (tmp_path / "rotor_forces.png").read_bytes()
    assert main(["plot", str(log), "--out", str(tmp_path)]) == 0   # its own figure: replaced
    assert (tmp_path / "rotor_forces.png").read_bytes() == drawn


@pytest.mark.parametrize("earlier", ["log", "empty"])
def test_run_replaces_an_earlier_log_and_recover_only_an_empty_file(tmp_path, capsys,
                                                                    earlier):
    """What they may replace: run its own kind of output (re-running into one --out is how
    a log is refreshed) and an empty file (nothing to lose); recover only an empty file: its
    copy is a fragment, which must not replace a finished log (it did until 2026-12-24)."""
    log = tmp_path / "in.mcap"
    synthetic_log(log, 10)
    for command in ("run", "recover"):
        out = tmp_path / f"{command}.mcap"
        if earlier == "log":
            synthetic_log(out, 3)
        else:
            out.write_bytes(b"")
        before = out.read_bytes()
        argv = (["run", CASE2, "--out", str(out), *FAST] if command == "run"
                else ["recover", str(log), "--out", str(out)])
        if command == "recover" and earlier == "log":
            assert main(argv) == 2
            one_line_error(capsys, "--out", "never replaces a log")
            assert out.read_bytes() == before
            continue
        assert main(argv) == 0
        replaced = read_log(out)
        assert replaced.complete and len(replaced.topics["/quad/state"]["t"]) > 3


def test_recover_in_the_library_never_replaces_a_device(tmp_path):
    from quad_vtol.log import LogError

    log = tmp_path / "in.mcap"
    synthetic_log(log, 10)
    device = fake_device(tmp_path)
    with pytest.raises(LogError, match="not a regular file"):
        recover_log(log, device)
    assert not stat.S_ISREG(os.lstat(device).st_mode)


# ----------------------------------------------------------------- one --out, two runs
def test_two_writers_of_one_path_never_share_a_file(tmp_path):
    out = tmp_path / "c.mcap"
    first = synthetic_log(out, 300, finish=False)
    second = synthetic_log(out, 50, t0_ns=10**9, finish=False)  # starts while first runs
    assert first.partial != second.partial
    second.finish({"status": "completed", "reason": "second"})
    assert read_log(out).summary["reason"] == "second"
    first.finish({"status": "completed", "reason": "first"})  # old code: No such file
    log = read_log(out)
    assert log.complete and log.summary["reason"] == "first"
    assert len(log.topics["/quad/state"]["t"]) == 300  # all its own rows, none of second's
    assert log.topics["/quad/state"]["log_time_ns"][0] == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.mcap"]


def test_two_runs_with_one_out_each_report_their_own_log(tmp_path):
    out = tmp_path / "c.mcap"
    slow = subprocess.Popen([sys.executable, "-m", "quad_vtol.cli.main", "run", CASE2,
                             "--out", str(out), "--duration", "20"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not partial_files(out):
        time.sleep(0.02)
    assert partial_files(out), "the first run never started its log"
    assert main(["run", CASE2, "--out", str(out), "--duration", "0.5"]) == 0
    assert slow.poll() is None, "the first run ended before the second: no overlap"
    assert len(read_log(out).topics["/quad/state"]["t"]) == 500  # the second run's log
    stdout, stderr = slow.communicate(timeout=120)
    assert slow.returncode == 0, stderr
    assert f"log: {out}" in stdout
    log = read_log(out)
    assert log.complete and len(log.topics["/quad/state"]["t"]) == 20_000  # the first's
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.mcap"]


def test_finished_log_has_the_mode_of_a_new_file(tmp_path):
    out = tmp_path / "run.mcap"
    synthetic_log(out, 5)
    assert stat.S_IMODE(out.stat().st_mode) == FILE_MODE
    fixed = tmp_path / "fixed.mcap"
    recover_log(out, fixed)
    assert stat.S_IMODE(fixed.stat().st_mode) == FILE_MODE  # old code: 0600


# ----------------------------------------------------------------- links at the partial name
@pytest.mark.parametrize("link", ["symlink", "hardlink"])
def test_a_link_left_at_the_partial_name_is_never_written_through(tmp_path, link):
    victim = tmp_path / "p.txt"
    victim.write_text("precious\n")
    out = tmp_path / "x.mcap"
    pointer = partial_path(out)
    if link == "symlink":
        pointer.symlink_to(victim)
    else:
        os.link(victim, pointer)
    synthetic_log(out, 20)
    assert victim.read_text() == "precious\n"
    assert read_log(out).complete
    if link == "hardlink":  # a regular file there is not ours to remove
        assert pointer.read_text() == "precious\n"


def test_a_killed_writer_leaves_a_readable_partial_behind_its_stable_name(tmp_path, capsys):
    out = tmp_path / "run.mcap"
    writer = synthetic_log(out, 200, finish=False)
    writer.flush()  # then, say, SIGKILL
    assert partial_path(out).resolve() == writer.partial.resolve()
    assert len(read_log(partial_path(out)).topics["/quad/state"]["t"]) == 200
    fixed = tmp_path / "fixed.mcap"
    assert main(["recover", str(partial_path(out)), "--out", str(fixed)]) == 0
    assert read_log(fixed).complete
    writer.finish({"status": "completed"})
    assert not os.path.lexists(partial_path(out))


# ----------------------------------------------------------------- damaged chunks
def chunk_offsets(path: Path) -> list[tuple[int, int, int]]:
    """(offset, start_ns, end_ns) of every chunk, from the summary (mcap's own reader)."""
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    return [(c.chunk_start_offset, c.message_start_time, c.message_end_time)
            for c in summary.chunk_indexes]


def test_recover_skips_a_damaged_chunk_and_keeps_every_intact_one(tmp_path, capsys):
    log = tmp_path / "run.mcap"
    synthetic_log(log, 10_000)
    chunks = chunk_offsets(log)
    assert len(chunks) > 20
    offset, start_ns, end_ns = chunks[8]
    data = bytearray(log.read_bytes())
    data[offset + 1 + 8 + 8 + 8 + 8] ^= 0xFF  # the chunk's uncompressed CRC
    log.write_bytes(bytes(data))
    lost = sum(1 for t in range(10_000) if start_ns <= t * 1_000_000 <= end_ns)

    fixed = tmp_path / "fixed.mcap"
    assert main(["recover", str(log), "--out", str(fixed)]) == 0
    out = capsys.readouterr().out
    assert f"{10_001 - lost} messages" in out and f"{lost} messages lost" in out
    assert f"{start_ns / 1e9:.3f} .. {end_ns / 1e9:.3f} s" in out
    recovered = read_log(fixed)
    assert recovered.complete and recovered.summary["status"] == "completed"
    times = recovered.topics["/quad/state"]["log_time_ns"]
    assert len(times) == 10_000 - lost and times[-1] == 9_999_000_000
    assert recovered.metadata["recovery"]["messages_lost"] == str(lost)
    with open(fixed, "rb") as f:  # a valid, indexed MCAP file
        reader = make_reader(f)
        assert reader.get_summary().statistics.message_count == 10_001 - lost
        assert sum(1 for _ in reader.iter_messages()) == 10_001 - lost
    assert main(["inspect", str(fixed)]) == 0
    assert "finished MCAP file" in capsys.readouterr().out

    assert main(["inspect", str(log)]) == 0  # the damaged file itself: read past the chunk
    report = capsys.readouterr().out
    assert "damaged chunk" in report and f"{lost} messages" in report
    damaged = read_log(log)              # plot and render read past it too (they stopped)
    assert damaged.complete and len(damaged.damaged) == 1
    assert "damaged chunk" in damaged.damaged[0]
    np.testing.assert_array_equal(damaged.topics["/quad/state"]["log_time_ns"], times)


def test_a_damaged_record_outside_the_chunks_loses_only_itself(tmp_path, capsys):
    """One bad byte in the scenario Metadata record (its framing intact) used to end every
    reader there: inspect found no topics, recover kept no message, plot refused the log.
    Now the record alone is skipped and named; every message is read."""
    log = tmp_path / "run.mcap"
    assert main(["run", str(SCENARIOS / "case2_vtol.toml"), "--duration", "0.5", "--out",
                 str(log)]) == 0
    data = bytearray(log.read_bytes())
    at = data.index(b"scenario_name") if b"scenario_name" in data else data.index(b"[vehicle]")
    data[at] = 0xFF                                        # not UTF-8: the record won't parse
    log.write_bytes(bytes(data))
    got = read_log(log)
    assert got.complete and len(got.topics["/quad/state"]["t"]) == 500
    assert len(got.damaged) == 1 and "Metadata record" in got.damaged[0]
    assert "scenario" not in got.metadata
    capsys.readouterr()
    assert main(["inspect", str(log)]) == 0
    report = capsys.readouterr().out
    assert "/quad/state" in report and "damaged Metadata record" in report
    fixed = tmp_path / "fixed.mcap"
    assert main(["recover", str(log), "--out", str(fixed)]) == 0
    assert len(read_log(fixed).topics["/quad/state"]["t"]) == 500
    record = json.loads(read_log(fixed).metadata["recovery"]["lost"])
    assert [r["kind"] for r in record] == ["Metadata record"]


def test_recover_gives_a_channel_its_schema_when_the_summary_repeats_a_damaged_one(
        tmp_path, capsys):
    """The first Schema record (quad_vtol.State) damaged: the copy used to register
    /quad/state without a schema, which protobuf readers cannot decode. The summary repeats
    the Schema, so the channel now waits for it."""
    log = tmp_path / "run.mcap"
    assert main(["run", str(SCENARIOS / "case2_vtol.toml"), "--duration", "0.5", "--out",
                 str(log)]) == 0
    data = bytearray(log.read_bytes())
    data[data.index(b"quad_vtol.State") + 3] = 0xFF
    log.write_bytes(bytes(data))
    fixed = tmp_path / "fixed.mcap"
    assert main(["recover", str(log), "--out", str(fixed)]) == 0
    with open(fixed, "rb") as f:
        summary = make_reader(f).get_summary()
    state = next(c for c in summary.channels.values() if c.topic == "/quad/state")
    assert summary.schemas[state.schema_id].name == "quad_vtol.State"
    assert len(read_log(fixed).topics["/quad/state"]["t"]) == 500
    capsys.readouterr()


def test_recover_keeps_the_messages_of_a_damaged_channel_record_the_summary_repeats(
        tmp_path, capsys):
    """The first /quad/state Channel record damaged: the copy used to drop all 500 state
    messages and report 0 lost. The summary declares the channel again, so its messages are
    copied then; of an unfinished file (no summary) they are counted as lost."""
    log = tmp_path / "run.mcap"
    assert main(["run", str(SCENARIOS / "case2_vtol.toml"), "--duration", "0.5", "--out",
                 str(log)]) == 0
    data = bytearray(log.read_bytes())
    topic = data.index(b"/quad/state")                  # in its first Channel record
    data[topic + 2] = 0xFF                              # no longer UTF-8
    log.write_bytes(bytes(data))
    fixed = tmp_path / "fixed.mcap"
    assert main(["recover", str(log), "--out", str(fixed)]) == 0
    assert len(read_log(fixed).topics["/quad/state"]["t"]) == 500
    unfinished = tmp_path / "cut.mcap"
    unfinished.write_bytes(bytes(data[:len(data) // 2]))  # killed: no summary section
    capsys.readouterr()
    assert main(["recover", str(unfinished), "--out", str(tmp_path / "cut_fixed.mcap")]) == 0
    out = capsys.readouterr().out
    copied = read_log(tmp_path / "cut_fixed.mcap")
    assert len(copied.topics["/quad/state"]["t"]) == 0
    lost = int(copied.metadata["recovery"]["messages_without_channel"])
    assert lost > 0 and f"lost: {lost} messages of a channel" in out


# ----------------------------------------------------------------- impossible records
def test_inspect_of_zeros_behind_the_magic_stops_at_once(tmp_path, capsys):
    zeros = tmp_path / "zeros.mcap"
    with open(zeros, "wb") as f:
        f.write(b"\x89MCAP0\r\n")
        f.truncate(100 * 2**20)  # 100 MB, sparse
    assert main(["inspect", str(zeros)]) == 2  # old code: 35 s, then exit 0
    one_line_error(capsys, str(zeros), "not an MCAP log", "opcode 0x00")
    assert main(["recover", str(zeros), "--out", str(tmp_path / "fixed.mcap")]) == 2
    one_line_error(capsys, "not an MCAP log")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["zeros.mcap"]


def test_a_zero_filled_tail_ends_the_scan_at_its_first_byte(tmp_path, capsys):
    log = tmp_path / "run.mcap"
    writer = synthetic_log(log, 500, finish=False)
    writer.flush()
    size = writer.partial.stat().st_size
    with open(writer.partial, "r+b") as f:
        f.truncate(size + 50 * 2**20)  # as after a crash on some file systems
    assert main(["inspect", str(writer.partial)]) == 0
    report = capsys.readouterr().out
    assert "UNFINISHED" in report and f"end at byte {size}" in report
    assert "opcode 0x00" in report and "500 messages" in report


# ----------------------------------------------------------------- missing folders
def test_every_command_creates_the_missing_folders_of_its_output(tmp_path, capsys):
    log = tmp_path / "in.mcap"
    synthetic_log(log, 10)
    out = tmp_path / "a" / "b"
    assert main(["run", CASE2, "--out", str(out / "run.mcap"), *FAST]) == 0
    assert read_log(out / "run.mcap").complete
    assert main(["recover", str(log), "--out", str(out / "c" / "fixed.mcap")]) == 0
    assert read_log(out / "c" / "fixed.mcap").complete
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for argv in (["run", CASE2, "--out", str(blocker / "run.mcap"), *FAST],
                 ["recover", str(log), "--out", str(blocker / "fixed.mcap")]):
        capsys.readouterr()
        assert main(argv) == 2
        one_line_error(capsys, "--out", "is a file, not a folder")


# ----------------------------------------------------------------- name and log.path
@pytest.mark.parametrize(("setting", "key", "says"), [
    ('name="../../escaped"', "name", "without '/'"),
    ('name=""', "name", "non-empty"),
    ('name=".."', "name", "not '.' or '..'"),
    ('name="a\\u0000b"', "name", "NUL"),
    (f'name="{"n" * 300}"', "name", "at most 200 bytes"),
    ('log.path="runs/a\\u0000b.mcap"', "log.path", "NUL byte"),
    (f'log.path="runs/{"p" * 300}.mcap"', "log.path", "more than the 255"),
])
def test_name_and_log_path_are_checked_as_file_names(tmp_path, capsys, monkeypatch, setting,
                                                     key, says):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    assert main(["run", CASE2, "--set", setting, *FAST]) == 2  # old: escaped, .mcap, traceback
    one_line_error(capsys, f"{key}: ", says)
    assert list(tmp_path.rglob("*")) == [work]  # nothing written anywhere


def test_out_with_a_nul_byte_or_a_long_component_is_bad_input(tmp_path, capsys):
    for out in (f"{tmp_path}/a\0b.mcap", f"{tmp_path}/{'o' * 300}.mcap"):
        assert main(["run", CASE2, "--out", out, *FAST]) == 2
        one_line_error(capsys, "--out")
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------- render
#: An earlier video's bytes as render may replace them: an MP4 quad_vtol encoded (its
#: index holds the comment ``quad_vtol``).
PREVIOUS_VIDEO = mp4_head() + b"the previous video"


@pytest.mark.render
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_render_keeps_the_previous_video_and_its_frames(tmp_path, signum):
    out = tmp_path / "case2.mp4"
    out.write_bytes(PREVIOUS_VIDEO)
    proc = subprocess.Popen([sys.executable, "-m", "quad_vtol.cli.main", "render", CASE2,
                             "--out", str(out), "--duration", "30", "--fps", "10", "--width",
                             "160", "--height", "120", "--quality", "draft"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    partials: list[Path] = []
    while time.monotonic() < deadline and proc.poll() is None:
        partials = list(tmp_path.glob("case2.mp4.*.partial"))
        if partials:  # simulated; frames are being rendered
            break
        time.sleep(0.02)
    time.sleep(1.0)  # about a quarter of the frames on 2 cores
    assert partials and proc.poll() is None, "the render never got going"
    proc.send_signal(signum)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr  # old code: a truncated or 48-byte case2.mp4
    assert out.read_bytes() == PREVIOUS_VIDEO
    kept = tmp_path / "case2.interrupted.mp4"
    assert f"kept in {kept}" in stderr
    with av.open(str(kept)) as container:  # finished, playable
        frames = sum(1 for _ in container.decode(video=0))
    assert 0 < frames < 300
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case2.interrupted.mp4", "case2.mp4"]


@pytest.mark.render
def test_render_replaces_its_output_only_when_finished_and_creates_folders(tmp_path):
    out = tmp_path / "new" / "folder" / "v.mp4"
    argv = ["render", CASE2, "--out", str(out), "--duration", "0.4", "--fps", "5",
            "--width", "64", "--height", "48", "--quality", "draft"]
    assert main(argv) == 0
    first = out.stat().st_ino
    assert main(argv) == 0
    assert out.stat().st_ino != first  # a new file renamed into place, not rewritten
    assert stat.S_IMODE(out.stat().st_mode) == FILE_MODE
    assert sorted(p.name for p in out.parent.iterdir()) == ["v.mp4"]


# ------------------------------------------------------------ property: failures change nothing
def snapshot(folder: Path) -> dict[str, tuple]:
    """Every entry under ``folder``: (mode, inode, rdev, mtime ns, bytes of a regular file)."""
    out = {}
    for path in sorted(folder.rglob("*")):
        st = os.lstat(path)
        data = path.read_bytes() if stat.S_ISREG(st.st_mode) else None
        out[str(path.relative_to(folder))] = (st.st_mode, st.st_ino, st.st_rdev,
                                              st.st_mtime_ns, data)
    return out


#: Commands that must fail ({f} is a pre-existing file of the folder, drawn).
FAILING = [
    ["run", "{toml}", "--out", "{f}", "--set", "vehicle.colour=1"],
    ["run", "{toml}", "--out", "{f}", "--set", "sim.duration=-1"],
    ["run", "{toml}", "--out", "{f}", "--set", 'name="../x"'],
    ["run", "{toml}", "--out", "{f}", "--duration", "nan"],
    ["run", "{toml}", "--out", "{toml}"],
    ["run", "{toml}", "--out", "{fifo}"],
    ["run", "{f}", "--out", "{f}"],
    ["recover", "{garbage}", "--out", "{f}"],
    ["recover", "{log}", "--out", "{log}"],
    ["recover", "{log}", "--out", "{fifo}"],
    ["render", "{log}", "--out", "{log}"],
    ["render", "{toml}", "--out", "{f}", "--fps", "0"],
    ["render", "{toml}", "--out", "{f}", "--camera", "nowhere", "--duration", "0.1"],
    ["render", "{garbage}", "--out", "{f}"],
    ["inspect", "{garbage}"],
]


@settings(max_examples=20, deadline=None, derandomize=True)
@given(argv=st.sampled_from(FAILING), target=st.sampled_from(
    ["toml", "log", "garbage", "notes", "video", "fifo", "link"]))
def test_no_failing_command_changes_a_file_on_disk(argv, target):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        files = {"toml": folder / "s.toml", "log": folder / "good.mcap",
                 "garbage": folder / "garbage.mcap", "notes": folder / "notes.txt",
                 "video": folder / "old.mp4", "fifo": folder / "fifo",
                 "link": folder / "link.mcap"}
        files["toml"].write_bytes(Path(CASE2).read_bytes())
        synthetic_log(files["log"], 20)
        files["garbage"].write_bytes(b"\x89MCAP0\r\n" + bytes(4096))
        files["notes"].write_text("keep me\n")
        files["video"].write_bytes(b"an old video")
        os.mkfifo(files["fifo"])
        files["link"].symlink_to(files["log"])
        before = snapshot(folder)
        words = {name: str(path) for name, path in files.items()} | {"f": str(files[target])}
        code = main([word.format(**words) for word in argv])
        assert code != 0, argv
        assert snapshot(folder) == before, argv


@pytest.mark.parametrize("command", ["run", "sweep", "compare", "benchmark", "reproduce"])
def test_an_out_through_a_link_to_nothing_is_bad_input_naming_it(tmp_path, capsys, command):
    """--out under (or at) a symbolic link to a missing path: one line naming --out and the
    link, exit 2 (it was an errno message, exit 1; and a link at --out itself was replaced
    by the log)."""
    link = tmp_path / "gone"
    link.symlink_to(tmp_path / "nowhere" / "zz")
    sweep_file = tmp_path / "sw.toml"
    sweep_file.write_text(f'base = "{CASE2}"\n[vary]\n"vehicle.mass" = [1.5]\n')
    suite = tmp_path / "suite.toml"
    suite.write_text(f'seeds = 1\n[controllers.a]\nkind = "pid"\n[tasks.t]\n'
                     f'scenario = "{CASE2}"\n')
    first = {"run": ["run", CASE2, *FAST], "sweep": ["sweep", str(sweep_file)],
             "compare": ["compare", CASE2, *FAST], "benchmark": ["benchmark", str(suite)],
             "reproduce": ["reproduce", "--only", "eq31"]}[command]
    assert main([*first, "--out", str(link / "x")]) == 2
    one_line_error(capsys, "--out", "is a symbolic link to a missing path")
    if command == "run":
        assert main([*first, "--out", str(link)]) == 2
        one_line_error(capsys, "--out", "is a symbolic link to a missing path")
    assert link.is_symlink() and not (tmp_path / "nowhere").exists()


def test_another_tools_mcap_file_is_never_replaced_by_a_run(tmp_path, capsys):
    """A ROS 2 bag (profile "ros2") or an MCAP file of another writer at --out is a user's
    file, not an earlier run log: refused, byte for byte kept (the MCAP magic alone used to
    make it replaceable); a quad-vtol log there is replaced."""
    import io

    from mcap.writer import Writer

    for profile, library in (("ros2", "rosbag2"), ("", "mcap-cpp/1.4")):
        buffer = io.BytesIO()
        writer = Writer(buffer)
        writer.start(profile=profile, library=library)
        writer.finish()
        bag = tmp_path / f"bag_{library.split('/')[0]}.mcap"
        bag.write_bytes(buffer.getvalue())
        assert main(["run", CASE2, *FAST, "--out", str(bag)]) == 2
        one_line_error(capsys, "--out", "is not a finished quad-vtol run log")
        assert bag.read_bytes() == buffer.getvalue()
    ours = tmp_path / "ours.mcap"
    assert main(["run", CASE2, *FAST, "--out", str(ours)]) == 0
    assert main(["run", CASE2, *FAST, "--out", str(ours)]) == 0
    capsys.readouterr()


def test_a_killed_robustness_sweeps_journal_does_not_bar_the_next_reproduce(tmp_path):
    """A robustness sweep killed outright leaves its row journal in its folder: reproduce's
    own file, so the next reproduce takes the folder (it refused it as a user's file), and
    a reproduce without the study removes it with the earlier sweeps."""
    from quad_vtol.studies import reproduce

    folder = tmp_path / "rep" / "robustness" / "ideal_mass"
    folder.mkdir(parents=True)
    journal = folder / "runs.0123abcd.partial.jsonl"
    journal.write_text('{"index": 0}\n')
    reproduce.check_outputs(tmp_path / "rep", ["robustness"])
    reproduce.drop_earlier_robustness(tmp_path / "rep")
    assert not journal.exists() and not folder.exists()


@pytest.mark.parametrize("command", ["sweep", "benchmark", "compare", "reproduce"])
def test_a_command_into_a_folder_another_one_is_writing_is_refused(tmp_path, capsys,
                                                                   command):
    """Two commands writing into one --out at once mixed their results file by file (and a
    stopped sweep dropped the other's unfinished logs as its own). A folder another command
    holds (here: this test, as a running command would) is refused with one line, exit 2,
    before anything is flown or written; once it is let go the command takes it."""
    from quad_vtol.paths import folder_held

    out = tmp_path / "out"
    out.mkdir()
    sweep_file = tmp_path / "s.toml"
    sweep_file.write_text(f'base = "{CASE2}"\n[set]\nsim.duration = 0.05\n'
                          '[vary]\n"vehicle.mass" = [1.5]\n')
    argv = {"sweep": ["sweep", str(sweep_file), "--workers", "1"],
            "benchmark": ["benchmark", str(SCENARIOS / "suites" / "robust.toml"), "--quick"],
            "compare": ["compare", CASE2, *FAST],
            "reproduce": ["reproduce", "--only", "eq31"]}[command]
    with folder_held(out):
        assert main([*argv, "--out", str(out)]) == 2
        one_line_error(capsys, "--out", str(out), "is in use")
        assert list(out.iterdir()) == []
    if command != "benchmark":                   # its quick suite is minutes, not seconds
        assert main([*argv, "--out", str(out)]) == 0
        assert list(out.iterdir())
        with folder_held(out):                   # let go when the command ended
            pass


@pytest.mark.parametrize("command", ["sweep", "benchmark"])
def test_a_folder_in_use_is_named_so_before_what_it_holds_is_judged(tmp_path, capsys,
                                                                     command):
    """Into a folder a running command is writing (it holds a file of that command's by
    now), the refusal says "in use" first: not a sweep's "not empty; pass --force" nor a
    benchmark's "holds no previous benchmark output", which sent a user to the wrong fix
    (found by a review)."""
    from quad_vtol.paths import folder_held

    out = tmp_path / "out"
    (out / "logs").mkdir(parents=True)
    (out / "logs" / "run_0000.mcap.partial").write_bytes(b"")
    sweep_file = tmp_path / "s.toml"
    sweep_file.write_text(f'base = "{CASE2}"\n[vary]\n"vehicle.mass" = [1.5]\n')
    argv = {"sweep": ["sweep", str(sweep_file)],
            "benchmark": ["benchmark", str(SCENARIOS / "suites" / "robust.toml"), "--quick"]}
    with folder_held(out):
        assert main([*argv[command], "--out", str(out)]) == 2
        one_line_error(capsys, "--out", "is in use")


def test_folder_held_is_exclusive_and_let_go_at_the_end_of_its_block(tmp_path):
    """One claim at a time (two in one process conflict too: each has its own open file);
    a claim ends with its block, also when the block raises."""
    from quad_vtol.errors import ScenarioError
    from quad_vtol.paths import folder_held

    with (folder_held(tmp_path), pytest.raises(ScenarioError, match=r"--opt: .* is in use"),
          folder_held(tmp_path, option="--opt")):
        pass
    with pytest.raises(RuntimeError), folder_held(tmp_path):
        raise RuntimeError
    with folder_held(tmp_path):
        pass


def test_a_sweep_started_into_the_folder_of_a_running_one_leaves_it_whole(tmp_path, capsys):
    """The race itself: a sweep runs in a process of its own; a second one into the same
    new folder, started while the first flies, exits 2 and the first finishes whole (its
    every row, its summary)."""
    out = tmp_path / "out"
    sweep_file = tmp_path / "s.toml"
    sweep_file.write_text(f'base = "{CASE2}"\n[set]\nsim.duration = 1.0\n'   # seconds
                          '[vary]\n"vehicle.mass" = [1.3, 1.4, 1.5, 1.6, 1.7, 1.8]\n')  # left
    first = subprocess.Popen([sys.executable, "-c", "import sys; from quad_vtol.console "
                              "import main; sys.exit(main())", "sweep", str(sweep_file),
                              "--out", str(out), "--workers", "1", "--executor", "local"],
                             cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    try:
        deadline = time.monotonic() + 120
        while not list(out.glob("runs.*.partial.jsonl")):    # its first row is in
            assert first.poll() is None and time.monotonic() < deadline, first.stderr.read()
            time.sleep(0.02)
        assert main(["sweep", str(sweep_file), "--out", str(out), "--force"]) == 2
        one_line_error(capsys, "--out", "is in use")
        _, err = first.communicate(timeout=120)
    finally:
        if first.poll() is None:
            first.kill()
    assert first.returncode == 0, err
    with open(out / "runs.csv", newline="") as fh:
        assert len(list(csv.DictReader(fh))) == 6
    assert json.loads((out / "summary.json").read_text())["finished"] == 6


def test_reproduce_leaves_a_robustness_sweep_that_is_being_written_alone(tmp_path, capsys):
    """reproduce removes (or replaces) an earlier robustness study's sweep folders as it
    ends; one that a sweep is writing into (here: held by this test, as the running sweep
    holds it) is refused before anything runs, and nothing in it is touched. It used to
    take the running sweep's row journal for a killed run's and remove the folder, and the
    sweep then failed at its end with every row lost (found by a review)."""
    from quad_vtol.paths import folder_held

    sweep = tmp_path / "rep" / "robustness" / "ideal_mass"
    sweep.mkdir(parents=True)
    journal = sweep / "runs.0123abcd.partial.jsonl"
    journal.write_text('{"index": 0}\n')
    with folder_held(sweep):
        assert main(["reproduce", "--only", "eq31", "--out", str(tmp_path / "rep")]) == 2
        one_line_error(capsys, "--out", "ideal_mass", "is in use")
    assert journal.read_text() == '{"index": 0}\n'
    assert sorted(p.name for p in (tmp_path / "rep").iterdir()) == ["robustness"]
    assert main(["reproduce", "--only", "eq31", "--out", str(tmp_path / "rep")]) == 0
    assert not (tmp_path / "rep" / "robustness").exists()   # let go: removed as before
