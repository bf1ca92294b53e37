"""docs/controllers.md says what the code does: its user-controller example is the fixture the
tests fly, its gain tables give the schema's defaults, and its protections are on and off in
the shipped scenarios where it says."""

from __future__ import annotations

import dataclasses
import re

import pytest

from quad_vtol.scenario.params import ControllerParams, load_scenario

from ..conftest import ROOT, SCENARIOS

DOC = (ROOT / "docs" / "controllers.md").read_text()
FIXTURE = ROOT / "tests" / "fixtures" / "my_controller.py"
DEFAULTS = {f.name: f.default for f in dataclasses.fields(ControllerParams)}
PROTECTIONS = ("max_tilt", "yaw_frame", "reference_filter", "reference_filter_yaw",
               "estimator_bound")


def test_the_user_controller_example_is_the_fixture_the_tests_fly():
    block = re.search(r"<!-- tests/fixtures/my_controller.py -->\n```python\n(.*?)```", DOC,
                      re.S)
    assert block is not None, "the marked python block is missing"
    assert block.group(1) == FIXTURE.read_text()


def _doc_value(text: str) -> object:
    """A default as the doc's tables write it: 5, 5, 5 / 0.6 / "sgn" / true."""
    text = text.strip()
    if text in ("true", "false"):
        return text == "true"
    if text.startswith('"'):
        return text.strip('"')
    values = tuple(float(v) for v in text.split(","))
    return values if len(values) > 1 else values[0]


#: The Table I vehicle: m (kg), I (kg m^2); se3's unset gains are its design rule's there.
TABLE_I = (1.5, (0.075, 0.075, 0.13))


def _default(key: str) -> object:
    value = DEFAULTS[key]
    if value is None:
        from quad_vtol.control.se3 import design_rule
        return tuple(float(v) for v in design_rule(*TABLE_I)[key])
    if isinstance(value, tuple):
        return tuple(float(v) for v in value)
    if isinstance(value, bool | str):
        return value
    return float(value)


def test_every_gain_table_row_gives_the_schemas_default():
    laws = DOC[DOC.index("## The sliding-mode cascade"):DOC.index("## Protections")]
    # the gain tables there: | `key` | default | ...
    rows = re.findall(r"^\| `(\w+)` \| ([^|]+) \|", laws, re.M)
    gains = dict(rows)
    builtin_gains = {f.name for f in dataclasses.fields(ControllerParams)
                     if f.metadata.get("kinds") and "python" not in f.metadata["kinds"]
                     and f.name not in PROTECTIONS}
    assert builtin_gains == set(gains)           # every built-in's own key, once
    for key, value in gains.items():
        assert _doc_value(value) == pytest.approx(_default(key)), key


OFF = {"max_tilt": None, "yaw_frame": "reference", "reference_filter": None,
       "reference_filter_yaw": None, "estimator_bound": None}


@pytest.mark.parametrize(("name", "on"), [
    ("case1_attitude", ()),
    ("case2_vtol", ()),
    ("case2_vtol_realistic", ("max_tilt", "yaw_frame", "estimator_bound")),
    ("lateral_steps", PROTECTIONS),
])
def test_the_protections_are_on_where_the_doc_says(name, on):
    controller = load_scenario(SCENARIOS / f"{name}.toml", []).controller
    for key in PROTECTIONS:
        assert (getattr(controller, key) != OFF[key]) == (key in on), (name, key)
    assert all(f"`{key}`" in DOC for key in PROTECTIONS)
