"""Rows of two results folders compared as `--jobs` and Dask must keep them: equal in
every column but timing and provenance, traces equal but for the step times."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from mmbench.bench.store import load_runs, load_trace
from mmbench.bench.store.schema import PROVENANCE, TIMING
from mmbench.bench.store.traces import MEASURED

# what differs between two runs of the same key wherever they ran (and `jobs`, by design)
NOT_COMPARED = (*TIMING, *PROVENANCE)
METHODS = "pinv_nullspace,qp_ik,lm_net"  # three of the shipped methods, each quick
SCENARIO = "line_noisy"  # measurement noise drawn from the seed: seeds differ (kill test)


def rows_by_key(out: Path) -> pd.DataFrame:
    runs = load_runs(out)
    return runs.drop(columns=list(NOT_COMPARED)).set_index("run_id").sort_index()


def assert_same_rows(a: Path, b: Path) -> None:
    ra, rb = rows_by_key(a), rows_by_key(b)
    pd.testing.assert_frame_equal(ra.drop(columns="trace"), rb.drop(columns="trace"))
    for rid in ra.index:
        row_a, row_b = ra.loc[rid].copy(), rb.loc[rid].copy()
        row_a["run_id"] = row_b["run_id"] = rid  # the columnar store finds a trace by it
        ta = load_trace(a, row_a).drop(columns=list(MEASURED))
        tb = load_trace(b, row_b).drop(columns=list(MEASURED))
        pd.testing.assert_frame_equal(ta, tb)
