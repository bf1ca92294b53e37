"""A scenario built in Python is held to the scenario file's rules (conversion.validate).

A value set with ``dataclasses.replace`` skips the loader's per-key checks; the library's
entry points (``Flight.mujoco``, ``Flight.analytic``, ``envs.load``) check it whole, so a bad
value is a ScenarioError naming its key, not a math domain error from deep in the model build.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from quad_vtol.errors import ScenarioError
from quad_vtol.scenario import conversion
from quad_vtol.scenario.params import load_scenario, validate
from quad_vtol.sim.flight import Flight

ROOT = Path(__file__).resolve().parents[2]
CASE2 = ROOT / "scenarios" / "case2_vtol.toml"


@pytest.fixture
def fresh_memo(monkeypatch: pytest.MonkeyPatch) -> None:
    """No scenario remembered as checked: every validate() call runs the checks."""
    monkeypatch.setattr(conversion, "_VALID", {})


def _with_vehicle(scenario, **changes):
    return dataclasses.replace(scenario, vehicle=dataclasses.replace(scenario.vehicle, **changes))


@pytest.mark.parametrize("build", [Flight.mujoco, Flight.analytic], ids=["mujoco", "analytic"])
def test_a_negative_mass_set_in_python_names_its_key(build) -> None:
    """mass = -1 kg passes no file (positive); set in Python it must not reach MuJoCo."""
    bad = _with_vehicle(load_scenario(CASE2), mass=-1.0)
    with pytest.raises(ScenarioError) as info:
        build(bad)
    assert info.value.key == "vehicle.mass"
    assert info.value.source == "scenario 'case2_vtol'"
    assert "positive" in info.value.problem and "-1.0" in info.value.problem


def test_a_wrong_type_set_in_python_names_its_key() -> None:
    """A string where a number is expected: the file's message, not a TypeError."""
    bad = _with_vehicle(load_scenario(CASE2), mass="1.0")
    with pytest.raises(ScenarioError, match=r"vehicle\.mass: expected a number.*, found '1.0'$"):
        validate(bad, "here")


def test_a_rule_across_keys_set_in_python_names_its_key() -> None:
    """eq. 25's 1 < p/q < 2 is checked on a scenario built in Python too."""
    s = load_scenario(CASE2)
    bad = dataclasses.replace(s, controller=dataclasses.replace(s.controller, p=7, q=3))
    with pytest.raises(ScenarioError) as info:
        validate(bad, "here")
    assert info.value.key == "controller.p" and "7/3" in info.value.problem


def test_numpy_values_are_taken_as_the_file_writes_them(fresh_memo: None) -> None:
    """An array for a 3-vector and a numpy float for a number: the same scenario as the
    file's lists and floats (equal, with tuples and Python floats)."""
    s = _with_vehicle(load_scenario(CASE2), mass=2.5)
    given = dataclasses.replace(
        _with_vehicle(s, mass=np.float64(2.5)),
        initial=dataclasses.replace(s.initial, position=np.array(s.initial.position)))
    checked = validate(given, "here")
    assert checked == s
    assert isinstance(checked.initial.position, tuple)
    assert type(checked.vehicle.mass) is float


def test_every_shipped_scenario_checks_whole_to_itself(fresh_memo: None) -> None:
    """The round trip through to_dict and from_mapping changes no valid scenario."""
    files = sorted((ROOT / "scenarios").glob("*.toml"))
    assert files
    for path in files:
        s = load_scenario(path)
        conversion._VALID.pop(id(s))
        assert not conversion.is_remembered(s)
        assert validate(s, str(path)) == s, path


def test_a_checked_scenario_is_remembered_and_a_bad_one_is_not(fresh_memo: None) -> None:
    """A loaded scenario (or one equal to it) is not checked again; a bad one never passes
    on a second try."""
    s = load_scenario(CASE2)
    assert conversion.is_remembered(s)             # the loader checked it whole
    assert validate(s, "here") is s
    bad = _with_vehicle(s, arm=0.0)
    for _ in range(2):
        with pytest.raises(ScenarioError, match=r"vehicle\.arm"):
            validate(bad, "here")
    assert not conversion.is_remembered(bad)


def test_an_equal_scenario_is_checked_all_the_same(fresh_memo: None) -> None:
    """The memo is by identity: sim.seed = 0.0 equals 0 (and hashes alike), but a float is
    no seed; with the valid scenario alive beside it, the copy is still refused (it reached
    numpy's SeedSequence when the memo compared by value: found by a review)."""
    s = dataclasses.replace(load_scenario(CASE2), sim=dataclasses.replace(
        load_scenario(CASE2).sim, seed=0))
    validate(s, "here")
    float_seed = dataclasses.replace(s, sim=dataclasses.replace(s.sim, seed=0.0))
    assert float_seed == s and hash(float_seed) == hash(s)
    with pytest.raises(ScenarioError, match=r"sim\.seed: 0\.0 is not an integer; write 0"):
        Flight.mujoco(float_seed)
    assert validate(dataclasses.replace(s), "here") == s     # an equal valid copy passes


@pytest.mark.parametrize(("table", "key", "expected"), [
    ("sim", "duration", "expected a number"),
    ("controller", "kind", "expected one of 'intsm'"),
    (None, "name", "expected a string"),
])
def test_none_where_a_key_takes_none_is_refused_not_defaulted(table, key, expected) -> None:
    """None set in Python for a key that has no unset state: refused, where dropping it
    (TOML has no null) flew the default (a 30 s run for sim.duration = None)."""
    s = load_scenario(CASE2)
    bad = (dataclasses.replace(s, **{key: None}) if table is None else dataclasses.replace(
        s, **{table: dataclasses.replace(getattr(s, table), **{key: None})}))
    dotted = key if table is None else f"{table}.{key}"
    with pytest.raises(ScenarioError) as info:
        validate(bad, "here")
    assert info.value.key == dotted and expected in info.value.problem
    assert info.value.problem.endswith("found None")


def test_none_for_an_optional_key_is_its_unset_state(fresh_memo: None) -> None:
    """vehicle.arm = None is "not set" (Table I's value), as false is in a file."""
    s = load_scenario(CASE2)
    assert s.vehicle.arm is None
    assert validate(_with_vehicle(s, arm=None), "here") == s


def test_a_path_object_is_taken_as_its_text(tmp_path: Path) -> None:
    """A pathlib.Path for a file key (vehicle.model) is the text a file would hold."""
    s = load_scenario(CASE2)
    model = ROOT / "models" / "quadrotor.xml"
    checked = validate(_with_vehicle(s, model=model), "here")
    assert checked.vehicle.model == str(model)


def test_not_a_scenario_is_refused() -> None:
    with pytest.raises(ScenarioError, match="expected a Scenario, found dict"):
        validate({}, "here")
