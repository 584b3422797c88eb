"""Adding rows to a `runs.csv` this process wrote last, in time that does not grow with
the rows already there: the new rows are appended, not the whole table rewritten.

`runs_file.save_runs` (the file's owner) calls `append` under the folder's lock; it
returns False whenever appending would not give the file a full merge gives (this
process did not write the file last, a new row's key is already there, the header
differs), and the owner then reads, merges and replaces the file as before, and calls
`remember`.  What the process remembers of a file is its identity after its own last
write (inode, size, modification time), its header and its run_ids: a file another
process wrote since no longer matches, and is read again in full.

An append is one `write(2)` of whole lines on a file opened with O_APPEND: a kill
cannot leave part of it (a signal takes effect when the call returns); a short write
(a full disk) is undone before the error is raised.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from mmbench.bench.errors import ResultsError
from mmbench.bench.store.csv_rows import Layout, check_text

FLOAT_FORMAT = "%.9g"  # runs.csv's float cells, in a full write and an append alike


@dataclass
class _Known:
    """A runs.csv as this process left it."""

    identity: tuple[int, int, int, int]  # st_dev, st_ino, st_size, st_mtime_ns
    header: tuple[str, ...]
    run_ids: set[str]


_KNOWN: dict[str, _Known] = {}


def _identity(path: Path) -> tuple[int, int, int, int] | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)


def _key(path: Path) -> str:
    return os.path.realpath(path)


def rows_text(rows: pd.DataFrame, header: bool) -> str:
    """`rows` as runs.csv text (with the header line if `header`)."""
    return rows.to_csv(index=False, header=header, float_format=FLOAT_FORMAT, lineterminator="\n")


def remember(path: Path, rows: pd.DataFrame) -> None:
    """After writing `rows` (the whole table) to `path` in full."""
    identity = _identity(path)
    if identity is None:
        _KNOWN.pop(_key(path), None)
        return
    _KNOWN[_key(path)] = _Known(identity, tuple(rows.columns), set(rows["run_id"]))


def forget(path: Path) -> None:
    _KNOWN.pop(_key(path), None)


def append(path: Path, rows: pd.DataFrame, layout: Layout) -> bool:
    """Append `rows` (typed, in the file's column order) to `path` if that gives what a
    full merge would: True if done, False if the caller must merge in full.

    The appended text is first read back with the checks a later reader applies (with
    the header, so its cells and keys are checked), so an append never makes the file
    one that would be refused."""
    known = _KNOWN.get(_key(path))
    if known is None or _identity(path) != known.identity:
        return False
    new_ids = list(rows["run_id"])
    if tuple(rows.columns) != known.header or known.run_ids.intersection(new_ids):
        return False
    body = rows_text(rows, header=False)
    head = rows_text(rows.iloc[:0], header=True)
    check_text(Path(f"{path} (to be appended)"), head + body, layout)
    try:
        append_bytes(path, body.encode("utf-8"))
    except ResultsError:
        forget(path)
        raise
    known.run_ids.update(new_ids)
    identity = _identity(path)
    if identity is None:
        forget(path)
    else:
        known.identity = identity
    return True


def append_bytes(path: Path, data: bytes, create: bool = False) -> None:
    """`data` (whole lines) appended to `path` in one `write(2)` (`create`: the file
    made if it is not there); a short write (a full disk) or a failed one is undone
    before the `ResultsError`, so the file is as it was."""
    flags = os.O_WRONLY | os.O_APPEND | (os.O_CREAT if create else 0)
    fd = os.open(path, flags, 0o644)
    try:
        size_before = os.fstat(fd).st_size
        try:
            written = os.write(fd, data)
        except OSError as exc:
            os.ftruncate(fd, size_before)
            raise ResultsError(
                f"{path}: cannot append the new rows ({exc.strerror or exc})"
            ) from None
        if written != len(data):
            os.ftruncate(fd, size_before)
            raise ResultsError(
                f"{path}: could not append the new rows (wrote {written} of "
                f"{len(data)} bytes: is the disk full?); the file is as it was"
            )
    finally:
        os.close(fd)
