"""The paper's controller without its protections: when does it diverge? (docs/controllers.md)

    python benchmarks/probe_unprotected.py

Flies ``scenarios/case2_vtol_realistic.toml`` (one-sided rotors limited to 7.36 N, 30 ms lag,
the paper's torque disturbance and gusts) with the four protections of docs/controllers.md
removed (``max_tilt``, ``yaw_frame``, ``reference_filter``, ``estimator_bound``: the paper),
starting level 1 m up, on four references: a 1 m step along x, along y, a 1 rad yaw step (all
at t = 0, ``waypoints``) and a circle of radius 1 m at 0.31 m/s with the tangent yaw. Each once
with the scenario's feasible sliding gains (K_s = 0.3, 0.3, 0.05 N m, sat) and once with
Table II's K_s = 3 N m and sgn switching. Prints, per case, the status and the time the run
stopped (tilt beyond ``sim.tilt_limit``, 1.4 rad), with no log written.
"""

from __future__ import annotations

import copy
from pathlib import Path

from quad_vtol.scenario.loading import read_toml, scenario_from_dict
from quad_vtol.sim.flight import Flight

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "case2_vtol_realistic.toml"
PROTECTIONS = ("max_tilt", "yaw_frame", "reference_filter", "reference_filter_yaw",
               "estimator_bound")
STEP = {"kind": "waypoints", "interpolation": "step", "times": [0.0]}
REFERENCES = {
    "1 m step along x": {**STEP, "waypoints": [[1.0, 0.0, 0.0, 0.0]]},
    "1 m step along y": {**STEP, "waypoints": [[0.0, 1.0, 0.0, 0.0]]},
    "1 rad yaw step": {**STEP, "waypoints": [[0.0, 0.0, 0.0, 1.0]]},
    "circle, 0.31 m/s, tangent yaw": {"kind": "circle", "radius": 1.0, "speed": 0.31,
                                      "yaw": "tangent"},
}
GAINS = {
    "feasible K_s, sat": {},
    "Table II K_s = 3, sgn": {"ks": [3.0, 3.0, 3.0], "switching": "sgn"},
}
DURATION_S = 20.0


def unprotected(reference: dict, gains: dict) -> dict:
    """The realistic scenario as nested dicts, its protections removed, this reference and
    these controller keys, level 1 m up."""
    data = copy.deepcopy(read_toml(SCENARIO))
    for key in PROTECTIONS:
        data["controller"].pop(key, None)
    if gains.get("switching") == "sgn":
        data["controller"].pop("boundary_layer", None)  # a key of sat switching only
    data["controller"].update(gains)
    data["reference"] = reference
    data["initial"] = {"position": [0.0, 0.0, 1.0], "attitude": [0.0, 0.0, 0.0]}
    data["sim"]["duration"] = DURATION_S
    return data


def main() -> None:
    print("| reference | gains | status | stopped at (s) |")
    print("|---|---|---|---|")
    for ref_name, reference in REFERENCES.items():
        for gain_name, gains in GAINS.items():
            scenario = scenario_from_dict(unprotected(reference, gains), str(SCENARIO))
            result = Flight.mujoco(scenario).run()
            print(f"| {ref_name} | {gain_name} | {result.status} | "
                  f"{result.metrics['sim_time_s']:.3f} |")


if __name__ == "__main__":
    main()
