"""Benchmark outputs: the output folder's check, runs.csv, scorecard.csv, paired.csv,
scorecard.md and benchmark.json (the marker that a folder holds a benchmark's output)."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from quad_vtol.errors import QuadVtolError
from quad_vtol.paths import Replaceable, check_output_file, write_text_whole, write_whole
from quad_vtol.studies.benchmark.aggregates import BETTER, MIN_PAIRS, PAIRED_METRICS, WORSE
from quad_vtol.studies.benchmark.suite import MEMBER_KEYS, Suite
from quad_vtol.studies.sweep.outputs import BOOKKEEPING, _cell, journals_only

#: Files a benchmark writes into its folder; ``benchmark.json`` marks the folder as one.
MARKER = "benchmark.json"
OUTPUT_FILES = ("runs.csv", "scorecard.csv", "paired.csv", "scorecard.md", "report.html",
                MARKER)

#: The kind of file each output may replace: a benchmark's own (by its fixed first bytes).
OUTPUT_KINDS: dict[str, Replaceable] = {
    "runs.csv": Replaceable("a benchmark's runs.csv", lambda head: head.startswith(b"index,task,")),
    "scorecard.csv": Replaceable("a benchmark scorecard", lambda head: head.startswith(
        (b"task,controller,", b"task\r\n"))),
    "paired.csv": Replaceable("a benchmark's paired comparison", lambda head: head.startswith(
        (b"task,subject,controller,", b"task\r\n"))),
    "scorecard.md": Replaceable("a benchmark scorecard", lambda head: head.startswith(
        b"# Benchmark scorecard: ")),
    "report.html": Replaceable("a benchmark report", lambda head: head.startswith(
        b'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>Benchmark: ')),
    MARKER: Replaceable("a benchmark summary", lambda head: head.startswith(b'{\n  "suite": ')),
}

#: runs.csv's first columns (then the drawn keys, STATUS_COLUMNS, the sorted metrics).
LEADING_COLUMNS = ("index", *MEMBER_KEYS, "seed")
STATUS_COLUMNS = ("status", "reason", "failure", "physics_steps")


def prepare_out_dir(out: Path) -> None:
    """Create ``out``; refuse a folder that is neither empty nor a previous benchmark's
    output (one with :data:`MARKER`), and in a previous one any file named as an output that
    is not of its kind (:data:`OUTPUT_KINDS`: a file of the user's under the same name).
    Nothing else in it is touched."""
    if out.exists() and not out.is_dir():
        raise QuadVtolError(f"--out {out}: exists and is not a folder")
    if out.is_dir() and not journals_only(out):
        if not (out / MARKER).is_file():
            raise QuadVtolError(f"--out {out}: folder is not empty and holds no previous "
                                f"benchmark output ({MARKER}); choose another folder")
        for name, kind in OUTPUT_KINDS.items():
            check_output_file(out / name, replaces=kind)
    out.mkdir(parents=True, exist_ok=True)


def run_columns(suite: Suite, rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """runs.csv's columns: LEADING_COLUMNS, every task's drawn keys (sorted), STATUS_COLUMNS,
    then every metric seen, sorted."""
    drawn = sorted({key for task in suite.tasks for key in task.random})
    fixed = [*LEADING_COLUMNS, *drawn, *STATUS_COLUMNS]
    metrics = sorted({key for row in rows for key in row} - {*fixed, *BOOKKEEPING})
    return [*fixed, *metrics]


def write_table(path: Path, columns: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> None:
    """A CSV with ``columns`` (floats as repr, so they read back exactly; NaN as 'nan')."""
    def write(fh: Any) -> None:
        writer = csv.DictWriter(fh, fieldnames=list(columns), restval="")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(v) for k, v in row.items() if k in columns})

    write_whole(path, write, newline="")


#: scorecard.md's columns: (key, header, format).
MD_COLUMNS = (
    ("rank", "rank", "{:d}"), ("controller", "controller", "{}"), ("runs", "runs", "{:d}"),
    ("failure_rate", "failure rate [95 % CI]", None),
    ("rmse_mean_m", "RMSE mean (m)", "{:.4f}"), ("rmse_p95_m", "RMSE p95 (m)", "{:.4f}"),
    ("rmse_cvar95_m", "RMSE CVaR95 (m)", "{:.4f}"),
    ("mean_max_position_error_m", "max error (m)", "{:.3f}"),
    ("mean_rms_attitude_error_rad", "att. RMSE (rad)", "{:.4f}"),
    ("mean_recovery_max_s", "recovery (s)", "{:.2f}"),
    ("mean_saturated_time_s", "saturated (s)", "{:.2f}"),
    ("mean_effort_Ns", "effort (N s)", "{:.1f}"),
    ("mean_chattering_Nm_per_s", "chattering (N m/s)", "{:.3g}"),
    ("mean_dhat_gap_Nm", "D-hat gap (N m)", "{:.3g}"),
)


def cell_text(row: Mapping[str, Any], key: str, fmt: str | None) -> str:
    """One scorecard cell as text ('-' for NaN)."""
    if key == "failure_rate":
        if not row["runs"]:
            return "-"
        if math.isnan(row["failure_low"]):            # one flight flown n times
            return (f"{row['failures']}/{row['runs']} = {row['failure_rate']:.0%} "
                    "(one flight: no interval)")
        return (f"{row['failures']}/{row['runs']} = {row['failure_rate']:.0%} "
                f"[{row['failure_low']:.0%}, {row['failure_high']:.0%}]")
    if key == "runs" and row.get("distinct_outcomes", row["runs"]) < row["runs"]:
        return f"{row['runs']} ({row['distinct_outcomes']} distinct)"
    never = row.get("not_recovered", 0)
    if key == "mean_recovery_max_s" and never:      # the mean is over the runs that came back
        shown = "-" if math.isnan(row[key]) else fmt.format(row[key])
        return f"{shown} ({never} of {row['runs'] - row['failures']} never)"
    value = row[key]
    if isinstance(value, float) and math.isnan(value):
        return "-"
    return fmt.format(value) if fmt else str(value)


def p_text(p: float) -> str:
    """A p value as the tables print it: two digits, three near 0.05 (so that 0.0496 beside
    'holds' does not read 0.05), or '< 0.001' below that (1 - P of
    :func:`~.aggregates.t_test_p` has no digits to show there)."""
    if p < 0.001:
        return "< 0.001"
    return f"{p:.3g}" if 0.045 <= p < 0.055 else f"{p:.2g}"


#: The paired comparison's columns in scorecard.md and report.html: (header, cell).
PAIRED_COLUMNS: tuple[tuple[str, Any], ...] = (
    ("controller", lambda r: r["controller"]),
    ("pairs", lambda r: f"{r['pairs']}" + (f" ({r['distinct_pairs']} distinct)"
                                           if r["distinct_pairs"] < r["pairs"] else "")),
    ("minus the subject's [95 % CI]", lambda r: "-" if not r["pairs"] else
     f"{r['diff']:+.3g}" + ("" if r["distinct_pairs"] < 2 else     # one flight: no interval
                              f" [{r['diff_low']:+.3g}, {r['diff_high']:+.3g}]")),
    ("of the subject's", lambda r: "-" if math.isnan(r["diff_pct"]) else
     f"{r['diff_pct']:+.3g} %"),
    ("subject lower", lambda r: f"{r['subject_wins']}/{r['pairs']}"),
    ("failed: only subject / only it / both", lambda r: f"{r['only_subject_failed']} / "
     f"{r['only_controller_failed']} / {r['both_failed']}"),
    ("subject is", lambda r: r["verdict"]),
    ("p [Holm]", lambda r: "-" if math.isnan(r["p_value"]) else
     f"{p_text(r['p_value'])} [{p_text(r['p_holm'])}]"),
    ("over all verdicts", lambda r: "-" if math.isnan(r["p_holm"]) or r["verdict"] not in (
        BETTER, WORSE) else "holds" if r["p_holm"] < 0.05 else "does not hold"),
    ("sign test p [Holm]", lambda r: "-" if math.isnan(r["sign_p"]) else
     f"{p_text(r['sign_p'])} [{p_text(r['sign_p_holm'])}]"),
)

#: What the paired tables say, in scorecard.md and report.html.
PAIRED_NOTE = ("Seed by seed: the subject against each other controller on the same draws "
               "(common random numbers), over the seeds where neither failed; the mean "
               "difference of the position RMSE, then of the attitude RMSE (positive: the "
               "subject tracks better) with its 95 % paired t interval; 'better' or 'worse' "
               "where the interval excludes 0, from at least {min_pairs} distinct pairs of "
               "flights; p: the paired t test's, under 0.05 there (the same test); Holm: that p "
               "adjusted for all the verdicts on the same RMSE ({families}), which 'holds' "
               "where it is under 0.05, so that the chance that any of them that holds is there "
               "by chance is at most 5 %. The verdict is about the mean difference, which one "
               "seed far off can carry; the sign test asks whether the subject is lower on "
               "most seeds, whatever by how much ('subject lower'). Seeds where either "
               "failed are left out: where one failed alone, the comparison is over the seeds "
               "both survived (docs/benchmark.md).")


def paired_note(pairs: Sequence[Mapping[str, Any]]) -> str:
    """What the paired tables say, with the number of verdicts each Holm adjustment is over."""
    families = ", ".join(
        f"{sum(r['metric'] == metric and not math.isnan(r['p_value']) for r in pairs)} on the "
        f"{label}" for metric, (label, _) in PAIRED_METRICS.items()
        if any(r["metric"] == metric for r in pairs))
    return PAIRED_NOTE.format(min_pairs=MIN_PAIRS, families=families)


def paired_tables(rows: Sequence[Mapping[str, Any]]
                  ) -> list[tuple[str, list[Mapping[str, Any]]]]:
    """One task's paired rows as (caption, rows) per compared loss, in PAIRED_METRICS order:
    "Position RMSE (m), paired with intsm:"."""
    out = []
    for metric, (label, unit) in PAIRED_METRICS.items():
        mine = [r for r in rows if r["metric"] == metric]
        if mine:
            out.append((f"{label[0].upper()}{label[1:]} ({unit}), paired with "
                        f"{mine[0]['subject']}:", mine))
    return out


def paired_markdown(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """One task's paired comparison (:func:`~.aggregates.paired` rows) as a Markdown table."""
    lines = ["| " + " | ".join(h for h, _ in PAIRED_COLUMNS) + " |",
             "|" + "|".join("---" for _ in PAIRED_COLUMNS) + "|"]
    return lines + ["| " + " | ".join(cell(r) for _, cell in PAIRED_COLUMNS) + " |"
                    for r in rows]


def scorecard_markdown(suite: Suite, scorecard: Sequence[Mapping[str, Any]],
                       note: str = "", pairs: Sequence[Mapping[str, Any]] = ()) -> str:
    """scorecard.md: one table per task, controllers by rank, and below it the subject
    against each other controller (``pairs``, :func:`~.aggregates.paired`)."""
    lines = [f"# Benchmark scorecard: {suite.path.name}", ""]
    if note:
        lines += [note, ""]
    lines += ["RMSE: 3D position error sqrt(mean |p - p_d|^2) over the runs that did not fail; "
              "p95 and CVaR95 of it over seeds (at 32 seeds, the worst two or three set "
              "them); failure rate with its Wilson 95 % interval "
              "(runs: 'n (k distinct)' where only k different flights were flown, the "
              "interval then counting n trials where there are k; none for one flight, "
              "whose outcome is certain under the draws); "
              "rank: no failures first by mean RMSE, then by failure rate (docs/benchmark.md).",
              ""]
    if pairs:
        lines += [paired_note(pairs), ""]
    for task in suite.tasks:
        rows = sorted((r for r in scorecard if r["task"] == task.name),
                      key=lambda r: (r["rank"], r["controller"]))
        lines += [f"## {task.name}", ""]
        if task.description:
            lines += [task.description, ""]
        lines.append("| " + " | ".join(header for _, header, _ in MD_COLUMNS) + " |")
        lines.append("|" + "|".join("---" for _ in MD_COLUMNS) + "|")
        lines += ["| " + " | ".join(cell_text(r, k, f) for k, _, f in MD_COLUMNS) + " |"
                  for r in rows]
        lines.append("")
        task_pairs = [r for r in pairs if r["task"] == task.name]
        for caption, table in paired_tables(task_pairs):
            lines += [caption, "", *paired_markdown(table), ""]
    return "\n".join(lines)


def write_outputs(suite: Suite, rows: Sequence[Mapping[str, Any]],
                  scorecard: Sequence[Mapping[str, Any]], summary: Mapping[str, Any],
                  out: Path, pairs: Sequence[Mapping[str, Any]] = ()) -> list[Path]:
    """runs.csv (sorted by index), scorecard.csv, paired.csv (``pairs``,
    :func:`~.aggregates.paired`), scorecard.md and benchmark.json."""
    rows = sorted(rows, key=lambda r: r["index"])
    write_table(out / "runs.csv", run_columns(suite, rows), rows)
    write_table(out / "scorecard.csv", list(scorecard[0]) if scorecard else ["task"], scorecard)
    write_table(out / "paired.csv", list(pairs[0]) if pairs else ["task"], pairs)
    note = "Interrupted: only the runs that finished are counted." \
        if summary.get("interrupted") else ""
    write_text_whole(out / "scorecard.md", scorecard_markdown(suite, scorecard, note, pairs))
    write_text_whole(out / MARKER, summary_json(summary))
    return [out / name for name in ("runs.csv", "scorecard.csv", "paired.csv", "scorecard.md",
                                    MARKER)]


def summary_json(summary: Mapping[str, Any]) -> str:
    """benchmark.json's text (NaN as null)."""
    return json.dumps(_json_safe(summary), indent=2) + "\n"


def _json_safe(value: Any) -> Any:
    """NaN and infinities as null (JSON has none)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Mapping):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value
