"""Scenario validation: bad input is a one-line error naming the file and the key (exit 2)."""

from __future__ import annotations

import pytest

from quad_vtol.cli import main
from quad_vtol.errors import ScenarioError
from quad_vtol.params import load_scenario, parse_override

from ..conftest import SCENARIOS

BAD = [
    ("[controller]\nkss = [1.0, 1.0, 1.0]\n", "controller.kss", "did you mean 'controller.ks'"),
    ("[controller]\nks = 'big'\n", "controller.ks", "expected"),
    ("[controller]\np = 4\n", "controller.p", "odd"),
    ("[controller]\nq = 6\n", "controller.q", "odd"),
    ("[controller]\np = 7\nq = 3\n", "controller.p", "1 < p/q < 2"),
    ("[controller]\np = 3\nq = 5\n", "controller.p", "1 < p/q < 2"),
    ("[vehicle]\nmass = -1.5\n", "vehicle.mass", "positive"),
    ("[vehicle]\nmass = 0.0\n", "vehicle.mass", "positive"),
    ("[vehicle]\ninertia = [0.075, 0.075]\n", "vehicle.inertia", "list of 3"),
    ("[sim]\ntimestep = nan\n", "sim.timestep", "finite"),
    ("[sim]\nduration = inf\n", "sim.duration", "finite"),
    ("[controller]\nrate = 300.0\n", "controller.rate", "whole multiple"),
    ("[vehicle]\nrotor = 'magic'\n", "vehicle.rotor", "'ideal', 'real'"),
    ("[sim]\nintegrator = 1\n", "sim.integrator", "one of"),
    ("colour = 'red'\n", "colour", "unknown key"),
    ("[disturbance.wind]\nforce = [1, 2, 'x']\n", "disturbance.wind.force", "expected"),
    ("controller = 3\n", "controller", "expected a table"),
    ("[controller\n", "", "TOML syntax error"),
]


@pytest.mark.parametrize(("text", "key", "message"), BAD)
def test_bad_scenarios_exit_2_naming_the_key(write_scenario, capsys, text, key, message):
    path = write_scenario(text)
    assert main(["run", str(path), "--no-log"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert str(path) in err and key in err and message in err


def test_empty_binary_and_directory_inputs(tmp_path, capsys):
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00\x01")
    for path, message in ((empty, "empty"), (binary, "UTF-8"), (tmp_path, "directory"),
                          (tmp_path / "missing.toml", "no such file")):
        assert main(["run", str(path), "--no-log"]) == 2
        assert message in capsys.readouterr().err


def test_set_overrides_are_validated_like_the_file(capsys):
    path = str(SCENARIOS / "case2_vtol.toml")
    assert main(["run", path, "--no-log", "--set", "controller.p=4"]) == 2
    assert "controller.p" in capsys.readouterr().err
    assert main(["run", path, "--no-log", "--set", "controller.ks"]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err


def test_overrides_parse_toml_values_and_bare_strings():
    assert parse_override("controller.ks=[0.5,0.5,0.1]") == ("controller.ks", [0.5, 0.5, 0.1])
    assert parse_override("controller.switching=sat") == ("controller.switching", "sat")
    assert parse_override("sim.duration = 2") == ("sim.duration", 2)
    with pytest.raises(ScenarioError):
        parse_override("noequals")


def test_shipped_scenarios_load_and_scalars_broadcast():
    for path in SCENARIOS.glob("*.toml"):
        load_scenario(path)
    sc = load_scenario(SCENARIOS / "case2_vtol.toml", ["controller.alpha=2.5"])
    assert sc.controller.alpha == (2.5, 2.5, 2.5)
    assert sc.controller.p == 5 and sc.controller.q == 3           # Table II
    assert sc.controller.ks == (3.0, 3.0, 3.0)
