"""`runs.csv`: one typed row per run, merged by key, schema checked on load.

The only module that reads or writes the file; the columns are `schema.RUNS`.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from mmbench.bench.errors import ResultsError
from mmbench.bench.results.meta_file import write_meta
from mmbench.bench.results.schema import CONTRACT_COLUMNS, SCHEMA

RUNS_FILE = "runs.csv"
STATUSES = ("ok", "diverged", "solver_failure", "error")
KEY = ("method", "settings", "scenario", "robot", "seed")
_STRING_FILLED = ("message", "scenario_doc", "success_reason")  # empty, never NA: "" is their "none"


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


def _fill_lacking(df: pd.DataFrame, col: str) -> None:
    """An extension column a file predates, filled as that file's rows would have it."""
    if col == "steps_planned" and "steps" in df.columns:
        df[col] = df["steps"]
    else:
        df[col] = {"float64": np.nan, "int64": 0, "bool": False}.get(SCHEMA[col], "")


def read_runs_file(out_dir: Path) -> tuple[pd.DataFrame, tuple[str, ...]]:
    """`runs.csv` as typed rows, and the extension columns it lacked.

    A file written before an extension column was added is still read, that column
    filled empty (NaN, 0, False or ""; `steps_planned` from `steps`; `scenario_doc` empty: no
    scenario file is read, and the report draws no obstacles for such rows), so old results can be
    merged into, reported and compared; a missing contract column is a `ResultsError`.
    """
    path = Path(out_dir) / RUNS_FILE
    if not path.exists():
        raise ResultsError(f"{path}: no such file (run `bench run` first)")
    strings = {c: "string" for c in ("settings", *_STRING_FILLED)}
    try:
        df = pd.read_csv(path, dtype=strings, keep_default_na=True)
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise ResultsError(f"{path}: not a readable CSV: {exc}") from None
    lacking = tuple(c for c in SCHEMA if c not in df.columns and c not in CONTRACT_COLUMNS)
    for c in lacking:
        _fill_lacking(df, c)
    for c in _STRING_FILLED:
        df[c] = df[c].fillna("")
    return typed(df, str(path)), lacking


def load_runs(out_dir: Path) -> pd.DataFrame:
    """`runs.csv` as typed rows (schema checked; see `read_runs_file`)."""
    return read_runs_file(out_dir)[0]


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


def save_runs(out_dir: Path, rows: pd.DataFrame) -> Path:
    """Merge `rows` into `out_dir/runs.csv` and record provenance in `runs.meta.json`.

    The read-merge-write holds an exclusive lock, so two `bench run` into one folder do
    not lose each other's rows, and the file is replaced atomically.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / RUNS_FILE
    with open(out_dir / ".runs.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        old = load_runs(out_dir) if path.exists() else None
        merged = merge_rows(old, rows)
        fd, tmp = tempfile.mkstemp(dir=out_dir, prefix=".runs.", suffix=".csv")
        os.chmod(tmp, 0o644)  # mkstemp's 0600 would make runs.csv private
        with os.fdopen(fd, "w") as fh:
            merged.to_csv(fh, index=False, float_format="%.9g")
        os.replace(tmp, path)
        write_meta(out_dir)
    return path
