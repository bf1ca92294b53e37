"""Bad input is named where the user gave it: ``--duration`` rather than the ``--set`` a
command made of it or the scenario file, the override behind a check across keys, a suite's
task rather than an override nobody typed. Each case printed another source before
2026-12-18 (a review's findings)."""

from __future__ import annotations

import pytest

from quad_vtol.cli.main import main
from quad_vtol.sim.loop import physical_memory, row_bytes

from ..conftest import SCENARIOS

REALISTIC = str(SCENARIOS / "case2_vtol_realistic.toml")


def one_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize(("argv", "says"), [
    (["compare", REALISTIC, "--duration", "inf"], "--duration: expected a positive number"),
    (["compare", REALISTIC, "--duration", "1e9"], "--duration: 1e+09 s at sim.timestep"),
    (["render", REALISTIC, "--duration", "1e9"], "--duration: 1e+09 s at sim.timestep"),
    (["run", REALISTIC, "--set", "sim.timestep=0.0003", "--no-log"],
     "--set sim.timestep=0.0003: controller.rate: the control period"),
    (["run", REALISTIC, "--set", "sim.duration=2", "--set", "sim.timestep=0.0003", "--no-log"],
     "--set sim.timestep=0.0003: controller.rate:"),
    (["run", REALISTIC, "--set", "controller.q=5", "--set", "controller.p=7",  # q=5 alone
      "--set", "sim.timestep=0.0003", "--no-log"],   # fails (p/q), mended by p=7: not blamed
     "--set sim.timestep=0.0003: controller.rate:"),
])
def test_the_option_that_caused_the_problem_is_named(tmp_path, capsys, argv, says):
    out = {"compare": ["--out", str(tmp_path / "cmp")],
           "render": ["--out", str(tmp_path / "v.mp4")]}.get(argv[0], [])
    assert main([*argv, *out]) == 2
    assert one_line(capsys).startswith(f"quad-vtol: error: {says}")
    assert not list(tmp_path.iterdir())


def test_a_run_too_long_for_memory_names_duration(capsys):
    seconds = 1e5                                # 1e8 physics steps: the longest run allowed
    memory = physical_memory()
    if memory is None or row_bytes(int(seconds * 1000)) <= memory / 2:
        pytest.skip("this machine would hold the rows of a 1e5 s run")
    assert main(["run", REALISTIC, "--duration", f"{seconds:g}", "--no-log"]) == 2
    assert one_line(capsys).startswith("quad-vtol: error: --duration: 100000 s is ")


@pytest.mark.parametrize(("key", "value", "says"), [
    ("vehicle.mass", "-1.0", "vehicle.mass: expected a positive value"),
    ("sim.timestep", "0.0003", "controller.rate: the control period"),
])
@pytest.mark.parametrize("quick", [True, False])
def test_a_bad_task_set_names_the_suite_and_the_task(tmp_path, capsys, key, value, says,
                                                     quick):
    suite = tmp_path / "suite.toml"
    suite.write_text(f'seeds = 2\n[controllers.intsm]\nkind = "intsm"\n[tasks.t1]\n'
                     f'scenario = "{SCENARIOS / "case2_vtol.toml"}"\n[tasks.t1.set]\n'
                     f'"{key}" = {value}\n')
    out = tmp_path / "out"
    assert main(["benchmark", str(suite), "--out", str(out), *(["--quick"] * quick)]) == 2
    err = one_line(capsys)
    assert err.startswith(f"quad-vtol: error: {suite}: tasks.t1: ") and says in err
    assert "--set" not in err and not out.exists()


@pytest.mark.parametrize("command", ["run", "render"])
def test_duration_is_the_last_word_on_sim_duration(tmp_path, capsys, command):
    """--duration D is the last sim.duration=D: a --set sim.duration too long for a run is
    mended by it, as compare already had it (run and render refused the run)."""
    out = (["--no-log"] if command == "run" else
           ["--out", str(tmp_path / "v.mp4"), "--width", "64", "--height", "48"])
    assert main([command, REALISTIC, "--set", "sim.duration=1e9", "--duration", "0.2",
                 *out]) == 0
    capsys.readouterr()
