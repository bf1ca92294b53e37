"""Sweeps: one base scenario, many members that differ in a few keys.

A sweep file (TOML, format in ``docs/sweeps.md``) names a base scenario, the keys to vary and
how, a run count and a seed. :func:`load_sweep` parses and validates it into a
:class:`SweepSpec`; :func:`expand` turns it into :class:`Task` members, each a base scenario
plus ``--set`` overrides plus its own ``sim.seed``; :func:`run_task` flies one member (a pure,
picklable function, so any executor can run it anywhere the scenario files are); the
executors in :data:`EXECUTORS` run a list of tasks; :func:`write_outputs` writes
``runs.csv``, ``summary.json`` and the plots.

Expansion rules:

- a list value is a grid axis; grid keys form the full factorial, in the order of the sorted
  dotted keys with the last key varying fastest (:func:`itertools.product`);
- a table ``{uniform = [lo, hi]}`` or ``{normal = [mu, sigma]}`` is a random key; every random
  key gets ``runs`` draws from ``numpy.random.default_rng(seed)``, key by key in sorted order;
- ``runs`` is always the total number of members. Grid only: omit it or give the grid size.
  Random only: required. Both: a multiple of the grid size, and every grid point gets
  ``runs / grid size`` consecutive members; member ``i`` takes random draw ``i``;
- member ``i`` gets ``sim.seed`` from ``numpy.random.SeedSequence(seed).spawn(runs)[i]``.
"""

from __future__ import annotations

import csv
import functools
import itertools
import json
import math
import os
import time
import typing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from quad_vtol.errors import QuadVtolError, ScenarioError
from quad_vtol.scenario.params import Scenario, load_scenario, read_toml

#: Keys of a sweep file.
SWEEP_KEYS = ("base", "runs", "seed", "set", "vary")

#: Distributions a random ``[vary]`` key can name, with the meaning of their two numbers.
DISTRIBUTIONS = {"uniform": ("lo", "hi"), "normal": ("mu", "sigma")}

#: Metrics plotted against every varied key.
PLOT_METRICS = ("max_ez_m", "max_lateral_m", "max_tilt_rad", "saturation_fraction")

#: Metrics that measure the computer, not the flight (they differ between identical runs).
WALL_CLOCK_METRICS = ("wall_s", "real_time_factor")

#: Quantiles in summary.json, as (name, fraction).
QUANTILES = (("p0", 0.0), ("p5", 0.05), ("p50", 0.5), ("p95", 0.95), ("p100", 1.0))

#: Columns that come before the varied keys and after them (then the sorted metrics).
LEADING_COLUMNS = ("index", "seed")
STATUS_COLUMNS = ("status", "reason", "physics_steps")

#: Files the sweep writes into its output folder (``--force`` may overwrite only these).
OUTPUT_FILES = ("runs.csv", "summary.json")
PLOTS_DIR, LOGS_DIR = "plots", "logs"


# ----------------------------------------------------------------------------- the sweep file
@dataclass(frozen=True)
class Distribution:
    """A random ``[vary]`` key: ``kind`` uniform (a = lo, b = hi) or normal (a = mu,
    b = sigma), in the key's own unit."""

    kind: str
    a: float
    b: float

    def draw(self, rng: np.random.Generator, n: int) -> list[float]:
        """``n`` draws from ``rng``."""
        if self.kind == "uniform":
            values = rng.uniform(self.a, self.b, size=n)
        else:
            values = rng.normal(self.a, self.b, size=n)
        return [float(v) for v in values]


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep file.

    ``path``: the sweep file; ``base``: the base scenario (resolved against the sweep file's
    folder); ``runs``: total number of members; ``seed``: the sweep seed (>= 0);
    ``fixed``: overrides applied to every member (``[set]``), dotted key -> TOML value;
    ``grid``: dotted key -> values; ``random``: dotted key -> distribution. Keys are sorted.
    """

    path: Path
    base: Path
    runs: int
    seed: int
    fixed: Mapping[str, Any] = field(default_factory=dict)
    grid: Mapping[str, tuple[Any, ...]] = field(default_factory=dict)
    random: Mapping[str, Distribution] = field(default_factory=dict)

    @property
    def varied(self) -> tuple[str, ...]:
        """Every varied key, sorted (the CSV's value columns)."""
        return tuple(sorted({*self.grid, *self.random}))


@dataclass(frozen=True)
class Task:
    """One sweep member: its index, its ``sim.seed``, the ``--set`` overrides that make it
    from the base scenario (``KEY=TOML value``) and the varied keys' values."""

    index: int
    seed: int
    overrides: tuple[str, ...]
    values: Mapping[str, Any]


def load_sweep(path: str | Path) -> SweepSpec:
    """Parse and validate a sweep file; every problem is a ScenarioError naming the key."""
    path = Path(path)
    source = str(path)
    data = read_toml(path)
    for key in data:
        if key not in SWEEP_KEYS:
            raise ScenarioError(source, key,
                                f"unknown key; valid keys here: {', '.join(SWEEP_KEYS)}")
    base = data.get("base")
    if not isinstance(base, str) or not base:
        raise ScenarioError(source, "base", "expected the base scenario's path (a string, "
                            "relative to the sweep file's folder)")
    base_path = Path(os.path.normpath(path.parent / base))
    if not base_path.is_file():
        raise ScenarioError(source, "base", f"{base_path}: no such file (the path is relative "
                            "to the sweep file's folder)")
    seed = data.get("seed", 0)
    if not _is_int(seed) or seed < 0:
        raise ScenarioError(source, "seed", f"expected an integer >= 0, found {seed!r}")
    fixed = _flatten(_table(data.get("set", {}), source, "set"), leaf=None)
    vary = _flatten(_table(data.get("vary", {}), source, "vary"), leaf=_is_distribution)
    if not vary:
        raise ScenarioError(source, "vary", "expected at least one key to vary, e.g. "
                            "vehicle.mass = { uniform = [1.2, 1.8] }")
    grid: dict[str, tuple[Any, ...]] = {}
    random: dict[str, Distribution] = {}
    for key in sorted(vary):
        where = f"vary.{key}"
        _check_scenario_key(key, source, where)
        if key in fixed:
            raise ScenarioError(source, where, "is also in [set]; keep it in one of them")
        value = vary[key]
        if isinstance(value, list):
            if not value:
                raise ScenarioError(source, where, "expected a non-empty list of values")
            grid[key] = tuple(value)
        else:
            random[key] = _distribution(value, source, where)
    for key in fixed:
        _check_scenario_key(key, source, f"set.{key}")
    runs = _runs(data.get("runs"), grid, bool(random), source)
    return SweepSpec(path=path, base=base_path, runs=runs, seed=seed, fixed=fixed, grid=grid,
                     random=random)


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value))


def _table(value: Any, source: str, key: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ScenarioError(source, key, f"expected a table, found {value!r}")
    return value


def _is_distribution(value: Any) -> bool:
    return isinstance(value, dict) and any(name in value for name in DISTRIBUTIONS)


def _flatten(table: dict[str, Any], leaf: Callable[[Any], bool] | None) -> dict[str, Any]:
    """Nested tables (TOML dotted keys) to ``{"a.b.c": value}``; ``leaf`` says which tables
    are values (distributions) rather than nesting."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        if isinstance(value, dict) and not (leaf is not None and leaf(value)):
            for sub, v in _flatten(value, leaf).items():
                out[f"{key}.{sub}"] = v
        else:
            out[key] = value
    return out


def _check_scenario_key(key: str, source: str, where: str) -> None:
    """``key`` must name one scenario value (not a section); ``sim.seed`` is the sweep's."""
    if key == "sim.seed":
        raise ScenarioError(source, where, "sim.seed is set for every member from the sweep's "
                            "seed; vary the top-level seed instead")
    cls: Any = Scenario
    parts = key.split(".")
    for i, part in enumerate(parts):
        hints = typing.get_type_hints(cls) if isinstance(cls, type) else {}
        if part not in hints:
            raise ScenarioError(source, where, f"{key!r} is not a scenario key "
                                "(docs/scenarios.md lists them)")
        cls = hints[part]
        is_section = isinstance(cls, type) and hasattr(cls, "__dataclass_fields__")
        if is_section != (i < len(parts) - 1):
            raise ScenarioError(source, where, f"{key!r} is a section, not a scenario key"
                                if is_section else f"{key!r} is not a scenario key")


def _distribution(value: dict[str, Any], source: str, where: str) -> Distribution:
    if len(value) != 1:
        raise ScenarioError(source, where, "expected one of {uniform = [lo, hi]} or "
                            f"{{normal = [mu, sigma]}}, found keys {sorted(value)}")
    (kind, args), = value.items()
    names = DISTRIBUTIONS[kind]
    if not (isinstance(args, list) and len(args) == 2 and all(_is_number(a) for a in args)):
        raise ScenarioError(source, f"{where}.{kind}",
                            f"expected [{', '.join(names)}] (two finite numbers), found {args!r}")
    a, b = float(args[0]), float(args[1])
    if kind == "uniform" and a > b:
        raise ScenarioError(source, f"{where}.uniform", f"expected lo <= hi, found [{a}, {b}]")
    if kind == "normal" and b < 0:
        raise ScenarioError(source, f"{where}.normal", f"expected sigma >= 0, found {b}")
    return Distribution(kind, a, b)


def _runs(runs: Any, grid: Mapping[str, tuple], has_random: bool, source: str) -> int:
    """The total member count (see the module docstring for the rules)."""
    size = math.prod(len(v) for v in grid.values())
    if runs is None:
        if has_random:
            raise ScenarioError(source, "runs", "expected the number of runs (random [vary] "
                                "keys need it)")
        return size
    if not _is_int(runs) or runs <= 0:
        raise ScenarioError(source, "runs", f"expected a positive integer, found {runs!r}")
    if grid and not has_random and runs != size:
        raise ScenarioError(source, "runs", f"the grid has {size} points; omit runs or set "
                            f"it to {size}, found {runs}")
    if grid and has_random and runs % size:
        raise ScenarioError(source, "runs", f"with grid and random keys runs must be a "
                            f"multiple of the grid size {size} (draws per grid point), "
                            f"found {runs}")
    return runs


# ----------------------------------------------------------------------------- expansion
def toml_value(value: Any) -> str:
    """``value`` as the one-line TOML text ``--set`` takes (floats round-trip exactly)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, (int, float)):
        return repr(value)
    return tomli_w.dumps({"v": value}).split("=", 1)[1].strip()


def member_seeds(seed: int, n: int) -> list[int]:
    """``sim.seed`` of each of ``n`` members: one 32-bit word of each SeedSequence child."""
    return [int(child.generate_state(1)[0]) for child in np.random.SeedSequence(seed).spawn(n)]


def expand(spec: SweepSpec) -> list[Task]:
    """Every member of the sweep, in index order (module docstring: the order and draws)."""
    rng = np.random.default_rng(spec.seed)
    draws = {key: dist.draw(rng, spec.runs) for key, dist in spec.random.items()}
    points = list(itertools.product(*spec.grid.values())) or [()]
    per_point = spec.runs // len(points)
    seeds = member_seeds(spec.seed, spec.runs)
    fixed = [f"{key}={toml_value(value)}" for key, value in spec.fixed.items()]
    tasks = []
    for index in range(spec.runs):
        values = dict(zip(spec.grid, points[index // per_point], strict=True))
        values.update({key: draws[key][index] for key in spec.random})
        values = {key: values[key] for key in spec.varied}
        overrides = (*fixed, *(f"{k}={toml_value(v)}" for k, v in values.items()),
                     f"sim.seed={seeds[index]}")
        tasks.append(Task(index=index, seed=seeds[index], overrides=overrides, values=values))
    return tasks


def validate_tasks(spec: SweepSpec, tasks: Sequence[Task]) -> None:
    """Load every member's scenario (nothing is run): a bad value fails before the sweep
    starts, as a ScenarioError naming the sweep file, the key and the member."""
    for task in tasks:
        try:
            load_scenario(spec.base, task.overrides)
        except ScenarioError as exc:
            if exc.source != str(spec.base) or not exc.key:  # the base file itself is bad
                raise
            kind = "vary" if exc.key in spec.varied else "set" if exc.key in spec.fixed else ""
            key = f"{kind}.{exc.key}" if kind else f"{spec.base}: {exc.key}"
            raise ScenarioError(str(spec.path), key,
                                f"run {task.index}: {exc.problem}") from None


# ----------------------------------------------------------------------------- one member
def log_path(log_dir: str | Path, index: int) -> Path:
    """The MCAP log of member ``index``: ``log_dir/run_XXXX.mcap``."""
    return Path(log_dir) / f"run_{index:04d}.mcap"


def run_task(base_path: str | Path, task: Task, log_dir: str | Path | None = None
             ) -> dict[str, Any]:
    """Fly one member (``quad-vtol run BASE --set ...``); with ``log_dir`` also log it.

    Returns one CSV row: index, seed, the varied values, status, reason, physics_steps (the
    simulated MuJoCo steps) and every metric of ``/run/summary``. Any exception becomes
    status ``error`` with the reason; this function never raises for a member's failure.
    """
    from quad_vtol.sim.logged_run import run_with_log
    from quad_vtol.sim.mujoco_plant import MujocoRunner

    row: dict[str, Any] = {"index": task.index, "seed": task.seed, **task.values}
    try:
        runner = MujocoRunner(load_scenario(base_path, task.overrides))
        if log_dir is None:
            result = runner.run()
        else:
            Path(log_dir).mkdir(parents=True, exist_ok=True)
            result = run_with_log(runner, log_path(log_dir, task.index))
    except Exception as exc:
        return {**row, "status": "error", "reason": f"{type(exc).__name__}: {exc}",
                "physics_steps": 0}
    return result_row(task, result, runner.substeps)


def result_row(task: Task, result: Any, substeps: int) -> dict[str, Any]:
    """The CSV row of a flown member: index, seed, varied values, status, reason,
    physics_steps and the metrics of its RunResult (``substeps`` physics steps a period)."""
    return {"index": task.index, "seed": task.seed, **task.values, "status": result.status,
            "reason": result.reason, "physics_steps": result.trajectory.n * substeps,
            **result.metrics}


def error_row(task: Task, reason: str) -> dict[str, Any]:
    """The row of a member whose worker failed outside :func:`run_task`."""
    return {"index": task.index, "seed": task.seed, **task.values, "status": "error",
            "reason": reason, "physics_steps": 0}


# ----------------------------------------------------------------------------- executors
Progress = Callable[[dict[str, Any]], None]
Executor = Callable[[Sequence[Task], Path, int, Path | None, Progress | None],
                    list[dict[str, Any]]]


def run_tasks(base_path: str | Path, log_dir: str | Path | None, tasks: Sequence[Task]
              ) -> list[dict[str, Any]]:
    """:func:`run_task` of each task, in order (the local executor's unit of work)."""
    return [run_task(base_path, task, log_dir) for task in tasks]


def execute_pool(work: Sequence[Sequence[Task]], fn: Callable[..., list[dict[str, Any]]],
                 args: tuple, workers: int, done: Progress) -> None:
    """``done(row)`` for every row of ``fn(*args, tasks)`` over each ``tasks`` in ``work``:
    in this process for ``workers == 1`` (a member ended by Ctrl-C stops the sweep), else
    in a ``ProcessPoolExecutor`` of ``workers`` spawned processes, where a worker that dies
    gives error rows for its tasks and the rest go on."""
    if workers == 1:
        for tasks in work:
            for row in fn(*args, tasks):
                done(row)
                if row["status"] == "interrupted":  # Ctrl-C ended this member: stop here
                    raise KeyboardInterrupt
        return
    import concurrent.futures as cf
    import multiprocessing

    with cf.ProcessPoolExecutor(max_workers=workers,
                                mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(fn, *args, tasks): tasks for tasks in work}
        try:
            for future in cf.as_completed(futures):
                try:
                    rows = future.result()
                except Exception as exc:  # a worker died (e.g. killed); keep going
                    rows = [error_row(task, f"worker failed: {type(exc).__name__}: {exc}")
                            for task in futures[future]]
                for row in rows:
                    done(row)
        except KeyboardInterrupt:
            pool.shutdown(wait=False, cancel_futures=True)
            raise


def _collector(progress: Progress | None) -> tuple[list[dict[str, Any]], Progress]:
    """(rows, done): done(row) appends the row and reports it to ``progress``."""
    rows: list[dict[str, Any]] = []

    def done(row: dict[str, Any]) -> None:
        rows.append(row)
        if progress is not None:
            progress(row)

    return rows, done


def execute_local(tasks: Sequence[Task], base_path: Path, workers: int,
                  log_dir: Path | None, progress: Progress | None) -> list[dict[str, Any]]:
    """Run the tasks on this machine one member at a time per process: in this process for
    ``workers == 1``, else ``workers`` processes. ``progress(row)`` after each member."""
    rows, done = _collector(progress)
    execute_pool([[task] for task in tasks], run_tasks, (base_path, log_dir), workers, done)
    return rows


def dask_distributed() -> tuple[Any, Any, Any]:
    """dask.distributed's (Client, LocalCluster, as_completed), or a QuadVtolError naming the
    extra to install."""
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise QuadVtolError("--executor dask needs the optional extra: "
                            "pip install 'quad-vtol[dask]'") from None
    return Client, LocalCluster, as_completed


def execute_dask(tasks: Sequence[Task], base_path: Path, workers: int, log_dir: Path | None,
                 progress: Progress | None, scheduler: str | None = None
                 ) -> list[dict[str, Any]]:
    """Run the tasks on a Dask cluster: the scheduler at ``scheduler`` (``tcp://HOST:8786``)
    or, without one, a ``LocalCluster`` of ``workers`` single-threaded processes."""
    Client, LocalCluster, as_completed = dask_distributed()
    rows: list[dict[str, Any]] = []
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
    try:
        client = Client(cluster if cluster is not None else scheduler)
    except OSError as exc:
        if cluster is not None:
            cluster.close()
        raise QuadVtolError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    try:
        base = str(Path(base_path).resolve())
        logs = None if log_dir is None else str(Path(log_dir).resolve())
        futures = {client.submit(run_task, base, task, logs, pure=False): task
                   for task in tasks}
        for future in as_completed(list(futures)):
            try:
                row = future.result()
            except Exception as exc:  # the worker died or could not run the task
                row = error_row(futures[future], f"worker failed: {type(exc).__name__}: {exc}")
            rows.append(row)
            if progress is not None:
                progress(row)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return rows


#: Executors by name; each is ``execute(tasks, base_path, workers, log_dir, progress)``.
#: Most members flown together in one process by the batch executor. Memory: each member
#: keeps its rows, 13 MB per 30 s at 1 kHz, so a batch of 64 holds about 0.85 GB; batches
#: are made smaller where the workers' batches would hold more than a quarter of the
#: machine's memory (:func:`batches`).
BATCH_SIZE = 64


def run_batch(base_path: str | Path, tasks: Sequence[Task]) -> list[dict[str, Any]]:
    """Fly compatible members together (:class:`quad_vtol.sim.batch.BatchRunner`): the rows
    :func:`run_task` gives for each, in order. If the batch cannot be formed or fails as a
    whole, its members are flown one by one."""
    from quad_vtol.sim.batch import BatchRunner

    try:
        runner = BatchRunner([load_scenario(base_path, task.overrides) for task in tasks])
        results = runner.run()
    except Exception:
        return [run_task(base_path, task) for task in tasks]
    return [result_row(task, result, member.substeps)
            for task, result, member in zip(tasks, results, runner.runners, strict=True)]


def member_row_bytes(scenario: Scenario) -> int:
    """Memory a batch member's recorded rows take, bytes."""
    from quad_vtol.sim.loop import control_periods, row_bytes, steps_per_period

    period = steps_per_period(scenario) * scenario.sim.timestep
    return row_bytes(control_periods(scenario.sim.duration, period))


def batches(tasks: Sequence[Task], base_path: Path, workers: int,
            size: int = BATCH_SIZE, memory: int | None = None
            ) -> tuple[list[list[Task]], list[dict[str, Any]]]:
    """Tasks grouped by :func:`quad_vtol.sim.batch.group_key` and cut into batches of at most
    ``size``, small enough that every worker gets one and that ``workers`` batches in flight
    hold at most a quarter of ``memory`` (default: this machine's) in rows; plus the rows of
    members whose scenario does not load."""
    from quad_vtol.sim.batch import group_key
    from quad_vtol.sim.loop import physical_memory

    memory = physical_memory() if memory is None else memory
    groups: dict[tuple, list[Task]] = {}
    row_bytes: dict[tuple, int] = {}
    failed: list[dict[str, Any]] = []
    for task in tasks:
        try:
            scenario = load_scenario(base_path, task.overrides)
            key = group_key(scenario)
        except Exception as exc:
            failed.append(error_row(task, f"{type(exc).__name__}: {exc}"))
            continue
        groups.setdefault(key, []).append(task)
        row_bytes[key] = member_row_bytes(scenario)
    out = []
    for key, members in groups.items():
        step = min(size, math.ceil(len(members) / workers))
        if memory is not None:
            step = min(step, memory // (4 * workers * max(row_bytes[key], 1)))
        step = max(1, step)
        out += [members[i:i + step] for i in range(0, len(members), step)]
    return out, failed


def execute_batch(tasks: Sequence[Task], base_path: Path, workers: int,
                  log_dir: Path | None, progress: Progress | None) -> list[dict[str, Any]]:
    """Batches of compatible members (:func:`batches`), each flown in one process
    (:func:`run_batch`), ``workers`` processes at a time. With ``log_dir`` (per-run logs) the
    members go through :func:`execute_local`."""
    if log_dir is not None:
        return execute_local(tasks, base_path, workers, log_dir, progress)
    rows, done = _collector(progress)
    work, failed = batches(tasks, base_path, workers)
    for row in failed:
        done(row)
    execute_pool(work, run_batch, (base_path,), workers, done)
    return rows


EXECUTORS: dict[str, Executor] = {"batch": execute_batch, "local": execute_local,
                                  "dask": execute_dask}


# ----------------------------------------------------------------------------- the sweep
@dataclass
class SweepResult:
    """A finished sweep: rows sorted by index, the summary, and the files written."""

    rows: list[dict[str, Any]]
    summary: dict[str, Any]
    files: list[Path]


def prepare_out_dir(out: Path, force: bool) -> None:
    """Create ``out``; refuse a non-empty one unless ``force`` (which overwrites only the
    sweep's own files and never deletes anything)."""
    if out.exists() and not out.is_dir():
        raise QuadVtolError(f"{out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise QuadVtolError(f"{out}: folder is not empty; choose another --out or pass --force "
                            "(overwrites runs.csv, summary.json, plots/ and logs/run_*.mcap "
                            "only)")
    out.mkdir(parents=True, exist_ok=True)


def run_sweep(spec: SweepSpec, out: str | Path, *, executor: str = "batch",
              workers: int | None = None, logs: bool = False, force: bool = False,
              scheduler: str | None = None, progress: Progress | None = None,
              plots: bool = True) -> SweepResult:
    """Expand, validate and run the sweep, then write its outputs into ``out``.

    ``workers``: processes (default: os.cpu_count(), at most one per member); ``logs``:
    write ``out/logs/run_XXXX.mcap``. A member's failure is a row, never an exception.
    On Ctrl-C the rows finished so far are written and KeyboardInterrupt propagates.
    """
    if executor not in EXECUTORS:
        raise QuadVtolError(f"--executor {executor}: expected one of {', '.join(EXECUTORS)}")
    if scheduler is not None and executor != "dask":
        raise QuadVtolError("--scheduler needs --executor dask")
    if workers is not None and workers < 1:
        raise QuadVtolError(f"--workers: expected a positive integer, found {workers}")
    if executor == "dask":
        dask_distributed()  # fail before anything runs or is written
    tasks = expand(spec)
    validate_tasks(spec, tasks)
    out = Path(out)
    prepare_out_dir(out, force)
    n = min(workers or os.cpu_count() or 1, len(tasks))
    log_dir = out / LOGS_DIR if logs else None
    extra = {"executor": executor, "workers": n} if scheduler is None else \
        {"executor": executor, "scheduler": scheduler}
    run = EXECUTORS[executor]
    if scheduler is not None:
        run = functools.partial(execute_dask, scheduler=scheduler)
    finished: list[dict[str, Any]] = []

    def on_row(row: dict[str, Any]) -> None:
        finished.append(row)
        if progress is not None:
            progress(row)

    wall0 = time.perf_counter()
    try:
        run(tasks, spec.base, n, log_dir, on_row)
    except KeyboardInterrupt:
        write_outputs(spec, finished, time.perf_counter() - wall0, out, plots=False,
                      extra={**extra, "interrupted": True})
        raise
    wall = time.perf_counter() - wall0
    return write_outputs(spec, finished, wall, out, plots=plots, extra=extra)


# ----------------------------------------------------------------------------- outputs
def columns(spec: SweepSpec, rows: Sequence[dict[str, Any]]) -> list[str]:
    """CSV columns: index, seed, the varied keys, status, reason, physics_steps, then every
    metric seen in any row, sorted."""
    fixed = [*LEADING_COLUMNS, *spec.varied, *STATUS_COLUMNS]
    metrics = sorted({key for row in rows for key in row} - set(fixed))
    return [*fixed, *metrics]


def summarize(spec: SweepSpec, rows: Sequence[dict[str, Any]], wall_s: float
              ) -> dict[str, Any]:
    """summary.json: counts, success rate (completed / runs), wall time (s), simulated
    physics steps per wall second, and quantiles of every metric over completed runs."""
    completed = [row for row in rows if row["status"] == "completed"]
    statuses: dict[str, int] = {}
    for row in rows:
        statuses[row["status"]] = statuses.get(row["status"], 0) + 1
    steps = sum(int(row.get("physics_steps", 0)) for row in rows)
    metric_keys = [c for c in columns(spec, rows) if c not in
                   (*LEADING_COLUMNS, *spec.varied, *STATUS_COLUMNS)]
    quantiles: dict[str, dict[str, float]] = {}
    for key in metric_keys:
        values = np.array([row[key] for row in completed if _is_number(row.get(key))], float)
        if len(values):
            quantiles[key] = {name: float(np.quantile(values, q)) for name, q in QUANTILES}
    return {"sweep": str(spec.path), "base": str(spec.base), "runs": spec.runs,
            "finished": len(rows), "completed": len(completed),
            "success_rate": len(completed) / spec.runs, "statuses": statuses,
            "wall_s": wall_s, "physics_steps": steps,
            "quad_steps_per_s": steps / wall_s if wall_s > 0 else 0.0,
            "varied": list(spec.varied), "quantiles": quantiles}


def write_csv(path: Path, spec: SweepSpec, rows: Sequence[dict[str, Any]]) -> None:
    """runs.csv, one row per member (floats as repr, so they read back exactly)."""
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns(spec, rows), restval="")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(v) for k, v in row.items()})


def _cell(value: Any) -> Any:
    return toml_value(value) if isinstance(value, (list, tuple, bool)) else value


def write_outputs(spec: SweepSpec, rows: Sequence[dict[str, Any]], wall_s: float, out: Path,
                  *, plots: bool = True, extra: Mapping[str, Any] | None = None
                  ) -> SweepResult:
    """Write runs.csv (rows sorted by index), summary.json and, with ``plots``, the PNGs."""
    rows = sorted(rows, key=lambda row: row["index"])
    summary = {**summarize(spec, rows, wall_s), **(extra or {})}
    write_csv(out / "runs.csv", spec, rows)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    files = [out / "runs.csv", out / "summary.json"]
    if plots:
        files += plot_sweep(spec, rows, out / PLOTS_DIR)
    return SweepResult(rows=rows, summary=summary, files=files)


def plot_sweep(spec: SweepSpec, rows: Sequence[dict[str, Any]], out: Path) -> list[Path]:
    """One scatter per (metric of PLOT_METRICS, varied key): ``out/METRIC_vs_KEY.png``;
    runs that did not complete are red."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for key in spec.varied:
        xs = [row[key] if _is_number(row[key]) else toml_value(row[key]) for row in rows]
        for metric in PLOT_METRICS:
            fig, ax = plt.subplots(figsize=(5.5, 4.0), layout="constrained")
            for ok, colour, label in ((True, "tab:blue", "completed"),
                                      (False, "tab:red", "not completed")):
                pts = [(x, row[metric]) for x, row in zip(xs, rows, strict=True)
                       if (row["status"] == "completed") == ok and _is_number(row.get(metric))]
                if pts:
                    ax.scatter(*zip(*pts, strict=True), s=14, c=colour, label=label)
            ax.set_xlabel(key)
            ax.set_ylabel(metric)
            ax.set_title(f"{metric} vs {key}")
            ax.grid(alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend()
            path = out / f"{metric}_vs_{key}.png"
            fig.savefig(path, dpi=100)
            plt.close(fig)
            paths.append(path)
    return paths
