"""Sweeps: one base scenario, many members that differ in a few keys (``docs/sweeps.md``).

One module each: :mod:`.spec` parses and validates the sweep file and expands it into
members; :mod:`.members` flies one member or a batch of them; :mod:`.executors` runs a list
of members (process pool, batches, Dask); :mod:`.outputs` writes ``runs.csv``,
``summary.json`` and the plots; :mod:`.runner` does the whole sweep. The names below are
re-exported so that ``from quad_vtol.studies.sweep import ...`` keeps working.
"""

from quad_vtol.studies.sweep.executors import (
    BATCH_SIZE,
    EXECUTORS,
    Executor,
    Progress,
    batches,
    dask_distributed,
    execute_batch,
    execute_dask,
    execute_local,
    execute_pool,
    member_row_bytes,
)
from quad_vtol.studies.sweep.members import (
    error_row,
    log_path,
    result_row,
    run_batch_members,
    run_task,
    run_tasks,
)
from quad_vtol.studies.sweep.outputs import (
    LEADING_COLUMNS,
    LOGS_DIR,
    OUTPUT_FILES,
    PLOT_METRICS,
    PLOTS_DIR,
    QUANTILES,
    STATUS_COLUMNS,
    WALL_CLOCK_METRICS,
    SweepResult,
    columns,
    plot_sweep,
    summarize,
    write_csv,
    write_outputs,
)
from quad_vtol.studies.sweep.runner import prepare_out_dir, run_sweep
from quad_vtol.studies.sweep.spec import (
    DISTRIBUTIONS,
    SWEEP_KEYS,
    Distribution,
    SweepSpec,
    Task,
    expand,
    load_sweep,
    member_seeds,
    toml_value,
    validate_tasks,
)

__all__ = [
    "BATCH_SIZE", "DISTRIBUTIONS", "EXECUTORS", "LEADING_COLUMNS", "LOGS_DIR", "OUTPUT_FILES",
    "PLOTS_DIR", "PLOT_METRICS", "QUANTILES", "STATUS_COLUMNS", "SWEEP_KEYS",
    "WALL_CLOCK_METRICS", "Distribution", "Executor", "Progress", "SweepResult", "SweepSpec",
    "Task", "batches", "columns", "dask_distributed", "error_row", "execute_batch",
    "execute_dask", "execute_local", "execute_pool", "expand", "load_sweep", "log_path",
    "member_row_bytes", "member_seeds", "plot_sweep", "prepare_out_dir", "result_row",
    "run_batch_members", "run_sweep", "run_task", "run_tasks", "summarize", "toml_value",
    "validate_tasks", "write_csv", "write_outputs",
]
