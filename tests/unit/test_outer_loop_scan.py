"""benchmarks/outer_loop_scan.py's choice of each kind's outer-loop bandwidth, on synthetic
scorecards, and the scan suite's gains against the closed forms its header derives."""

from __future__ import annotations

import importlib.util
import math
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def scan():
    spec = importlib.util.spec_from_file_location(
        "outer_loop_scan", ROOT / "benchmarks" / "outer_loop_scan.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_geometric_mean_is_over_the_tasks_the_default_flies(scan):
    """Ratios to w = 4 on the tasks where w = 4 has a mean (a task it fails on every run,
    NaN, is left out for every w); a w that fails every run of a scored task scores
    infinity; failures count over every task."""
    nan = math.nan
    by_w = {3.0: {"a": (2.0, 0), "b": (9.0, 0), "c": (nan, 4), "d": (nan, 4)},
            4.0: {"a": (1.0, 0), "b": (4.0, 0), "c": (1.0, 0), "d": (nan, 4)},
            5.0: {"a": (0.5, 1), "b": (1.0, 0), "c": (0.1, 0), "d": (1.0, 0)}}
    scored, scores = scan.score(by_w)
    assert scored == ["a", "b", "c"]
    assert scores[3.0][:2] == (8, math.inf)
    assert scores[4.0][:2] == (4, 1.0)
    assert scores[5.0][0] == 1
    assert scores[5.0][1] == pytest.approx((0.5 * 0.25 * 0.1) ** (1 / 3))


def test_the_pick_is_the_lowest_mean_that_fails_no_more_than_w4(scan):
    scores = {4.0: (2, 1.0, []), 5.0: (2, 0.7, []), 6.0: (3, 0.5, []), 3.0: (0, 1.4, [])}
    assert scan.pick(scores) == 5.0             # 6 fails one run more: not allowed
    scores[6.0] = (2, 0.5, [])
    assert scan.pick(scores) == 6.0


def test_the_scan_suites_gains_are_the_closed_forms_of_its_header():
    """(s + w)^2: k1 = w + 1, k2 = w - 1 (eq. 10: k1 + k2 = 2 w, 1 + k1 k2 = w^2); pid
    vel_kp = 2 w, pos_kp vel_kp = w^2; se3 k_v / m = 2 w, k_x / m = w^2 at m = 1.5 kg; and w = 4
    is Table II's k1 = 5, k2 = 3."""
    suite = tomllib.loads((ROOT / "scenarios" / "suites" / "outer_loop_scan.toml").read_text())
    mass = 1.5
    for name, table in suite["controllers"].items():
        w = float(name.split("_w")[1])
        g = table["gains"]
        if table["kind"] in ("intsm", "ntsm", "smc"):
            for k1, k2 in zip(g["k1"], g["k2"], strict=True):
                assert k1 + k2 == 2 * w and 1 + k1 * k2 == w * w
        elif table["kind"] == "pid":
            for kp, kv in zip(g["pos_kp"], g["vel_kp"], strict=True):
                assert kv == 2 * w and kp * kv == w * w
        else:
            for kx, kv in zip(g["kx"], g["kv"], strict=True):
                assert kv / mass == 2 * w and kx / mass == w * w
    assert suite["controllers"]["intsm_w4"]["gains"] == {"k1": [5.0] * 3, "k2": [3.0] * 3}
