"""`runs.csv`: one typed row per run, merged by key, schema checked on load.

The only module that reads or writes the file; the columns are `schema.RUNS`.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pandas as pd

import mmbench.bench.store.columnar as columnar
from mmbench.bench.errors import ResultsError
from mmbench.bench.store.csv_rows import Layout, read_rows, read_text
from mmbench.bench.store.folder import LOCK_FILE, Part, folder_lock, write_atomically
from mmbench.bench.store.meta_file import META_FILE, read_meta, write_meta
from mmbench.bench.store.runs_append import append as append_rows
from mmbench.bench.store.runs_append import remember as remember_rows
from mmbench.bench.store.runs_append import rows_text
from mmbench.bench.store.schema import CONTRACT_COLUMNS, SCHEMA
from mmbench.bench.store.traces import TRACE_DIR

RUNS_FILE = "runs.csv"
# timeout: past --timeout; crashed: its worker process died (the signal in the message)
STATUSES = ("ok", "diverged", "solver_failure", "timeout", "crashed", "error")
KEY = ("method", "settings", "scenario", "robot", "seed")
_STRING_FILLED = (
    "message",
    "scenario_doc",
    "success_reason",
    "method_origin",
    "robot_sha256",
)  # empty, never NA: "" is their "none"


def run_id(method: str, settings: str, scenario: str, robot: str, seed: int) -> str:
    key = json.dumps([method, settings, scenario, robot, int(seed)])
    return hashlib.sha1(key.encode()).hexdigest()[:12]


def _as_bool(v: object) -> bool:
    return bool(v) if isinstance(v, bool | np.bool_) else str(v).strip().lower() == "true"


def typed(df: pd.DataFrame, source: str = "rows") -> pd.DataFrame:
    """Columns in schema order with schema dtypes; `ResultsError` if one is missing."""
    missing = [c for c in SCHEMA if c not in df.columns]
    if missing:
        raise ResultsError(f"{source}: missing columns {', '.join(missing)}")
    extra = [c for c in df.columns if c not in SCHEMA]
    out = df[list(SCHEMA) + extra].copy()
    for col, dtype in SCHEMA.items():
        try:
            if dtype == "bool":
                out[col] = out[col].map(_as_bool).astype(bool)
            else:
                out[col] = out[col].astype(dtype)
        except (ValueError, TypeError) as exc:
            raise ResultsError(f"{source}: column {col!r} is not {dtype}: {exc}") from None
    bad = sorted(set(out["status"]) - set(STATUSES))
    if bad:
        raise ResultsError(f"{source}: status {bad[0]!r} not one of {', '.join(STATUSES)}")
    return out


def layout() -> Layout:
    """What every row of runs.csv must be (`csv_rows.read_rows` checks it): the contract
    columns present, each cell of its schema type, no blank name or provenance, a known
    status, a seed >= 0, and no two rows with the same run_id or the same key."""
    return Layout(
        schema=SCHEMA,
        required=CONTRACT_COLUMNS,
        not_blank=(
            "run_id",
            "method",
            "settings",
            "scenario",
            "robot",
            "status",
            "commit",
            "env_id",
            "created_utc",
        ),
        keys=(("run_id",), KEY),
        allowed={"status": STATUSES},
        minimum={"seed": 0, "steps": 0, "steps_planned": 0, "fallback_steps": 0},
    )


def _fill_lacking(df: pd.DataFrame, col: str) -> None:
    """An extension column a file predates, filled as that file's rows would have it."""
    if col == "steps_planned" and "steps" in df.columns:
        df[col] = df["steps"]
    elif col == "jobs":  # every run before the column ran alone
        df[col] = 1
    else:
        df[col] = {"float64": np.nan, "int64": 0, "bool": False}.get(SCHEMA[col], "")


def read_runs_file(out_dir: Path) -> tuple[pd.DataFrame, tuple[str, ...]]:
    """`runs.csv` as typed rows, and the extension columns it lacked.

    Every row is checked (`layout`): a damaged file (cut short, a repeated row, a cell of
    the wrong type, a blank name, an unknown status, empty, a folder in its place) is a
    `ResultsError` naming the file and the line, and is left as it is.  A file written
    before an extension column was added is still read, that column filled empty (NaN,
    0, False or ""; `steps_planned` from `steps`; `jobs` 1; `scenario_doc` empty: no scenario file
    is read, and the report draws no obstacles for such rows), so old results can be
    merged into, reported and compared; a missing contract column is a `ResultsError`.
    """
    path = Path(out_dir) / RUNS_FILE
    source = str(path)
    if columnar.has_store(out_dir):
        _one_store(Path(out_dir))
        df = columnar.read_rows_store(Path(out_dir), layout())
        source = str(Path(out_dir) / columnar.ROWS_DIR)
    elif not path.exists() and not path.is_symlink():
        raise ResultsError(f"{path}: no such file (run `bench run` first)")
    else:
        df = read_rows(path, layout())
    lacking = tuple(c for c in SCHEMA if c not in df.columns)
    for c in lacking:
        _fill_lacking(df, c)
    for c in _STRING_FILLED:
        df[c] = df[c].fillna("")
    return typed(df, source), lacking


def has_rows(out_dir: Path) -> bool:
    """Whether the folder holds rows: a runs.csv or a columnar store (`columnar`)."""
    path = Path(out_dir) / RUNS_FILE
    return path.exists() or path.is_symlink() or columnar.has_store(out_dir)


def store_of(out_dir: Path) -> str | None:
    """The folder's store: "csv" (runs.csv), "parquet" (runs.parquet/) or None (no
    rows yet); `ResultsError` if it holds both."""
    if columnar.has_store(out_dir):
        _one_store(Path(out_dir))
        return "parquet"
    path = Path(out_dir) / RUNS_FILE
    return "csv" if path.exists() or path.is_symlink() else None


def rows_name(out_dir: Path) -> str:
    """What holds the folder's rows, for messages: `runs.csv` or `runs.parquet/`."""
    return f"{columnar.ROWS_DIR}/" if columnar.has_store(out_dir) else RUNS_FILE


def _one_store(folder: Path) -> None:
    path = folder / RUNS_FILE
    if path.exists() or path.is_symlink():
        raise ResultsError(
            f"{folder}: holds both {RUNS_FILE} and {columnar.ROWS_DIR}/: a results folder "
            "keeps its rows in one store; move one of them to a folder of its own"
        )


def load_runs(out_dir: Path) -> pd.DataFrame:
    """`runs.csv` as typed rows (every row checked; see `read_runs_file`)."""
    return read_runs_file(out_dir)[0]


def check_runs(out_dir: Path) -> None:
    """`ResultsError` if `out_dir`'s rows (runs.csv or the columnar store) exist and are
    damaged (see `read_runs_file`)."""
    if has_rows(out_dir):
        load_runs(out_dir)


def merge_rows(old: pd.DataFrame | None, new: pd.DataFrame) -> pd.DataFrame:
    """Rows of `old` whose key is not in `new`, then `new`; sorted by key for stable diffs."""
    new = typed(new)
    if old is None or old.empty:
        merged = new
    else:
        keep = old[~old["run_id"].isin(set(new["run_id"]))]
        merged = pd.concat([keep, new], ignore_index=True)
    return merged.sort_values(["scenario", "method", "robot", "seed", "settings"]).reset_index(
        drop=True
    )


def _checked_text(out_dir: Path, merged: pd.DataFrame) -> str:
    """The CSV text of `merged`, read back by the same checks a later reader applies, so
    that runs.csv is never written in a form it would then be refused in."""
    text = rows_text(merged, header=True)
    probe = Path(out_dir) / f"{RUNS_FILE} (to be written)"
    read_text(probe, text, layout())
    return text


def save_runs(
    out_dir: Path, rows: pd.DataFrame, environments: dict[str, dict] | None = None
) -> Path:
    """Merge `rows` into `out_dir/runs.csv` and record provenance in `runs.meta.json`
    (this process's environment, and `environments`, env_id -> environment, of rows
    made in other processes: Dask workers).

    The read-merge-write holds the folder's lock, so two `bench run` into one folder do
    not lose each other's rows, and each file is replaced atomically.  A damaged runs.csv
    or runs.meta.json is refused (`ResultsError`) before either is written.

    Rows whose keys are new, saved into a file this process wrote last, are appended
    instead (`runs_append`): a campaign's save costs the same at its 10 000th row as at
    its first.  The file is then sorted by key up to its appended tail; row order is not
    part of the contract.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / RUNS_FILE
    with folder_lock(out_dir):
        meta = read_meta(out_dir)
        new = typed(rows)
        if not append_rows(path, new, layout()):
            old = load_runs(out_dir) if path.exists() or path.is_symlink() else None
            merged = merge_rows(old, new)
            text = _checked_text(out_dir, merged)
            write_atomically(path, text)
            remember_rows(path, merged)
        write_meta(out_dir, meta=meta, others=environments)
    return path


# what `bench run` writes into its --out folder, each checked before the first run
RUN_PARTS: tuple[Part, ...] = (
    Part(RUNS_FILE, check=check_runs),
    Part(columnar.ROWS_DIR, folder=True, check=check_runs),
    Part(columnar.TRACES_DIR, folder=True),
    Part(META_FILE, check=read_meta),
    Part(TRACE_DIR, folder=True),
    Part(LOCK_FILE),
)
