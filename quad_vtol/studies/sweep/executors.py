"""Sweep executors: where and how many members run at a time (a process pool on this
machine, one member or one batch per task, or a Dask cluster); :data:`EXECUTORS` by name."""

from __future__ import annotations

import contextlib
import logging
import math
import os
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from quad_vtol.errors import QuadVtolError
from quad_vtol.scenario.params import Scenario, load_scenario
from quad_vtol.signals import ignore_sigint, sigint_blocked, signals_deferred
from quad_vtol.studies.sweep.members import (
    error_row,
    release_row_memory,
    run_batch_members,
    run_task,
    run_tasks,
)
from quad_vtol.studies.sweep.spec import Task

Progress = Callable[[dict[str, Any]], None]
#: ``execute(tasks, base_path, workers, log_dir, progress) -> rows``: every row also goes to
#: ``progress(row)`` as its member ends, where run_sweep journals it (docs/sweeps.md,
#: "Executors"; rows returned and not reported are taken at the end).
Executor = Callable[[Sequence[Task], Path, int, Path | None, Progress | None],
                    list[dict[str, Any]]]



def execute_pool(work: Sequence[Sequence[Task]], fn: Callable[..., list[dict[str, Any]]],
                 args: tuple, workers: int, done: Progress) -> None:
    """``done(row)`` for every row of ``fn(*args, tasks)`` over each ``tasks`` in ``work``:
    in this process for ``workers == 1`` (``fn(..., report=done)`` reports each row as its
    member ends; a member ended by Ctrl-C stops the sweep after the rows of its unit of
    work), else in a ``ProcessPoolExecutor`` of ``workers`` spawned
    processes.

    A worker that dies (killed, or a crash in native code) breaks the whole pool: the units
    of work that had started and not come back are then flown again member by member, each
    member alone in a process of its own (:func:`_fly_alone`), so that only the member that
    kills its process gets an error row and the others get their own rows; the units that
    had not started go to a fresh pool as they were (a worker marks each unit as it begins
    it, :func:`_begin`). Work items are tasks or (base, task) members (a benchmark's).

    KeyboardInterrupt (Ctrl-C, or SIGTERM as the CLI maps it) stops the pool at once
    (:func:`stop_pool`: no worker outlives it); every row that came back before is reported
    and the exception propagates."""
    if workers == 1:
        for tasks in work:
            rows = fn(*args, tasks, report=done)   # each row as its member ends: a member
            if any(row["status"] == "interrupted" for row in rows):   # that kills this
                raise KeyboardInterrupt            # process loses none before it
        return
    import concurrent.futures as cf
    import shutil
    import tempfile

    pool = _spawn_pool(workers)
    futures: dict[cf.Future, Sequence[Task]] = {}
    numbers: dict[cf.Future, int] = {}
    reported: set[cf.Future] = set()
    broken: list[cf.Future] = []            # units of work that a dead worker took down
    marks = Path(tempfile.mkdtemp(prefix="quad_vtol_begun_"))

    def report(future: cf.Future, stopping: bool = False) -> None:
        reported.add(future)
        try:
            rows = future.result()
        except cf.process.BrokenProcessPool:
            if not stopping:
                broken.append(future)
            return
        except Exception as exc:  # e.g. a result that does not unpickle; keep going
            rows = _failed_rows(futures[future], exc)
        for row in rows:
            if not (stopping and row["status"] == "interrupted"):  # stopped, or never begun
                done(row)

    try:
        for number, tasks in enumerate(work):
            with _spawning():
                future = pool.submit(_begin, marks / str(number), fn, *args, tasks)
                futures[future], numbers[future] = tasks, number
        for future in cf.as_completed(futures):
            report(future)
    except BaseException:  # Ctrl-C, SIGTERM (as KeyboardInterrupt) or a failure here
        try:
            stop_pool(pool)
        finally:  # the rows that came back while stopping are kept too (not the stopped:
            for future in futures:  # members in flight, or never begun, have no row)
                if (future not in reported and future.done() and not future.cancelled()
                        and future.exception() is None):
                    report(future, stopping=True)
            shutil.rmtree(marks, ignore_errors=True)
        raise
    pool.shutdown(wait=True)
    begun = [f for f in broken if (marks / str(numbers[f])).exists()]
    shutil.rmtree(marks, ignore_errors=True)
    if broken:
        waiting = [futures[f] for f in broken if f not in begun]
        _fly_alone([task for f in begun for task in futures[f]], fn, args, workers, done)
        if waiting:                   # never begun: batched again, in a fresh pool
            execute_pool(waiting, fn, args, workers, done)


def _begin(mark: Path, fn: Callable[..., list[dict[str, Any]]], *args: Any
           ) -> list[dict[str, Any]]:
    """In a worker: leave ``mark`` (this unit of work has begun), then ``fn(*args)``."""
    mark.touch()
    return fn(*args)


def _failed_rows(items: Sequence[Any], exc: Exception) -> list[dict[str, Any]]:
    """Error rows for work items whose worker failed outside the flight (``exc``)."""
    return [error_row(_task_of(item), f"worker failed: {type(exc).__name__}: {exc}")
            for item in items]


def _task_of(item: Any) -> Task:
    """The :class:`Task` of a work item: a task, or a benchmark's (base, task) member."""
    return item[1] if isinstance(item, tuple) else item


def _spawn_pool(workers: int) -> Any:
    """A ``ProcessPoolExecutor`` of ``workers`` spawned processes that ignore Ctrl-C (each
    submitted within :func:`_spawning`)."""
    import concurrent.futures as cf
    import multiprocessing

    return cf.ProcessPoolExecutor(max_workers=workers, initializer=ignore_sigint,
                                  mp_context=multiprocessing.get_context("spawn"))


def _resource_tracker_running() -> None:
    """Start multiprocessing's resource tracker if it is not running, before SIGINT is
    blocked (:func:`_spawning`): starting it unblocks SIGINT in the thread that starts it,
    which would undo sigint_blocked for the workers spawned after it (a pool's queues start
    it anyway, CPython 3.11; this keeps the order if that changes). Posix only: spawn's
    tracker (Windows has none)."""
    if os.name == "posix":
        from multiprocessing import resource_tracker

        resource_tracker.ensure_running()


@contextlib.contextmanager
def _spawning() -> Iterator[None]:
    """Around a ``submit`` that may spawn a worker, and the line that keeps its future: a
    signal meanwhile is acted on once the worker and its pool are where the caller's
    handler stops them (:func:`stop_pool`), and the worker starts with SIGINT blocked until
    its initializer ignores it (:func:`~quad_vtol.signals.sigint_blocked`: a Ctrl-C during
    its start-up used to end it with a traceback)."""
    _resource_tracker_running()
    with signals_deferred(), sigint_blocked():
        yield


def _fly_alone(items: Sequence[Any], fn: Callable[..., list[dict[str, Any]]], args: tuple,
               workers: int, done: Progress) -> None:
    """``fn(*args, [item])`` for each work item in a process of its own, ``workers`` at a
    time: a member whose process dies gets an error row that names it, and no other. Ctrl-C
    stops every process at once, as :func:`execute_pool`."""
    import concurrent.futures as cf

    pending = list(items)
    running: dict[cf.Future, tuple[Any, Any]] = {}
    try:
        while pending or running:
            while pending and len(running) < workers:
                item = pending.pop(0)
                alone = _spawn_pool(1)
                with _spawning():
                    running[alone.submit(fn, *args, [item])] = (alone, item)
            finished, _ = cf.wait(running, return_when=cf.FIRST_COMPLETED)
            for future in finished:
                alone, item = running.pop(future)
                try:
                    rows = future.result()
                except cf.process.BrokenProcessPool:
                    rows = [error_row(_task_of(item), "its process died while it flew alone "
                                      "(killed, or a crash in native code)")]
                except Exception as exc:
                    rows = _failed_rows([item], exc)
                alone.shutdown(wait=True)
                for row in rows:
                    done(row)
    except BaseException:
        with signals_deferred():     # a second signal after every pool is stopped, not one
            for alone, _ in running.values():    # pool in (each stop_pool holds its own)
                stop_pool(alone)
        raise


#: Seconds a worker is given to exit after SIGTERM before it is killed (SIGKILL).
STOP_GRACE_S = 1.0


def stop_pool(pool: Any, grace_s: float = STOP_GRACE_S) -> None:
    """Stop a ``ProcessPoolExecutor`` now: cancel the work not started, terminate every worker
    (SIGTERM, then SIGKILL after ``grace_s`` s) and join it, so that no process outlives the
    sweep. Members in flight are lost (they have no row).

    A second Ctrl-C or SIGTERM meanwhile (a user pressing it twice; ``timeout`` signals the
    process and its group) is held until every worker is gone, then acted on: it used to
    stop this half-way, and the workers left alive kept the interpreter from exiting."""
    import time

    with signals_deferred():
        processes = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            if process.is_alive():
                process.terminate()
        deadline = time.monotonic() + grace_s
        for process in processes:
            process.join(max(0.0, deadline - time.monotonic()))
            if process.is_alive():
                process.kill()
                process.join()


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


def _ignore_ctrl_c_plugin() -> Any:
    """A Dask worker plugin that makes a LocalCluster's worker processes ignore SIGINT: a
    Ctrl-C in the terminal reaches the whole process group, and each worker printed its
    KeyboardInterrupt traceback while the command, which answers it, stopped them (as the
    process pool's workers do, :func:`~quad_vtol.signals.ignore_sigint`). Defined here:
    dask is optional."""
    from distributed import WorkerPlugin

    class IgnoreCtrlC(WorkerPlugin):
        name = "quad-vtol-ignore-ctrl-c"

        def setup(self, worker: Any) -> None:      # in the worker's main thread
            from quad_vtol.signals import ignore_sigint

            ignore_sigint()

    return IgnoreCtrlC()


def execute_dask(tasks: Sequence[Task], base_path: Path, workers: int, log_dir: Path | None,
                 progress: Progress | None, scheduler: str | None = None
                 ) -> list[dict[str, Any]]:
    """Run the tasks on a Dask cluster: the scheduler at ``scheduler`` (``tcp://HOST:8786``)
    or, without one, a ``LocalCluster`` of ``workers`` single-threaded processes."""
    Client, LocalCluster, as_completed = dask_distributed()
    rows: list[dict[str, Any]] = []
    cluster = None
    try:
        if scheduler is None:
            # Ctrl-C acted on once the cluster is up, so that it is closed below (cut short
            # while its workers start, it was left to distributed's exit hook, which failed
            # on them with a traceback after the command's last line), and its workers
            # spawned deaf to it (its event loop's thread, which spawns them, is started
            # here and keeps the blocked mask)
            with _spawning():
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                       processes=True, dashboard_address=None,
                                       silence_logs=logging.ERROR)  # workers' warnings unsaid
        client = Client(cluster if cluster is not None else scheduler)
        if cluster is not None:          # our own workers: Ctrl-C is the command's to answer
            with contextlib.suppress(Exception):
                client.register_plugin(_ignore_ctrl_c_plugin())
    except (OSError, ValueError, TypeError) as exc:   # unreachable, or not an address
        if cluster is not None:
            cluster.close()
        raise QuadVtolError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    except BaseException:       # Ctrl-C while the local cluster starts: closed, not leaked
        for name in ("distributed", "tornado", "asyncio"):
            logging.getLogger(name).setLevel(logging.CRITICAL)
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close()
        raise
    futures: dict[Any, Task] = {}
    reported: set[Any] = set()

    def report(future: Any, row: dict[str, Any]) -> None:
        reported.add(future)
        rows.append(row)
        if progress is not None:
            progress(row)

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
            report(future, row)
    except KeyboardInterrupt:   # what closing the cluster mid-task logs here is not news
        for name in ("distributed", "tornado"):
            logging.getLogger(name).setLevel(logging.CRITICAL)
        with signals_deferred():   # members that finished but were not yet taken: kept
            for future in futures:
                if future not in reported and future.status == "finished":
                    with contextlib.suppress(Exception):
                        report(future, future.result(timeout=5))
        raise
    finally:
        with signals_deferred():   # a second Ctrl-C once the local cluster's workers are gone
            client.close()         # (as stop_pool), not half-way through closing it
            if cluster is not None:
                cluster.close()
    return rows


def check_executor(executor: str, workers: int | None, scheduler: str | None) -> None:
    """QuadVtolError (exit 2) for an unknown executor, bad workers, a scheduler without dask,
    or dask missing, before anything runs."""
    if executor not in EXECUTORS:
        raise QuadVtolError(f"--executor {executor}: expected one of {', '.join(EXECUTORS)}")
    if scheduler is not None and executor != "dask":
        raise QuadVtolError("--scheduler needs --executor dask")
    if workers is not None and workers < 1:
        raise QuadVtolError(f"--workers: expected a positive integer, found {workers}")
    if executor == "dask":
        dask_distributed()
    if scheduler is not None:
        _check_address(scheduler)


def _check_address(scheduler: str) -> None:
    """QuadVtolError for a scheduler address that is not ``SCHEME://HOST:PORT`` of a scheme
    Dask knows, before anything runs or is written (one that cannot be reached is found when
    the sweep connects)."""
    from distributed.comm import registry
    from distributed.comm.addressing import parse_address, parse_host_port

    try:
        scheme, location = parse_address(scheduler, strict=False)  # HOST:PORT is tcp
        parse_host_port(location)
        if scheme not in registry.backends:
            raise ValueError(f"unknown scheme {scheme!r}")
    except (ValueError, TypeError) as exc:
        raise QuadVtolError(f"--scheduler {scheduler}: expected an address like "
                            f"tcp://HOST:8786 ({exc})") from None


#: Most members flown together in one process by the batch executor. Memory: each member
#: keeps its rows (its own controller's columns), 13-17 MB per 30 s at 1 kHz, so a batch of
#: 160 holds about 2.5 GB; batches are made smaller where the workers' batches would hold
#: more than MEMORY_SHARE of the machine's memory (:func:`member_batches`). Larger batches
#: (320, with 40 % of the memory) measured no faster over the whole benchmark suite with two
#: workers (948.8 against 948.6 worker-seconds; docs/performance.md).
BATCH_SIZE = 160

#: The share of this machine's memory the rows of the batches in flight may take.
MEMORY_SHARE = 1 / 3

#: A member of a batch from any scenario file: (its base scenario, the member).
Member = tuple[Path, Task]


def _internal_names(scenario: Scenario) -> tuple[str, ...]:
    """The internals a member's controller logs (a user controller: as its class declares;
    one that does not load counts as none, its run reports why)."""
    from quad_vtol.control.protocol import internal_names
    from quad_vtol.control.registry import controller_class

    try:
        return internal_names(controller_class(scenario.controller))
    except Exception:
        return ()


def member_row_bytes(scenario: Scenario) -> int:
    """Memory a batch member's recorded rows take, bytes (its own controller's internals
    columns: :class:`~quad_vtol.sim.loop.RowMemory` holds each member's own table)."""
    from quad_vtol.scenario.checks import control_periods
    from quad_vtol.sim.flight import steps_per_period
    from quad_vtol.sim.table import row_width

    period = steps_per_period(scenario) * scenario.sim.timestep
    return (control_periods(scenario.sim.duration, period) * 8
            * row_width(_internal_names(scenario), scenario.sensors.enabled))


def member_batches(members: Sequence[Member], workers: int, size: int = BATCH_SIZE,
                   memory: int | None = None
                   ) -> tuple[list[list[Member]], list[dict[str, Any]]]:
    """Members (of one scenario file or several) grouped by
    :func:`quad_vtol.sim.batch.group_key`, whatever their controllers, and cut into as few
    batches as fit: at most ``size`` members, and few enough that ``workers`` batches in
    flight hold at most MEMORY_SHARE of ``memory`` (default: this machine's) in rows; a group
    is cut further only while there are fewer batches than workers. Within a group the
    members are ordered by controller kind (:func:`by_controller`), so a batch holds as few
    controllers as it can. The batches come largest first (the longest work starts first);
    plus the error rows of members whose scenario does not load."""
    from quad_vtol.sim.batch import group_key
    from quad_vtol.sim.loop import physical_memory

    memory = physical_memory() if memory is None else memory
    groups: dict[tuple, list[Member]] = {}
    row_bytes: dict[tuple, int] = {}        # the most a member of the group takes
    kinds: dict[tuple, list[str]] = {}      # each member's controller kind
    failed: list[dict[str, Any]] = []
    for base, task in members:
        try:
            scenario = load_scenario(base, task.overrides)
            key = group_key(scenario)
        except Exception as exc:
            failed.append(error_row(task, f"{type(exc).__name__}: {exc}"))
            continue
        groups.setdefault(key, []).append((base, task))
        kinds.setdefault(key, []).append(scenario.controller.kind)
        row_bytes[key] = max(row_bytes.get(key, 0), member_row_bytes(scenario))
    groups = {key: by_controller(group, kinds[key]) for key, group in groups.items()}
    cap = {key: max(1, min(size, size if memory is None else
                           int(memory * MEMORY_SHARE) // (workers * max(row_bytes[key], 1))))
           for key in groups}
    count = {key: math.ceil(len(g) / cap[key]) for key, g in groups.items()}
    while sum(count.values()) < workers:
        splittable = [key for key in groups if count[key] < len(groups[key])]
        if not splittable:
            break
        count[max(splittable, key=lambda k: len(groups[k]) / count[k])] += 1
    out = []
    for key, group in groups.items():
        step = math.ceil(len(group) / count[key])
        out += [(row_bytes[key] * step, group[i:i + step])
                for i in range(0, len(group), step)]
    out.sort(key=lambda cost_batch: -cost_batch[0])          # stable: ties keep their order
    return [batch for _, batch in out], failed


def by_controller(group: Sequence[Member], kinds: Sequence[str]) -> list[Member]:
    """A group's members ordered by their controllers' kinds (in the order the kinds first
    appear; stable within a kind). Each controller in a batch costs its own fixed time per
    control period (~70-150 us, docs/performance.md), so a benchmark's tasks that share one
    plant (its three hover tasks: 480 members of five controllers) are cut into batches of
    two controllers each rather than five."""
    first: dict[str, int] = {}
    for kind in kinds:
        first.setdefault(kind, len(first))
    order = sorted(range(len(group)), key=lambda i: first[kinds[i]])
    return [group[i] for i in order]


def batches(tasks: Sequence[Task], base_path: Path, workers: int,
            size: int = BATCH_SIZE, memory: int | None = None
            ) -> tuple[list[list[Task]], list[dict[str, Any]]]:
    """:func:`member_batches` of one sweep's tasks (their base ``base_path``)."""
    work, failed = member_batches([(Path(base_path), t) for t in tasks], workers, size,
                                  memory)
    return [[task for _, task in batch] for batch in work], failed


def execute_batch_members(members: Sequence[Member], workers: int,
                          progress: Progress | None) -> list[dict[str, Any]]:
    """Members of any scenario files in batches (:func:`member_batches`), each flown in one
    process (:func:`run_batch_members`), ``workers`` processes at a time (one pool for
    all)."""
    rows, done = _collector(progress)
    work, failed = member_batches(members, workers)
    for row in failed:
        done(row)
    try:
        execute_pool(work, run_batch_members, (), workers, done)
    finally:                     # workers == 1 flew here: its row memory is not kept after
        release_row_memory()
    return rows


def execute_batch(tasks: Sequence[Task], base_path: Path, workers: int,
                  log_dir: Path | None, progress: Progress | None) -> list[dict[str, Any]]:
    """Batches of compatible members (:func:`member_batches`), each flown in one process,
    ``workers`` processes at a time. With ``log_dir`` (per-run logs) the members go through
    :func:`execute_local`."""
    if log_dir is not None:
        return execute_local(tasks, base_path, workers, log_dir, progress)
    return execute_batch_members([(Path(base_path), t) for t in tasks], workers, progress)


#: Executors by name; each is ``execute(tasks, base_path, workers, log_dir, progress)``.
EXECUTORS: dict[str, Executor] = {"batch": execute_batch, "local": execute_local,
                                  "dask": execute_dask}

