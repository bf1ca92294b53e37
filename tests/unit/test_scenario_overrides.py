"""--set overrides: a value holding '=', the default scenario name, and the error that names the
override which took effect."""

from __future__ import annotations

import pytest

from quad_vtol.errors import ScenarioError
from quad_vtol.scenario.params import load_scenario, parse_override
from quad_vtol.shipped import scenarios_dir


def test_an_override_splits_at_its_first_equals_sign_only():
    assert parse_override("name='a=b'") == ("name", "a=b")
    assert parse_override("name = x=y=z") == ("name", "x=y=z")      # a bare string


def test_a_scenario_without_a_name_takes_its_file_stem(tmp_path):
    text = (scenarios_dir() / "case2_vtol.toml").read_text()
    lines = [line for line in text.splitlines() if not line.startswith("name =")]
    path = tmp_path / "my_hover.v2.toml"
    path.write_text("\n".join(lines) + "\n")
    assert load_scenario(path).name == "my_hover.v2"
    assert load_scenario(path, ["name='a=b'"]).name == "a=b"


def test_a_problem_names_the_last_override_of_its_key():
    with pytest.raises(ScenarioError) as info:
        load_scenario(scenarios_dir() / "case2_vtol.toml",
                      ["sim.duration=-1", "controller.rate=1000", "sim.duration=-2"])
    assert info.value.source == "--set sim.duration=-2" and info.value.key == "sim.duration"


def test_a_value_where_an_override_needs_a_table_blames_whoever_set_it(tmp_path):
    """``sim = 5`` in the file and ``sim.duration`` overridden: the file's key is at fault,
    as without the override (until 2026-12-25 the message named --set, which the user had
    not given: ``--duration`` is one internally); a value that an earlier --set put there
    names the override that needed the table."""
    path = tmp_path / "odd.toml"
    path.write_text("sim = 5\n")
    for overrides in ((), ("sim.duration=1.0",)):
        with pytest.raises(ScenarioError) as exc:
            load_scenario(path, overrides)
        assert (exc.value.source, exc.value.key) == (str(path), "sim")
        assert exc.value.problem == "expected a table, found 5"
    case2 = scenarios_dir() / "case2_vtol.toml"
    with pytest.raises(ScenarioError) as exc:
        load_scenario(case2, ["sim=5", "sim.duration=1.0"])
    assert (exc.value.source, exc.value.key) == ("--set sim.duration=1.0", "sim")
    with pytest.raises(ScenarioError) as exc:          # the file's number is right there:
        load_scenario(case2, ["sim.duration.x=1"])     # the --set wants a table of it
    assert (exc.value.source, exc.value.key) == ("--set sim.duration.x=1", "sim.duration")
    path.write_text('[controller]\nkind = "python"\nparams = 5\n')   # a free table's too
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path, ["controller.params.kp=2"])
    assert (exc.value.source, exc.value.key) == (str(path), "controller.params")


@pytest.mark.parametrize(("first", "problem"), [
    ("sim.duration=abc", "expected a number, found 'abc'"),
    ("sim.duration=-1", "expected a positive value, found -1"),
    ("vehicle.rotor='fast'", "expected one of 'ideal', "),
    ("controller.p=4", "expected a positive odd integer"),
])
def test_a_bad_value_given_again_later_is_still_an_error(first, problem):
    """``--set sim.duration=abc --duration 0.2``: the later value is flown, but the earlier
    one is a mistake of the command line all the same, named at its own override (until
    2026-12-25 it was accepted unseen)."""
    key = first.split("=")[0]
    good = {"sim.duration": "0.2", "vehicle.rotor": "'ideal'", "controller.p": "5"}[key]
    path = scenarios_dir() / "case2_vtol.toml"
    assert load_scenario(path, [f"{key}={good}"])      # the later value alone is fine
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, [first, "controller.rate=1000", f"{key}={good}"])
    assert info.value.source == f"--set {first}" and info.value.key == key
    assert problem in info.value.problem


def test_a_value_given_twice_that_is_right_both_times_loads_the_last():
    scenario = load_scenario(scenarios_dir() / "case2_vtol.toml",
                             ["sim.duration=3", "sim.duration=0.5"])
    assert scenario.sim.duration == 0.5


@pytest.mark.parametrize("overrides", [
    ["sim.duration=abc", "sim={duration=0.2}"],            # the key, then its table whole
    ['sim={duration="abc"}', "sim.duration=0.2"],          # the table whole, then the key
])
def test_a_bad_value_shadowed_through_its_table_is_still_an_error(overrides):
    """A table given whole sets each of its keys: a bad value given before or inside it is
    checked as if given alone (the table's dict is kept as given: the later key would have
    changed it in place; found by a review)."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(scenarios_dir() / "case2_vtol.toml", overrides)
    assert info.value.source == f"--set {overrides[0]}" and info.value.key == "sim.duration"
    assert info.value.problem == "expected a number, found 'abc'"


def _file_with(tmp_path, base: str, key_line: str, value: str):
    """A copy of a shipped scenario with the line ``key_line = ...`` set to ``value``."""
    lines = (scenarios_dir() / base).read_text().splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith(f"{key_line} ="))
    lines[at] = f"{key_line} = {value}"
    path = tmp_path / base
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize(("base", "key", "value", "overrides", "problem"), [
    ("case2_vtol.toml", "sim.duration", '"ten"', ["sim.duration=1"],
     "expected a number, found 'ten'"),
    ("case2_vtol.toml", "sim.duration", "-5.0", ["sim={duration=1.0}"],
     "expected a positive value, found -5.0"),
    ("case2_vtol_realistic.toml", "controller.ks", '"abc"', ["controller.kind='pid'"],
     "expected a list of 3 numbers, found 'abc'"),     # dropped as another kind's key
])
def test_a_bad_value_in_the_file_is_an_error_even_where_an_override_replaces_it(
        tmp_path, base, key, value, overrides, problem):
    """The file's own mistake, named at the file: a short run with --duration 1 passed where
    the real run (or a colleague's, without the override) then failed (found by a user
    test); the file alone fails with the same line."""
    path = _file_with(tmp_path, base, key.split(".")[-1], value)
    for given in ([], overrides):
        with pytest.raises(ScenarioError) as info:
            load_scenario(path, given)
        assert (info.value.source, info.value.key) == (str(path), key)
        assert problem in info.value.problem


def test_the_files_values_an_override_replaces_with_good_ones_load():
    """Every shipped value replaced, dropped by a change of kind, or whole tables replaced:
    the shipped files' own values are right, so these load."""
    path = scenarios_dir() / "case2_vtol_realistic.toml"
    assert load_scenario(path, ["controller.kind='pid'", "sim={duration=0.5}",
                                "vehicle.mass=1.2"]).controller.kind == "pid"


@pytest.mark.parametrize(("overrides", "key"), [
    (["sim=5", "sim={duration=0.5}"], "sim"),
    (["controller.kind='python'", "controller.path='mine.py:Mine'", "controller.params=5",
      "controller.params={kp=2.0}"], "controller.params"),
])
def test_a_table_given_a_number_earlier_is_an_error_all_the_same(overrides, key):
    """A value given again later for a whole table (a schema table, or the free-form
    controller.params): the earlier 5 where a table goes is the command line's mistake, as a
    bad earlier value of a plain key is (it was accepted unseen: found by a mutation probe);
    it must not reach the per-key conversion either (a TypeError, 'unsupported annotation',
    was the result once)."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(scenarios_dir() / "case2_vtol.toml", overrides)
    bad = next(o for o in overrides if o.endswith("=5"))
    assert (info.value.source, info.value.key) == (f"--set {bad}", key)
    assert info.value.problem == "expected a table, found 5"
    good = [o for o in overrides if o != bad]
    scenario = load_scenario(scenarios_dir() / "case2_vtol.toml", good)
    if key == "sim":
        assert scenario.sim.duration == 0.5
    else:
        assert dict(scenario.controller.params) == {"kp": 2.0}
