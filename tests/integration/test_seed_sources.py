"""seed_sources: a scenario's flight depends on sim.seed exactly where it says so. Two seeds
flown 0.3 s: the same rows where no table draws from the seed, different rows where Dryden's
noise or the sensors' noise and bias walks do; and the benchmark warns, before flying, of a
task whose seeds would fly one flight."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from quad_vtol.cli.main import main
from quad_vtol.scenario.params import load_scenario
from quad_vtol.sim.flight import SEEDED_SENSOR_KEYS, Flight, seed_sources
from quad_vtol.studies.benchmark import load_suite, unvaried_tasks

from ..conftest import SCENARIOS

QUIET = tuple(f"sensors.{key}=0.0" for key in SEEDED_SENSOR_KEYS)


def _states(base: str, overrides: tuple[str, ...], seed: int) -> np.ndarray:
    scenario = load_scenario(SCENARIOS / base, (*overrides, "sim.duration=0.3",
                                                f"sim.seed={seed}"))
    return Flight.mujoco(scenario).run().trajectory.block("state").copy()


@pytest.mark.parametrize(("base", "overrides", "sources"), [
    ("case2_vtol.toml", (), ()),
    ("crazyflie_hover_turbulence.toml", (), ("disturbance.wind",)),
    ("sensor_noise_delay.toml", (), ("sensors",)),
    ("sensor_noise_delay.toml", QUIET, ()),          # latency and fixed biases: no draw
    ("sensor_noise_delay.toml", (*QUIET, "sensors.rate_bias_walk=[0, 0, 4e-5]"), ("sensors",)),
    ("crazyflie_hover_turbulence.toml", ("disturbance.wind.intensity='explicit'",
                                         "disturbance.wind.sigma=[0, 0, 0]"), ()),
])
def test_a_flight_depends_on_the_seed_exactly_where_seed_sources_says(base, overrides,
                                                                       sources):
    scenario = load_scenario(SCENARIOS / base, overrides)
    assert seed_sources(scenario) == sources
    same = np.array_equal(_states(base, overrides, 1), _states(base, overrides, 2))
    assert same == (not sources)


SUITE = """
seed = 1
seeds = 3

[controllers.smc]
kind = "smc"

[tasks.same]
scenario = "case2.toml"
[tasks.same.set]
"sim.duration" = 0.05

[tasks.drawn]
scenario = "case2.toml"
[tasks.drawn.set]
"sim.duration" = 0.05
[tasks.drawn.vary]
"vehicle.mass" = { uniform = [1.4, 1.6] }

[tasks.noisy]
scenario = "case2.toml"
[tasks.noisy.set]
"sim.duration" = 0.05
"sensors.enabled" = true
"sensors.position_noise" = 0.001

[tasks.once]
scenario = "case2.toml"
seeds = 1
[tasks.once.set]
"sim.duration" = 0.05
"""


def test_the_benchmark_warns_before_flying_of_a_task_whose_seeds_fly_one_flight(
        tmp_path, capsys):
    """Only 'same' (three seeds, nothing drawn, no seeded table) is warned of; a drawn key,
    sensor noise or a single seed is not. The warning comes before the runs, on stderr, and
    the benchmark still flies."""
    shutil.copy(SCENARIOS / "case2_vtol.toml", tmp_path / "case2.toml")
    path = tmp_path / "suite.toml"
    path.write_text(SUITE)
    assert [t.name for t in unvaried_tasks(load_suite(path))] == ["same"]
    code = main(["benchmark", str(path), "--out", str(tmp_path / "out"), "--executor", "local",
                 "--workers", "1", "--no-report"])
    err = capsys.readouterr().err
    assert code == 0
    warnings = [line for line in err.splitlines() if "warning:" in line]
    assert len(warnings) == 1 and "tasks.same draws nothing per seed" in warnings[0]
    assert "its 3 seeds fly one flight per controller" in warnings[0]
    assert "warning:" in err.splitlines()[0]                # before the first run's progress
