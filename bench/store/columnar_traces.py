"""Traces in the columnar store (`columnar`, whose docstring has the layout): one Parquet
part holds the traces of a writer's batch of runs, one row group a run, one row a step
with a `run_id` column; each run's own columns and their dtypes are kept in the part's
metadata, so a trace reads back as it was saved (a column another run of the part has
and this one lacks is left out, a dtype the part's union widened is cast back).  Until
its part is written a trace waits as `traces.parquet/pending/<part>.<run_id>.npz`
(`traces.encode_trace`'s bytes)."""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd

import mmbench.bench.store.trace_files as npz
from mmbench.bench.errors import ResultsError
from mmbench.bench.store.columnar import (
    PENDING_DIR,
    TRACES_DIR,
    pyarrow_modules,
    read_parquet,
    replacing,
    unreadable,
)

RUN_ID = "run_id"
COLUMNS_KEY = b"mmbench.columns"  # part metadata: run_id -> [[column, dtype], ...]
Trace = tuple[str, pd.DataFrame]  # (run_id, its trace)


def pending_path(folder: Path, cell: str, rid: str) -> Path:
    """Where the trace of run `rid`, bound for the part `cell`, waits for it."""
    return Path(folder) / TRACES_DIR / PENDING_DIR / f"{Path(cell).stem}.{rid}{npz.TRACE_SUFFIX}"


def save_pending(folder: Path, cell: str, rid: str, data: bytes) -> None:
    """The trace of run `rid` (its `.npz` bytes), whole, until its part `cell` exists."""
    path = pending_path(folder, cell, rid)
    path.parent.mkdir(parents=True, exist_ok=True)
    npz.write_whole(path, data)


def remove_pending(folder: Path, cell: str, rids: Iterable[str]) -> None:
    for rid in rids:
        pending_path(folder, cell, rid).unlink(missing_ok=True)


def write_traces(path: Path, schema_of: list[Trace], traces: Iterable[Trace]) -> set[str]:
    """The traces as the one part `path` (a row group a run), its schema the union of
    `schema_of`'s columns (the same runs, or their first rows: only names and dtypes are
    read); written whole (`columnar.replacing`).  The run_ids written."""
    pa, pq = pyarrow_modules()
    fields: dict[str, object] = {RUN_ID: pa.string()}  # type: ignore[attr-defined]
    per_run: dict[str, list[list[str]]] = {}
    for rid, trace in schema_of:
        per_run[rid] = [[str(c), str(trace[c].dtype)] for c in trace.columns]
        for field in pa.Schema.from_pandas(trace, preserve_index=False):  # type: ignore[attr-defined]
            fields.setdefault(field.name, field.type)
    schema = pa.schema(list(fields.items()))  # type: ignore[attr-defined]
    schema = schema.with_metadata({COLUMNS_KEY: json.dumps(per_run)})
    written: set[str] = set()
    with replacing(path) as tmp, pq.ParquetWriter(tmp, schema, compression="zstd") as sink:  # type: ignore[attr-defined]
        for rid, trace in traces:
            n = len(trace)
            arrays = []
            for field in schema:
                if field.name == RUN_ID:
                    values = np.full(n, rid, dtype=object)
                elif field.name in trace.columns:
                    values = trace[field.name].to_numpy()
                else:  # a column another run of the part has
                    arrays.append(pa.nulls(n, type=field.type))  # type: ignore[attr-defined]
                    continue
                arrays.append(pa.array(values, type=field.type))  # type: ignore[attr-defined]
            sink.write_table(pa.Table.from_arrays(arrays, schema=schema))  # type: ignore[attr-defined]
            written.add(rid)
    return written


def write_part(folder: Path, cell: str, rids: list[str]) -> None:
    """The pending traces of `rids` as the one part `cell` (relative to `folder`)."""
    loaded = [(rid, npz.read_trace_file(pending_path(folder, cell, rid))) for rid in rids]
    write_traces(Path(folder) / cell, loaded, loaded)


def _meta(path: Path) -> dict[str, list[list[str]]]:
    """The part's run columns (its metadata), read once while the file is unchanged."""
    return _meta_of(path, path.stat().st_mtime_ns)


@lru_cache(maxsize=512)
def _meta_of(path: Path, mtime_ns: int) -> dict[str, list[list[str]]]:
    _, pq = pyarrow_modules()
    try:
        schema = pq.read_schema(path)  # type: ignore[attr-defined]
    except (OSError, ValueError) as exc:
        raise unreadable(path, exc) from None
    meta = schema.metadata or {}
    if COLUMNS_KEY not in meta or RUN_ID not in schema.names:
        raise ResultsError(f"{path}: not a trace part (no run_id column or run columns)")
    columns: dict[str, list[list[str]]] = json.loads(meta[COLUMNS_KEY])
    return columns


def _own(frame: pd.DataFrame, columns: list[list[str]]) -> pd.DataFrame:
    """A run's rows of a part as the run saved them: its columns, in its order and
    dtypes."""
    own = {}
    for name, dtype in columns:
        if name in frame.columns:
            values = frame[name]
            own[name] = values if str(values.dtype) == dtype else values.astype(dtype)
    return pd.DataFrame(own).reset_index(drop=True)


@lru_cache(maxsize=512)  # every part of a 10^5-run campaign, for the step-time column
def _columns(
    path: Path, mtime_ns: int, columns: tuple[str, ...]
) -> tuple[dict[str, np.ndarray], dict[str, tuple[int, int]]]:
    """A part's `columns` as arrays and each run's rows [start, stop): read once for all
    the runs it holds (run_id read as a dictionary: a code a step, not a string)."""
    _, pq = pyarrow_modules()
    have = set(pq.read_schema(path).names)  # type: ignore[attr-defined]
    table = read_parquet(path, [RUN_ID, *(c for c in columns if c in have)], (RUN_ID,))
    ids = table.pop(RUN_ID)
    codes = ids.cat.codes.to_numpy()
    change = np.flatnonzero(codes[1:] != codes[:-1]) + 1
    starts = np.concatenate([[0], change]).astype(int)
    stops = np.concatenate([change, [len(codes)]]).astype(int)
    names = ids.cat.categories
    spans = {str(names[codes[a]]): (int(a), int(b)) for a, b in zip(starts, stops, strict=True)}
    return {str(c): table[c].to_numpy() for c in table.columns}, spans


def load(
    folder: Path, cell: str, rid: str, columns: tuple[str, ...] | None = None
) -> pd.DataFrame | None:
    """The trace of run `rid` whose row names the part `cell`: from the part (its row
    group alone), or pending before the part exists; None if neither holds it.
    `columns`: only those, read for every run of the part at once and kept (the
    report's step-time pools read one column of 10^5 traces)."""
    path = Path(folder) / cell
    for _ in range(3):  # the part may be written between the two looks
        if path.exists():
            return _from_part(path, rid, columns)
        pending = pending_path(folder, cell, rid)
        try:
            trace = npz.read_trace_file(pending)
        except FileNotFoundError:
            continue
        return trace if columns is None else trace[[c for c in columns if c in trace.columns]]
    return None


def _from_part(path: Path, rid: str, columns: tuple[str, ...] | None) -> pd.DataFrame | None:
    per_run = _meta(path)
    if rid not in per_run:
        return None
    own = per_run[rid]
    if columns is not None:
        arrays = columns_of(path, rid, columns)
        return None if arrays is None else pd.DataFrame(arrays)
    _, pq = pyarrow_modules()
    try:
        table = pq.read_table(path, filters=[(RUN_ID, "==", rid)])  # type: ignore[attr-defined]
    except (OSError, ValueError) as exc:
        raise unreadable(path, exc) from None
    return _own(table.to_pandas(), own)


def columns_of(path: Path, rid: str, columns: tuple[str, ...]) -> dict[str, np.ndarray] | None:
    """The `columns` run `rid` has in the part `path`, as arrays in their saved dtypes
    (views of the part's columns, read once for all its runs); None if it holds no such
    run."""
    per_run = _meta(path)
    if rid not in per_run:
        return None
    arrays, spans = _columns(path, path.stat().st_mtime_ns, columns)
    a, b = spans[rid]
    out = {}
    for name, dtype in per_run[rid]:
        if name in arrays:
            v = arrays[name][a:b]
            out[name] = v if str(v.dtype) == dtype else v.astype(dtype)
    return out


def part_traces(folder: Path, cell: str, rids: list[str]) -> Iterator[Trace]:
    """The traces of `rids` whose rows name `cell`, a part read once (not kept) or their
    pending files; a run neither holds is a `ResultsError` (its row names a trace)."""
    path = Path(folder) / cell
    if path.exists():
        per_run = _meta(path)
        groups = dict(tuple(read_parquet(path).groupby(RUN_ID, sort=False)))
        for rid in rids:
            if rid not in per_run or rid not in groups:
                raise ResultsError(f"{path}: holds no trace of run {rid}, which its row names")
            yield rid, _own(groups[rid], per_run[rid])
        return
    for rid in rids:
        pending = pending_path(folder, cell, rid)
        if not pending.exists():
            raise ResultsError(f"{path}: missing, and no pending trace of run {rid} ({pending})")
        yield rid, npz.read_trace_file(pending)
