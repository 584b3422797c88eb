"""A `bench run` process's writes into a folder's columnar store (`columnar`, whose
docstring has the layout): each finished run's row journaled and its trace pending at
once, every `BATCH_RUNS` runs (and at the end) one row part and one trace part.

A writer holds a lease while it lives: an exclusive `flock` on
`runs.parquet/live-<writer>.lock`, which `bench compact` tests, so that it never folds a
folder a writer is still adding to (the lease ends with the process, however it ends).
"""

from __future__ import annotations

import fcntl
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import pandas as pd

import mmbench.bench.store.columnar_traces as columnar_traces
from mmbench.bench.store.columnar import (
    BATCH_RUNS,
    JOURNAL_PREFIX,
    LEASE_PREFIX,
    ROWS_DIR,
    TRACES_DIR,
    _writer_name,
    part_name,
    write_parquet,
)
from mmbench.bench.store.csv_rows import Layout, read_rows
from mmbench.bench.store.folder import folder_lock
from mmbench.bench.store.meta_file import read_meta, write_meta
from mmbench.bench.store.runs_append import append_bytes, rows_text


@dataclass
class Writer:
    """One process's writes into one folder's store (module docstring)."""

    folder: Path
    name: str = field(default_factory=_writer_name)
    seq: int = 0
    journaled: list[str] = field(default_factory=list)  # run_ids in the journal
    pending: list[str] = field(default_factory=list)  # run_ids with a pending trace
    environments: dict[str, dict | None] = field(default_factory=dict)  # for runs.meta.json
    lease: IO[str] | None = None

    @property
    def journal(self) -> Path:
        return self.folder / ROWS_DIR / f"{JOURNAL_PREFIX}{self.name}.csv"

    def trace_part(self) -> str:
        """The trace part the journaled runs' traces go into (a row's `trace` cell)."""
        return f"{TRACES_DIR}/{part_name(self.name, self.seq)}"

    def _take_lease(self) -> None:
        if self.lease is None:
            (self.folder / ROWS_DIR).mkdir(parents=True, exist_ok=True)
            path = self.folder / ROWS_DIR / f"{LEASE_PREFIX}{self.name}.lock"
            self.lease = open(path, "a")  # noqa: SIM115 - held for the writer's life
            fcntl.flock(self.lease, fcntl.LOCK_EX | fcntl.LOCK_NB)

    def save(
        self, row: pd.DataFrame, trace: bytes | None, layout: Layout, environment: dict | None
    ) -> pd.DataFrame:
        """Save one finished run: its trace pending (the row's `trace` cell then names
        the part it goes into), its row (typed, one) journaled; the row as saved."""
        self._take_lease()
        if trace is not None:
            rid = str(row["run_id"].iloc[0])
            columnar_traces.save_pending(self.folder, self.trace_part(), rid, trace)
            self.pending.append(rid)
            row = row.assign(trace=self.trace_part())
        env_id = str(row["env_id"].iloc[0])
        if env_id not in self.environments:
            self.environments[env_id] = environment
            self._write_meta()
        self._append(row)
        self.journaled += list(row["run_id"])
        if len(self.journaled) >= BATCH_RUNS:
            self.flush(layout)
        return row

    def _write_meta(self) -> None:
        others = {k: v for k, v in self.environments.items() if v}
        with folder_lock(self.folder):
            write_meta(self.folder, meta=read_meta(self.folder), others=others or None)

    def _append(self, row: pd.DataFrame) -> None:
        """The row's line (and the header into a new journal), one `write(2)`."""
        new = not self.journal.exists() or self.journal.stat().st_size == 0
        append_bytes(self.journal, rows_text(row, header=new).encode("utf-8"), create=True)

    def flush(self, layout: Layout) -> None:
        """The journal as one row part, the pending traces as one trace part (each on
        disk before the journal and the pending files are removed); nothing to do
        without journaled rows."""
        if not self.journaled:
            return
        rows = read_rows(self.journal, layout)
        if self.pending:
            columnar_traces.write_part(self.folder, self.trace_part(), self.pending)
        write_parquet(self.folder / ROWS_DIR / part_name(self.name, self.seq), rows)
        self.journal.unlink()
        columnar_traces.remove_pending(self.folder, self.trace_part(), self.pending)
        self._write_meta()  # the latest write's date
        self.seq += 1
        self.journaled, self.pending = [], []

    def close(self, layout: Layout) -> None:
        try:
            self.flush(layout)
        finally:
            if self.lease is not None:
                self.lease.close()
                Path(self.lease.name).unlink(missing_ok=True)
                self.lease = None


_WRITERS: dict[str, Writer] = {}


def writer(folder: Path) -> Writer:
    """This process's writer into `folder`."""
    key = os.path.realpath(folder)
    if key not in _WRITERS:
        _WRITERS[key] = Writer(Path(folder))
    return _WRITERS[key]


def close_writers(layout: Layout) -> None:
    """Flush and close every writer of this process (the end of `bench run`, or its
    interrupt)."""
    try:
        for w in list(_WRITERS.values()):
            w.close(layout)
    finally:
        _WRITERS.clear()
