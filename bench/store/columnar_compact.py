"""`bench compact`: a columnar store's parts, journals and pending traces folded into one
row part and one trace part (`columnar`, whose docstring has the layout).

Everything is read and checked first (a damaged file is refused and nothing is written);
the new parts are written under a writer name later than every one there, so until the
old files are removed a reader already takes the new rows; then the old files go.  It
refuses a folder a `bench run` on this machine is still writing to (a journal of a
process that is alive).
"""

from __future__ import annotations

import json
import os
import socket
from pathlib import Path

import pandas as pd

from mmbench.bench.errors import UsageError
from mmbench.bench.store import columnar, columnar_traces
from mmbench.bench.store.folder import folder_lock
from mmbench.bench.store.runs_file import layout, typed


def _live_writer(folder: Path) -> str | None:
    """A journal of a process on this host that is still running, if there is one."""
    host = "".join(c if c.isalnum() else "_" for c in socket.gethostname())[:40] or "host"
    for path in columnar.row_files(folder):
        if not path.name.startswith(columnar.JOURNAL_PREFIX):
            continue
        writer = path.name[len(columnar.JOURNAL_PREFIX) : -len(".csv")]
        _, wrote_host, pid = writer.split("-", 2) if writer.count("-") >= 2 else ("", "", "")
        if wrote_host == host and pid.isdigit() and _alive(int(pid)) and int(pid) != os.getpid():
            return path.name
    return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def compact(folder: Path) -> tuple[int, int, int]:
    """Fold the store of `folder` into one row part and one trace part: (rows, traces,
    files removed)."""
    folder = Path(folder)
    if not columnar.has_store(folder):
        raise UsageError(f"--in {folder}: holds no columnar store ({columnar.ROWS_DIR}/)")
    live = _live_writer(folder)
    if live is not None:
        raise UsageError(
            f"--in {folder}: {columnar.ROWS_DIR}/{live} belongs to a bench run still "
            "running; compact once it has ended"
        )
    with folder_lock(folder):
        rows = typed(columnar.read_rows_store(folder, layout()), str(folder / columnar.ROWS_DIR))
        old = columnar.row_files(folder) + list(columnar.iter_parts(folder, columnar.TRACES_DIR))
        pending_dir = folder / columnar.TRACES_DIR / columnar.PENDING_DIR
        pending = sorted(pending_dir.glob("*.npz")) if pending_dir.is_dir() else []
        name = columnar._writer_name() + "-compact"  # after every writer there
        part = f"{columnar.TRACES_DIR}/{columnar.PART_PREFIX}{name}-00000.parquet"
        kept = _fold_traces(folder, rows, folder / part)
        has = rows["run_id"].isin(kept)
        rows.loc[has, "trace"] = part
        rows.loc[~has & rows["trace"].str.startswith(columnar.TRACES_DIR), "trace"] = ""
        row_part = folder / columnar.ROWS_DIR / f"{columnar.PART_PREFIX}{name}-00000.parquet"
        columnar.write_parquet(row_part, rows)
        for path in [*old, *pending]:
            path.unlink(missing_ok=True)
    return len(rows), len(kept), len(old) + len(pending)


def _fold_traces(folder: Path, rows: pd.DataFrame, out: Path) -> set[str]:
    """Each row's trace (from the part or the pending file its row names) into the one
    part `out`, written a source at a time (a campaign's traces need not fit in memory);
    the run_ids whose trace it holds."""
    pa, pq = columnar.pyarrow_modules()
    cells = rows[rows["trace"].str.startswith(columnar.TRACES_DIR)]
    sources = cells.groupby("trace")["run_id"].apply(list)
    tables = []  # (cell, run_ids) with each source's arrow schema, first pass
    per_run: dict[str, list[str]] = {}
    schemas = []
    for cell, rids in sources.items():
        frame = _source(folder, str(cell), [str(r) for r in rids], per_run)
        if frame is not None:
            schemas.append(pa.Schema.from_pandas(frame, preserve_index=False))
            tables.append((str(cell), [str(r) for r in rids]))
    if not schemas:
        return set()
    schema = pa.unify_schemas(schemas).remove_metadata()
    meta = {columnar_traces.COLUMNS_KEY.decode(): json.dumps(per_run)}
    schema = schema.with_metadata(meta)
    tmp = out.with_name(f".{out.name}.part")
    with pq.ParquetWriter(tmp, schema, compression="zstd") as sink:
        for cell, rids in tables:
            frame = _source(folder, cell, rids, {})
            assert frame is not None  # read in the first pass
            for name in schema.names:
                if name not in frame.columns:
                    frame[name] = None
            table = pa.Table.from_pandas(frame[schema.names], preserve_index=False)
            sink.write_table(table.cast(schema))
    os.replace(tmp, out)
    return set(per_run)


def _source(
    folder: Path, cell: str, rids: list[str], per_run: dict[str, list[str]]
) -> pd.DataFrame | None:
    """The traces of `rids` that their rows put in `cell`, one table with run_id first;
    each one's columns noted in `per_run`."""
    frames = []
    for rid in rids:
        trace = columnar_traces.load(folder, cell, rid)
        if trace is None:
            continue
        per_run[rid] = [str(c) for c in trace.columns]
        frames.append(trace.assign(**{columnar_traces.RUN_ID: rid}))
    if not frames:
        return None
    table = pd.concat(frames, ignore_index=True)
    return table[[columnar_traces.RUN_ID] + [c for c in table.columns if c != columnar_traces.RUN_ID]]
