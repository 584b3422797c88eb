"""`perf.csv`, written by `bench perf`: one row per method plus the kinematics floor.
The only module that reads or writes it; the columns are `schema.PERF`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from mmbench.bench.errors import ResultsError
from mmbench.bench.store.csv_rows import Layout, read_rows
from mmbench.bench.store.folder import LOCK_FILE, Part, folder_lock, write_atomically
from mmbench.bench.store.meta_file import LATEST_PERF, META_FILE, read_meta, write_meta
from mmbench.bench.store.schema import PERF_SCHEMA

PERF_FILE = "perf.csv"
REQUIRED = ("method", "step_time_median_us")  # a file without these is not a perf.csv


@dataclass(frozen=True)
class PerfFile:
    """perf.csv as typed rows, and the schema columns it lacked (written by an older
    mmbench; read as empty)."""

    frame: pd.DataFrame
    lacking: tuple[str, ...]


def _typed(df: pd.DataFrame, source: str) -> pd.DataFrame:
    extra = [c for c in df.columns if c not in PERF_SCHEMA]
    out = df[list(PERF_SCHEMA) + extra].copy()
    for col, dtype in PERF_SCHEMA.items():
        try:
            if dtype == "bool":
                out[col] = out[col].map(lambda v: str(v).strip().lower() == "true").astype(bool)
            elif dtype == "string":
                out[col] = out[col].fillna("").astype("string")
            else:
                out[col] = out[col].astype(dtype)
        except (ValueError, TypeError) as exc:
            raise ResultsError(f"{source}: column {col!r} is not {dtype}: {exc}") from None
    return out


def write_perf(out_dir: Path, rows: pd.DataFrame) -> Path:
    """Write `rows` (one robot's) into `out_dir/perf.csv`: the rows of other robots kept,
    this robot's replaced; schema order, replaced atomically; provenance recorded in
    runs.meta.json, under the folder's lock."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    missing = [c for c in PERF_SCHEMA if c not in rows.columns]
    if missing:
        raise ResultsError(f"perf rows: missing columns {', '.join(missing)}")
    path = out_dir / PERF_FILE
    with folder_lock(out_dir):
        meta = read_meta(out_dir)  # an invalid file is refused before perf.csv is written
        old = read_perf(out_dir)  # a damaged one is refused, never rewritten
        merged = _typed(rows, "perf rows")
        if old is not None:  # other robots' rows stay; this robot's are replaced
            keep = old.frame[~old.frame["robot"].isin(set(merged["robot"]))]
            merged = pd.concat([keep[list(merged.columns)], merged], ignore_index=True)
        text = merged.to_csv(index=False, float_format="%.6g", lineterminator="\n")
        write_atomically(path, text)
        write_meta(out_dir, LATEST_PERF, meta=meta)
    return path


LAYOUT = Layout(
    schema=PERF_SCHEMA,
    required=REQUIRED,
    not_blank=("method",),
    keys=(("method", "robot"),),
    minimum={"samples": 0},
)


def read_perf(folder: Path) -> PerfFile | None:
    """perf.csv beside runs.csv, None if there is none; `ResultsError` naming the line if
    it is damaged (every row checked, as runs.csv's are: `csv_rows.read_rows`)."""
    path = Path(folder) / PERF_FILE
    if not path.exists() and not path.is_symlink():
        return None
    df = read_rows(path, LAYOUT)
    lacking = tuple(c for c in PERF_SCHEMA if c not in df.columns)
    for c in lacking:
        df[c] = {"float64": np.nan, "int64": 0, "bool": False}.get(PERF_SCHEMA[c], "")
    return PerfFile(_typed(df, str(path)), lacking)


# what `bench perf` writes into its --out folder (perf.csv is replaced whole, unread)
PERF_PARTS: tuple[Part, ...] = (Part(PERF_FILE), Part(META_FILE, check=read_meta), Part(LOCK_FILE))
