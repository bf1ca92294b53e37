"""docs/foxglove-layout.json reads what a run log holds: every topic and field it names is
one of the log schemas', and every panel it places is configured (issue 15)."""

from __future__ import annotations

import json

from quad_vtol.log.schemas import SUMMARY_TOPIC, TF_CHILD_FRAME, TF_PARENT_FRAME, TF_TOPIC, TOPICS

from ..conftest import ROOT

LAYOUT = json.loads((ROOT / "docs" / "foxglove-layout.json").read_text())


def _leaves(node: object) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert isinstance(node, dict) and node.get("direction") in ("row", "column"), node
    return _leaves(node["first"]) + _leaves(node["second"])


def _split(path: str) -> tuple[str, str]:
    """``/quad/state.z`` -> (``/quad/state``, ``z``)."""
    topic, _, field = path.rpartition(".")
    return topic, field


def test_every_plotted_path_is_a_field_of_a_logged_topic():
    paths = [p["value"] for panel, config in LAYOUT["configById"].items()
             if panel.startswith("Plot!") for p in config["paths"]]
    assert len(paths) >= 20
    for path in paths:
        topic, field = _split(path)
        assert topic in TOPICS and topic != TF_TOPIC, path
        assert field in TOPICS[topic], path


def test_the_panels_cover_the_run():
    configs = LAYOUT["configById"]
    assert sorted(_leaves(LAYOUT["layout"])) == sorted(configs)  # each placed panel configured
    plotted = {_split(p["value"]) for panel, c in configs.items() if panel.startswith("Plot!")
               for p in c["paths"]}
    # position vs reference, attitude vs setpoint, rotor forces, disturbances
    assert {("/quad/state", a) for a in "xyz"} <= plotted
    assert {("/quad/reference", a) for a in "xyz"} <= plotted
    assert {("/quad/state", a) for a in ("phi", "theta", "psi")} <= plotted
    assert {("/quad/control", f"f{i}_applied") for i in range(1, 5)} <= plotted
    assert {("/quad/disturbance", f) for f in ("fx", "fy", "fz")} <= plotted
    (three_d,) = (c for panel, c in configs.items() if panel.startswith("3D!"))
    assert three_d["followTf"] == TF_CHILD_FRAME
    assert set(three_d["topics"]) == {TF_TOPIC}
    assert {f"frame:{TF_PARENT_FRAME}", f"frame:{TF_CHILD_FRAME}"} <= set(three_d["transforms"])
    assert [c["topicPath"] for panel, c in configs.items()
            if panel.startswith("RawMessages!")] == [SUMMARY_TOPIC]
