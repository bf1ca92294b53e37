"""The sweep's Python API: what run_sweep writes unasked and its wall time, and the order and
split of batches handed to the workers."""

from __future__ import annotations

import json
import time
from pathlib import Path

from quad_vtol.shipped import scenarios_dir
from quad_vtol.studies.sweep import batches, expand, load_sweep, run_sweep


def test_run_sweep_times_its_members_and_logs_nothing_by_default(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(f'base = "{scenarios_dir() / "case2_vtol.toml"}"\n'
                    '[set]\n"sim.duration" = 0.1\n[vary]\n"vehicle.mass" = [1.4, 1.6]\n')
    out = tmp_path / "out"
    t0 = time.perf_counter()
    result = run_sweep(load_sweep(path), out, workers=1, plots=False)
    elapsed = time.perf_counter() - t0
    summary = json.loads((out / "summary.json").read_text())
    assert [r["status"] for r in result.rows] == ["completed", "completed"]
    assert 0 < summary["wall_s"] <= elapsed          # within the call that flew them
    assert not (out / "logs").exists()
    assert sorted(p.name for p in out.iterdir()) == ["runs.csv", "summary.json"]


def test_the_batches_come_largest_first(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(f'base = "{scenarios_dir() / "case2_vtol.toml"}"\n[vary]\n'
                    '"sim.duration" = [0.2, 1.0]\n"vehicle.mass" = [1.4, 1.5, 1.6]\n')
    spec = load_sweep(path)
    tasks = expand(spec)        # the 0.2 s members first (sorted keys, the last fastest)
    work, failed = batches(tasks, Path(spec.base), workers=1, memory=10**12)
    assert failed == []
    # two groups (the duration splits them), 3 members each: the 1 s batch, 5x the rows,
    # goes first
    assert [[t.values["sim.duration"] for t in b] for b in work] == [[1.0] * 3, [0.2] * 3]


def test_with_fewer_batches_than_workers_the_largest_batches_are_cut(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(f'base = "{scenarios_dir() / "case2_vtol.toml"}"\n[vary]\n'
                    '"sim.duration" = [0.2, 1.0]\n"vehicle.mass" = [1.4, 1.5]\n'
                    '"controller.switching" = ["sgn", "sat", "sgn"]\n')
    spec = load_sweep(path)     # 6 members a duration; keep 6 of 0.2 s and 3 of 1 s
    tasks = [t for t in expand(spec)
             if t.values["sim.duration"] == 0.2 or t.values["vehicle.mass"] == 1.4]
    work, _ = batches(tasks, Path(spec.base), workers=3, memory=10**12)
    # 2 batches < 3 workers: the group of 6 is cut in two (3 + 3), not the group of 3
    assert sorted(len(b) for b in work) == [3, 3, 3]


def test_an_executor_that_only_returns_its_rows_still_gives_them(tmp_path, monkeypatch):
    """docs/sweeps.md's executor contract: rows go to progress(row) as members end; an
    executor that returns its rows without reporting them (as the contract's signature
    suggests) still gives a full sweep (it gave one of none)."""
    from quad_vtol.studies.sweep import EXECUTORS, run_task

    sweep = tmp_path / "s.toml"
    sweep.write_text(f'base = "{scenarios_dir() / "case2_vtol.toml"}"\n[set]\nsim.duration = 0.05\n'
                     '[vary]\n"vehicle.mass" = [1.4, 1.6]\n')
    monkeypatch.setitem(EXECUTORS, "serial", lambda tasks, base, workers, logs, progress: [
        run_task(base, task, logs) for task in tasks])
    result = run_sweep(load_sweep(sweep), tmp_path / "out", executor="serial", workers=1,
                       plots=False)
    assert [row["index"] for row in result.rows] == [0, 1]
    assert result.summary["finished"] == 2
