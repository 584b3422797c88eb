"""`perf.csv`, written by `bench perf`: one row per method plus the kinematics floor.
The only module that reads or writes it; the columns are `schema.PERF`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from mmbench.bench.errors import ResultsError
from mmbench.bench.results.meta_file import LATEST_PERF, write_meta
from mmbench.bench.results.schema import PERF_SCHEMA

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
    """Write `out_dir/perf.csv` (schema order) and record provenance in runs.meta.json."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    missing = [c for c in PERF_SCHEMA if c not in rows.columns]
    if missing:
        raise ResultsError(f"perf rows: missing columns {', '.join(missing)}")
    path = out_dir / PERF_FILE
    _typed(rows, "perf rows").to_csv(path, index=False, float_format="%.6g")
    write_meta(out_dir, LATEST_PERF)
    return path


def read_perf(folder: Path) -> PerfFile | None:
    """perf.csv beside runs.csv, None if there is none; `ResultsError` if unreadable."""
    path = Path(folder) / PERF_FILE
    if not path.exists():
        return None
    try:
        df = pd.read_csv(path, dtype={"settings": "string", "message": "string"})
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise ResultsError(f"{path}: not a readable CSV: {exc}") from None
    missing = [c for c in REQUIRED if c not in df.columns]
    if missing:
        raise ResultsError(f"{path}: missing columns {', '.join(missing)}")
    lacking = tuple(c for c in PERF_SCHEMA if c not in df.columns)
    for c in lacking:
        df[c] = {"float64": np.nan, "int64": 0, "bool": False}.get(PERF_SCHEMA[c], "")
    return PerfFile(_typed(df, str(path)), lacking)
