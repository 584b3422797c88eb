"""The report's inputs: the rows of `runs.csv` and each run's trace, read through their
file owners (`store.runs_file`, `results.traces`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from mmbench.bench.errors import ResultsError
from mmbench.bench.report.doc import Block, Text
from mmbench.bench.report.figures import RunTrace
from mmbench.bench.store.folder import LOCK_FILE, Part, check_part
from mmbench.bench.store.runs_file import read_runs_file, rows_name
from mmbench.bench.store.traces import FIGURE_COLUMNS, TRACE_DIR, load_trace


@dataclass(frozen=True)
class Runs:
    """runs.csv, and the extension columns it lacked (written by an older mmbench)."""

    frame: pd.DataFrame
    lacking: tuple[str, ...]

    def note(self, folder: Path) -> list[Block]:
        if not self.lacking:
            return []
        how = "they are read as empty"
        if "scenario_doc" in self.lacking:
            how += (
                " (scenario_doc: copied from the scenario file whose sha256 the row "
                "recorded, where one is found)"
            )
        return [
            Text(
                f"`{folder / rows_name(folder)}` predates the columns {', '.join(self.lacking)}: {how}."
            )
        ]


def read_runs(folder: Path) -> Runs:
    """runs.csv and the extension columns an older file lacked (`read_runs_file`: every
    row checked); `ResultsError` too if `traces` beside it is not a folder or the lock
    file not a file."""
    runs = Runs(*read_runs_file(folder))
    for part in (Part(TRACE_DIR, folder=True), Part(LOCK_FILE)):  # as `bench run` needs them
        check_part(Path(folder), part)
    return runs


def run_trace(folder: Path, row: pd.Series) -> tuple[RunTrace, str | None]:
    """The run with its trace, or with None and why (missing, unreadable, old format)."""
    problem: str | None = None
    try:
        trace = load_trace(folder, row)
        if trace is None:
            problem = "trace file missing"
    except (OSError, ValueError, pd.errors.ParserError, EOFError, ResultsError) as exc:
        trace, problem = None, f"trace unreadable ({type(exc).__name__})"
    if trace is not None:
        lacking = [c for c in FIGURE_COLUMNS if c not in trace.columns]
        if lacking:
            trace, problem = None, f"trace lacks {', '.join(lacking)}"
    run = RunTrace(
        label=str(row["label"]),
        method=str(row["method"]),
        scenario=str(row["scenario"]),
        status=str(row["status"]),
        dt=float(row["dt_s"]),
        trace=trace,
    )
    return run, problem
