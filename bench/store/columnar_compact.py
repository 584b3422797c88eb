"""`bench compact`: a columnar store's parts, journals and pending traces folded into one
row part and one trace part (`columnar`, whose docstring has the layout).

It refuses a folder a writer still holds a lease on (a `bench run` adding to it on this
machine; on a filesystem where `flock` does not reach other hosts, run it once every
`bench run` into the folder has ended).  Everything is read and checked first (a damaged
file, or a row naming a trace its part does not hold, is refused and nothing is
written); the new parts are written (on disk) under a writer name later than every one
there, so until the old files are removed a reader already takes the new rows; then
exactly the files that were read are removed.
"""

from __future__ import annotations

import fcntl
from collections.abc import Iterator
from pathlib import Path

import pandas as pd

import mmbench.bench.store.columnar as columnar
import mmbench.bench.store.columnar_traces as columnar_traces
from mmbench.bench.errors import UsageError
from mmbench.bench.store.folder import folder_lock
from mmbench.bench.store.runs_file import layout, typed


def _held_lease(folder: Path) -> str | None:
    """A writer's lease that is held (its process alive), if there is one."""
    for path in sorted((folder / columnar.ROWS_DIR).glob(f"{columnar.LEASE_PREFIX}*.lock")):
        with open(path, "a") as fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                return path.name
            fcntl.flock(fh, fcntl.LOCK_UN)
    return None


def compact(folder: Path) -> tuple[int, int, int]:
    """Fold the store of `folder` into one row part and one trace part: (rows, traces,
    files removed)."""
    folder = Path(folder)
    if not columnar.has_store(folder):
        raise UsageError(f"--in {folder}: holds no columnar store ({columnar.ROWS_DIR}/)")
    with folder_lock(folder):
        held = _held_lease(folder)
        if held is not None:
            raise UsageError(
                f"--in {folder}: {columnar.ROWS_DIR}/{held} is held by a bench run still "
                "writing there; compact once it has ended"
            )
        listed = columnar.row_files(folder) + list(columnar.iter_parts(folder, columnar.TRACES_DIR))
        pending_dir = folder / columnar.TRACES_DIR / columnar.PENDING_DIR
        listed += sorted(pending_dir.glob("*.npz")) if pending_dir.is_dir() else []
        leases = sorted((folder / columnar.ROWS_DIR).glob(f"{columnar.LEASE_PREFIX}*.lock"))
        rows = typed(columnar.read_rows_store(folder, layout()), str(folder / columnar.ROWS_DIR))
        name = columnar._writer_name() + "-compact"  # after every writer there
        cell = f"{columnar.TRACES_DIR}/{columnar.part_name(name, 0)}"
        kept = _fold_traces(folder, rows, folder / cell)
        has = rows["run_id"].isin(kept)
        rows.loc[has, "trace"] = cell
        row_part = folder / columnar.ROWS_DIR / columnar.part_name(name, 0)
        columnar.write_parquet(row_part, rows)
        for path in [*listed, *leases]:
            if path not in (row_part, folder / cell):
                path.unlink(missing_ok=True)
    return len(rows), len(kept), len(listed)


def _fold_traces(folder: Path, rows: pd.DataFrame, out: Path) -> set[str]:
    """Each row's trace (from the part or the pending file its row names) into the one
    part `out`, a source part in memory at a time; the run_ids it holds."""
    named = rows[rows["trace"].str.startswith(columnar.TRACES_DIR)]
    sources = [(str(c), [str(r) for r in g]) for c, g in named.groupby("trace")["run_id"]]
    if not sources:
        return set()

    def every() -> Iterator[columnar_traces.Trace]:
        for cell, rids in sources:
            yield from columnar_traces.part_traces(folder, cell, rids)

    heads = [(rid, trace.head(1)) for rid, trace in every()]  # names and dtypes: pass 1
    return columnar_traces.write_traces(out, heads, every())
