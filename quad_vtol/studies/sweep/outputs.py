"""Sweep outputs: runs.csv, summary.json and the plots."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quad_vtol.errors import ScenarioError
from quad_vtol.log.files import MCAP_OUTPUT
from quad_vtol.paths import (
    PNG_METADATA,
    PNG_OUTPUT,
    Replaceable,
    check_output_file,
    create_exclusive,
    remove_earlier_output,
    write_bytes_whole,
    write_text_whole,
    write_whole,
)
from quad_vtol.studies.sweep.members import log_path
from quad_vtol.studies.sweep.spec import (
    SweepSpec,
    Task,
    _is_number,
    check_scenario_key,
    toml_value,
)

#: Metrics plotted against every varied key.
PLOT_METRICS = ("max_ez_m", "max_lateral_m", "max_tilt_rad", "saturation_fraction")

#: Metrics that measure the computer, not the flight (they differ between identical runs).
WALL_CLOCK_METRICS = ("wall_s", "real_time_factor")

#: Quantiles in summary.json, as (name, fraction).
QUANTILES = (("p0", 0.0), ("p5", 0.05), ("p50", 0.5), ("p95", 0.95), ("p100", 1.0))

#: Columns that come before the varied keys and after them (then the sorted metrics).
LEADING_COLUMNS = ("index", "seed")
#: Keys of a member's row that are bookkeeping, not results, and not columns of runs.csv:
#: ``flown_alone`` is counted in summary.json (the local and dask executors, which fly every
#: member alone, have none, and runs.csv is the same whichever executor flew it); ``track``
#: is a kept trajectory (``Task.track``, the benchmark's overlays).
BOOKKEEPING = ("flown_alone", "track")
STATUS_COLUMNS = ("status", "reason", "physics_steps")

#: Files the sweep writes into its output folder (``--force`` may overwrite only these).
OUTPUT_FILES = ("runs.csv", "summary.json")
PLOTS_DIR, LOGS_DIR = "plots", "logs"


@dataclass
class SweepResult:
    """A finished sweep: rows sorted by index, the summary, and the files written."""

    rows: list[dict[str, Any]]
    summary: dict[str, Any]
    files: list[Path]


def columns(spec: SweepSpec, rows: Sequence[dict[str, Any]]) -> list[str]:
    """CSV columns: index, seed, the varied keys, status, reason, physics_steps, then every
    metric seen in any row, sorted."""
    fixed = [*LEADING_COLUMNS, *spec.varied, *STATUS_COLUMNS]
    metrics = sorted({key for row in rows for key in row} - {*fixed, *BOOKKEEPING})
    return [*fixed, *metrics]


def summarize(spec: SweepSpec, rows: Sequence[dict[str, Any]], wall_s: float
              ) -> dict[str, Any]:
    """summary.json: counts, success rate (completed / runs), wall time (s), simulated
    physics steps per wall second, quantiles of every metric over the completed runs where
    it is a finite number, and per metric how many completed runs have it NaN or infinite
    (``not_finite``: a recovery time of a run that never recovered is NaN, which the
    quantiles alone would hide)."""
    completed = [row for row in rows if row["status"] == "completed"]
    statuses: dict[str, int] = {}
    for row in rows:
        statuses[row["status"]] = statuses.get(row["status"], 0) + 1
    steps = sum(int(row.get("physics_steps", 0)) for row in rows)
    metric_keys = [c for c in columns(spec, rows) if c not in
                   (*LEADING_COLUMNS, *spec.varied, *STATUS_COLUMNS)]
    quantiles: dict[str, dict[str, float]] = {}
    not_finite: dict[str, int] = {}
    for key in metric_keys:
        values = np.array([row[key] for row in completed if _is_number(row.get(key))], float)
        if len(values):
            quantiles[key] = {name: float(np.quantile(values, q)) for name, q in QUANTILES}
        missing = sum(isinstance(row.get(key), float) and not math.isfinite(row[key])
                      for row in completed)
        if missing:
            not_finite[key] = missing
    return {"sweep": str(spec.path), "base": str(spec.base), "runs": spec.runs,
            "finished": sum(row["status"] != "interrupted" for row in rows),
            "completed": len(completed),
            "success_rate": len(completed) / spec.runs, "statuses": statuses,
            "wall_s": wall_s, "physics_steps": steps,
            "quad_steps_per_s": steps / wall_s if wall_s > 0 else 0.0,
            "varied": list(spec.varied), "quantiles": quantiles, "not_finite": not_finite,
            "flown_alone": sum(1 for row in rows if row.get("flown_alone")),
            **({"note": "members whose controller does not batch (no stacked/take) were flown "
                        "one by one"} if any(row.get("flown_alone") for row in rows) else {})}


def write_csv(path: Path, spec: SweepSpec, rows: Sequence[dict[str, Any]]) -> None:
    """runs.csv, one row per member (floats as repr, so they read back exactly)."""
    fields = columns(spec, rows)

    def write(fh: Any) -> None:
        writer = csv.DictWriter(fh, fieldnames=fields, restval="")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(v) for k, v in row.items() if k in fields})

    write_whole(path, write, newline="")


def _cell(value: Any) -> Any:
    return toml_value(value) if isinstance(value, (list, tuple, bool)) else value


def write_outputs(spec: SweepSpec, rows: Sequence[dict[str, Any]], wall_s: float, out: Path,
                  *, extra: Mapping[str, Any] | None = None) -> SweepResult:
    """Write runs.csv (rows sorted by index) and summary.json (the plots: :func:`plot_sweep`)."""
    rows = sorted(rows, key=lambda row: row["index"])
    summary = {**summarize(spec, rows, wall_s), **(extra or {})}
    write_csv(out / "runs.csv", spec, rows)
    write_summary(out, summary)
    return SweepResult(rows=rows, summary=summary, files=[out / "runs.csv", out / "summary.json"])


def write_summary(out: Path, summary: Mapping[str, Any]) -> Path:
    """summary.json in ``out``, written whole."""
    return write_text_whole(out / "summary.json", json.dumps(summary, indent=2) + "\n")


def check_plot_outputs(spec: SweepSpec, folder: Path) -> None:
    """Before the runs: the plots :func:`plot_sweep` will write into ``folder`` replace only
    an earlier sweep's (PNG figures quad_vtol drew, ``paths.check_output_file``), and
    ``folder`` is not a link (the figures would land outside ``--out``). Raises
    ScenarioError (exit 2) naming ``--out``."""
    if folder.is_symlink():
        raise ScenarioError("", "--out", f"{folder} is a link; the sweep draws its plots into "
                            "a folder of its own (remove the link, or choose another --out)")
    for key in spec.varied:
        for metric in PLOT_METRICS:
            check_output_file(folder / f"{metric}_vs_{key}.png", replaces=PNG_OUTPUT)


#: The tables a sweep writes into ``--out``, and the kind of file each may replace there.
TABLE_OUTPUTS: dict[str, Replaceable] = {
    "runs.csv": Replaceable("a sweep's runs.csv", lambda head: head.startswith(b"index,seed,")),
    "summary.json": Replaceable("a sweep summary", lambda head: head.startswith(b'{\n  "sweep": ')),
}


def check_table_outputs(out: Path) -> None:
    """Before the runs (``--force`` into a folder): runs.csv and summary.json there replace
    only an earlier sweep's (``paths.check_output_file``: not a user's file, not a folder).
    Raises ScenarioError (exit 2) naming ``--out``."""
    for name, kind in TABLE_OUTPUTS.items():
        check_output_file(out / name, replaces=kind)


def check_log_outputs(tasks: Sequence[Task], folder: Path) -> None:
    """Before the runs of a sweep with ``--logs``: ``folder`` is not a link (the logs would
    land outside ``--out``) and each member's ``run_XXXX.mcap`` there replaces only an
    earlier log (``paths.check_output_file``). Raises ScenarioError (exit 2) naming
    ``--out``."""
    if folder.is_symlink():
        raise ScenarioError("", "--out", f"{folder} is a link; the sweep writes its logs into "
                            "a folder of its own (remove the link, or choose another --out)")
    paths = [log_path(folder, task.index) for task in tasks]
    for path in paths[:1] + [p for p in paths[1:] if os.path.lexists(p)]:  # the folder once
        check_output_file(path, replaces=MCAP_OUTPUT)


def drop_plots(folder: Path) -> None:
    """Remove the plots an earlier sweep drew into ``folder``, so that the folder never shows
    another sweep's figures beside this one's rows: regular files named
    ``METRIC_vs_KEY.png`` with a metric of PLOT_METRICS and a scenario key (whatever that
    sweep varied) that are PNG figures quad_vtol drew (``paths.PNG_OUTPUT``: a user's image
    of that name stays). Nothing else, and nothing when ``folder`` is a link
    (its files are not the sweep's)."""
    if folder.is_symlink() or not folder.is_dir():
        return
    for metric in PLOT_METRICS:
        for path in folder.glob(f"{metric}_vs_*.png"):
            if _is_key(path.name[len(metric) + len("_vs_"):-len(".png")]):
                remove_earlier_output(path, PNG_OUTPUT)


def _is_key(text: str) -> bool:
    """Whether ``text`` names one scenario value (a sweep could have varied it)."""
    try:
        check_scenario_key(text, "", "")
    except ScenarioError:
        return False
    return True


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
            buffer = io.BytesIO()
            fig.savefig(buffer, format="png", dpi=100, metadata=PNG_METADATA)
            plt.close(fig)
            write_bytes_whole(path, buffer.getvalue())
            paths.append(path)
    return paths


#: The name of a :class:`RowJournal` (what a sweep or benchmark killed outright leaves): the
#: output folder's own file, never a user's, so a folder holding only journals counts as
#: empty and reproduce's folder checks take it.
JOURNAL_NAME = re.compile(r"runs\.[0-9a-f]{8}\.partial\.jsonl")


def journals_only(folder: Path) -> bool:
    """Whether ``folder`` holds nothing but :data:`JOURNAL_NAME` files (or nothing)."""
    return all(JOURNAL_NAME.fullmatch(entry.name) and entry.is_file()
               and not entry.is_symlink() for entry in folder.iterdir())


class RowJournal:
    """Each finished member's row as it comes back, one JSON object a line, in a file of its
    own, ``runs.<random>.partial.jsonl`` in the output folder (created exclusively at the
    first row: never a file that was there). Removed once the tables are written
    (:meth:`close`). After a crash of the sweep's own process (SIGKILL, out of memory, a
    crash in native code while members fly in it with ``--workers 1``) or an error that
    ends the sweep, it holds every row that had finished: what would otherwise be lost with
    the rows kept in memory. Best effort: a journal that cannot be written (a full disk)
    stops journaling, never the sweep."""

    def __init__(self, out: Path) -> None:
        self.out = out
        self.path: Path | None = None
        self._file: Any = None
        self._broken = False

    def add(self, row: Mapping[str, Any]) -> None:
        """Append ``row`` (its numbers and strings; arrays, such as a kept track, left out)."""
        if self._file is None and not self._broken:
            try:
                fd, self.path = create_exclusive(self.out, "runs.", ".partial.jsonl")
                self._file = open(fd, "w", encoding="utf-8")  # noqa: SIM115 (see close())
            except OSError:
                self._broken = True
        if self._file is None:
            return
        kept = {k: (float(v) if isinstance(v, np.floating) else v) for k, v in row.items()
                if v is None or isinstance(v, (str, bool, int, float, np.floating))}
        try:
            self._file.write(json.dumps(kept) + "\n")
            self._file.flush()
        except (OSError, ValueError):
            self._broken = True
            self.close()

    def close(self) -> None:
        """Close and remove the journal (the tables now hold its rows)."""
        if self._file is not None:
            with contextlib.suppress(OSError):
                self._file.close()
            self._file = None
        if self.path is not None:
            self.path.unlink(missing_ok=True)
            self.path = None

