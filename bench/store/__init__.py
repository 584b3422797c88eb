"""The results files, one owner each: `runs.csv` (`runs_file`, appended by
`runs_append`), `runs.meta.json` (`meta_file`), `perf.csv` (`perf_file`), traces
(`traces`), the `scenario_doc` column (`scenario_doc`), the folder as a whole (`folder`),
provenance (`provenance`); their columns in `schema`; strict CSV reading in `csv_rows`.

File formats only: no metric is computed here.  `run` writes and `report` reads through
these; may import `scenario` and the loose modules.  The names below are the ones callers
use; import the modules for the rest.
"""

from mmbench.bench.store.meta_file import META_FILE, read_meta, write_meta
from mmbench.bench.store.perf_file import PERF_FILE, read_perf, write_perf
from mmbench.bench.store.runs_file import (
    KEY,
    RUNS_FILE,
    STATUSES,
    load_runs,
    merge_rows,
    read_runs_file,
    run_id,
    save_runs,
    typed,
)
from mmbench.bench.store.schema import CONTRACT_COLUMNS, SCHEMA
from mmbench.bench.store.traces import TRACE_DIR, load_trace, save_trace, trace_path

__all__ = [
    "CONTRACT_COLUMNS",
    "KEY",
    "META_FILE",
    "PERF_FILE",
    "RUNS_FILE",
    "SCHEMA",
    "STATUSES",
    "TRACE_DIR",
    "load_runs",
    "load_trace",
    "merge_rows",
    "read_meta",
    "read_perf",
    "read_runs_file",
    "run_id",
    "save_runs",
    "save_trace",
    "trace_path",
    "typed",
    "write_meta",
    "write_perf",
]
