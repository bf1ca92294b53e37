"""Running a whole sweep: expand, validate, execute, write the outputs."""

from __future__ import annotations

import contextlib
import functools
import os
import re
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from quad_vtol.errors import KeptInterrupt, QuadVtolError
from quad_vtol.paths import (
    adopt_staged,
    folder_held,
    keep_beside,
    keep_unless_empty,
    refuse_if_held,
    staging_folder,
)
from quad_vtol.signals import signals_deferred
from quad_vtol.studies.sweep.executors import EXECUTORS, Progress, check_executor, execute_dask
from quad_vtol.studies.sweep.outputs import (
    LOGS_DIR,
    PLOTS_DIR,
    RowJournal,
    SweepResult,
    check_log_outputs,
    check_plot_outputs,
    check_table_outputs,
    drop_plots,
    journals_only,
    plot_sweep,
    write_outputs,
    write_summary,
)
from quad_vtol.studies.sweep.spec import SweepSpec, Task, expand, validate_tasks


def prepare_out_dir(out: Path, force: bool) -> None:
    """Create ``out``; refuse a non-empty one unless ``force`` (which overwrites only the
    sweep's own files; the one thing a sweep removes is an earlier sweep's plots, once its
    runs end, ``outputs.drop_plots``)."""
    if out.exists() and not out.is_dir():
        raise QuadVtolError(f"{out}: exists and is not a folder")
    if out.is_dir() and not journals_only(out) and not force:
        raise QuadVtolError(f"{out}: folder is not empty; choose another --out or pass --force "
                            "(overwrites runs.csv, summary.json, plots/ and logs/run_*.mcap "
                            "only)")
    out.mkdir(parents=True, exist_ok=True)


#: A member's files in logs/: run_XXXX.mcap, run_XXXX.interrupted(-N).mcap (beside an
#: earlier log), run_XXXX.mcap.partial and run_XXXX.mcap.<random>.partial (while written).
MEMBER_FILE = re.compile(r"run_(\d+)\.")


def log_snapshot(log_dir: Path | None) -> dict[str, tuple[int, int, int]]:
    """What ``log_dir`` holds before the sweep flies: name -> (inode, mtime ns, size)."""
    if log_dir is None:
        return {}
    try:
        return {e.name: _stamp(e) for e in os.scandir(log_dir)}
    except FileNotFoundError:
        return {}


def _stamp(entry: os.DirEntry) -> tuple[int, int, int]:
    st = entry.stat(follow_symlinks=False)
    return st.st_ino, st.st_mtime_ns, st.st_size


def drop_rowless_logs(log_dir: Path, finished: Sequence[dict[str, Any]],
                      before: dict[str, tuple[int, int, int]]) -> None:
    """After an interrupt, remove what this sweep left in ``log_dir`` for members that have
    no row and did not finish: the logs it finished as interrupted, and partial files of
    workers stopped while writing. Kept: any file that was there before it flew (``before``,
    :func:`log_snapshot`: an earlier, killed run's finished logs), and a log that finished
    as completed (a member that ended as the sweep stopped: a result, though its row did not
    come back). One scan of the folder."""
    from quad_vtol.log.inspect import inspect_log

    rowed = {row["index"] for row in finished}
    try:
        entries = list(os.scandir(log_dir))
    except FileNotFoundError:
        return
    for entry in entries:
        member = MEMBER_FILE.match(entry.name)
        if member is None or int(member.group(1)) in rowed:
            continue
        with contextlib.suppress(OSError):
            if before.get(entry.name) == _stamp(entry):
                continue                               # not this sweep's doing
            if entry.name.endswith(".mcap") and not entry.is_symlink():
                info = inspect_log(entry.path)
                if (info.summary or {}).get("status") == "completed":
                    continue                           # a finished flight: kept
            os.unlink(entry.path)


def _check_outputs(spec: SweepSpec, tasks: Sequence[Task], out: Path, *, plots: bool,
                   logs: bool) -> None:
    """Every file the sweep would write into ``out`` replaces only an earlier sweep's
    (plots, logs, tables). Raises ScenarioError (exit 2) naming ``--out``."""
    if plots:
        check_plot_outputs(spec, out / PLOTS_DIR)
    if logs:
        check_log_outputs(tasks, out / LOGS_DIR)
    check_table_outputs(out)


def run_sweep(spec: SweepSpec, out: str | Path, *, executor: str = "batch",
              workers: int | None = None, logs: bool = False, force: bool = False,
              scheduler: str | None = None, progress: Progress | None = None,
              plots: bool = True) -> SweepResult:
    """Expand, validate and run the sweep, then write its outputs into ``out``.

    ``workers``: processes (default: os.cpu_count(), at most one per member); ``logs``:
    write ``out/logs/run_XXXX.mcap``. A member's failure is a row, never an exception.
    On Ctrl-C (or SIGTERM, as the CLI maps it) the workers are stopped at once, the rows
    finished so far are written (``"interrupted": true`` in summary.json, no plots) and
    KeyboardInterrupt propagates; one that comes while the plots are drawn leaves every row
    and ``"interrupted": "plots"``. Each file is written whole (a temporary file renamed).
    """
    check_executor(executor, workers, scheduler)  # fail before anything runs or is written
    tasks = expand(spec)
    validate_tasks(spec, tasks)
    out = Path(out)
    refuse_if_held(out)
    _check_outputs(spec, tasks, out, plots=plots, logs=logs)   # before anything is written
    created = not out.exists()
    prepare_out_dir(out, force)
    with folder_held(out):
        # again, now that no other command writes here: one may have ended meanwhile
        prepare_out_dir(out, force)
        _check_outputs(spec, tasks, out, plots=plots, logs=logs)
        earlier = force and (out / "summary.json").is_file()   # a sweep's: checked above
        # Over an earlier sweep (--force) the tables, plots and logs are made in a fresh folder
        # inside ``out`` and replace the earlier sweep's only once this one has finished.
        made = staging_folder(out, ".new-") if earlier else out
        n = min(workers or os.cpu_count() or 1, len(tasks))
        log_dir = made / LOGS_DIR if logs else None
        flown_by = "local" if executor == "batch" and logs else executor  # execute_batch's rule
        extra = {"executor": flown_by, "workers": n} if scheduler is None else \
            {"executor": executor, "scheduler": scheduler}
        run = EXECUTORS[executor]
        if scheduler is not None:
            run = functools.partial(execute_dask, scheduler=scheduler)
        finished: list[dict[str, Any]] = []
        journal = RowJournal(out)

        def on_row(row: dict[str, Any]) -> None:
            finished.append(row)
            journal.add(row)
            if progress is not None:
                progress(row)

        logs_before = log_snapshot(log_dir)   # an earlier (killed) run's logs: never removed
        wall0 = time.perf_counter()
        try:
            returned = run(tasks, spec.base, n, log_dir, on_row)
            reported = {row["index"] for row in finished}
            for row in returned or ():          # an executor that returns rows it did not report
                if row["index"] not in reported:
                    on_row(row)
        except KeyboardInterrupt:
            with signals_deferred():  # a second Ctrl-C does not cut runs.csv short
                if log_dir is not None:
                    drop_rowless_logs(log_dir, finished, logs_before)
                write_outputs(spec, finished, time.perf_counter() - wall0, made,
                              extra={**extra, "interrupted": True})
                journal.close()
                kept = out
                if earlier:           # beside the earlier sweep, which stays as it was
                    kept = keep_beside(made, out)
                else:
                    drop_plots(out / PLOTS_DIR)   # an earlier sweep's: not of these rows
            raise KeptInterrupt(kept) from None
        except BaseException as exc:
            if earlier:
                keep_unless_empty(made, out, exc)
            if created and not finished:         # e.g. no scheduler: nothing is left behind
                with contextlib.suppress(OSError):
                    out.rmdir()
            raise
        wall = time.perf_counter() - wall0
        result = None
        complete = False      # set, inside a deferral, once every output is in place
        try:
            with signals_deferred():  # the tables are written whole before a signal counts
                result = write_outputs(spec, finished, wall, made, extra=extra)
                journal.close()
                drop_plots(made / PLOTS_DIR)
            if plots:
                result.files += plot_sweep(spec, result.rows, made / PLOTS_DIR)
            with signals_deferred():
                if earlier:      # the earlier sweep's plots go first: none of these rows
                    drop_plots(out / PLOTS_DIR)
                    result.files = adopt_staged(made, out, result.files, last=("summary.json",))
                complete = True
        except KeyboardInterrupt:  # after the runs: every row is there, the plots may not be
            if complete:              # it came as the sweep ended: nothing is missing
                raise
            with signals_deferred():
                if result is not None:
                    result.summary["interrupted"] = "plots"
                    write_summary(made, result.summary)
                kept = keep_beside(made, out) if earlier else out
            raise KeptInterrupt(kept) from None
        except BaseException as exc:
            if earlier and not complete:
                keep_unless_empty(made, out, exc)
            raise
        return result
