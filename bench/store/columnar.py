"""The columnar store of a big campaign: rows and traces as Parquet datasets (pyarrow),
a few files for any number of runs, beside `runs.meta.json`.

    runs.parquet/part-<writer>-<n>.parquet     rows, one part per batch of a writer
    runs.parquet/journal-<writer>.csv          the writer's rows not in a part yet
    runs.parquet/live-<writer>.lock            held (flock) while the writer lives
    traces.parquet/part-<writer>-<n>.parquet   the same runs' traces, a run_id column
    traces.parquet/pending/<part>.<run_id>.npz a journaled row's trace, until its part

A writer is one `bench run` process (its start time, host and pid name it), so any number
of them (array jobs on a cluster) add to one folder without a lock between them.  Each
finished run's row is appended to the writer's journal (runs.csv's text, one `write(2)`)
and its trace saved as a pending `.npz` at once, so a kill loses nothing saved; every
`BATCH_RUNS` runs, and at the end, the journal becomes one row part and the pending
traces one trace part (each written under a temporary name and renamed), and the
journal and the pending files are removed.  A row's `trace` cell names its trace part
(`traces.parquet/part-....parquet`, the run found in it by run_id); until the part is
written the trace is read from `pending/`.

Reading: every part and journal, each checked as runs.csv is (a part pyarrow cannot
read, a missing column, a column of the wrong type, a bad value, a repeated key: a
`ResultsError` naming the file and the row, the file left as it is); a run saved twice
(a rerun) is its newest row.  `compact` folds all parts, journals and pending traces
into one part each.
"""

from __future__ import annotations

import os
import socket
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pandas as pd

from mmbench.bench.errors import ResultsError, UsageError
from mmbench.bench.store.csv_rows import Layout, read_rows
from mmbench.bench.store.frame_check import check_frame

ROWS_DIR = "runs.parquet"
TRACES_DIR = "traces.parquet"
PENDING_DIR = "pending"
BATCH_RUNS = 500  # runs a part holds (a writer's last part fewer)
PART_PREFIX, JOURNAL_PREFIX, LEASE_PREFIX = "part-", "journal-", "live-"
INSTALL_HINT = "pip install 'mmbench[parquet]' (pyarrow)"


def pyarrow_modules() -> tuple[object, object]:
    """(pyarrow, pyarrow.parquet), or a one-line `UsageError` naming the extra."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise UsageError(f"--store parquet needs pyarrow: {INSTALL_HINT}") from None
    return pa, pq


def has_store(folder: Path) -> bool:
    return (Path(folder) / ROWS_DIR).exists()


def _writer_name() -> str:
    ns = time.time_ns()  # to the microsecond: writers' names sort by their start
    stamp = time.strftime("%Y%m%dT%H%M%S", time.gmtime(ns / 1e9)) + f".{ns // 1000 % 10**6:06d}"
    host = "".join(c if c.isalnum() else "_" for c in socket.gethostname())[:40] or "host"
    return f"{stamp}-{host}-{os.getpid()}"


def part_name(writer: str, seq: int) -> str:
    """The file name of a writer's `seq`-th part (rows and traces alike)."""
    return f"{PART_PREFIX}{writer}-{seq:05d}.parquet"


@contextmanager
def replacing(path: Path) -> Iterator[Path]:
    """A temporary path beside `path` to write the new file to; on leaving, it becomes
    `path`, on disk (`durable_replace`), or is removed if the writing failed."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".parquet")
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, 0o644)
        durable_replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_parquet(path: Path, frame: pd.DataFrame, metadata: dict[str, str] | None = None) -> None:
    """`frame` as the Parquet file `path`, written whole (`replacing`)."""
    pa, pq = pyarrow_modules()
    table = pa.Table.from_pandas(frame, preserve_index=False)  # type: ignore[attr-defined]
    if metadata:
        table = table.replace_schema_metadata({**(table.schema.metadata or {}), **metadata})
    with replacing(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")  # type: ignore[attr-defined]


def unreadable(path: Path, exc: BaseException) -> ResultsError:
    """The one-line error of a part pyarrow cannot read (its message's first line)."""
    first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return ResultsError(f"{path}: not a readable Parquet part ({first})")


def durable_replace(tmp: Path, path: Path) -> None:
    """Rename the written file `tmp` to `path`, both on disk first (file and folder
    synced), so that a file removed after this (a journal, an old part) never outlives
    the one that replaces it after a power cut."""
    fd = os.open(tmp, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, path)
    dfd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dfd)
    finally:
        os.close(dfd)


def read_parquet(
    path: Path, columns: list[str] | None = None, dictionary: tuple[str, ...] = ()
) -> pd.DataFrame:
    """One part as a DataFrame (the `dictionary` columns as categoricals); `ResultsError`
    naming it if pyarrow cannot read it."""
    _, pq = pyarrow_modules()
    try:
        table = pq.read_table(path, columns=columns, read_dictionary=list(dictionary) or None)  # type: ignore[attr-defined]
        return table.to_pandas()
    except (OSError, ValueError) as exc:  # pyarrow's ArrowInvalid is a ValueError
        raise unreadable(path, exc) from None


def row_files(folder: Path) -> list[Path]:
    """The row parts and journals, oldest writer first, each writer's journal after its
    parts (so a later row of a run replaces an earlier one)."""
    root = Path(folder) / ROWS_DIR
    if not root.is_dir():
        raise ResultsError(f"{root}: is not a folder (bench keeps its row parts there)")

    def order(p: Path) -> tuple[str, int, str]:
        name = p.name
        if name.startswith(JOURNAL_PREFIX):
            return (name[len(JOURNAL_PREFIX) : -len(".csv")], 1, "")
        writer, _, n = name[len(PART_PREFIX) : -len(".parquet")].rpartition("-")
        return (writer, 0, n)

    files = [
        p
        for p in root.iterdir()
        if (p.name.startswith(PART_PREFIX) and p.name.endswith(".parquet"))
        or (p.name.startswith(JOURNAL_PREFIX) and p.name.endswith(".csv"))
    ]
    return sorted(files, key=order)


def read_rows_store(folder: Path, layout: Layout) -> pd.DataFrame:
    """Every row of the store (see the module docstring), each file checked by `layout`;
    a run_id saved twice keeps its newest row (the later `created_utc`, then the later
    file).  A file a writer folds into a part while this reads (its journal gone, its
    part new) is read again from a fresh listing."""
    for _ in range(5):
        try:
            return _read_listed(row_files(folder), layout)
        except FileNotFoundError:
            continue  # a writer's flush renamed a journal into a part meanwhile
    raise ResultsError(f"{Path(folder) / ROWS_DIR}: its files keep changing while read")


def _read_listed(files: list[Path], layout: Layout) -> pd.DataFrame:
    """The rows of the listed files (FileNotFoundError if one is gone since listed)."""
    frames = []
    for order, path in enumerate(files):
        try:
            if path.name.startswith(JOURNAL_PREFIX):
                if path.stat().st_size == 0:
                    continue  # made, not yet written to: no rows
                frame = read_rows(path, layout)
            else:
                frame = read_parquet(path)
                check_frame(path, frame, layout)
        except ResultsError:
            if not path.exists():
                raise FileNotFoundError(path) from None
            raise
        frames.append(frame.assign(_file_order=order))
    if not frames:
        return pd.DataFrame(columns=list(layout.schema))
    rows = pd.concat(frames, ignore_index=True)
    rows = rows.sort_values(["created_utc", "_file_order"], kind="stable")
    rows = rows.drop_duplicates("run_id", keep="last").drop(columns="_file_order")
    return rows.reset_index(drop=True)


def iter_parts(folder: Path, kind: str) -> Iterator[Path]:
    """The part files of `kind` (ROWS_DIR or TRACES_DIR), by name."""
    root = Path(folder) / kind
    if root.is_dir():
        yield from sorted(p for p in root.iterdir() if p.name.startswith(PART_PREFIX))
