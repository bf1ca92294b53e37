"""Default log names (cli/naming.py): a variant's name is a digest of what its overrides
set, so the same run gets the same name however it was spelled."""

from __future__ import annotations

from pathlib import Path

from quad_vtol.cli.naming import default_log_path, overrides_digest, overrides_of


def test_the_same_overrides_in_any_order_or_spelling_name_the_same_log():
    a = overrides_digest(["controller.ks=[0.5,0.5,0.1]", "sim.duration=2"])
    assert a == overrides_digest(["sim.duration = 2.0", "controller.ks = [0.5, 0.5, 0.1]"])
    assert a == overrides_digest(["sim.duration=9", "controller.ks=[0.5,0.5,0.1]",
                                  "sim.duration=2"])                  # the last one counts
    assert a != overrides_digest(["controller.ks=[0.5,0.5,0.1]", "sim.duration=3"])


def test_duration_and_a_set_of_sim_duration_name_the_same_log():
    """--duration 1 is sim.duration=1.0; --set sim.duration=1 is the same run (they had
    two names: 1 and 1.0 hashed apart)."""
    assert overrides_digest(overrides_of([], 1.0)) == overrides_digest(["sim.duration=1"])
    assert overrides_digest(["initial.attitude=[0, 0, 1]"]) == overrides_digest(
        ["initial.attitude=[0.0, 0.0, 1.0]"])
    assert overrides_digest(["log.enabled=true"]) != overrides_digest(["log.enabled=1"])


def test_a_plain_run_is_named_by_its_scenario_alone():
    assert default_log_path("case2_vtol", []) == Path("runs/case2_vtol.mcap")
    name = default_log_path("case2_vtol", ["sim.duration=1"]).name
    assert name == f"case2_vtol-{overrides_digest(['sim.duration=1'])}.mcap" and len(name) == 24


def test_a_user_controllers_own_values_are_named_as_given():
    """controller.params may hold 2 or 2.0 and the user's class may tell them apart: two
    runs, two names (the whole-number rule would have sent both to one log)."""
    assert overrides_digest(["controller.params.kp=2"]) != overrides_digest(
        ["controller.params.kp=2.0"])
    assert overrides_digest(["controller.params={ kp = 2 }"]) != overrides_digest(
        ["controller.params={ kp = 2.0 }"])
