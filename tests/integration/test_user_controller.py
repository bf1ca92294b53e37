"""Anyone's controller by path: flown by quad-vtol run, by a sweep and by the env; bad ones
refused with one line (exit 2); a NaN command ends the run as diverged (exit 1)."""

from __future__ import annotations

import json
import shutil
import sys

import numpy as np
import pytest

from quad_vtol.cli import main
from quad_vtol.log import read_log

from ..conftest import ROOT, SCENARIOS

FIXTURES = ROOT / "tests" / "fixtures"
CASE2 = str(SCENARIOS / "case2_vtol.toml")


def sweep_file(folder, set_lines: str, vary_lines: str, head: str = ""):
    """``folder/sweep.toml`` on Case 2: ``head``, then [set] and [vary] with the given lines."""
    path = folder / "sweep.toml"
    path.write_text(f'base = "{CASE2}"\n{head}[set]\n{set_lines}[vary]\n{vary_lines}')
    return path


def user(path: str) -> list[str]:
    return ["--controller", "python", "--set", f"controller.path={path!r}"]


def test_run_flies_a_user_controller_and_records_it(tmp_path, capsys):
    """Relative to the scenario file's folder; the log's metadata names the path and the
    file's hash, its /quad/controller topic holds the user's internals."""
    shutil.copy(FIXTURES / "my_controller.py", tmp_path / "my_controller.py")
    scenario = tmp_path / "mine.toml"
    scenario.write_text((SCENARIOS / "case2_vtol.toml").read_text())
    out = tmp_path / "mine.mcap"
    code = main(["run", str(scenario), "--out", str(out), "--duration", "3",
                 *user("my_controller.py:MyController")])
    assert code == 0, capsys.readouterr().err
    log = read_log(out)
    controller = json.loads(log.metadata["scenario"]["controller"])
    assert controller["kind"] == "python"
    assert controller["path"].endswith("my_controller.py:MyController")
    assert len(controller["sha256"]) == 64
    z = np.asarray(log.topics["/quad/state"]["z"])
    assert abs(z[-1] - z[0] - 0.3) < 0.05                  # climbed at 0.1 m/s for 3 s


def test_a_sweep_flies_a_user_controller_member_by_member(tmp_path):
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'base = "{SCENARIOS / "case2_vtol.toml"}"\nruns = 2\nseed = 1\n'
                     f'[set]\n"controller.kind" = "python"\n'
                     f'"controller.path" = "{FIXTURES / "my_controller.py"}:MyController"\n'
                     f'"sim.duration" = 1.0\n'
                     '[vary]\n"vehicle.mass" = { uniform = [1.4, 1.6] }\n')
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "out"), "--workers", "1"]) == 0
    rows = (tmp_path / "out" / "runs.csv").read_text().splitlines()
    assert len(rows) == 3 and all(",completed," in r for r in rows[1:])
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["flown_alone"] == 2 and "one by one" in summary["note"]
    assert "flown_alone" not in rows[0] and "flown_alone" not in summary["quantiles"]


def test_the_env_flies_a_user_controller():
    from quad_vtol.envs import ScenarioController, load
    from quad_vtol.scenario.params import load_scenario

    env = load(load_scenario(CASE2, ["sim.duration=1", "controller.kind='python'",
                                     f"controller.path='{FIXTURES}/my_controller.py:"
                                     "MyController'"]))
    policy = ScenarioController(env)
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(policy(timestep))
    assert policy.controller.kind == "my_pd" and timestep.discount == 1.0


def test_a_controller_file_imports_its_own_helper_modules_beside_it(tmp_path):
    """As for ``python file.py``: a module beside the controller file imports from it (its
    folder is on sys.path while it is imported, and off it again after)."""
    folder = tmp_path / "mine"
    folder.mkdir()
    shutil.copy(FIXTURES / "my_controller.py", folder / "pd_helpers.py")
    (folder / "uses_helper.py").write_text("from pd_helpers import MyController as Wrapped\n\n"
                                           "class UsesHelper(Wrapped):\n    pass\n")
    before = list(sys.path)
    assert main(["run", CASE2, "--no-log", "--duration", "0.1",
                 *user(f"{folder}/uses_helper.py:UsesHelper")]) == 0
    assert sys.path == before


def test_two_controller_files_import_their_own_helper_of_one_name(tmp_path):
    """a/ctl.py and b/ctl.py each import helper.py beside them: each gets its own (the first
    helper cached in sys.modules under its bare name would have served both)."""
    from quad_vtol.scenario.user_code import load_object

    for who in ("a", "b"):
        (tmp_path / who).mkdir()
        (tmp_path / who / "helper.py").write_text(f"WHO = {who!r}\n")
        (tmp_path / who / "ctl.py").write_text("from helper import WHO\n\n"
                                               "class C:\n    who = WHO\n")
    classes = [load_object(f"{tmp_path / who / 'ctl.py'}:C", "controller.path", "Class")
               for who in ("a", "b")]
    assert [c.who for c in classes] == ["a", "b"]
    assert "helper" not in sys.modules


def test_a_module_path_that_is_not_importable_says_where_it_is_looked_for(capsys):
    code = main(["run", CASE2, "--no-log", "--duration", "0.1",
                 *user("my_own_pkg.controllers:Mine")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert "No module named 'my_own_pkg'" in err and "set PYTHONPATH" in err


@pytest.mark.parametrize("name", ["ExtraDefault", "Wrapped", "VarArgs", "Static"])
def test_a_step_the_loop_can_call_by_position_is_accepted(name):
    """A default after the four, a wrapper of (*a, **k), *args, a staticmethod: each can be
    called as step(t, state, obs, ref), so each is taken and flies (they were refused for not
    having exactly four positional parameters after the first: found by a user test)."""
    code = main(["run", CASE2, "--no-log", "--duration", "0.05",
                 *user(f"{FIXTURES}/callable_steps.py:{name}")])
    assert code == 0




@pytest.mark.parametrize(("path", "message"), [
    ("missing.py:X", "missing.py: no such file (a relative path is taken from the scenario "
                     "file's folder)"),
    (f"{FIXTURES}/broken_import.py:X", "cannot import: ModuleNotFoundError"),
    (f"{FIXTURES}/my_controller.py:Nope", "has no class 'Nope'"),
    (f"{FIXTURES}/bad_controllers.py:WrongSignature", "step must take (t, state, obs, ref)"),
    ("no_colon_here", 'expected "file.py:Class"'),
    (f"{FIXTURES}/bad_controllers.py:KeywordOnlyStep", "(self, t, state, *, obs, ref)"),
    (f"{FIXTURES}/bad_controllers.py:StaticTooFew", "step must take (t, state, obs, ref) by "
                                                    "position, its signature is (t, obs, ref)"),
    (f"{FIXTURES}/bad_controllers.py:SpacedKind", "SpacedKind.kind must be a name"),
    (f"{FIXTURES}/bad_controllers.py:ClashingInternals", "'e' and 'e' clash"),
    (f"{FIXTURES}/bad_controllers.py:ReservedInternal", "'log_time_ns' is reserved"),
    (f"{FIXTURES}/bad_controllers.py:SlotsWithoutKind", "has no kind and takes none"),
    (f"{FIXTURES}/bad_controllers.py:FromParamsFails", "from_params(params, ...) failed: "
                                                        "KeyError"),
])
def test_bad_user_controllers_exit_2_with_one_line(tmp_path, capsys, path, message):
    code = main(["run", CASE2, "--out", str(tmp_path / "new" / "x.mcap"), "--duration", "0.1",
                 *user(path)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and message in err and "controller.path" in err
    assert len(err.splitlines()) == 1 and not (tmp_path / "new").exists()   # no folder either


def test_a_nan_command_ends_the_run_as_diverged(tmp_path, capsys):
    out = tmp_path / "nan.mcap"
    code = main(["run", CASE2, "--out", str(out), "--duration", "1",
                 *user(f"{FIXTURES}/bad_controllers.py:NanAfterAWhile")])
    assert code == 1
    summary = read_log(out).summary
    assert summary["status"] == "diverged"
    assert summary["reason"].endswith(
        "the controller returned a non-finite command or desired attitude")
    assert summary["metrics"]["diverged_at_s"] == pytest.approx(0.2)


def test_a_controller_that_changes_the_folder_still_gets_its_log_finished(tmp_path, capsys,
                                                                         monkeypatch):
    """A relative --out is the folder the command started in: the log used to be left at
    its .partial name when the controller changed the working directory mid-run."""
    monkeypatch.chdir(tmp_path)
    path = f"{FIXTURES}/bad_controllers.py:ChangesTheFolder"
    assert main(["run", CASE2, "--out", "rel/chdir.mcap", "--duration", "0.1",
                 *user(path)]) == 0
    log = read_log(tmp_path / "rel" / "chdir.mcap")
    assert log.complete and log.summary["status"] == "completed"
    assert sorted(p.name for p in (tmp_path / "rel").iterdir()) == ["chdir.mcap"]


@pytest.mark.parametrize(("name", "problem"), [
    ("ThreeValueWrench", "short_wrench.step: its wrench is not 4 numbers"),
    ("PlainTupleOutput", "plain_tuple.step: its output is a tuple, not a ControlOutput"),
    ("OutputWithoutState", "no_state.step returned a ControlOutput alone; expected ("),
    ("TextInternal", "text_internal.step: its internal 'mode' is not a number"),
])
def test_a_step_that_returns_the_wrong_shape_says_what_was_expected(tmp_path, capsys, name,
                                                                    problem):
    """Checked on the first period: the run ends as "error" (exit 1, the log finished) with
    a reason that names the controller and what step must return, instead of an unpacking
    error deep in the mixer or the log."""
    out = tmp_path / "shape.mcap"
    code = main(["run", CASE2, "--out", str(out), "--duration", "0.1",
                 *user(f"{FIXTURES}/bad_controllers.py:{name}")])
    printed = capsys.readouterr().out
    summary = read_log(out).summary
    assert code == 1 and summary["status"] == "error"
    assert summary["reason"].startswith(f"ControllerOutputError: {problem}")
    assert "expected (ControlOutput(wrench=(T, tau_1, tau_2, tau_3)" in summary["reason"]
    assert problem in printed


def test_an_undeclared_internal_may_be_anything():
    """Only the declared internal_names are logged, so only they must be numbers: a label
    the controller returns without declaring it flies as before."""
    assert main(["run", CASE2, "--no-log", "--duration", "0.1",
                 *user(f"{FIXTURES}/bad_controllers.py:UndeclaredLabel")]) == 0


def test_a_controller_that_calls_sys_exit_is_an_error_not_the_end_of_the_command(tmp_path,
                                                                                 capsys):
    """sys.exit(3) in a user's step is the controller failing: the run ends as "error" with
    the reason (exit 1), its log finished; a sweep keeps it as an error row (it used to end
    the process with status 3 and no message, the log saying "interrupted")."""
    out = tmp_path / "exits.mcap"
    path = f"{FIXTURES}/bad_controllers.py:ExitsAfterAWhile"
    assert main(["run", CASE2, "--out", str(out), "--duration", "0.5", *user(path)]) == 1
    summary = read_log(out).summary
    assert summary["status"] == "error" and summary["reason"] == "SystemExit: 3"
    sweep = sweep_file(tmp_path, f"sim.duration = 0.5\ncontroller.kind = \"python\"\n"
                       f"controller.path = \"{path}\"\n",
                       '"disturbance.wind.scale" = [0.5, 1.0]\n')
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "sw"), "--workers", "1",
                 "--no-plots"]) == 0
    rows = (tmp_path / "sw" / "runs.csv").read_text()
    assert rows.count("SystemExit: 3") == 2
    capsys.readouterr()
    early = f"{FIXTURES}/bad_controllers.py:ExitsInItsConstructor"   # while it is built
    assert main(["run", CASE2, "--out", str(tmp_path / "e.mcap"), *user(early)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "failed: SystemExit: 3" in err
    sweep = sweep_file(tmp_path, f"sim.duration = 0.5\ncontroller.kind = \"python\"\n"
                       f"controller.path = \"{early}\"\n",
                       '"disturbance.wind.scale" = [0.5, 1.0]\n')
    for workers, executor in (("1", "local"), ("2", "local"), ("1", "batch")):
        out = tmp_path / f"early{workers}{executor}"
        assert main(["sweep", str(sweep), "--out", str(out), "--workers", workers,
                     "--no-plots", "--executor", executor]) == 0
        assert (out / "runs.csv").read_text().count("SystemExit: 3") == 2
    capsys.readouterr()
    module = tmp_path / "exits_on_import.py"
    module.write_text("import sys\nsys.exit(4)\n")
    assert main(["run", CASE2, "--out", str(tmp_path / "x.mcap"), *user(f"{module}:C")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "cannot import: SystemExit: 4" in err


def test_a_nan_desired_attitude_ends_the_run_before_mujoco_sees_anything(tmp_path, capfd):
    """A non-finite desired attitude is a diverged run too (not a completed one with a NaN
    attitude error), and a non-finite command never reaches MuJoCo: no warning of its on
    stderr (it would reset the data)."""
    for name, at in (("NanDesiredAttitude", 0.0), ("NanAfterAWhile", 0.2)):
        out = tmp_path / f"{name}.mcap"
        code = main(["run", CASE2, "--out", str(out), "--duration", "0.5",
                     *user(f"{FIXTURES}/bad_controllers.py:{name}")])
        assert code == 1
        summary = read_log(out).summary
        assert summary["status"] == "diverged" and summary["metrics"]["diverged_at_s"] == (
            pytest.approx(at))
        assert "WARNING" not in capfd.readouterr().err


def test_a_module_path_is_recorded_with_its_files_hash(tmp_path, monkeypatch, capsys):
    package = tmp_path / "mypkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "ctrl.py").write_bytes((FIXTURES / "my_controller.py").read_bytes())
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / "pkg.mcap"
    assert main(["run", CASE2, "--out", str(out), "--duration", "0.1",
                 *user("mypkg.ctrl:MyController")]) == 0, capsys.readouterr().err
    controller = json.loads(read_log(out).metadata["scenario"]["controller"])
    import hashlib
    assert controller["sha256"] == hashlib.sha256((package / "ctrl.py").read_bytes()).hexdigest()


def test_bad_user_controllers_of_a_sweep_or_a_suite_exit_2_before_anything_runs(
        tmp_path, monkeypatch, capsys):
    """Found when the files are read, not scored as failed runs; a suite's controller path is
    relative to the suite's folder however the suite is named (a relative suite path)."""
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'base = "{SCENARIOS / "case2_vtol.toml"}"\nruns = 2\nseed = 1\n'
                     f'[set]\n"controller.kind" = "python"\n'
                     f'"controller.path" = "{FIXTURES / "bad_controllers.py"}:WrongSignature"\n'
                     '[vary]\n"vehicle.mass" = { uniform = [1.4, 1.6] }\n')
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "sw")]) == 2
    err = capsys.readouterr().err.strip()
    assert "sweep.toml: set.controller.path" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "sw").exists()

    folder = tmp_path / "suites"
    folder.mkdir()
    shutil.copy(FIXTURES / "my_controller.py", folder / "my_controller.py")
    shutil.copy(FIXTURES / "bad_controllers.py", folder / "bad_controllers.py")
    for name, cls in (("good", "MyController"), ("bad", "WrongSignature")):
        (folder / f"{name}.toml").write_text(
            'seed = 1\nseeds = 1\n'
            f'[controllers.mine]\nkind = "python"\npath = "'
            f'{"my_controller" if name == "good" else "bad_controllers"}.py:{cls}"\n'
            f'[tasks.hover]\nscenario = "{SCENARIOS / "case2_vtol.toml"}"\n'
            '[tasks.hover.set]\n"sim.duration" = 0.2\n')
    monkeypatch.chdir(tmp_path)
    assert main(["benchmark", "suites/bad.toml", "--out", "bad_out", "--no-report"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "suites/bad.toml: controllers.mine.path" in err
    assert not (tmp_path / "bad_out").exists()
    assert main(["benchmark", "suites/good.toml", "--out", "good_out", "--no-report"]) == 0
    assert ",completed," in (tmp_path / "good_out" / "runs.csv").read_text()


def test_a_failing_constructor_names_where_the_path_came_from(tmp_path, capsys):
    """Found only when the flight is built, it is still bad input naming the --set (or the
    scenario file) that gave controller.path, with nothing written."""
    path = f"{FIXTURES}/bad_controllers.py:FromParamsFails"
    code = main(["run", CASE2, "--out", str(tmp_path / "new" / "x.mcap"), *user(path)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.startswith("quad-vtol: error: --set controller.path=")
    assert ": controller.path: " in err and "FromParamsFails.from_params" in err
    assert not (tmp_path / "new").exists()
    import tomllib

    import tomli_w

    data = tomllib.loads((SCENARIOS / "case2_vtol.toml").read_text())
    data["controller"] = {"kind": "python", "path": path}
    scenario = tmp_path / "mine.toml"
    scenario.write_text(tomli_w.dumps(data))
    assert main(["run", str(scenario), "--out", str(tmp_path / "y.mcap")]) == 2
    assert f"{scenario}: controller.path:" in capsys.readouterr().err


def test_a_user_controllers_params_reach_it_from_a_set_a_sweep_and_a_suite(tmp_path, capsys):
    """[controller.params] is the user class's params.params: the same gain given by --set,
    by a sweep's [vary] and by a suite's gains flies the same flight, bit for bit, and
    another value (or the class's default) flies another."""
    from quad_vtol.scenario.params import load_scenario
    from quad_vtol.sim.flight import Flight

    path = f"{FIXTURES / 'my_controller.py'}:MyController"
    sets = ["sim.duration=1.0", "controller.kind='python'", f"controller.path={path!r}"]
    built = Flight.mujoco(load_scenario(CASE2, [*sets, "controller.params.kp=3.5"])).controller
    assert (built.kp, built.kd) == (3.5, 2.5)                  # kd: the class's default

    def single(*extra: str) -> dict:
        out = tmp_path / f"run{len(list(tmp_path.glob('run*.mcap')))}.mcap"
        args = ["run", CASE2, "--out", str(out)]
        for s in (*sets, *extra):
            args += ["--set", s]
        assert main(args) == 0, capsys.readouterr().err
        return read_log(out).summary["metrics"]

    stiff, default = single("controller.params.kp=3.5"), single()
    assert stiff["rms_position_error_m"] != default["rms_position_error_m"]

    sweep = sweep_file(tmp_path, f'"controller.kind" = "python"\n"controller.path" = "{path}"\n'
                       '"sim.duration" = 1.0\n', '"controller.params.kp" = [2.0, 3.5]\n',
                       head="seed = 1\n")
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "sw"), "--workers", "1"]) == 0
    suite = tmp_path / "suite.toml"
    suite.write_text(f'seed = 1\nseeds = 1\n[controllers.mine]\nkind = "python"\npath = '
                     f'"{path}"\ngains = {{ params = {{ kp = 3.5 }} }}\n[tasks.hover]\n'
                     f'scenario = "{CASE2}"\n[tasks.hover.set]\n"sim.duration" = 1.0\n')
    assert main(["benchmark", str(suite), "--out", str(tmp_path / "bm"), "--no-report"]) == 0
    import csv
    swept = list(csv.DictReader((tmp_path / "sw" / "runs.csv").open()))
    suited = list(csv.DictReader((tmp_path / "bm" / "runs.csv").open()))
    by_kp = {float(r["controller.params.kp"]): r for r in swept}
    for row, expect in ((by_kp[3.5], stiff), (by_kp[2.0], default), (suited[0], stiff)):
        assert float(row["rms_position_error_m"]) == expect["rms_position_error_m"]
        assert float(row["max_lateral_m"]) == expect["max_lateral_m"]


@pytest.mark.parametrize(("value", "message"), [
    ("[[1.0]]", "controller.params.kp: expected a number, true or false, a string or a list"),
    ("1e300", "controller.params.kp: expected a number within"),
])
def test_bad_params_exit_2_naming_the_key(tmp_path, capsys, value, message):
    out = tmp_path / "x.mcap"
    code = main(["run", CASE2, "--out", str(out),
                 *user(f"{FIXTURES / 'my_controller.py'}:MyController"),
                 "--set", f"controller.params.kp={value}"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and message in err and len(err.splitlines()) == 1, err
    assert not out.exists()
    assert main(["run", CASE2, "--out", str(out), "--set", "controller.params.kp=1.0"]) == 2
    assert "controller.params: belongs to controller.kind = 'python'" in capsys.readouterr().err
    for order in (("controller.params.kp=1.0", "controller.kind='pid'"),
                  ("controller.kind='pid'", "controller.params.kp=1.0")):   # before or after
        args = ["run", CASE2, "--out", str(out)]
        for text in order:
            args += ["--set", text]
        assert main(args) == 2
        assert "controller.params: belongs to controller.kind = 'python'" in \
            capsys.readouterr().err


def test_params_are_a_read_only_hashable_table_of_plain_names(tmp_path, capsys):
    """The schema stays frozen and hashable with a params table; a name must be one scenario
    key's last part (a sweep or a suite sets it as controller.params.NAME)."""
    import pickle

    from quad_vtol.scenario.params import load_scenario

    path = f"{FIXTURES / 'my_controller.py'}:MyController"
    sets = ["controller.kind='python'", f"controller.path={path!r}"]
    scenario = load_scenario(CASE2, [*sets, "controller.params.kp=3", "controller.params.v=[1,2]"])
    params = scenario.controller.params
    assert dict(params) == {"kp": 3, "v": (1.0, 2.0)} and isinstance(params["kp"], int)
    assert hash(scenario) == hash(load_scenario(CASE2, [*sets, "controller.params.kp=3",
                                                        "controller.params.v=[1,2]"]))
    assert pickle.loads(pickle.dumps(scenario)) == scenario
    with pytest.raises(TypeError):
        params["kp"] = 4                                         # read-only
    for name in ("'a.b'", "'a-b'", "'1st'"):
        code = main(["run", CASE2, "--no-log", *user(path), "--set",
                     f"controller.params={{{name} = 1.0}}"])
        err = capsys.readouterr().err
        assert code == 2 and "expected a name of letters, digits and _" in err, err


@pytest.mark.parametrize("body", [
    '"controller.params" = [{ kp = 1.0 }, { kp = 2.0 }]',       # a whole table varied
    '"controller.params.a-b" = [1.0, 2.0]',                      # not a plain name
])
def test_a_sweep_sets_params_name_by_name(tmp_path, capsys, body):
    sweep = sweep_file(tmp_path, '"controller.kind" = "python"\n"controller.path" = '
                       f'"{FIXTURES / "my_controller.py"}:MyController"\n', f"{body}\n")
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "expected controller.params.NAME" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "out").exists()
    sweep = sweep_file(tmp_path, '"controller.params" = {}\n',           # an empty table too
                       '"sim.tilt_limit" = [1.0]\n')
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "out")]) == 2
    assert "set.controller.params" in capsys.readouterr().err


def test_a_python_kind_given_without_a_path_names_the_option_not_the_file(tmp_path, capsys):
    """The file has no controller.path: the problem is the --controller (or --set) that asked
    for the python kind; a path given empty where it is set stays that key's problem."""
    out = tmp_path / "x.mcap"
    assert main(["run", CASE2, "--out", str(out), "--controller", "python"]) == 2
    err = capsys.readouterr().err
    assert "error: --controller python: controller.path:" in err     # the option typed
    assert main(["run", CASE2, "--out", str(out), "--set", "controller.kind='python'"]) == 2
    assert "error: --set controller.kind='python': controller.path:" in capsys.readouterr().err
    assert main(["run", CASE2, "--out", str(out), "--controller", "python",
                 "--set", "controller.path=''"]) == 2
    assert "error: --set controller.path='': controller.path:" in capsys.readouterr().err
    assert not out.exists()
    sweep = sweep_file(tmp_path, '"controller.kind" = "python"\n', '"sim.tilt_limit" = [1.0]\n')
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "out")]) == 2
    assert "sweep.toml: set.controller.kind: run 0: controller.path: " in \
        capsys.readouterr().err


def test_an_empty_table_as_a_value_is_refused_in_a_sweep_and_a_suite(tmp_path, capsys):
    sweep = sweep_file(tmp_path, '"sim.tilt_limit" = {}\n', '"sim.duration" = [0.1]\n')
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "sw")]) == 2
    assert "set.sim.tilt_limit: expected a value, found an empty table" in \
        capsys.readouterr().err
    for extra, key in (('gains = { pos_kp = {} }\n', "controllers.p.gains.pos_kp"),
                       ('[tasks.h]\nscenario = "X"\nset = { "sim.tilt_limit" = {} }\n',
                        "tasks.h.set.sim.tilt_limit")):
        tasks = "" if extra.startswith("[tasks") else '[tasks.h]\nscenario = "X"\n'
        suite = tmp_path / "suite.toml"
        suite.write_text(('seed = 1\nseeds = 1\n[controllers.p]\nkind = "pid"\n' + extra
                          + tasks).replace('"X"', f'"{CASE2}"'))
        assert main(["benchmark", str(suite), "--out", str(tmp_path / "bm"), "--no-report"]) == 2
        err = capsys.readouterr().err
        assert f"{key}: expected a value, found an empty table" in err, err
    assert not (tmp_path / "sw").exists() and not (tmp_path / "bm").exists()


def test_equal_params_hash_alike_whatever_their_order():
    from quad_vtol.scenario.checks import FreeTable

    a, b = FreeTable({"kp": 2.0, "kd": 1.0}), FreeTable({"kd": 1.0, "kp": 2.0})
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1
    assert FreeTable({"kp": 2.0}) != FreeTable({"kp": 2.5})
