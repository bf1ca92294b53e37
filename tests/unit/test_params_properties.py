"""Property tests of scenario validation: whatever the input, the only failure is a
ScenarioError with a one-line message (the CLI turns it into exit code 2), never another
exception (which would be a traceback)."""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from quad_vtol.errors import ScenarioError
from quad_vtol.scenario.params import Scenario, load_scenario, scenario_from_dict

from ..conftest import SCENARIOS

EXAMPLES = settings(max_examples=200, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


def _schema(cls: type) -> dict[str, typing.Any]:
    """Section -> field names (nested dicts for sub-sections), from the dataclasses."""
    hints = typing.get_type_hints(cls)
    return {f.name: _schema(hints[f.name]) if dataclasses.is_dataclass(hints[f.name]) else None
            for f in dataclasses.fields(cls)}


SCHEMA = _schema(Scenario)


def _paths(schema: dict[str, typing.Any], prefix: str = "") -> list[str]:
    out = []
    for name, sub in schema.items():
        out += _paths(sub, f"{prefix}{name}.") if sub else [prefix + name]
    return out


KEY_PATHS = _paths(SCHEMA)

scalars = st.one_of(
    st.none(), st.booleans(),
    st.integers(), st.integers(min_value=-(10**400), max_value=10**400),
    st.floats(allow_nan=True, allow_infinity=True), st.floats(-1e3, 1e3),
    st.text(max_size=12), st.sampled_from(["RK4", "real", "sat", "waypoints", "gusts", ""]),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=5),
                            st.dictionaries(st.text(max_size=8), inner, max_size=4)),
    max_leaves=12,
)


@st.composite
def documents(draw: st.DrawFn, schema: dict[str, typing.Any] = SCHEMA) -> dict[str, typing.Any]:
    """A scenario-like table: mostly valid keys (sub-tables recursed into) with values of
    random type, sometimes unknown keys or a value where a table belongs."""
    doc: dict[str, typing.Any] = {}
    names = draw(st.lists(st.sampled_from(sorted(schema)), max_size=6, unique=True))
    for name in names:
        sub = schema[name]
        if sub and draw(st.integers(0, 9)):
            doc[name] = draw(documents(sub))
        else:
            doc[name] = draw(values)
    if not draw(st.integers(0, 4)):
        doc[draw(st.text(min_size=1, max_size=10))] = draw(values)
    return doc


def _only_scenario_error(call: typing.Callable[[], Scenario]) -> None:
    try:
        assert isinstance(call(), Scenario)
    except ScenarioError as exc:
        assert len(str(exc).splitlines()) == 1 and str(exc).isprintable(), str(exc)


@EXAMPLES
@given(documents())
def test_random_documents_give_a_scenario_or_a_scenario_error(doc):
    _only_scenario_error(lambda: scenario_from_dict(doc, "random.toml"))


toml_values = st.one_of(
    st.text(max_size=20),
    st.integers().map(str), st.floats().map(repr),
    st.sampled_from(["nan", "inf", "-inf", "[1, 2, 3]", "[1, 'a', 3]", "[]", "true", "{}",
                     "{a = 1}", "'sat'", "[[1,2,3,4]]", "1e400", "9" * 400, "[" * 3000,
                     "1\n[x]", "\"unterminated"]),
)
override_keys = st.one_of(st.sampled_from(KEY_PATHS), st.text(max_size=20),
                          st.sampled_from(KEY_PATHS).map(lambda k: k + ".x"),
                          st.sampled_from(sorted(SCHEMA)))


@EXAMPLES
@given(st.lists(st.tuples(override_keys, st.sampled_from(["=", " = ", ""]), toml_values),
                min_size=1, max_size=3))
def test_random_set_overrides_give_a_scenario_or_a_scenario_error(parts):
    overrides = [f"{key}{sep}{value}" for key, sep, value in parts]
    _only_scenario_error(lambda: load_scenario(SCENARIOS / "case2_vtol.toml", overrides))


@pytest.fixture(scope="module")
def scratch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("random_files") / "random.toml"


@EXAMPLES
@given(st.one_of(st.binary(max_size=200),
                 st.text(max_size=200).map(str.encode),
                 st.sampled_from([b"\xef\xbb\xbfname = 'bom'\n", b"[sim]\nduration = \n",
                                  b"a = [" * 2000, b"[sim\n", b"\x00\x00", b" \n\t\n"])))
def test_random_file_contents_give_a_scenario_or_a_scenario_error(scratch, content):
    scratch.write_bytes(content)
    _only_scenario_error(lambda: load_scenario(scratch))
