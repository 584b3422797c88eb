"""A `bench run` process's writes into a folder's columnar store (`columnar`, whose
docstring has the layout): each finished run's row journaled and its trace pending at
once, every `BATCH_RUNS` runs (and at the end) one row part and one trace part."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from mmbench.bench.store import columnar_traces
from mmbench.bench.store.columnar import (
    BATCH_RUNS,
    JOURNAL_PREFIX,
    PART_PREFIX,
    ROWS_DIR,
    TRACES_DIR,
    _writer_name,
    write_parquet,
)
from mmbench.bench.store.csv_rows import Layout, read_rows
from mmbench.bench.store.folder import folder_lock
from mmbench.bench.store.meta_file import read_meta, write_meta
from mmbench.bench.store.runs_append import rows_text


@dataclass
class Writer:
    """One process's writes into one folder's store (module docstring)."""

    folder: Path
    name: str = field(default_factory=_writer_name)
    seq: int = 0
    journaled: list[str] = field(default_factory=list)  # run_ids in the journal
    pending: list[str] = field(default_factory=list)  # run_ids with a pending trace
    environments: set[str] = field(default_factory=set)  # env_ids in runs.meta.json

    @property
    def journal(self) -> Path:
        return self.folder / ROWS_DIR / f"{JOURNAL_PREFIX}{self.name}.csv"

    def trace_part(self) -> str:
        """The trace part the journaled runs' traces go into (a row's `trace` cell)."""
        return f"{TRACES_DIR}/{PART_PREFIX}{self.name}-{self.seq:05d}.parquet"

    def save(
        self, row: pd.DataFrame, trace: bytes | None, layout: Layout, environment: dict | None
    ) -> None:
        """Save one finished run: its trace pending (the row's `trace` cell then names
        the part it goes into), its environment in runs.meta.json if new, its row
        (typed, one) journaled."""
        if trace is not None:
            rid = str(row["run_id"].iloc[0])
            columnar_traces.save_pending(self.folder, rid, trace)
            self.pending.append(rid)
            row = row.assign(trace=self.trace_part())
        env_id = str(row["env_id"].iloc[0])
        if env_id not in self.environments:
            with folder_lock(self.folder):
                meta = read_meta(self.folder)
                write_meta(
                    self.folder, meta=meta, others={env_id: environment} if environment else None
                )
            self.environments.add(env_id)
        self._add(row, layout)

    def _add(self, row: pd.DataFrame, layout: Layout) -> None:
        """Append one typed row (its trace already pending) to the journal."""
        (self.folder / ROWS_DIR).mkdir(parents=True, exist_ok=True)
        new = not self.journal.exists() or self.journal.stat().st_size == 0
        text = rows_text(row, header=new)
        fd = os.open(self.journal, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, text.encode("utf-8"))
        finally:
            os.close(fd)
        self.journaled += list(row["run_id"])
        if len(self.journaled) >= BATCH_RUNS:
            self.flush(layout)

    def flush(self, layout: Layout) -> None:
        """The journal as one row part, the pending traces as one trace part; then both
        removed.  Nothing to do without journaled rows."""
        if not self.journaled:
            return
        rows = read_rows(self.journal, layout)
        if self.pending:
            columnar_traces.write_part(self.folder, self.trace_part(), self.pending)
        part = self.folder / ROWS_DIR / f"{PART_PREFIX}{self.name}-{self.seq:05d}.parquet"
        write_parquet(part, rows)
        self.journal.unlink()
        if self.pending:
            columnar_traces.remove_pending(self.folder, self.pending)
        self.seq += 1
        self.journaled, self.pending = [], []


_WRITERS: dict[str, Writer] = {}


def writer(folder: Path) -> Writer:
    """This process's writer into `folder`."""
    key = os.path.realpath(folder)
    if key not in _WRITERS:
        _WRITERS[key] = Writer(Path(folder))
    return _WRITERS[key]


def close_writers(layout: Layout) -> None:
    """Flush every writer of this process (the end of `bench run`, or its interrupt)."""
    for w in list(_WRITERS.values()):
        w.flush(layout)
    _WRITERS.clear()
