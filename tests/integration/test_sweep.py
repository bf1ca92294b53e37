"""quad-vtol sweep: expansion, members equal single runs, failures recorded, executors agree."""

from __future__ import annotations

import csv
import itertools
import json
import math
import subprocess
import sys
import time

import numpy as np
import pytest

from quad_vtol.cli.main import main
from quad_vtol.log import read_log
from quad_vtol.studies.sweep import WALL_CLOCK_METRICS, expand, load_sweep

from ..conftest import ROOT, SCENARIOS, png_bytes

BASE = SCENARIOS / "case2_vtol_realistic.toml"

#: Short flights with one gust inside them (the base's gusts start at 5 s).
SHORT = '[set]\nsim.duration = 1.0\ndisturbance.wind.gust_times = [0.5]\n'


@pytest.fixture
def write_sweep(tmp_path):
    """Write a sweep file on BASE with the given body; return its path."""

    def write(body: str, head: str = f'base = "{BASE}"\n', name: str = "sweep.toml"):
        path = tmp_path / name
        path.write_text(head + body)
        return path

    return write


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def sweep(path, out, *extra: str) -> int:
    return main(["sweep", str(path), "--out", str(out), "--no-plots", *extra])


# ----------------------------------------------------------------------------- expansion
def test_grid_is_the_full_factorial_in_sorted_key_order(write_sweep):
    spec = load_sweep(write_sweep('[vary]\n"vehicle.mass" = [1.4, 1.6]\n'
                                  'controller.ks = [0.2, 0.3, 0.4]\n'
                                  'disturbance.wind.scale = [0.5, 1.5]\n'))
    tasks = expand(spec)
    assert spec.runs == 12 and [t.index for t in tasks] == list(range(12))
    keys = ("controller.ks", "disturbance.wind.scale", "vehicle.mass")   # sorted; last fastest
    expected = list(itertools.product([0.2, 0.3, 0.4], [0.5, 1.5], [1.4, 1.6]))
    assert [tuple(t.values[k] for k in keys) for t in tasks] == expected
    assert tasks[5].overrides[:3] == ("controller.ks=0.3", "disturbance.wind.scale=0.5",
                                      "vehicle.mass=1.6")
    seeds = [t.seed for t in tasks]
    assert len(set(seeds)) == 12
    assert all(t.overrides[-1] == f"sim.seed={t.seed}" for t in tasks)
    assert seeds == [t.seed for t in expand(spec)]


def test_random_draws_are_reproducible_from_the_seed_and_within_bounds(write_sweep):
    body = ('[vary]\nvehicle.mass = { uniform = [1.2, 1.8] }\n'
            'disturbance.wind.scale = { normal = [1.0, 0.1] }\n')
    a = expand(load_sweep(write_sweep("runs = 400\nseed = 7\n" + body, name="a.toml")))
    again = expand(load_sweep(write_sweep("runs = 400\nseed = 7\n" + body, name="b.toml")))
    other = expand(load_sweep(write_sweep("runs = 400\nseed = 8\n" + body, name="c.toml")))
    assert a == again
    mass = np.array([t.values["vehicle.mass"] for t in a])
    scale = np.array([t.values["disturbance.wind.scale"] for t in a])
    assert mass.min() >= 1.2 and mass.max() <= 1.8
    assert mass.min() < 1.22 and mass.max() > 1.78                # it covers the interval
    assert abs(scale.mean() - 1.0) < 0.02 and abs(scale.std() - 0.1) < 0.02
    assert not np.allclose(mass, [t.values["vehicle.mass"] for t in other])
    assert [t.seed for t in a] != [t.seed for t in other]
    # the draws are numpy's default_rng(seed), key by key in sorted order
    rng = np.random.default_rng(7)
    assert scale.tolist() == rng.normal(1.0, 0.1, 400).tolist()
    assert mass.tolist() == rng.uniform(1.2, 1.8, 400).tolist()


def test_grid_times_random_gives_each_grid_point_its_share_of_the_draws(write_sweep):
    tasks = expand(load_sweep(write_sweep(
        "runs = 6\n[vary]\nsim.tilt_limit = [0.5, 1.4]\nvehicle.mass = { uniform = [1, 2] }\n")))
    assert [t.values["sim.tilt_limit"] for t in tasks] == [0.5] * 3 + [1.4] * 3
    assert len({t.values["vehicle.mass"] for t in tasks}) == 6


# ----------------------------------------------------------------------------- running
def test_a_sweep_member_equals_the_single_run_with_its_set_values(write_sweep, tmp_path):
    path = write_sweep("runs = 2\nseed = 3\n" + SHORT + "[vary]\n"
                       "vehicle.mass = { uniform = [1.2, 1.8] }\n"
                       "disturbance.wind.scale = [0.5, 1.5]\n")
    assert sweep(path, tmp_path / "out", "--workers", "1", "--logs") == 0
    rows = read_csv(tmp_path / "out" / "runs.csv")
    assert [r["status"] for r in rows] == ["completed", "completed"]
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["executor"] == "local"         # batch hands a sweep with --logs to local
    for row in rows:
        log = tmp_path / f"single_{row['index']}.mcap"
        code = main(["run", str(BASE), "--out", str(log),
                     "--set", "sim.duration=1.0", "--set", "disturbance.wind.gust_times=[0.5]",
                     "--set", f"vehicle.mass={row['vehicle.mass']}",
                     "--set", f"disturbance.wind.scale={row['disturbance.wind.scale']}",
                     "--set", f"sim.seed={row['seed']}"])
        assert code == 0
        single = read_log(log).summary["metrics"]
        compared = [k for k in single if k not in WALL_CLOCK_METRICS]
        assert len(compared) > 20
        assert {k: float(row[k]) for k in compared} == {k: single[k] for k in compared}
        # the member's own log holds the same summary, and the gust at the varied amplitude
        member = read_log(tmp_path / "out" / "logs" / f"run_{int(row['index']):04d}.mcap")
        assert {k: member.summary["metrics"][k] for k in compared} == \
            {k: single[k] for k in compared}
        fx = member.topics["/quad/disturbance"]["fx"]
        assert fx.max() == pytest.approx(float(row["disturbance.wind.scale"]) * 1.0)
        # and says how it was made, as `run BASE --set ...` would: its overrides
        recorded = json.loads(member.metadata["scenario"]["overrides"])
        assert f"sim.seed={row['seed']}" in recorded and any(
            text.startswith("vehicle.mass=") for text in recorded)
    assert rows[0]["max_lateral_m"] != rows[1]["max_lateral_m"]   # the gust amplitude matters


def test_a_member_cut_short_by_an_interrupt_is_not_counted_as_finished(write_sweep, tmp_path):
    """With --workers 1 the member flying when Ctrl-C lands keeps its row, status
    "interrupted" (docs/sweeps.md), but it did not run to its end: summary.json's finished
    leaves it out (it counted it)."""
    stops = tmp_path / "stops.py"
    stops.write_text(
        "from quad_vtol.control.signals import ControlOutput\n"
        "class Stops:\n"
        "    kind = 'stops'\n"
        "    def __init__(self, params, model):\n"
        "        self.weight = model.mass * model.gravity_up[2]\n"
        "    def initial_state(self, obs, ref):\n"
        "        return ()\n"
        "    def step(self, t, state, obs, ref):\n"
        "        if t > 0.1:\n"
        "            raise KeyboardInterrupt  # as Ctrl-C landing in the flight\n"
        "        return ControlOutput((self.weight, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), {}), state\n")
    path = write_sweep(SHORT + f'controller.kind = "python"\ncontroller.path = "{stops}:Stops"\n'
                       '[vary]\n"sim.tilt_limit" = [1.0, 1.2]\n')
    assert sweep(path, tmp_path / "out", "--workers", "1", "--executor", "local") == 130
    rows = read_csv(tmp_path / "out" / "runs.csv")
    assert [r["status"] for r in rows] == ["interrupted"]
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["finished"] == 0 and summary["statuses"] == {"interrupted": 1}


def test_diverging_and_failing_members_are_recorded_and_the_rest_complete(write_sweep,
                                                                          tmp_path):
    broken = tmp_path / "broken_model.xml"         # there, but no MJCF: found when built
    broken.write_text("<mujoco><worldbody><body name='quad'/></worldbody></mujoco>")
    path = write_sweep(SHORT + '[vary]\nsim.tilt_limit = [0.001, 1.4]\n'
                       f'vehicle.model = ["scene.xml", "{broken}"]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "2"]) == 0
    rows = read_csv(out / "runs.csv")
    assert [r["index"] for r in rows] == ["0", "1", "2", "3"]          # sorted by index
    assert [r["status"] for r in rows] == ["diverged", "error", "completed", "error"]
    assert "tilt" in rows[0]["reason"] and "ModelError" in rows[1]["reason"]
    assert float(rows[2]["sim_time_s"]) == pytest.approx(1.0)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == 4 and summary["completed"] == 1
    assert summary["success_rate"] == 0.25
    assert summary["statuses"] == {"completed": 1, "diverged": 1, "error": 2}
    assert summary["physics_steps"] == 1000 + int(rows[0]["physics_steps"])
    assert summary["quad_steps_per_s"] == pytest.approx(summary["physics_steps"]
                                                        / summary["wall_s"])
    q = summary["quantiles"]["max_ez_m"]                              # completed run only
    assert q["p0"] == q["p100"] == float(rows[2]["max_ez_m"])
    plots = sorted(p.name for p in (out / "plots").iterdir())
    assert len(plots) == 8 and "max_ez_m_vs_sim.tilt_limit.png" in plots


def test_dask_executor_gives_the_same_csv_as_the_local_one(write_sweep, tmp_path):
    pytest.importorskip("dask.distributed")
    path = write_sweep("runs = 4\nseed = 11\n" + SHORT +
                       "[vary]\nvehicle.mass = { uniform = [1.2, 1.8] }\n")
    assert sweep(path, tmp_path / "local", "--workers", "1") == 0
    assert sweep(path, tmp_path / "dask", "--executor", "dask", "--workers", "2") == 0

    def table(name):
        return [{k: v for k, v in row.items() if k not in WALL_CLOCK_METRICS}
                for row in read_csv(tmp_path / name / "runs.csv")]

    local = table("local")
    assert [r["status"] for r in local] == ["completed"] * 4
    assert table("dask") == local


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(("body", "named"), [
    ("rusn = 3\n[vary]\nvehicle.mass = [1.5]\n", "rusn: unknown key"),
    ("[vary]\nvehicle.mas = [1.5]\n", "vary.vehicle.mas"),
    ("[vary]\nvehicle = [1.5]\n", "vary.vehicle"),
    ("runs = 4\n[vary]\nvehicle.mass = { uniform = [1.8, 1.2] }\n", "vary.vehicle.mass.uniform"),
    ("runs = 0\n[vary]\nvehicle.mass = { uniform = [1.2, 1.8] }\n", "runs"),
    ("runs = 3\n[vary]\nvehicle.mass = [1.4, 1.6]\n", "runs: the grid has 2 points"),
    ("[vary]\nvehicle.mass = { uniform = [1.2, 1.8] }\n", "runs"),
    ("runs = 2\n[vary]\ncontroller.p = { uniform = [3, 7] }\n", "vary.controller.p: run 0"),
    ("[vary]\nvehicle.mass = [1.5, -1.0]\n", "vary.vehicle.mass: run 1"),
    ("[vary]\nsim.seed = [1, 2]\n", "vary.sim.seed"),
    ("[vary]\nvehicle.mass = 1.5\n", "vary.vehicle.mass: expected a list of values"),
    ("[vary]\nvehicle.mass = true\n", "vary.vehicle.mass: expected a list of values"),
    ('[vary]\n"vehicle.mass" = [1.2]\nvehicle.mass = [1.7]\n', "vary.vehicle.mass: is given twice"),
    ('[set]\n"vehicle.mass" = 1.2\nvehicle.mass = 1.7\n[vary]\nvehicle.arm = [0.3]\n',
     "set.vehicle.mass: is given twice"),
    # a typo'd distribution: the value key, and what [vary] takes (found by a user test)
    ("runs = 2\n[vary]\nvehicle.mass = { triangular = [1, 2] }\n",
     "vary.vehicle.mass.triangular: 'vehicle.mass.triangular' is not a scenario key: "
     "'vehicle.mass' is a value, not a table (a [vary] value is a list of values, "
     "{uniform = [lo, hi]} or {normal = [mu, sigma]})"),
    ("[set]\nvehicle.mass = { x = 1 }\n[vary]\nvehicle.arm = [0.3]\n",
     "set.vehicle.mass.x: 'vehicle.mass.x' is not a scenario key: 'vehicle.mass' is a value, "
     "not a table\n"),
])
def test_bad_sweep_files_exit_2_naming_the_key(write_sweep, tmp_path, capsys, body, named):
    path = write_sweep(body)
    assert sweep(path, tmp_path / "out") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{path}: {named}" in err
    assert not (tmp_path / "out").exists()                  # nothing ran, nothing written


@pytest.mark.parametrize("address", ["bad", "", "tcp://host:notaport", "foo://127.0.0.1:8786",
                                     "tcp://[::1"])
def test_a_malformed_scheduler_address_is_bad_input_before_anything(write_sweep, tmp_path,
                                                                    capsys, address):
    """One line naming --scheduler and the expected form, exit 2, no folder (it was an
    internal error after the output folder had been made)."""
    path = write_sweep("[vary]\nvehicle.mass = [1.5]\n")
    assert sweep(path, tmp_path / "out", "--executor", "dask", "--scheduler", address) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--scheduler {address}: expected an address like" in err
    assert not (tmp_path / "out").exists()


def test_dasks_own_address_forms_are_taken():
    """tcp://HOST:PORT, and HOST:PORT (tcp by default, as Dask's Client takes it)."""
    from quad_vtol.studies.sweep.executors import _check_address

    for address in ("tcp://127.0.0.1:8786", "127.0.0.1:8786", "tcp://[::1]:8786"):
        _check_address(address)


def test_a_missing_base_and_a_non_empty_out_are_refused(write_sweep, tmp_path, capsys):
    assert sweep(write_sweep("[vary]\nvehicle.mass = [1.5]\n", head='base = "nope.toml"\n'),
                 tmp_path / "out") == 2
    assert "base: " in capsys.readouterr().err
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    path = write_sweep("[vary]\nsim.duration = [0.05]\n")
    assert sweep(path, out) == 2
    assert "--force" in capsys.readouterr().err
    assert sweep(path, out, "--force") == 0
    assert (out / "notes.txt").read_text() == "keep me" and (out / "runs.csv").exists()


def test_dask_executor_without_dask_names_the_extra(write_sweep, tmp_path, capsys,
                                                    monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)     # import fails
    path = write_sweep("[vary]\nvehicle.mass = [1.5]\n")
    assert sweep(path, tmp_path / "out", "--executor", "dask") == 2
    assert "pip install 'quad-vtol[dask]'" in capsys.readouterr().err


def test_batch_executor_gives_the_same_csv_as_the_local_one(write_sweep, tmp_path):
    """Members flown together (the default executor: one controller call per period for the
    whole batch, gains differing per member) give the rows of members flown one by one, bit
    for bit: also a member that diverges mid-batch and drops out, and the batch after it."""
    path = write_sweep(
        'runs = 4\nseed = 3\n' + SHORT +
        '[vary]\n"vehicle.mass" = { uniform = [1.3, 1.7] }\n'
        '"controller.ks" = [[0.3, 0.3, 0.05], [0.5, 0.5, 0.1]]\n'
        '"disturbance.torque.scale" = [[1.0, 1.0, 1.0], [60.0, 60.0, 0.0]]\n')  # 2nd flips
    assert sweep(path, tmp_path / "local", "--executor", "local", "--workers", "1") == 0
    assert sweep(path, tmp_path / "batch", "--workers", "1") == 0
    local, batch = (read_csv(tmp_path / name / "runs.csv") for name in ("local", "batch"))
    assert len(local) == len(batch) == 4
    assert {r["status"] for r in batch} == {"completed", "diverged"}
    for a, b in zip(local, batch, strict=True):
        for key in a:
            if key not in WALL_CLOCK_METRICS:
                assert a[key] == b[key], key


def test_a_batch_that_cannot_be_formed_flies_its_members_one_by_one(write_sweep, tmp_path):
    broken = tmp_path / "broken_model.xml"         # there, but no MJCF: found when built
    broken.write_text("<mujoco><worldbody><body name='quad'/></worldbody></mujoco>")
    path = write_sweep(SHORT + f'[vary]\nvehicle.model = ["scene.xml", "{broken}"]\n')
    assert sweep(path, tmp_path / "out", "--workers", "1") == 0
    rows = read_csv(tmp_path / "out" / "runs.csv")
    assert [r["status"] for r in rows] == ["completed", "error"]
    assert "ModelError" in rows[1]["reason"]


def test_a_member_that_starts_in_the_ground_is_refused_before_anything_flies(
        write_sweep, tmp_path, capsys):
    """A start attitude that puts a rotor in the ground (0.5 rad of roll on the gear) is bad
    input, found when the members are checked: exit 2, one line naming the run and the key,
    nothing written."""
    path = write_sweep(SHORT + '[vary]\ninitial.attitude = [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], '
                       '[0.01, 0.0, 0.0]]\n')
    assert sweep(path, tmp_path / "out", "--workers", "1") == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "vary.initial.attitude: run 1:" in err and "rotor1" in err
    assert not (tmp_path / "out" / "runs.csv").exists()


def test_batches_share_the_work_and_fit_in_memory(write_sweep):
    """Compatible members are cut into batches that give every worker one, at most
    BATCH_SIZE, and small enough that the workers' batches in flight hold at most
    MEMORY_SHARE of the memory; members whose plants differ never share a batch, members whose
    controllers differ do."""
    from pathlib import Path

    from quad_vtol.scenario.params import load_scenario
    from quad_vtol.studies.sweep import BATCH_SIZE, batches, member_row_bytes
    from quad_vtol.studies.sweep.executors import MEMORY_SHARE

    spec = load_sweep(write_sweep('runs = 10\nseed = 1\n' + SHORT +
                                  '[vary]\n"vehicle.mass" = { uniform = [1.3, 1.7] }\n'))
    tasks = expand(spec)
    row_bytes = member_row_bytes(load_scenario(Path(spec.base), tasks[0].overrides))
    plenty = 10**12
    work, failed = batches(tasks, Path(spec.base), workers=2, memory=plenty)
    assert failed == [] and [len(b) for b in work] == [5, 5]
    assert [t.index for b in work for t in b] == list(range(10))
    assert [len(b) for b in batches(tasks, Path(spec.base), 1, memory=plenty)[0]] == [10]
    assert BATCH_SIZE >= 10
    tight = math.ceil(2 * row_bytes * 3 / MEMORY_SHARE)   # room for 3 members per worker
    assert [len(b) for b in batches(tasks, Path(spec.base), 2, memory=tight)[0]] == [3, 3, 3, 1]
    spec = load_sweep(write_sweep(SHORT + '[vary]\ncontroller.switching = ["sgn", "sat"]\n'
                                  'sim.tilt_limit = [1.0, 1.2]\n', name="mixed.toml"))
    work, _ = batches(expand(spec), Path(spec.base), workers=1, memory=plenty)
    assert sorted(len(b) for b in work) == [2, 2]           # the plant's settings split them
    assert all(len({t.values["sim.tilt_limit"] for t in b}) == 1 for b in work)
    # the controllers' do not: each flies its own members of the batch plant
    assert all(len({t.values["controller.switching"] for t in b}) == 2 for b in work)


def test_a_groups_members_are_cut_into_batches_by_controller_kind(write_sweep):
    """Members that share a plant are ordered by controller kind before they are cut, so
    each batch holds as few controllers as it can (each costs its own fixed time per
    period); within a kind the order is kept."""
    from pathlib import Path

    from quad_vtol.studies.sweep import batches
    from quad_vtol.studies.sweep.executors import by_controller

    assert by_controller(list("abcdef"), ["pid", "se3", "pid", "intsm", "se3", "pid"]) == [
        "a", "c", "f", "b", "e", "d"]
    spec = load_sweep(write_sweep(SHORT + '[vary]\ncontroller.kind = ["pid", "se3"]\n'
                                  '"vehicle.mass" = [1.4, 1.5, 1.6]\n', name="kinds.toml"))
    grid = expand(spec)                                    # pid x 3, then se3 x 3
    tasks = [grid[i] for i in (0, 3, 1, 4, 2, 5)]          # interleaved, as a benchmark's
    work, _ = batches(tasks, Path(spec.base), workers=2, memory=10**12)
    assert [[t.index for t in b] for b in work] == [[0, 1, 2], [3, 4, 5]]
    assert [{t.values["controller.kind"] for t in b} for b in work] == [{"pid"}, {"se3"}]


def test_an_in_process_batch_sweep_lets_its_row_memory_go(write_sweep):
    """With one worker the batches fly in this process on one kept RowMemory; it is released
    when the sweep ends (a library user's process does not keep gigabytes of rows)."""
    from pathlib import Path

    from quad_vtol.studies.sweep import members
    from quad_vtol.studies.sweep.executors import execute_batch

    spec = load_sweep(write_sweep('runs = 3\nseed = 1\n' + SHORT +
                                  '[vary]\n"vehicle.mass" = { uniform = [1.3, 1.7] }\n'))
    seen = []
    rows = execute_batch(expand(spec), Path(spec.base), 1, None,
                         lambda row: seen.append(members._ROW_MEMORY[:]))
    assert len(rows) == 3 and all(r["status"] == "completed" for r in rows)
    assert seen and all(len(kept) == 1 for kept in seen)   # kept while the batches fly
    assert members._ROW_MEMORY == []                       # and let go after


def test_an_interrupt_while_plotting_keeps_every_row_and_says_so(write_sweep, tmp_path,
                                                                 monkeypatch, capsys):
    import quad_vtol.studies.sweep.runner as runner

    def interrupted(*_args, **_kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "plot_sweep", interrupted)
    path = write_sweep(SHORT + '[vary]\n"vehicle.mass" = [1.4, 1.6]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 130
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] == "plots" and summary["finished"] == 2
    assert len(read_csv(out / "runs.csv")) == 2
    assert sorted(p.name for p in out.iterdir()) == ["runs.csv", "summary.json"]
    capsys.readouterr()


def test_a_forced_sweep_leaves_no_plot_of_the_sweep_before(write_sweep, tmp_path,
                                                           monkeypatch, capsys):
    """--force into an earlier sweep's folder: once this sweep has drawn its own plots, the
    earlier one's (another varied key) go; a file of the user's in plots/ stays. Cut while
    flying or while drawing, this sweep's tables go to out/interrupted and the earlier sweep
    stays as it was, its plots included (until 2026-12-25 a cut sweep replaced its tables
    and removed its plots: a finished sweep was lost to an interrupted one)."""
    import quad_vtol.studies.sweep.runner as runner

    out = tmp_path / "out"
    first = write_sweep(SHORT + '[vary]\n"vehicle.mass" = [1.4, 1.6]\n', name="first.toml")
    assert main(["sweep", str(first), "--out", str(out), "--workers", "1"]) == 0
    before = sorted(p.name for p in (out / "plots").iterdir())
    assert len(before) == 4 and all("_vs_vehicle.mass" in name for name in before)
    (out / "plots" / "notes.txt").write_text("mine")
    second = write_sweep(SHORT + '[vary]\n"sim.tilt_limit" = [1.0, 1.1]\n', name="second.toml")
    assert main(["sweep", str(second), "--out", str(out), "--workers", "1", "--force"]) == 0
    after = sorted(p.name for p in (out / "plots").iterdir())
    assert after == sorted(["notes.txt",
                            *(n.replace("vehicle.mass", "sim.tilt_limit") for n in before)])

    def interrupted(*_args, **_kwargs):
        raise KeyboardInterrupt

    assert main(["sweep", str(first), "--out", str(out), "--workers", "1", "--force"]) == 0
    earlier = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    for cut, kept in (("plot_sweep", "interrupted"), ("EXECUTORS", "interrupted-1")):
        if cut == "plot_sweep":
            monkeypatch.setattr(runner, "plot_sweep", interrupted)
        else:
            monkeypatch.setitem(runner.EXECUTORS, "batch", interrupted)
        assert main(["sweep", str(second), "--out", str(out), "--workers", "1", "--force"]) == 130
        monkeypatch.undo()
        assert f"what was made is in {out / kept}" in capsys.readouterr().err
        assert {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()
                and not p.relative_to(out).parts[0].startswith("interrupted")} == earlier, cut
        summary = json.loads((out / kept / "summary.json").read_text())
        assert summary["interrupted"] == ("plots" if cut == "plot_sweep" else True), cut
        assert summary["finished"] == (2 if cut == "plot_sweep" else 0), cut
    assert not [p for p in out.iterdir() if p.name.startswith(".new-")]
    capsys.readouterr()


def test_a_forced_sweep_with_logs_replaces_the_earlier_logs_only_when_it_has_flown(
        write_sweep, tmp_path, monkeypatch, capsys):
    """--force --logs over an earlier sweep with logs: the members' logs are made beside the
    earlier ones and moved over them only when every member has flown; cut short, the
    earlier logs stay byte for byte and the new ones are kept in out/interrupted."""
    import quad_vtol.studies.sweep.runner as runner
    from quad_vtol.log import read_log

    out = tmp_path / "out"
    first = write_sweep(SHORT + '[vary]\n"vehicle.mass" = [1.4, 1.6]\n', name="first.toml")
    second = write_sweep(SHORT.replace("1.0", "0.5") + '[vary]\n"vehicle.mass" = [1.5, 1.7]\n',
                         name="second.toml")
    args = ["--out", str(out), "--workers", "1", "--logs", "--no-plots"]
    assert main(["sweep", str(first), *args]) == 0
    earlier = {p.name: p.read_bytes() for p in (out / "logs").iterdir()}
    assert sorted(earlier) == ["run_0000.mcap", "run_0001.mcap"]

    original = runner.write_outputs

    def cut_once_flown(*args, **kwargs):
        """Every member flown and logged, the tables written: then Ctrl-C."""
        original(*args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "write_outputs", cut_once_flown)
    assert main(["sweep", str(second), *args, "--force"]) == 130
    monkeypatch.undo()
    assert {p.name: p.read_bytes() for p in (out / "logs").iterdir()} == earlier
    kept = out / "interrupted" / "logs"
    assert sorted(p.name for p in kept.iterdir()) == sorted(earlier)
    assert all(read_log(kept / name).complete and (kept / name).read_bytes() != earlier[name]
               for name in earlier)
    assert main(["sweep", str(second), *args, "--force"]) == 0
    replaced = {p.name: p.read_bytes() for p in (out / "logs").iterdir()}
    assert sorted(replaced) == sorted(earlier) and all(
        replaced[name] != earlier[name] for name in earlier)
    assert not [p for p in out.iterdir() if p.name.startswith(".new-")]
    capsys.readouterr()


def test_a_signal_while_a_forced_sweep_is_moved_into_place_leaves_it_finished(
        write_sweep, tmp_path, monkeypatch):
    """Ctrl-C that lands while the finished sweep replaces the earlier one (deferred until
    the move is done) ends the call with KeyboardInterrupt and the new sweep in place,
    marked finished (until 2026-12-25 the handler wrote into the emptied staging folder:
    FileNotFoundError)."""
    import os
    import signal

    import quad_vtol.studies.sweep.runner as runner
    from quad_vtol.studies.sweep import load_sweep, run_sweep

    out = tmp_path / "out"
    first = write_sweep(SHORT + '[vary]\n"vehicle.mass" = [1.4]\n', name="first.toml")
    second = write_sweep(SHORT + '[vary]\n"vehicle.mass" = [1.6, 1.7]\n', name="second.toml")
    run_sweep(load_sweep(first), out, workers=1)
    adopt = runner.adopt_staged

    def signalled(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)
        return adopt(*args, **kwargs)

    monkeypatch.setattr(runner, "adopt_staged", signalled)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(load_sweep(second), out, workers=1, force=True)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["finished"] == 2 and "interrupted" not in summary
    assert sorted(p.name for p in out.iterdir()) == ["plots", "runs.csv", "summary.json"]


def test_drop_plots_removes_only_a_sweeps_own_figures(tmp_path):
    """Named METRIC_vs_KEY.png with a scenario key, and a PNG figure quad_vtol drew: a
    user's figure with another name, a user's image (a PNG without quad_vtol's stamp) with a
    sweep's name, a file that is not a PNG, a link, and a linked plots/ folder stay."""
    from quad_vtol.paths import PNG_METADATA
    from quad_vtol.studies.sweep.outputs import drop_plots

    png = png_bytes(*PNG_METADATA.items())
    plots = tmp_path / "plots"
    plots.mkdir()
    (plots / "max_ez_m_vs_vehicle.mass.png").write_bytes(png)          # a sweep's: goes
    (plots / "max_tilt_rad_vs_controller.params.kp.png").write_bytes(png)   # goes
    kept = {"max_ez_m_vs_my_thesis.png": png, "max_lateral_m_vs_sim.tilt_limit.png": b"notes",
            "other.png": png, "saturation_fraction_vs_sim.tilt_limit.png": png_bytes(),
            "max_tilt_rad_vs_sim.tilt_limit.png": png_bytes(("Software", "matplotlib"))}
    for name, data in kept.items():
        (plots / name).write_bytes(data)
    outside = tmp_path / "mine"
    outside.mkdir()
    (outside / "max_ez_m_vs_vehicle.mass.png").write_bytes(png)
    (plots / "saturation_fraction_vs_vehicle.mass.png").symlink_to(
        outside / "max_ez_m_vs_vehicle.mass.png")
    drop_plots(plots)
    assert sorted(p.name for p in plots.iterdir()) == sorted(
        [*kept, "saturation_fraction_vs_vehicle.mass.png"])
    linked = tmp_path / "linked"
    linked.mkdir()
    (linked / "plots").symlink_to(outside)
    drop_plots(linked / "plots")
    assert (outside / "max_ez_m_vs_vehicle.mass.png").read_bytes() == png


def test_a_sweep_never_logs_over_a_users_file_or_through_a_linked_logs_folder(
        write_sweep, tmp_path, capsys):
    """--logs --force: a file of the user's named as a member's log (not a run log), or a
    logs/ that links elsewhere, is refused before anything runs (exit 2), and kept; without
    --logs the folder is not the sweep's business."""
    path = write_sweep(SHORT + '[vary]\n"sim.tilt_limit" = [1.0]\n')
    out = tmp_path / "out"
    (out / "logs").mkdir(parents=True)
    mine = out / "logs" / "run_0000.mcap"
    mine.write_text("precious")
    args = ["sweep", str(path), "--out", str(out), "--force", "--workers", "1", "--no-plots"]
    assert main([*args, "--logs"]) == 2
    assert "is not a finished quad-vtol run log" in capsys.readouterr().err
    assert mine.read_text() == "precious" and not (out / "runs.csv").exists()
    elsewhere = tmp_path / "elsewhere"
    (out / "logs").rename(elsewhere)
    (out / "logs").symlink_to(elsewhere)
    assert main([*args, "--logs"]) == 2
    assert "is a link" in capsys.readouterr().err
    assert sorted(p.name for p in elsewhere.iterdir()) == ["run_0000.mcap"]
    assert (elsewhere / "run_0000.mcap").read_text() == "precious"
    assert main(args) == 0 and (elsewhere / "run_0000.mcap").read_text() == "precious"
    capsys.readouterr()


@pytest.mark.parametrize(("name", "mine"), [("runs.csv", "name,score\nalice,3\n"),
                                           ("summary.json", '{"mine": 1}\n'),
                                           ("runs.csv", None)])          # None: a folder
def test_force_never_writes_its_tables_over_a_users_file(write_sweep, tmp_path, capsys, name,
                                                          mine):
    """--force replaces only an earlier sweep's runs.csv and summary.json: a user's file
    under either name, or a folder there, is refused before any member flies (exit 2), and
    kept (it was overwritten, or the folder found only after every run)."""
    path = write_sweep(SHORT + '[vary]\n"sim.tilt_limit" = [1.0]\n')
    out = tmp_path / "out"
    out.mkdir()
    if mine is None:
        (out / name).mkdir()
    else:
        (out / name).write_text(mine)
    assert sweep(path, out, "--force", "--workers", "1") == 2
    assert "--out" in capsys.readouterr().err
    assert len(list(out.iterdir())) == 1
    if mine is not None:
        assert (out / name).read_text() == mine
        (out / name).unlink()
        assert sweep(path, out, "--workers", "1") == 0 and sweep(path, out, "--force",
                                                                 "--workers", "1") == 0
    capsys.readouterr()


def test_a_sweep_never_draws_over_a_users_file_or_through_a_linked_plots_folder(
        write_sweep, tmp_path, capsys):
    """With --force, a file of the user's named as one of the sweep's plots (not a PNG, or
    a PNG image quad_vtol did not draw), or a plots/ that links elsewhere, is refused before
    anything runs (exit 2), and kept."""
    path = write_sweep(SHORT + '[vary]\n"sim.tilt_limit" = [1.0]\n')
    out = tmp_path / "out"
    (out / "plots").mkdir(parents=True)
    mine = out / "plots" / "max_ez_m_vs_sim.tilt_limit.png"
    mine.write_text("my notes")
    assert main(["sweep", str(path), "--out", str(out), "--force", "--workers", "1"]) == 2
    assert "is not a PNG figure quad_vtol drew" in capsys.readouterr().err
    assert mine.read_text() == "my notes" and not (out / "runs.csv").exists()
    mine.write_bytes(png_bytes())                         # a user's image of that name
    assert main(["sweep", str(path), "--out", str(out), "--force", "--workers", "1"]) == 2
    assert "is not a PNG figure quad_vtol drew" in capsys.readouterr().err
    assert mine.read_bytes() == png_bytes() and not (out / "runs.csv").exists()
    elsewhere = tmp_path / "elsewhere"
    (out / "plots").rename(elsewhere)
    (out / "plots").symlink_to(elsewhere)
    mine = elsewhere / "max_ez_m_vs_sim.tilt_limit.png"
    mine.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(8))
    assert main(["sweep", str(path), "--out", str(out), "--force", "--workers", "1"]) == 2
    assert "is a link" in capsys.readouterr().err
    assert mine.read_bytes() == b"\x89PNG\r\n\x1a\n" + bytes(8)
    assert main(["sweep", str(path), "--out", str(out), "--force", "--workers", "1",
                 "--no-plots"]) == 0                       # no plots: nothing to draw there
    assert mine.read_bytes() == b"\x89PNG\r\n\x1a\n" + bytes(8)
    capsys.readouterr()


def test_a_sweep_killed_outright_leaves_its_finished_rows_in_a_journal(write_sweep, tmp_path):
    """With --workers 1 the members fly in the sweep's own process, so SIGKILL (or a native
    crash) ends it before runs.csv is written: the rows that had finished are in
    runs.<random>.partial.jsonl, one JSON object a line (they were lost); a sweep that ends
    removes its journal."""
    path = write_sweep("runs = 40\n" + SHORT
                       + '[vary]\n"vehicle.mass" = { uniform = [1.4, 1.6] }\n')
    out = tmp_path / "out"
    assert sweep(path, tmp_path / "done", "--workers", "1") == 0
    assert not list((tmp_path / "done").glob("*.jsonl"))
    proc = subprocess.Popen([sys.executable, "-m", "quad_vtol.cli", "sweep", str(path),
                             "--out", str(out), "--workers", "1", "--no-plots",
                             "--executor", "local"], cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    journal = []
    while time.monotonic() < deadline and proc.poll() is None:
        journal = list(out.glob("runs.*.partial.jsonl"))
        if journal and journal[0].read_text().count("\n") >= 3:
            break
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    assert journal and not (out / "runs.csv").exists()
    rows = [json.loads(line) for line in journal[0].read_text().splitlines()]
    assert len(rows) >= 3 and all(r["status"] == "completed" for r in rows)
    assert {"index", "seed", "vehicle.mass", "rms_ez_m"} <= set(rows[0])


def test_the_batch_executor_in_process_journals_each_row_as_its_member_ends(
        write_sweep, tmp_path):
    """--workers 1 with the default executor: a user controller that does not stack flies
    its members one after another inside one unit of work; the last kills the process, and
    the three rows before it are in the journal (until 2026-12-25 the unit's rows were
    reported only when all of it had flown: none was kept)."""
    controller = ROOT / "tests" / "fixtures" / "bad_controllers.py"
    path = write_sweep('[set]\nsim.duration = 0.2\ncontroller.kind = "python"\n'
                       f'controller.path = "{controller}:KillsItsProcess"\n'
                       '[vary]\n"controller.params.die" = [0, 0, 0, 1]\n')
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "quad_vtol.cli", "sweep", str(path), "--out",
                           str(out), "--workers", "1", "--no-plots"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == -9, proc.stderr              # SIGKILL: no runs.csv written
    (journal,) = out.glob("runs.*.partial.jsonl")
    rows = [json.loads(line) for line in journal.read_text().splitlines()]
    assert [(r["index"], r["status"]) for r in rows] == [(i, "completed") for i in range(3)]


def test_a_sweep_that_fails_leaves_no_journal_of_nothing_and_a_folder_of_journals_is_empty(
        write_sweep, tmp_path, capsys):
    """The journal is made at the first row: a sweep that fails before any (an unreachable
    scheduler) leaves its folder as empty as before, so a rerun into it is not refused;
    a folder holding only the journals of killed sweeps counts as empty too (they stay)."""
    from quad_vtol.studies.sweep.outputs import RowJournal

    path = write_sweep(SHORT + '[vary]\n"vehicle.mass" = [1.5]\n')
    out = tmp_path / "out"
    out.mkdir()
    journal = RowJournal(out)
    assert journal.path is None and list(out.iterdir()) == []      # nothing before a row
    journal.add({"index": 0, "status": "completed"})
    journal._file.close()                                          # as SIGKILL leaves it
    left = journal.path
    assert sweep(path, out, "--workers", "1") == 0
    assert left.is_file() and (out / "runs.csv").is_file()
    capsys.readouterr()


def test_a_sweep_or_benchmark_refused_by_its_executor_leaves_no_folder_it_made(
        write_sweep, tmp_path, monkeypatch, capsys):
    """An executor that fails before any row with bad input (an unreachable scheduler,
    exit 2) leaves no --out folder behind when the command made it (until 2026-12-25 an
    empty one stayed); a folder that was there before stays."""
    import quad_vtol.studies.benchmark.runner as bench_runner
    import quad_vtol.studies.sweep.runner as runner
    from quad_vtol.errors import QuadVtolError

    def unreachable(*_args, **_kwargs):
        raise QuadVtolError("--scheduler tcp://127.0.0.1:1: cannot connect (refused)")

    monkeypatch.setitem(runner.EXECUTORS, "batch", unreachable)
    monkeypatch.setattr(bench_runner, "run_members", unreachable)
    path = write_sweep(SHORT + '[vary]\n"vehicle.mass" = [1.5]\n')
    suite = ROOT / "scenarios" / "suites" / "robust.toml"
    for argv in (["sweep", str(path)], ["benchmark", str(suite), "--quick"]):
        out = tmp_path / "new" / argv[0]
        assert main([*argv, "--out", str(out), "--workers", "1"]) == 2
        assert "cannot connect" in capsys.readouterr().err
        assert not out.exists()
        out.mkdir(parents=True)
        assert main([*argv, "--out", str(out), "--workers", "1"]) == 2
        assert out.is_dir() and list(out.iterdir()) == []
    capsys.readouterr()


def test_after_a_worker_dies_only_the_units_it_had_begun_fly_alone():
    """Unit 0 kills its worker at once; the pool breaks with units queued that no worker had
    begun. Those go to a fresh pool as they were (a few processes for many units); only the
    begun ones fly each in a process of its own, and only unit 0 is an error row."""
    from quad_vtol.studies.sweep.executors import execute_pool
    from quad_vtol.studies.sweep.spec import Task
    from tests.fixtures.pool_work import fly

    work = [[Task(index=i, seed=i, overrides=(), values={})] for i in range(12)]
    rows: list[dict] = []
    execute_pool(work, fly, (), 2, rows.append)
    by_index = {row["index"]: row for row in rows}
    assert sorted(by_index) == list(range(12)) and len(rows) == 12
    assert by_index[0]["status"] == "error" and "its process died" in by_index[0]["reason"]
    assert all(by_index[i]["status"] == "completed" for i in range(1, 12))
    pids = {by_index[i]["pid"] for i in range(1, 12)}
    assert len(pids) < 11          # not one process per unit: the queued ones were batched


def test_a_failing_report_of_a_batch_row_is_raised_not_taken_for_a_batch_failure(tmp_path):
    """run_batch_members' report callback raising (the journal on a full disk) propagates
    at once: the batch is not flown again member by member as if it had failed."""
    import errno

    from quad_vtol.studies.sweep.members import run_batch_members
    from quad_vtol.studies.sweep.spec import Task

    calls = []

    def full_disk(row):
        calls.append(row["index"])
        raise OSError(errno.ENOSPC, "No space left on device")

    members = [(BASE, Task(index=i, seed=i, overrides=("sim.duration=0.05",), values={}))
               for i in range(2)]
    with pytest.raises(OSError, match="No space left"):
        run_batch_members(members, report=full_disk)
    assert calls == [0]


def test_a_forced_sweep_that_crashes_after_its_runs_says_where_it_kept_them(
        write_sweep, tmp_path, monkeypatch, capsys):
    """--force over an earlier sweep, the plots failing (a full disk, say) once every member
    has flown: exit 1 with one line that says where the new rows are (out/unfinished: not an
    interrupt), and the earlier sweep byte for byte."""
    import quad_vtol.studies.sweep.runner as runner

    out = tmp_path / "out"
    first = write_sweep(SHORT + '[vary]\n"vehicle.mass" = [1.4, 1.6]\n', name="first.toml")
    assert main(["sweep", str(first), "--out", str(out), "--workers", "1"]) == 0
    earlier = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}

    def full_disk(*_args, **_kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(runner, "plot_sweep", full_disk)
    capsys.readouterr()
    assert main(["sweep", str(first), "--out", str(out), "--workers", "1", "--force"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err, err
    assert err.rstrip().endswith(f"; what was made is kept in {out / 'unfinished'}"), err
    now = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()
           and p.relative_to(out).parts[0] != "unfinished"}
    assert now == earlier
    assert (out / "unfinished" / "runs.csv").is_file()
