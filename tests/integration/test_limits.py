"""Resource limits and environment failures: what cannot finish or fit is refused up front
with one line (exit 2); a full disk during a run exits 1 with the metrics printed."""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import sys
import time

import pytest

from quad_vtol.cli.main import main
from quad_vtol.log import LogError, RunLogWriter, read_log
from quad_vtol.scenario.params import load_scenario

from ..conftest import ROOT, SCENARIOS

BASE = SCENARIOS / "case2_vtol.toml"


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


# ----------------------------------------------------------------------------- input files
def test_a_device_as_scenario_is_refused_at_once(capsys):
    t0 = time.monotonic()
    assert main(["run", "/dev/zero", "--no-log"]) == 2
    assert time.monotonic() - t0 < 5
    line = one_line_error(capsys)
    assert "/dev/zero" in line and "not a regular file" in line


def test_a_fifo_as_scenario_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "scenario.toml"
    os.mkfifo(fifo)
    proc = subprocess.run([sys.executable, "-m", "quad_vtol.cli", "run", str(fifo), "--no-log"],
                          cwd=ROOT, capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    assert str(fifo) in proc.stderr and "not a regular file" in proc.stderr


def test_a_scenario_file_over_1_mib_is_refused(tmp_path, capsys):
    big = tmp_path / "big.toml"
    big.write_text(BASE.read_text() + "\n" + "#" * (1 << 20) + "\n")
    assert main(["run", str(big), "--no-log"]) == 2
    line = one_line_error(capsys)
    assert str(big) in line and "1 MiB" in line
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'base = "{BASE}"\n[vary]\nvehicle.mass = [1.5]\n' + " " * (1 << 20))
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "out")]) == 2
    assert "1 MiB" in one_line_error(capsys)


@pytest.mark.parametrize("model", ["mine/scene.xml", "./mine/scene.xml"])
def test_a_users_mjcf_path_is_relative_to_the_scenario_file(tmp_path, monkeypatch, model):
    """vehicle.model with a folder is the scenario's neighbour wherever the command runs
    from (as controller.path and the other path keys); a bare name stays the package's."""
    folder = tmp_path / "study"
    shutil.copytree(ROOT / "models", folder / "mine")
    scenario = folder / "own_model.toml"
    scenario.write_text(BASE.read_text().replace("[vehicle]", f'[vehicle]\nmodel = "{model}"'))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main(["run", str(scenario), "--no-log", "--duration", "0.05"]) == 0
    assert load_scenario(scenario).vehicle.model == str(folder / "mine" / "scene.xml")
    assert load_scenario(BASE).vehicle.model == "scene.xml"


def test_an_mjcf_that_does_not_parse_is_one_line_naming_the_key_and_the_file(tmp_path,
                                                                             capsys):
    """MuJoCo's XML error spans lines (error, element, line number): the message is one
    line naming vehicle.model and the MJCF file (it was three lines)."""
    model = tmp_path / "bad.xml"
    model.write_text('<mujoco>\n<worldbody>\n<body name="x">\n</worldbody>\n')
    scenario = tmp_path / "bad.toml"
    scenario.write_text(BASE.read_text().replace("[vehicle]", '[vehicle]\nmodel = "./bad.xml"'))
    assert main(["run", str(scenario), "--no-log", "--duration", "0.05"]) == 2
    line = one_line_error(capsys)
    assert f"vehicle.model: {model}: cannot read it as MJCF" in line and "Line number=3" in line


def test_a_missing_mjcf_names_the_file_or_the_set_that_gave_it(tmp_path, capsys):
    scenario = tmp_path / "moved.toml"
    scenario.write_text(BASE.read_text().replace("[vehicle]", '[vehicle]\nmodel = "gone.xml"'))
    assert main(["run", str(scenario), "--no-log"]) == 2
    line = one_line_error(capsys)
    assert line.startswith(f"quad-vtol: error: {scenario}: vehicle.model: no MJCF file at ")
    assert main(["run", str(BASE), "--no-log", "--set", "vehicle.model='gone.xml'"]) == 2
    assert "error: --set vehicle.model='gone.xml': vehicle.model: no MJCF" in one_line_error(capsys)
    for command, out in (("render", tmp_path / "x.mp4"), ("compare", tmp_path / "cmp")):
        assert main([command, str(scenario), "--out", str(out)]) == 2
        assert f"error: {scenario}: vehicle.model: no MJCF" in one_line_error(capsys)
        assert not out.exists()
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'base = "{BASE}"\n[set]\n"vehicle.model" = "gone.xml"\n'
                     '[vary]\n"sim.tilt_limit" = [1.0]\n')
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "sw")]) == 2   # before any run
    assert "sweep.toml: set.vehicle.model: run 0: no MJCF file" in one_line_error(capsys)
    assert not (tmp_path / "sw").exists()


# ----------------------------------------------------------------------------- values
@pytest.mark.parametrize(("override", "key", "accepted"), [
    ("controller.filter_frequency=1e300", "controller.filter_frequency", "1e+12"),
    ("controller.filter_frequency=5000.0", "controller.filter_frequency", "Nyquist"),
    ("vehicle.mass=1e200", "vehicle.mass", "1e+12"),
    ("disturbance.wind.force=[1e300, 0, 0]", "disturbance.wind.force", "1e+12"),
    ("sim.timestep=1e-300", "sim.timestep", "at least 1e-06 s"),
    ("sim.duration=1e9", "sim.duration", "at most 1e+08"),
    ("sim.seed=99999999999999999999", "sim.seed", "1e+12"),       # integers too
    ("controller.p=10000000000001", "controller.p", "1e+12"),
])
@pytest.mark.parametrize("command", ["run", "compare"])
def test_values_that_overflow_or_never_finish_are_bad_input(tmp_path, capsys, command,
                                                             override, key, accepted):
    out = ["--no-log"] if command == "run" else ["--out", str(tmp_path / "cmp")]
    t0 = time.monotonic()
    assert main([command, str(BASE), "--set", override, *out]) == 2
    assert time.monotonic() - t0 < 10
    line = one_line_error(capsys)
    assert key in line and accepted in line
    assert not (tmp_path / "cmp").exists()


def test_a_duration_beyond_the_physics_step_bound_is_refused(capsys):
    assert main(["run", str(BASE), "--duration", "1e6", "--no-log"]) == 2
    line = one_line_error(capsys)
    assert "--duration" in line and "physics steps" in line


@pytest.mark.parametrize(("body", "key", "accepted"), [
    ("runs = 1000000000\n[vary]\nvehicle.mass = { uniform = [1.2, 1.8] }\n", "runs",
     "at most 100000"),
    ("[vary]\nvehicle.mass = [1.5]\nsim.tilt_limit = [" + ", ".join(["1.0"] * 400) + "]\n"
     "controller.ks = [" + ", ".join(["1.0"] * 400) + "]\n", "vary", "at most 100000"),
    ("runs = 4\n[vary]\nvehicle.mass = { uniform = [-1.7e308, 1.7e308] }\n",
     "vary.vehicle.mass.uniform", "1e+12"),
    ("runs = 4\n[vary]\nvehicle.mass = { normal = [1.5, 1e300] }\n",
     "vary.vehicle.mass.normal", "1e+12"),
    ("[set]\ncontroller.filter_frequency = 1e300\n[vary]\nvehicle.mass = [1.2, 1.5]\n",
     "set.controller.filter_frequency", "1e+12"),
    ("seed = 99999999999999999999999\n[vary]\nvehicle.mass = [1.2, 1.5]\n", "seed",
     "from 0 to 1e+12"),
])
def test_sweeps_that_cannot_fit_or_overflow_are_refused_at_once(tmp_path, capsys, body, key,
                                                                  accepted):
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'base = "{BASE}"\n' + body)
    t0 = time.monotonic()
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "out")]) == 2
    assert time.monotonic() - t0 < 10
    line = one_line_error(capsys)
    assert key in line and accepted in line
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------- disk full
def _disk_full(*args, **kwargs):
    cause = OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    raise LogError(f"cannot write run log: {cause}") from cause


def test_a_full_disk_during_a_run_exits_1_with_the_metrics(tmp_path, capsys, monkeypatch):
    """The disk fills up after the first block of rows: the flight goes on, its metrics are
    printed, the log is finished with what it holds, exit 1 (not 2: the input was good)."""
    original = RunLogWriter.write_periods
    calls = []

    def fill_up(self, *args, **kwargs):
        calls.append(1)
        if len(calls) > 1:
            _disk_full()
        original(self, *args, **kwargs)

    monkeypatch.setattr(RunLogWriter, "write_periods", fill_up)
    out = tmp_path / "full.mcap"
    assert main(["run", str(BASE), "--duration", "3", "--out", str(out)]) == 1
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    assert "case2_vtol: error" in captured.out and "No space left" in captured.out
    assert "max tilt" in captured.out and "simulated time" in captured.out
    assert "(incomplete)" in captured.out
    log = read_log(out)
    assert log.complete and log.summary["status"] == "error"
    assert 0 < len(log.topics["/quad/state"]["t"]) < 3000


def test_a_disk_full_also_for_the_summary_exits_1_with_the_metrics(tmp_path, capsys,
                                                                   monkeypatch):
    monkeypatch.setattr(RunLogWriter, "write_periods", _disk_full)
    monkeypatch.setattr(RunLogWriter, "finish", _disk_full)
    out = tmp_path / "x.mcap"
    assert main(["run", str(BASE), "--duration", "0.5", "--out", str(out)]) == 1
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    assert "No space left" in captured.out and "max tilt" in captured.out
    # never finished, so never renamed: the log line names the partial file that holds it
    # and how to finish it (it named x.mcap, which does not exist: found by a review)
    assert not out.exists() and (tmp_path / "x.mcap.partial").exists()
    assert captured.out.splitlines()[-1] == (
        f"log: {out}.partial (incomplete; `quad-vtol recover {out}.partial --out FILE` makes "
        "a finished copy)")


@pytest.mark.skipif(os.geteuid() != 0 or shutil.which("mount") is None,
                    reason="mounting a small tmpfs needs root")
def test_a_really_full_disk_exits_1_with_the_metrics(tmp_path):
    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(disk)],
                             capture_output=True)
    if mounted.returncode:
        pytest.skip("cannot mount a tmpfs here")
    try:
        proc = subprocess.run([sys.executable, "-m", "quad_vtol.cli", "run", str(BASE),
                               "--duration", "5", "--out", str(disk / "x.mcap")],
                              cwd=ROOT, capture_output=True, text=True, timeout=60)
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "No space left" in proc.stdout and "max tilt" in proc.stdout


def test_a_bad_mujoco_gl_is_one_line_of_bad_input():
    """MuJoCo refuses an unknown MUJOCO_GL when it is imported (every command imports it):
    one line naming the variable, exit 2 (it was an "internal error" whose --debug hint
    showed nothing, --debug being read after the import)."""
    env = {**os.environ, "MUJOCO_GL": "bogus"}
    for argv in (["--help"], ["inspect", "x.mcap", "--debug"]):
        proc = subprocess.run([sys.executable, "-m", "quad_vtol.cli", *argv], cwd=ROOT,
                              env=env, capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.strip().splitlines()[-1] == (
            "quad-vtol: error: invalid value for environment variable MUJOCO_GL: bogus "
            "(expected egl or osmesa offscreen, glfw or glx with a display)")
    assert "Traceback" in proc.stderr                         # --debug shows it


def test_out_with_no_log_is_refused_not_ignored(tmp_path, capsys):
    """--out names a log that --no-log (or log.enabled = false) says not to write: one line,
    exit 2, nothing written (it was silently ignored)."""
    out = tmp_path / "x.mcap"
    for extra in (["--no-log"], ["--set", "log.enabled=false"]):
        assert main(["run", str(BASE), "--duration", "0.1", "--out", str(out), *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "--out: no log is written" in err
    assert not out.exists()


def test_an_empty_out_is_refused_as_such(capsys):
    """--out "" is no path (Path("") would be the current folder, '.')."""
    assert main(["run", str(BASE), "--duration", "0.1", "--out", ""]) == 2
    assert "--out: expected a file path, found an empty string" in capsys.readouterr().err


def test_a_library_flight_duration_that_holds_no_period_is_a_typed_error():
    """Flight.run and fly_batch with a duration that is negative, zero, under one control
    period, NaN, text or a bool: ScenarioError naming duration (they were numpy's negative
    dimensions, a memoryview cast, a NaN-to-integer ValueError, an operand TypeError); a
    numpy number of seconds flies."""
    import numpy as np

    from quad_vtol.errors import ScenarioError
    from quad_vtol.sim.batch import fly_batch
    from quad_vtol.sim.flight import Flight

    scenario = load_scenario(BASE, ["sim.duration=0.05"])
    for bad in (-1, 0, 0.0005, float("nan"), float("inf"), "1", True):
        for fly in (lambda d: Flight.mujoco(scenario).run(duration=d),
                    lambda d: fly_batch([scenario], duration=d)):
            with pytest.raises(ScenarioError) as exc:
                fly(bad)
            assert exc.value.key == "duration" and "at least one control period" in str(exc)
    assert Flight.mujoco(scenario).run(duration=np.float32(0.0125)).trajectory.n == 12
