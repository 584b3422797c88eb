"""Traces in the columnar store (`columnar`, whose docstring has the layout): one Parquet
part holds the traces of a writer's batch of runs, one row per step with a `run_id`
column, each run's own columns (their order and dtypes) kept in the part's metadata so
a trace reads back as it was saved; until its part is written a trace waits as
`traces.parquet/pending/<run_id>.npz` (`traces.encode_trace`'s bytes)."""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd

from mmbench.bench.errors import ResultsError
from mmbench.bench.store import traces as npz
from mmbench.bench.store.columnar import (
    PENDING_DIR,
    TRACES_DIR,
    pyarrow_modules,
    read_parquet,
    write_parquet,
)

RUN_ID = "run_id"
COLUMNS_KEY = b"mmbench.columns"  # part metadata: run_id -> that trace's column names


def pending_path(folder: Path, rid: str) -> Path:
    return Path(folder) / TRACES_DIR / PENDING_DIR / f"{rid}{npz.TRACE_SUFFIX}"


def save_pending(folder: Path, rid: str, data: bytes) -> None:
    """The trace of run `rid` (its `.npz` bytes), whole, until its part is written."""
    path = pending_path(folder, rid)
    path.parent.mkdir(parents=True, exist_ok=True)
    npz.write_whole(path, data)


def write_part(folder: Path, part: str, rids: list[str]) -> None:
    """The pending traces of `rids` as the one part `part` (relative to `folder`)."""
    frames, columns = [], {}
    for rid in rids:
        trace = npz.read_trace_file(pending_path(folder, rid))
        columns[rid] = [str(c) for c in trace.columns]
        frames.append(trace.assign(**{RUN_ID: rid}))
    table = pd.concat(frames, ignore_index=True)
    table = table[[RUN_ID] + [c for c in table.columns if c != RUN_ID]]
    path = Path(folder) / part
    path.parent.mkdir(parents=True, exist_ok=True)
    write_parquet(path, table, {COLUMNS_KEY.decode(): json.dumps(columns)})


def remove_pending(folder: Path, rids: list[str]) -> None:
    for rid in rids:
        pending_path(folder, rid).unlink(missing_ok=True)


@lru_cache(maxsize=512)  # every part of a 10^5-run campaign, for one column
def _part(
    path: Path, mtime_ns: int, columns: tuple[str, ...] | None
) -> tuple[dict[str, np.ndarray], dict[str, list[str]], dict[str, tuple[int, int]]]:
    """A part's columns (only `columns`, if given) as arrays, each run's own column
    names, and each run's rows [start, stop): read once for all the runs it holds (the
    run_id column read as a dictionary: one code a step, not one string)."""
    _, pq = pyarrow_modules()
    try:
        schema = pq.read_schema(path)  # type: ignore[attr-defined]
    except (OSError, ValueError) as exc:
        raise ResultsError(f"{path}: not a readable Parquet part ({exc})") from None
    meta = schema.metadata or {}
    if COLUMNS_KEY not in meta or RUN_ID not in schema.names:
        raise ResultsError(f"{path}: not a trace part (no run_id column or run columns)")
    per_run: dict[str, list[str]] = json.loads(meta[COLUMNS_KEY])
    wanted = None if columns is None else [RUN_ID, *(c for c in columns if c in schema.names)]
    table = read_parquet(path, wanted, dictionary=(RUN_ID,))
    ids = table.pop(RUN_ID)
    codes = ids.cat.codes.to_numpy()
    change = np.flatnonzero(codes[1:] != codes[:-1]) + 1
    starts = np.concatenate([[0], change]).astype(int)
    stops = np.concatenate([change, [len(codes)]]).astype(int)
    names = ids.cat.categories
    spans = {str(names[codes[a]]): (int(a), int(b)) for a, b in zip(starts, stops, strict=True)}
    arrays = {str(c): table[c].to_numpy() for c in table.columns}
    return arrays, per_run, spans


def load(
    folder: Path, cell: str, rid: str, columns: tuple[str, ...] | None = None
) -> pd.DataFrame | None:
    """The trace of run `rid` whose row names the part `cell`: from the part, or pending
    before the part exists; None if neither holds it.  `columns`: only those (the
    report's step-time pools read one column of 10^5 traces)."""
    path = Path(folder) / cell
    if not path.exists():
        pending = pending_path(folder, rid)
        if not pending.exists():
            return None
        trace = npz.read_trace_file(pending)
        return trace if columns is None else trace[[c for c in columns if c in trace.columns]]
    arrays, per_run, spans = _part(path, path.stat().st_mtime_ns, columns)
    if rid not in spans:
        return None
    a, b = spans[rid]
    own = [c for c in per_run.get(rid, []) if c in arrays]
    return pd.DataFrame({c: arrays[c][a:b] for c in own})
