"""The rows of a columnar part file checked against a `csv_rows.Layout`: the same rules a
runs.csv row is held to, applied to whole columns (a Parquet part keeps each column's
type, so there is no cell text to parse).  Each problem is a `ResultsError` naming the
file, the row (1-based, in the part) and the column; nothing is filled in or mended.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from mmbench.bench.errors import ResultsError
from mmbench.bench.store.csv_rows import Layout, shown
from mmbench.bench.store.csv_rows import first_true as _first

# a column's pandas dtype kind -> the schema types it can hold
_KINDS = {"int64": "iu", "float64": "fiu", "bool": "b", "string": "OUST"}


def _bad(path: Path, i: int, col: str, value: object, why: str) -> ResultsError:
    return ResultsError(f"{path}: row {i + 1}: {col} = {shown(str(value))!r}: {why}")


def check_frame(path: Path, df: pd.DataFrame, layout: Layout) -> None:
    """`ResultsError` for the first row of `df` (the rows of the part `path`) that breaks
    `layout`: a required column missing, a column of the wrong type, an empty name, an
    unknown status, a value under its minimum, two rows with the same key."""
    missing = [c for c in layout.required if c not in df.columns]
    if missing:
        raise ResultsError(f"{path}: missing columns {', '.join(missing)}")
    for col in df.columns:
        dtype = layout.schema.get(str(col))
        if dtype is None:
            continue
        values = df[col]
        kind = values.dtype.kind if not isinstance(values.dtype, pd.StringDtype) else "U"
        if kind not in _KINDS[dtype]:
            raise ResultsError(f"{path}: column {col!r} holds {values.dtype}, expected {dtype}")
        _check_values(path, str(col), dtype, values, layout)
    for key in layout.keys:
        cols = [c for c in key if c in df.columns]
        if cols and (i := _first(df.duplicated(cols).to_numpy())) is not None:
            what = cols[0] if len(cols) == 1 else f"({', '.join(cols)})"
            raise ResultsError(
                f"{path}: row {i + 1}: the same {what} as an earlier row: each row must have its own"
            )


def _check_values(path: Path, col: str, dtype: str, values: pd.Series, layout: Layout) -> None:
    if dtype == "string":
        text = values.astype("string")
        if (i := _first(text.isna().to_numpy())) is not None:
            raise _bad(path, i, col, "null", 'missing, needs text ("" for none)')
        blank = _first((text.str.strip() == "").to_numpy())
        if col in layout.not_blank and blank is not None:
            raise _bad(path, blank, col, "", "empty")
        allowed = layout.allowed.get(col)
        if allowed is not None and (i := _first((~text.isin(allowed)).to_numpy())) is not None:
            raise _bad(path, i, col, text.iloc[i], f"not one of {', '.join(allowed)}")
        return
    if dtype == "int64":
        if (i := _first(values.isna().to_numpy())) is not None:
            raise _bad(path, i, col, "null", "empty, needs an integer")
        low = layout.minimum.get(col)
        if low is not None and (i := _first((values < low).to_numpy())) is not None:
            raise _bad(path, i, col, values.iloc[i], f"must be >= {low}")
