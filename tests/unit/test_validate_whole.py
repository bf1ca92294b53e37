"""A scenario built in Python is held to the scenario file's rules (conversion.validate).

A value set with ``dataclasses.replace`` skips the loader's per-key checks; the library's
entry points (``Flight.mujoco``, ``Flight.analytic``, ``envs.load``) check it whole, so a bad
value is a ScenarioError naming its key, not a math domain error from deep in the model build.
"""

from __future__ import annotations

import dataclasses
import weakref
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
    monkeypatch.setattr(conversion, "_VALID", weakref.WeakSet())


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
        conversion._VALID.discard(s)
        assert s not in conversion._VALID
        assert validate(s, str(path)) == s, path


def test_a_checked_scenario_is_remembered_and_a_bad_one_is_not(fresh_memo: None) -> None:
    """A loaded scenario (or one equal to it) is not checked again; a bad one never passes
    on a second try."""
    s = load_scenario(CASE2)
    assert s in conversion._VALID            # the loader checked it whole
    assert validate(s, "here") is s
    bad = _with_vehicle(s, arm=0.0)
    for _ in range(2):
        with pytest.raises(ScenarioError, match=r"vehicle\.arm"):
            validate(bad, "here")
    assert bad not in conversion._VALID


def test_not_a_scenario_is_refused() -> None:
    with pytest.raises(ScenarioError, match="expected a Scenario, found dict"):
        validate({}, "here")
