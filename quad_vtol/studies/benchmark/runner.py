"""A whole benchmark: expand and validate the suite, fly every member through the sweep
executors, aggregate, write the tables, then the report page."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from quad_vtol.errors import KeptInterrupt
from quad_vtol.paths import (
    adopt_staged,
    folder_held,
    keep_beside,
    keep_unless_empty,
    refuse_if_held,
    remove_earlier_output,
    staging_folder,
    write_text_whole,
)
from quad_vtol.signals import signals_deferred
from quad_vtol.studies.benchmark.aggregates import PAIRED_METRICS, aggregate, paired
from quad_vtol.studies.benchmark.outputs import (
    MARKER,
    OUTPUT_KINDS,
    prepare_out_dir,
    summary_json,
    write_outputs,
)
from quad_vtol.studies.benchmark.runs import (
    ClipMaker,
    Expanded,
    Track,
    default_workers,
    error_runs,
    failure_clips,
    run_members,
    take_track,
    worst_failures,
)
from quad_vtol.studies.benchmark.suite import Suite, expand, validate_members
from quad_vtol.studies.sweep.executors import check_executor
from quad_vtol.studies.sweep.outputs import RowJournal


@dataclass
class BenchmarkResult:
    """A finished benchmark: the runs (sorted by index), the scorecard, benchmark.json's
    summary, the files written, the tracks the runs kept (seed 0 of each controller of
    each task, for the overlays; in the order they finished) and the paired comparison
    (:func:`~.aggregates.paired`: the rows of each of PAIRED_METRICS, position first)."""

    rows: list[dict[str, Any]]
    scorecard: list[dict[str, Any]]
    summary: dict[str, Any]
    files: list[Path]
    tracks: list[Track] = field(default_factory=list)
    pairs: list[dict[str, Any]] = field(default_factory=list)


def prepare(suite: Suite, *, quick: bool = False) -> tuple[Suite, Expanded]:
    """The suite to fly (``quick``: :meth:`Suite.quick`) and its validated members."""
    if quick:
        suite = suite.quick()
    expanded = expand(suite)
    validate_members(suite, expanded)
    return suite, expanded


def run_benchmark(suite: Suite, out: str | Path, *, executor: str = "batch",
                  workers: int | None = None, quick: bool = False,
                  scheduler: str | None = None,
                  progress: Callable[[dict[str, Any]], None] | None = None,
                  report: bool = True, make_clip: ClipMaker | None = None,
                  on_phase: Callable[[str], None] | None = None,
                  on_start: Callable[[], None] | None = None) -> BenchmarkResult:
    """Fly the suite and write runs.csv, scorecard.csv, paired.csv, scorecard.md,
    benchmark.json and, with ``report``, report.html into ``out``.

    Args:
        suite: the parsed suite. out: the output folder (new, empty, or a previous
            benchmark's). executor: a sweep executor (batch, local, dask). workers:
            processes (default: the CPU count, at most one per run). quick: few seeds, short
            runs. scheduler: a Dask scheduler address. progress: ``progress(row)`` per run.
        report: write report.html (with the tracks seed 0 of each controller kept, and each
            controller's worst failure re-flown when ``make_clip`` renders clips).
        make_clip: (scenario, overrides, failure time s) -> MP4 bytes; None: no clips.
        on_phase: told the name of each phase after the runs ("report").
        on_start: called once the input is checked (the suite, every member's scenario, the
            output folder), before the first run: where a caller's warnings go, so that bad
            input stays one line.

    Raises:
        KeyboardInterrupt: Ctrl-C or SIGTERM: the workers are stopped, the tables of the
            runs that finished are written (``"interrupted": true``, no report): into
            ``out``, or into ``out/interrupted`` (``-1``, ...) when ``out`` holds a previous
            benchmark, which then stays as it was.
        QuadVtolError: bad input, before anything runs or is written.
    """
    check_executor(executor, workers, scheduler)
    suite, expanded = prepare(suite, quick=quick)
    out = Path(out)
    refuse_if_held(out)
    created = not out.exists()
    prepare_out_dir(out)
    with folder_held(out):
        prepare_out_dir(out)     # again, now that no other command writes here
        if on_start is not None:
            on_start()
        earlier = (out / MARKER).is_file()          # a previous benchmark's, checked as ours
        runs = sum(len(members) for _, members in expanded)
        n = default_workers(workers, runs)
        finished: list[dict[str, Any]] = []
        tracks: list[Track] = []
        journal = RowJournal(out)

        def on_row(row: dict[str, Any]) -> None:
            track = take_track(row)
            if track is not None:
                tracks.append(track)
            finished.append(row)
            journal.add(row)
            if progress is not None:
                progress(row)

        tasks = [t.name for t in suite.tasks]
        controllers = [c.name for c in suite.controllers]
        base = {"suite": str(suite.path), "quick": quick, "executor": executor,
                **({"scheduler": scheduler} if scheduler else {"workers": n}),
                "runs": runs, "tasks": tasks, "controllers": controllers, "seed": suite.seed}
        wall0 = time.perf_counter()
        try:
            run_members(expanded, executor, n, on_row, scheduler)
        except KeyboardInterrupt:
            with signals_deferred():  # a second Ctrl-C does not cut the tables short
                kept = (keep_beside(staging_folder(out, ".interrupted-"), out) if earlier
                        else out)                                  # beside a previous one
                _write(suite, finished, {**base, "interrupted": True}, wall0, kept, tasks,
                       controllers)
                journal.close()
                if not earlier:
                    _drop_stale_report(out)
            raise KeptInterrupt(kept) from None
        except BaseException:
            if created and not finished:          # e.g. no scheduler: nothing is left behind
                with contextlib.suppress(OSError):
                    out.rmdir()
            raise
        result = None
        # Over a previous benchmark the new one is made in a fresh folder inside ``out`` and
        # replaces the previous files only once its report is written too.
        made = staging_folder(out, ".new-") if earlier else out
        complete = False      # set, inside a deferral, once every output is in place
        try:
            with signals_deferred():  # the tables are written whole before a signal counts
                result = _write(suite, finished, {**base, "interrupted": False}, wall0, made,
                                tasks, controllers)
                journal.close()
            result.tracks = tracks
            if report:
                if on_phase is not None:
                    on_phase("report")
                result.files.append(write_report(suite, expanded, result, made, make_clip))
                result.summary["report_s"] = (time.perf_counter() - wall0
                                              - result.summary["wall_s"])
                with signals_deferred():
                    write_text_whole(made / MARKER, summary_json(result.summary))
            with signals_deferred():
                if earlier:
                    result.files = adopt_staged(made, out, result.files, last=(MARKER,))
                if not report:
                    _drop_stale_report(out)  # --no-report: no page of other rows beside these
                complete = True
        except KeyboardInterrupt:  # after the runs: every row is there, the report is not
            if complete:              # it came as the benchmark ended: nothing is missing
                raise
            with signals_deferred():
                if result is not None:
                    result.summary["interrupted"] = "report"
                    write_text_whole(made / MARKER, summary_json(result.summary))
                kept = out
                if earlier:                  # kept beside the previous one, which stays whole
                    kept = keep_beside(made, out)
                else:
                    _drop_stale_report(out)
            raise KeptInterrupt(kept) from None
        except BaseException as exc:
            if earlier and not complete:
                keep_unless_empty(made, out, exc)
            raise
        return result


def _drop_stale_report(out: Path) -> None:
    """A benchmark interrupted, or run without a report, has none: a previous run's
    report.html in ``out`` (its own output, the folder being a previous benchmark's) would
    describe other rows."""
    remove_earlier_output(out / "report.html", OUTPUT_KINDS["report.html"])


def _write(suite: Suite, rows: list[dict[str, Any]], base: Mapping[str, Any], wall0: float,
           out: Path, tasks: Sequence[str], controllers: Sequence[str]) -> BenchmarkResult:
    rows = sorted(rows, key=lambda r: r["index"])
    wall = time.perf_counter() - wall0
    steps = sum(int(r.get("physics_steps", 0) or 0) for r in rows)
    finished = sum(row["status"] != "interrupted" for row in rows)  # not one cut short
    summary = {**base, "runs_finished": finished, "wall_s": wall, "physics_steps": steps,
               "quad_steps_per_s": steps / wall if wall > 0 else 0.0}
    scorecard = aggregate(rows, tasks, controllers)
    pairs = [pair for metric in PAIRED_METRICS
             for pair in paired(rows, tasks, controllers, suite.subject_name, metric)]
    files = write_outputs(suite, rows, scorecard, summary, out, pairs)
    return BenchmarkResult(rows=rows, scorecard=scorecard, summary=summary, files=files,
                           pairs=pairs)


def write_report(suite: Suite, expanded: Expanded, result: BenchmarkResult, out: Path,
                 make_clip: ClipMaker | None) -> Path:
    """report.html from the finished runs: figures, overlays (the tracks the runs kept),
    clips (each controller's worst failure re-flown)."""
    from quad_vtol.studies.benchmark.figures import (
        failure_bars,
        png,
        rmse_boxplot,
        trajectory_overlay,
    )
    from quad_vtol.studies.benchmark.report import render_page

    tasks = [t.name for t in suite.tasks]
    controllers = [c.name for c in suite.controllers]
    boxes = {t: png(rmse_boxplot(t, result.rows, controllers)) for t in tasks}
    tracks = sorted(result.tracks, key=lambda t: controllers.index(t.controller))
    overlays = {t: png(trajectory_overlay(t, tracks, controllers)) for t in tasks}
    failures = png(failure_bars(result.scorecard, tasks, controllers))
    worst = worst_failures(result.rows, controllers)
    clips = failure_clips(expanded, worst, make_clip)
    page = render_page(suite, result.scorecard, result.summary, boxes, overlays, failures,
                       clips, worst, result.pairs, error_runs(result.rows, controllers))
    path = out / "report.html"
    write_text_whole(path, page)
    return path
