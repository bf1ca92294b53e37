"""quad-vtol benchmark: suite parsing, bad suites, common random numbers, a member equals its
single run, --quick end to end (tables, page), Ctrl-C keeps the finished rows, the output
folder's check, the dask executor."""

from __future__ import annotations

import csv
import json
import math
import shutil
import subprocess
import time

import pytest

from quad_vtol.cli.main import main
from quad_vtol.log import read_log
from quad_vtol.studies.benchmark import expand, load_suite, run_benchmark
from quad_vtol.studies.sweep import WALL_CLOCK_METRICS

from ..conftest import ROOT, SCENARIOS

BASE = SCENARIOS / "case2_vtol_realistic.toml"

#: A tiny suite: a short gust task with draws, and a task every controller fails at once
#: (started 1 m up, tilted beyond the tilt limit); intsm, pid with a gain and a user
#: controller.
TINY = f"""
seed = 7
seeds = 2
quick = {{ seeds = 2, duration = 1.2 }}

[controllers.intsm]
kind = "intsm"

[controllers.pid]
kind = "pid"
gains = {{ pos_kp = [2.0, 2.0, 2.5] }}

[controllers.mine]
kind = "python"
path = "my_controller.py:MyController"

[tasks.gust]
scenario = "sc/case2.toml"
description = "a short gust"
[tasks.gust.set]
"sim.duration" = 1.5
"disturbance.wind.gust_times" = [0.4]
"disturbance.wind.gust_duration" = 0.3
[tasks.gust.vary]
"disturbance.wind.scale" = {{ uniform = [0.5, 1.5] }}
"vehicle.mass" = {{ uniform = [1.4, 1.6] }}
"initial.attitude" = [{{ normal = [0.0, 0.02] }}, {{ normal = [0.0, 0.02] }}, 0.0]

[tasks.tilt]
scenario = "{BASE}"
seeds = 1
[tasks.tilt.set]
"sim.duration" = 0.5
"initial.attitude" = [0.8, 0.0, 0.0]
"initial.position" = [0.0, 0.0, 1.0]
"sim.tilt_limit" = 0.5
"""


@pytest.fixture
def write_suite(tmp_path):
    """Write a suite beside sc/case2.toml and my_controller.py; return its path."""
    (tmp_path / "sc").mkdir(exist_ok=True)
    shutil.copy(BASE, tmp_path / "sc" / "case2.toml")
    shutil.copy(ROOT / "tests" / "fixtures" / "my_controller.py", tmp_path)

    def write(body: str = TINY, name: str = "suite.toml"):
        path = tmp_path / name
        path.write_text(body)
        return path

    return write


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


# ----------------------------------------------------------------------------- parsing
def test_a_suite_parses_in_file_order_with_paths_relative_to_it(write_suite, tmp_path):
    suite = load_suite(write_suite())
    assert [t.name for t in suite.tasks] == ["gust", "tilt"]
    assert [c.name for c in suite.controllers] == ["intsm", "pid", "mine"]
    gust, tilt = suite.tasks
    assert gust.scenario == tmp_path / "sc" / "case2.toml" and tilt.scenario == BASE
    assert (gust.seeds, tilt.seeds) == (2, 1)
    assert list(gust.random) == ["disturbance.wind.scale", "initial.attitude", "vehicle.mass"]
    assert gust.fixed["disturbance.wind.gust_times"] == [0.4]
    mine = suite.controllers[2]
    assert mine.path == f"{tmp_path / 'my_controller.py'}:MyController"
    assert suite.controllers[1].overrides() == ("controller.kind=\"pid\"",
                                                "controller.pos_kp=[2.0, 2.0, 2.5]")
    assert suite.runs == (2 + 1) * 3
    assert suite.subject == "" and suite.subject_name == "intsm"      # the first controller
    named = load_suite(write_suite(TINY.replace("seed = 7", 'seed = 7\nsubject = "pid"', 1)))
    assert named.subject_name == "pid"
    quick = suite.quick()
    assert [t.seeds for t in quick.tasks] == [2, 1]
    assert quick.tasks[0].fixed["sim.duration"] == 1.2      # capped
    assert quick.tasks[1].fixed["sim.duration"] == 0.5      # shorter already


@pytest.mark.parametrize("edit, named", [
    (('kind = "pid"', 'kind = "pdi"'), "controllers.pid.kind: unknown controller kind 'pdi' "
                                       "(did you mean 'pid'?)"),
    (('scenario = "sc/case2.toml"', 'scenario = "sc/nope.toml"'), "tasks.gust.scenario:"),
    (('scenario = "sc/case2.toml"', 'scenario = "sc/nope.toml"'), "sc/nope.toml: no such "
     "file (the path is relative to the suite file's folder)"),
    (('scenario = "sc/case2.toml"', 'scenario = "/nowhere/nope.toml"'), "tasks.gust.scenario: "
     "/nowhere/nope.toml: no such file\n"),         # absolute: no word of the suite's folder
    (('path = "my_controller.py:MyController"', 'path = "/nowhere/c.py:C"'),
     "controllers.mine.path: /nowhere/c.py: no such file\n"),
    (("seeds = 1", "seeds = 0"), "tasks.tilt.seeds: expected a positive number of seeds"),
    (('"vehicle.mass" =', '"vehicle.mas" ='), "'vehicle.mas' is not a scenario key "
                                               "(did you mean 'vehicle.mass'?)"),
    (('"sim.tilt_limit"', '"sim.tilt_limt"'), "(did you mean 'sim.tilt_limit'?)"),
    (("pos_kp =", "pos_kpp ="), "controllers.pid.gains.pos_kpp"),
    (('"vehicle.mass" = {', '"sim.seed" = {'), "sim.seed is drawn for every seed"),
    (("[1.4, 1.6]", "[-1.6, -1.4]"), "tasks.gust: controller intsm, seed 0:"),
    (("seed = 7", "seed = 7\nrepeats = 3"), "repeats: unknown key"),
    (("seed = 7", 'seed = 7\nsubject = "intms"'), "subject: expected the name of one of "
     "[controllers] (intsm, pid, mine) (did you mean 'intsm'?), found 'intms'"),
    (("seed = 7", "seed = 7\nsubject = 1"), "subject: expected the name of one of"),
    # a gain of another kind is the controller's mistake, not the task's or a seed's
    (('path = "my_controller.py:MyController"',
      'path = "my_controller.py:MyController"\ngains = { pos_kp = 1.0 }'),
     "controllers.mine.gains.pos_kp: belongs to controller.kind = 'pid', not to this "
     "controller.kind = 'python'"),
    (("pos_kp = [2.0, 2.0, 2.5]", "k1 = 1.0"), "controllers.pid.gains.k1: belongs to "
     "controller.kind = 'intsm' or 'ntsm' or 'smc'"),
    (('path = "my_controller.py:MyController"',
      'path = "my_controller.py:MyController"\ngains = { kp = 9.0 }'),
     "controllers.mine.gains.kp: is not a [controller] key; a user controller's own values "
     "go in its params: gains = { params = { kp = ... } }"),
    (('"vehicle.mass" = {', 'vehicle.mass = { uniform = [1.5, 1.6] }\n"vehicle.mass" = {'),
     "tasks.gust.vary.vehicle.mass: is given twice"),
    # on the ground tilted 0.8 rad a rotor starts in it: refused before anything flies
    (('"initial.position" = [0.0, 0.0, 1.0]', '"initial.position" = [0.0, 0.0, 0.0]'),
     "tasks.tilt: controller intsm, seed 0: initial.attitude: at the start attitude"),
])
def test_bad_suites_exit_2_with_one_line(write_suite, tmp_path, capsys, edit, named):
    path = write_suite(TINY.replace(*edit, 1))
    assert main(["benchmark", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert named in err and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists()               # nothing ran, nothing written


def test_a_quick_duration_shorter_than_a_control_period_names_quick_duration(
        write_suite, tmp_path, capsys):
    path = write_suite(TINY.replace("duration = 1.2", "duration = 0.0005", 1))
    args = ["benchmark", str(path), "--out", str(tmp_path / "out"), "--quick"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "quick.duration: expected at least one control period" in err, err
    assert err.count("\n") == 1 and not (tmp_path / "out").exists()
    # a cap one 1 kHz period long, too short only for a controller that runs at 100 Hz
    slow = TINY.replace("duration = 1.2", "duration = 0.005", 1).replace(
        "gains = { pos_kp = [2.0, 2.0, 2.5] }",
        "gains = { pos_kp = [2.0, 2.0, 2.5], rate = 100.0 }", 1)
    assert "rate = 100.0" in slow
    path = write_suite(slow)
    assert main(["benchmark", str(path), "--out", str(tmp_path / "out"), "--quick"]) == 2
    err = capsys.readouterr().err
    assert "quick.duration: expected at least one control period" in err, err


def test_quick_cuts_a_drawn_duration_too(write_suite):
    """A task that draws sim.duration within 5-6 s: --quick (1.2 s) flies 1.2 s, and the
    row says so (the draw came after the cap and won: 5-6 s runs)."""
    from quad_vtol.scenario.params import load_scenario

    body = TINY.replace('"sim.duration" = 1.5\n', "", 1).replace(
        '[tasks.gust.vary]\n', '[tasks.gust.vary]\n"sim.duration" = { uniform = [5.0, 6.0] }\n',
        1)
    suite = load_suite(write_suite(body))
    full = expand(suite)[0][1][0]
    assert 5.0 <= full.values["sim.duration"] <= 6.0
    for member in expand(suite.quick())[0][1]:
        assert member.values["sim.duration"] == 1.2
        assert load_scenario(suite.tasks[0].scenario, member.overrides).sim.duration == 1.2


# ----------------------------------------------------------------------------- seeds
def test_every_controller_meets_the_same_seeds_and_draws(write_suite):
    """Common random numbers: for seed i of a task, every controller has the same sim.seed
    and drawn values (so the same gust amplitude, mass and start attitude); seeds differ;
    --quick flies a prefix of the full suite's draws; the suite's seed changes them."""
    suite = load_suite(write_suite(TINY.replace("seeds = 2\n", "seeds = 5\n", 1)))
    (_, members), _ = expand(suite)
    assert len(members) == 3 * 5 and [m.index for m in members] == list(range(15))
    by_seed: dict[int, set] = {}
    for m in members:
        drawn = tuple(o for o in m.overrides if not o.startswith("controller."))
        by_seed.setdefault(m.values["replicate"], set()).add((m.seed, drawn))
    assert all(len(v) == 1 for v in by_seed.values())            # one draw per seed
    seeds = [next(iter(v))[0] for v in by_seed.values()]
    assert len(set(seeds)) == 5
    scales = {m.values["disturbance.wind.scale"] for m in members}
    assert len(scales) == 5 and all(0.5 <= s <= 1.5 for s in scales)
    assert all(m.values["initial.attitude"][2] == 0.0 for m in members)
    quick = expand(suite.quick())[0][1]
    full = {(m.values["controller"], m.values["replicate"]): m for m in members}
    for m in quick:
        twin = full[(m.values["controller"], m.values["replicate"])]
        assert (m.seed, {k: v for k, v in m.values.items()}) == (twin.seed, dict(twin.values))
    other = expand(load_suite(write_suite(TINY.replace("seed = 7", "seed = 8"), "b.toml")))
    assert other[0][1][0].seed != members[0].seed


# ----------------------------------------------------------------------------- end to end
@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """The tiny suite flown once with --quick (batch executor, in this process)."""
    tmp = tmp_path_factory.mktemp("bench")
    (tmp / "sc").mkdir()
    shutil.copy(BASE, tmp / "sc" / "case2.toml")
    shutil.copy(ROOT / "tests" / "fixtures" / "my_controller.py", tmp)
    path = tmp / "suite.toml"
    path.write_text(TINY)
    out = tmp / "out"
    t0 = time.perf_counter()
    code = main(["benchmark", str(path), "--out", str(out), "--quick", "--workers", "1"])
    return code, path, out, time.perf_counter() - t0


def test_quick_suite_end_to_end(quick_run):
    code, _, out, wall = quick_run
    assert code == 0
    assert wall < 30, f"--quick on the tiny suite took {wall:.1f} s"
    for name in ("runs.csv", "scorecard.csv", "paired.csv", "scorecard.md", "report.html",
                 "benchmark.json"):
        assert (out / name).is_file(), name
    rows = read_csv(out / "runs.csv")
    assert len(rows) == 3 * 2 + 3 * 1
    assert [int(r["index"]) for r in rows] == list(range(9))
    gust = [r for r in rows if r["task"] == "gust"]
    assert {r["status"] for r in gust} == {"completed"}
    assert all(float(r["sim_time_s"]) == pytest.approx(1.2) for r in gust)   # --quick cap
    tilt = [r for r in rows if r["task"] == "tilt"]
    assert {(r["status"], r["failure"]) for r in tilt} == {("diverged", "tilt_limit")}
    card = read_csv(out / "scorecard.csv")
    assert [(r["task"], r["controller"]) for r in card] == [
        (t, c) for t in ("gust", "tilt") for c in ("intsm", "pid", "mine")]
    tilt_card = [r for r in card if r["task"] == "tilt"]
    assert {r["failure_rate"] for r in tilt_card} == {"1.0"}
    assert {r["rank"] for r in tilt_card} == {"1"}                 # all equal: a shared rank
    summary = json.loads((out / "benchmark.json").read_text())
    assert summary["quick"] is True and summary["interrupted"] is False
    assert summary["runs_finished"] == 9
    assert 0 < summary["report_s"] < wall - summary["wall_s"]     # the report's own time
    assert summary["physics_steps"] == sum(int(r["physics_steps"]) for r in rows) > 0
    assert summary["quad_steps_per_s"] == pytest.approx(          # steps per second of runs
        summary["physics_steps"] / summary["wall_s"], rel=1e-12)
    md = (out / "scorecard.md").read_text()
    assert "## gust" in md and "## tilt" in md and "| intsm |" in md
    assert md.count("Position RMSE (m), paired with intsm:") == 2
    assert md.count("Attitude RMSE (rad), paired with intsm:") == 2


def test_paired_csv_is_runs_csv_seed_by_seed(quick_run):
    """paired.csv from runs.csv by hand: the subject (the first controller, intsm) against
    each other one, on the position RMSE, then on the attitude RMSE; on gust both fly both
    seeds (2 pairs, too few for a verdict), on tilt every run fails (no pairs, one seed where
    both failed)."""
    from quad_vtol.studies.benchmark.aggregates import mean_interval

    _, _, out, _ = quick_run
    runs = read_csv(out / "runs.csv")
    pairs = read_csv(out / "paired.csv")
    assert [(r["task"], r["subject"], r["controller"], r["metric"]) for r in pairs] == [
        (t, "intsm", c, m) for m in ("rms_position_error_m", "rms_attitude_error_rad")
        for t in ("gust", "tilt") for c in ("pid", "mine")]
    for row in pairs:
        if row["task"] == "tilt":
            assert (row["pairs"], row["both_failed"], row["verdict"]) == ("0", "1", "no pairs")
            continue
        rmse = {(r["controller"], r["replicate"]): float(r[row["metric"]])
                for r in runs if r["task"] == "gust"}
        d = [rmse[(row["controller"], k)] - rmse[("intsm", k)] for k in ("0", "1")]
        assert row["pairs"] == "2" and row["verdict"] == "too few pairs"
        assert float(row["diff"]) == pytest.approx((d[0] + d[1]) / 2, rel=1e-12)
        low, high = mean_interval(d)
        assert float(row["diff_low"]) == pytest.approx(low, rel=1e-12)
        assert float(row["diff_high"]) == pytest.approx(high, rel=1e-12)
        assert int(row["subject_wins"]) == sum(x > 0 for x in d)


def test_a_member_equals_the_single_run_with_its_values(quick_run, tmp_path):
    """Rows of runs.csv re-flown with `quad-vtol run SCENARIO --set ...` (the controller, the
    task's set, the --quick duration, the drawn values and sim.seed from the row) give the
    same metrics bit for bit (the batch executor flew them together)."""
    _, path, out, _ = quick_run
    suite = load_suite(path)
    rows = [r for r in read_csv(out / "runs.csv") if r["task"] == "gust"
            and r["controller"] in ("pid", "intsm")]
    task = suite.tasks[0]
    for row in rows:
        controller = next(c for c in suite.controllers if c.name == row["controller"])
        sets = [*controller.overrides(), "sim.duration=1.5", "disturbance.wind.gust_times=[0.4]",
                "disturbance.wind.gust_duration=0.3", "sim.duration=1.2",
                *(f"{k}={row[k]}" for k in task.random), f"sim.seed={row['seed']}"]
        log = tmp_path / f"single_{row['index']}.mcap"
        args = ["run", str(task.scenario), "--out", str(log)]
        for s in sets:
            args += ["--set", s]
        assert main(args) == 0
        single = read_log(log).summary["metrics"]
        compared = [k for k in single if k not in WALL_CLOCK_METRICS]
        assert len(compared) > 20
        expect = {k: (math.nan if single[k] is None else single[k]) for k in compared}
        got = {k: float(row[k]) for k in compared}
        assert {k: v for k, v in got.items() if not math.isnan(v)} == \
            {k: v for k, v in expect.items() if not math.isnan(v)}
        assert {k for k, v in got.items() if math.isnan(v)} == \
            {k for k, v in expect.items() if math.isnan(v)}


@pytest.mark.parametrize("executor", ["batch", "local"])
def test_the_overlay_tracks_are_the_flights_of_seed_0(write_suite, tmp_path, executor):
    """The tracks the runs keep for the overlays (no re-flight) are seed 0 of every
    controller of every task, equal bit for bit to that member flown alone and decimated;
    runs.csv's rows keep none."""
    from quad_vtol.scenario.params import load_scenario
    from quad_vtol.sim.flight import Flight
    from quad_vtol.studies.benchmark.runner import prepare
    from quad_vtol.studies.sweep.members import flight_track

    suite = load_suite(write_suite())
    result = run_benchmark(suite, tmp_path / "out", executor=executor, workers=1, quick=True,
                           report=False)
    _, expanded = prepare(suite, quick=True)
    seed0 = {(t.name, m.values["controller"]): (t.scenario, m)
             for t, members in expanded for m in members if m.values["replicate"] == 0}
    assert sorted((t.task, t.controller) for t in result.tracks) == sorted(seed0)
    assert not any("track" in row for row in result.rows)
    for track in result.tracks:
        scenario, member = seed0[track.task, track.controller]
        alone = Flight.mujoco(load_scenario(scenario, member.overrides)).run()
        expect = flight_track(alone.trajectory)
        assert track.status == alone.status
        assert len(track.time_s) == (1200 if track.task == "gust" else 1)  # tilt: at once
        for name in ("time_s", "position_m", "reference_m"):
            assert getattr(track, name).tobytes() == expect[name].tobytes(), name


def test_a_track_is_decimated_to_at_most_its_points():
    """flight_track keeps every k-th period from the first, k = ceil(n / points)."""
    from quad_vtol.scenario.params import load_scenario
    from quad_vtol.sim.flight import Flight
    from quad_vtol.studies.sweep.members import flight_track

    flown = Flight.mujoco(load_scenario(BASE, ["sim.duration=0.25"])).run().trajectory
    assert flown.n == 250
    for points, kept in ((1500, 250), (250, 250), (100, 84), (7, 7)):
        track = flight_track(flown, points)
        assert len(track["time_s"]) == kept == len(track["position_m"])
        step = math.ceil(250 / points)
        assert track["time_s"].tobytes() == flown.time[::step].tobytes()
        assert track["position_m"].shape == track["reference_m"].shape == (kept, 3)


def test_the_page_is_self_contained(quick_run):
    _, _, out, _ = quick_run
    page = (out / "report.html").read_text()
    assert "http://" not in page and "https://" not in page and "<script" not in page
    assert page.count("<table") == 2 * 3      # per task: its scorecard and two paired tables
    assert page.count('src="data:image/png;base64,') == 5
    assert page.count('src="data:video/mp4;base64,') == 3 or "no clip:" in page


def test_a_signal_as_the_summary_prints_says_the_new_benchmark_is_whole(write_suite, tmp_path,
                                                                       monkeypatch, capsys):
    """Over a previous benchmark, a signal after the new one is in place (as the command
    prints its scorecard): exit 130, but the message says the folder holds the new benchmark,
    whole (it said only 'interrupted', and docs/benchmark.md that 130 leaves the previous
    one as it was: found by a user test)."""
    import quad_vtol.cli.benchmark as cli

    out = tmp_path / "out"
    args = ["benchmark", str(write_suite()), "--out", str(out), "--quick", "--no-report",
            "--executor", "local", "--workers", "1"]
    assert main(args) == 0
    capsys.readouterr()

    def signal_while_printing(*_args, **_kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "format_scorecard", signal_while_printing)
    assert main(args) == 130
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        f"quad-vtol: interrupted after its work was done: {out} holds the new benchmark, whole")
    assert json.loads((out / "benchmark.json").read_text())["interrupted"] is False
    assert not (out / "interrupted").exists()


def test_a_staging_folder_a_killed_run_left_is_named_and_left_alone(write_suite, tmp_path,
                                                                    capsys):
    """A benchmark killed (SIGKILL) while it made its new result over a previous one leaves
    DIR/.new-XXXXXXXX, hidden: the next run names it on stderr and touches nothing in it."""
    from quad_vtol.paths import staging_folder

    out = tmp_path / "out"
    args = ["benchmark", str(write_suite()), "--out", str(out), "--quick", "--no-report",
            "--executor", "local", "--workers", "1"]
    assert main(args) == 0
    left = staging_folder(out, ".new-")
    (left / "runs.csv").write_text("index,task\n")
    capsys.readouterr()
    assert main(args) == 0
    warnings = [line for line in capsys.readouterr().err.splitlines() if "warning:" in line]
    assert len(warnings) == 1 and f"{left.name} is a result an earlier run was making" in (
        warnings[0])
    assert (left / "runs.csv").read_text() == "index,task\n"
    journal = out / "runs.0123abcd.partial.jsonl"     # the rows of a run killed outright
    journal.write_text('{"index": 0}\n')
    assert main(args) == 0
    warnings = [line for line in capsys.readouterr().err.splitlines() if "warning:" in line]
    assert len(warnings) == 2 and f"{journal.name} holds the rows" in warnings[1]
    assert journal.read_text() == '{"index": 0}\n'                   # kept: it holds rows


def test_ctrl_c_keeps_the_finished_rows_and_exits_130(write_suite, tmp_path, monkeypatch,
                                                      capsys):
    """A KeyboardInterrupt after the third finished run (as Ctrl-C in the executor): exit
    130, runs.csv and the scorecard hold the finished runs, benchmark.json says so."""
    import quad_vtol.cli.benchmark as cli

    def counter(bar):
        seen = []

        def update(row):
            seen.append(row)
            if len(seen) == 3:
                raise KeyboardInterrupt

        return update

    monkeypatch.setattr(cli, "_run_counter", counter)
    out = tmp_path / "out"
    code = main(["benchmark", str(write_suite()), "--out", str(out), "--quick",
                 "--executor", "local", "--workers", "1"])
    assert code == 130
    rows = read_csv(out / "runs.csv")
    assert len(rows) == 3 and [int(r["index"]) for r in rows] == [0, 1, 2]
    summary = json.loads((out / "benchmark.json").read_text())
    assert summary["interrupted"] is True and summary["runs_finished"] == 3
    assert not (out / "report.html").exists()
    assert "interrupted" in capsys.readouterr().err


def test_an_interrupt_keeps_the_earlier_benchmark_and_one_in_the_report_says_so(
        write_suite, tmp_path, monkeypatch, capsys):
    """Into a previous benchmark's folder: interrupted during the runs, its tables go to
    out/interrupted and the previous benchmark stays as it was (until 2026-12-24 the
    interrupted tables replaced it and its report.html went); interrupted while the report
    is made (every row flown), the same: the new tables, whose benchmark.json says
    "report", go to out/interrupted-1 (until 2026-12-25 they replaced the previous ones and
    its report.html went). A finished benchmark then replaces the previous one, and with
    --no-report leaves no report of other rows."""
    import quad_vtol.cli.benchmark as cli
    import quad_vtol.studies.benchmark.runner as runner

    out = tmp_path / "out"
    out.mkdir()
    earlier_page = ('<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>'
                    'Benchmark: suite.toml</title></head><body>an earlier run</body></html>\n')
    (out / "benchmark.json").write_text('{\n  "suite": "suite.toml"\n}\n')
    (out / "report.html").write_text(earlier_page)

    def interrupt_at_once(bar):
        def update(row):
            raise KeyboardInterrupt
        return update

    args = ["benchmark", str(write_suite()), "--out", str(out), "--quick", "--executor",
            "local", "--workers", "1"]
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with monkeypatch.context() as m:
        m.setattr(cli, "_run_counter", interrupt_at_once)
        assert main(args) == 130
    assert f"interrupted; what was made is in {out / 'interrupted'}" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    kept = json.loads((out / "interrupted" / "benchmark.json").read_text())
    assert kept["interrupted"] is True and (out / "interrupted" / "runs.csv").is_file()

    def interrupted_report(*_args, **_kwargs):
        raise KeyboardInterrupt

    with monkeypatch.context() as m:
        m.setattr(runner, "write_report", interrupted_report)
        assert main(args) == 130
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    summary = json.loads((out / "interrupted-1" / "benchmark.json").read_text())
    assert summary["interrupted"] == "report" and summary["runs_finished"] == summary["runs"]
    assert len(read_csv(out / "interrupted-1" / "runs.csv")) == summary["runs"]
    assert not (out / "interrupted-1" / "report.html").exists()
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["interrupted",
                                                                    "interrupted-1"]
    assert main(args) == 0                              # finished: it replaces the previous
    summary = json.loads((out / "benchmark.json").read_text())
    assert summary["interrupted"] is False and summary["runs_finished"] == summary["runs"]
    assert (out / "report.html").read_text() != earlier_page
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["interrupted",
                                                                    "interrupted-1"]

    (out / "report.html").write_text(earlier_page)     # --no-report: no page of other rows
    assert main([*args, "--no-report"]) == 0
    assert not (out / "report.html").exists()
    capsys.readouterr()


def test_a_folder_that_is_not_a_benchmark_output_is_refused(write_suite, tmp_path, capsys):
    """Refused with one line, even where the suite has a task that would be warned of (the
    warnings come once the input is checked: a warning then the error were two lines, found
    by an interfaces review) and the folder holds a stale staging folder."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    (out / ".new-abcdefgh").mkdir()
    unvaried = TINY.replace("seeds = 1\n[tasks.tilt.set]", "seeds = 2\n[tasks.tilt.set]")
    assert "seeds = 2\n[tasks.tilt.set]" in unvaried            # tilt: 2 seeds, nothing drawn
    assert main(["benchmark", str(write_suite(unvaried)), "--out", str(out), "--quick"]) == 2
    err = capsys.readouterr().err
    assert "holds no previous benchmark output" in err and err.count("\n") == 1, err
    assert (out / "notes.txt").read_text() == "mine" and len(list(out.iterdir())) == 2


@pytest.mark.parametrize("name", ["benchmark.json", "scorecard.md", "report.html"])
def test_a_benchmark_json_alone_does_not_make_a_folder_a_benchmarks(write_suite, tmp_path,
                                                                   capsys, name):
    """A folder with a file named benchmark.json that is not a benchmark's summary, or a
    benchmark's folder where one output name holds a user's file, is refused (exit 2) and
    left as it was; a benchmark's own folder is replaced (it used to overwrite them all)."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "benchmark.json").write_text('{\n  "suite": "mine"}\n')
    (out / name).write_text("precious\n")
    args = ["benchmark", str(write_suite()), "--out", str(out), "--quick", "--no-clips"]
    assert main(args) == 2
    assert "is never replaced" in capsys.readouterr().err
    assert (out / name).read_text() == "precious\n"
    assert len(list(out.iterdir())) == 2 - (name == "benchmark.json")


def test_dask_executor_gives_the_rows_of_the_batch_one(write_suite, tmp_path):
    pytest.importorskip("dask.distributed")
    suite = load_suite(write_suite())
    rows = {}
    for executor in ("batch", "dask"):
        result = run_benchmark(suite, tmp_path / executor, executor=executor, workers=1,
                               quick=True, report=False)
        # flown_alone: the batch executor marks the user controller's members, which it
        # flies one by one (dask flies every member alone)
        rows[executor] = [{k: v for k, v in r.items()
                           if k not in (*WALL_CLOCK_METRICS, "flown_alone")}
                          for r in result.rows]
    assert repr(rows["batch"]) == repr(rows["dask"])


# ----------------------------------------------------------------------------- the page in Chromium
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def chromium(tmp_path, *args: str) -> subprocess.CompletedProcess:
    """Headless Chromium (its own CLI: no driver) with the console on stderr."""
    return subprocess.run([CHROMIUM, "--headless", "--disable-gpu", "--no-sandbox",
                           "--hide-scrollbars", "--enable-logging=stderr", "--v=0",
                           f"--user-data-dir={tmp_path / 'chromium-profile'}", *args],
                          capture_output=True, text=True, timeout=120, check=False)


def console_lines(stderr: str) -> list[str]:
    """Chromium's console messages (logged as ':CONSOLE' lines) and uncaught errors."""
    return [line for line in stderr.splitlines() if ":CONSOLE" in line or "Uncaught" in line]


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (apt-get install -y "
                    "chromium; .ci/run installs it)")
def test_the_page_renders_in_headless_chromium(quick_run, tmp_path):
    """report.html in a real browser: it loads with no console message, the DOM holds the
    tables, the images and the clips, and a screenshot is not blank (pixel variance). The
    console check is proven on a page with a script error."""
    from matplotlib.image import imread

    _, _, out, _ = quick_run
    url = (out / "report.html").as_uri()
    dom = chromium(tmp_path, "--dump-dom", url)
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert not console_lines(dom.stderr), console_lines(dom.stderr)
    html = dom.stdout
    assert html.count("<table") == 2 * 3 and html.count("<tr") >= 2 * (1 + 3) + 4 * (1 + 2)
    assert html.count('<img src="data:image/png;base64,') == 5
    assert html.count('<video') == 3
    shot = tmp_path / "shot.png"
    done = chromium(tmp_path, f"--screenshot={shot}", "--window-size=1280,2000", url)
    assert done.returncode == 0 and shot.is_file(), done.stderr[-2000:]
    pixels = imread(shot)[..., :3].mean(axis=2)             # grey levels in [0, 1]
    assert pixels.shape == (2000, 1280)
    assert pixels.std() > 0.05 and (pixels < 0.5).mean() > 0.005   # text and plots drawn
    bad = tmp_path / "bad.html"
    bad.write_text('<p>x</p><script>throw new Error("boom")</script>')
    assert any("boom" in line for line in console_lines(
        chromium(tmp_path, "--dump-dom", bad.as_uri()).stderr))


def test_the_shipped_suite_loads_every_task_with_every_controller():
    """scenarios/suites/robust.toml: 11 tasks x 5 controllers x 32 seeds, every member's
    scenario valid (--quick's and the full suite's draws alike)."""
    from quad_vtol.studies.benchmark import prepare

    suite = load_suite(SCENARIOS / "suites" / "robust.toml")
    assert [c.kind for c in suite.controllers] == ["intsm", "ntsm", "smc", "pid", "se3"]
    assert len(suite.tasks) == 11 and {t.seeds for t in suite.tasks} == {32}
    quick, expanded = prepare(suite, quick=True)
    assert sum(len(m) for _, m in expanded) == 11 * 5 * 2
    assert all(t.fixed["sim.duration"] <= 3.0 for t in quick.tasks)


def test_the_earlier_baselines_suite_is_robust_tomls_tasks_with_the_earlier_gains():
    """scenarios/suites/earlier_baselines.toml (docs/benchmark.md, "The baselines' earlier
    defaults"): the same tasks, seeds and draws as robust.toml (so seed i is the same flight
    conditions), and the baselines' gains before they were matched to the backstepping
    loop: eq. 10 with xi_2 = e' + k1 e gives e'' + (k1 + k2) e' + (1 + k1 k2) e = 0, a
    stiffness of 16 s^-2 for Table II's k1 = 5, k2 = 3, which the defaults now have and the
    earlier gains do not (PID's pos_kp vel_kp 8 s^-2, SE(3)'s k_x / m 10 s^-2 on the
    scenarios' 1.5 kg vehicle)."""
    from quad_vtol.scenario.params import ControllerParams

    robust = load_suite(SCENARIOS / "suites" / "robust.toml")
    earlier = load_suite(SCENARIOS / "suites" / "earlier_baselines.toml")
    assert earlier.tasks == robust.tasks and earlier.seed == robust.seed
    kinds = {c.name: c for c in earlier.controllers}
    assert [c.kind for c in earlier.controllers] == ["intsm", "pid", "se3"]
    defaults = ControllerParams()
    pid, se3 = kinds["pid_earlier"].gains, kinds["se3_earlier"].gains
    mass = 1.5
    for axis in (0, 1):
        stiffness = 1.0 + defaults.k1[axis] * defaults.k2[axis]
        assert stiffness == defaults.pos_kp[axis] * defaults.vel_kp[axis] == 16.0
        assert defaults.pos_kp[axis] * pid["vel_kp"][axis] == stiffness / 2
        assert se3["kx"][axis] / mass == 10.0
    assert pid["yaw_frame"] == "reference"           # pid's tilt at psi_d, as it was
    assert se3 == {"kx": [15.0] * 3, "kv": [9.0] * 3, "kr": [12.0, 12.0, 2.1],
                   "komega": [1.9, 1.9, 1.04]}


def test_the_outer_loop_suites_are_robust_tomls_tasks_scanned_and_picked():
    """scenarios/suites/outer_loop_scan.toml and best_outer_loops.toml (docs/benchmark.md,
    "Each controller at its best outer loop"): robust.toml's tasks but the Crazyflie's; the
    scan on draws of its own (another suite seed), the picks on robust.toml's (its seed), each
    pick one of the scan's controllers with its gains; every member's scenario valid."""
    import dataclasses

    from quad_vtol.studies.benchmark import prepare

    robust = load_suite(SCENARIOS / "suites" / "robust.toml")
    scan = load_suite(SCENARIOS / "suites" / "outer_loop_scan.toml")
    best = load_suite(SCENARIOS / "suites" / "best_outer_loops.toml")
    tasks = [t for t in robust.tasks if t.name != "crazyflie"]
    assert len(tasks) == 10 and list(best.tasks) == tasks
    assert [dataclasses.replace(t, seeds=32) for t in scan.tasks] == tasks
    assert scan.seed != robust.seed == best.seed and {t.seeds for t in scan.tasks} == {4}
    scanned = {c.name: c for c in scan.controllers}
    assert len(scanned) == 5 * 7
    assert [c.kind for c in best.controllers] == ["intsm", "ntsm", "smc", "pid", "se3"]
    for c in best.controllers:
        assert c.gains == scanned[c.name].gains and c.kind == scanned[c.name].kind
    for suite in (scan, best):
        prepare(suite, quick=True)


@pytest.mark.parametrize("executor", ["batch", "local"])
def test_a_worker_killed_by_one_controller_fails_only_that_controller(tmp_path, capsys,
                                                                      executor):
    """One controller kills its worker process (as an out-of-memory kill or a native crash
    would): the pool breaks, the members it took down fly again each alone, so only the
    killer's runs are errors and the other controller's are its own flights (before: a
    batch benchmark stopped with an internal error and wrote nothing; a local one gave every
    unfinished run of either controller an error row, and the scorecard blamed both)."""
    shutil.copy(ROOT / "tests" / "fixtures" / "bad_controllers.py", tmp_path)
    suite = tmp_path / "crash.toml"
    suite.write_text(f"""
seed = 3
seeds = 2

[controllers.dies]
kind = "python"
path = "bad_controllers.py:KillsItsProcess"
gains = {{ params = {{ die = 1 }} }}

[controllers.intsm]
kind = "intsm"

[tasks.hover]
scenario = "{BASE}"
[tasks.hover.set]
"sim.duration" = 0.3
""")
    out = tmp_path / "out"
    assert main(["benchmark", str(suite), "--out", str(out), "--executor", executor,
                 "--workers", "2", "--no-report"]) == 0
    rows = list(csv.DictReader((out / "runs.csv").open()))
    assert sorted((r["controller"], r["status"]) for r in rows) == [
        ("dies", "error"), ("dies", "error"), ("intsm", "completed"), ("intsm", "completed")]
    assert all("its process died" in r["reason"] for r in rows if r["controller"] == "dies")
    capsys.readouterr()
