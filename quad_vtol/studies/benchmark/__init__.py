"""The robust-control benchmark: tasks x controllers x seeds -> a scorecard and a report page
(``docs/benchmark.md``).

One module each: :mod:`.suite` parses a suite file and expands it into sweep members;
:mod:`.runs` flies them through the sweep executors (seed 0 keeping its track for the
overlays) and re-flies the worst failures the report's clips show;
:mod:`.aggregates` has the statistics (CVaR, Wilson interval, ranks); :mod:`.outputs` writes
runs.csv, scorecard.csv, scorecard.md and benchmark.json; :mod:`.figures` draws the plots;
:mod:`.report` writes report.html; :mod:`.runner` does the whole benchmark.
"""

from quad_vtol.studies.benchmark.aggregates import (
    CVAR_ALPHA,
    LOSS,
    aggregate,
    cvar,
    distinct_outcomes,
    failure_kind,
    ranks,
    wilson,
)
from quad_vtol.studies.benchmark.outputs import MARKER, OUTPUT_FILES, prepare_out_dir
from quad_vtol.studies.benchmark.runner import BenchmarkResult, prepare, run_benchmark
from quad_vtol.studies.benchmark.suite import (
    QUICK_DURATION_S,
    QUICK_SEEDS,
    BenchmarkController,
    BenchmarkTask,
    Suite,
    draw_values,
    expand,
    load_suite,
    unvaried_tasks,
    validate_members,
)

__all__ = [
    "CVAR_ALPHA", "LOSS", "MARKER", "OUTPUT_FILES", "QUICK_DURATION_S", "QUICK_SEEDS",
    "BenchmarkController", "BenchmarkResult", "BenchmarkTask", "Suite", "aggregate", "cvar",
    "distinct_outcomes", "draw_values", "expand", "failure_kind", "load_suite", "prepare",
    "prepare_out_dir", "ranks", "run_benchmark", "unvaried_tasks", "validate_members", "wilson",
]
