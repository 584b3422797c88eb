"""A results CSV read strictly: the file, its header and every row checked against the
file's `Layout`, each problem a `ResultsError` naming the file, the line and what is wrong.

Used by the owners of `runs.csv` and `perf.csv`.  Nothing here is filled in or guessed:
a file this refuses is left as it is, for its owner to report and the user to mend.
"""

from __future__ import annotations

import csv
import io
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from mmbench.bench.errors import ResultsError

INT64_MAX = 2**63 - 1
# what pandas wrote (or read) for a missing float; a float column may hold these
_FLOAT_NA = frozenset({"", "nan", "na", "n/a", "null", "none"})
_INTEGER = r"[+-]?[0-9]+"
_SHOWN = 60  # characters of a bad value quoted in a message


@dataclass(frozen=True)
class Layout:
    """What the rows of one results file must be.

    Attributes:
        schema: column -> dtype (string, int64, float64, bool) of every known column.
        required: columns the file must have (the others may be absent in an older file).
        not_blank: string columns that must not be empty, where the file has them.
        keys: column sets no two rows may share (only the columns the file has).
        allowed: column -> its allowed values.
        minimum: int column -> its least value.
    """

    schema: dict[str, str]
    required: tuple[str, ...]
    not_blank: tuple[str, ...] = ()
    keys: tuple[tuple[str, ...], ...] = ()
    allowed: dict[str, tuple[str, ...]] = field(default_factory=dict)
    minimum: dict[str, int] = field(default_factory=dict)


def check_regular_file(path: Path) -> None:
    """`ResultsError` if `path` exists and is not a regular file (a folder, a FIFO...)."""
    if path.is_dir():
        raise ResultsError(f"{path}: is a folder, expected a file")
    if path.exists() and not path.is_file():
        raise ResultsError(f"{path}: is not a regular file")


def _text(path: Path) -> str:
    check_regular_file(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ResultsError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise ResultsError(f"{path}: line {line}: not UTF-8 text") from None
    if not text.strip():
        raise ResultsError(f"{path}: line 1: the file is empty (no header, no rows)")
    if not text.endswith(("\n", "\r")):
        line = text.count("\n") + 1
        raise ResultsError(
            f"{path}: line {line}: the last line is cut short (the file does "
            "not end with a newline: it was truncated)"
        )
    return text


def _records(path: Path, text: str) -> tuple[list[str], list[list[str]], list[int]]:
    """Header, the rows (blank lines skipped) and the line each row starts on."""
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    records: list[list[str]] = []
    lines: list[int] = []
    while True:
        start = reader.line_num + 1
        try:
            rec = next(reader)
        except StopIteration:
            break
        except csv.Error as exc:
            why = str(exc)
            if "unexpected end of data" in why:  # in a quoted field: the rest is gone
                why = "a quoted field is never closed: the row is cut short"
            raise ResultsError(f"{path}: line {start}: not valid CSV ({why})") from None
        if rec:
            records.append(rec)
            lines.append(start)
    if not records:
        raise ResultsError(f"{path}: line 1: the file is empty (no header, no rows)")
    header, rows = records[0], records[1:]
    return header, rows, lines[1:]


def _check_header(path: Path, header: list[str], layout: Layout) -> None:
    where = f"{path}: line 1 (the header)"
    for i, name in enumerate(header):
        if not name.strip():
            raise ResultsError(f"{where}: column {i + 1} has no name")
        if name in header[:i]:
            raise ResultsError(f"{where}: column {name!r} appears twice")
    missing = [c for c in layout.required if c not in header]
    if missing:
        raise ResultsError(f"{where}: missing columns {', '.join(missing)}")


def shown(value: str) -> str:
    """A bad value as a message quotes it: at most _SHOWN characters."""
    return value if len(value) <= _SHOWN else value[: _SHOWN - 3] + "..."


def _bad(path: Path, line: int, col: str, value: str, why: str) -> ResultsError:
    return ResultsError(f"{path}: line {line}: {col} = {shown(value)!r}: {why}")


def first_true(mask: pd.Series | np.ndarray) -> int | None:
    """The position of the first True of `mask`, None if none."""
    hits = np.flatnonzero(np.asarray(mask))
    return int(hits[0]) if hits.size else None


def _typed_column(
    path: Path, col: str, dtype: str, cells: pd.Series, lines: list[int], layout: Layout
) -> pd.Series:
    """One column's cells (strings) as `dtype`; the first bad cell is a `ResultsError`."""

    def fail(i: int, why: str) -> ResultsError:
        return _bad(path, lines[i], col, str(cells.iloc[i]), why)

    if dtype == "int64":
        i = first_true(~cells.str.fullmatch(_INTEGER))
        if i is not None:
            raise fail(i, "not an integer" if cells.iloc[i].strip() else "empty, needs an integer")
        big = cells.map(lambda v: abs(int(v)) > INT64_MAX)
        if (i := first_true(big)) is not None:
            raise fail(i, "outside the 64-bit integer range")
        values = cells.map(int).astype("int64")
        low = layout.minimum.get(col)
        if low is not None and (i := first_true(values < low)) is not None:
            raise fail(i, f"must be >= {low}")
        return values
    if dtype == "float64":
        values = pd.to_numeric(cells.where(cells.str.strip() != "", np.nan), errors="coerce")
        i = first_true(values.isna() & ~cells.str.strip().str.lower().isin(_FLOAT_NA))
        if i is not None:
            raise fail(i, "not a number")
        return values.astype("float64")
    if dtype == "bool":
        low = cells.str.strip().str.lower()
        if (i := first_true(~low.isin(("true", "false")))) is not None:
            raise fail(i, "not a boolean (True or False)")
        return low == "true"
    if col in layout.not_blank and (i := first_true(cells.str.strip() == "")) is not None:
        raise fail(i, "empty")
    allowed = layout.allowed.get(col)
    if allowed is not None and (i := first_true(~cells.isin(allowed))) is not None:
        raise fail(i, f"not one of {', '.join(allowed)}")
    return cells.astype("string")


def _check_keys(path: Path, df: pd.DataFrame, lines: list[int], layout: Layout) -> None:
    for key in layout.keys:
        cols = [c for c in key if c in df.columns]
        if not cols:
            continue
        first_dup = first_true(df.duplicated(cols, keep="first"))
        if first_dup is None:
            continue
        same = df[cols].iloc[first_dup]
        earlier = first_true((df[cols] == same).all(axis=1))
        what = cols[0] if len(cols) == 1 else f"({', '.join(cols)})"
        raise ResultsError(
            f"{path}: line {lines[first_dup]}: the same {what} as line {lines[earlier or 0]} "
            f"({', '.join(shown(str(v)) for v in same)}): each row must have its own"
        )


def read_rows(path: Path, layout: Layout) -> pd.DataFrame:
    """The rows of the CSV file `path`, every cell checked and typed by `layout` (columns
    the file lacks are absent; columns it has that `layout` does not know are kept as
    strings).  `ResultsError` naming the file and the line for the first problem: not
    a regular file, unreadable, empty, cut short, a row with too few or too many fields,
    a required column missing, a cell of the wrong type or empty, a repeated key."""
    return read_text(Path(path), _text(Path(path)), layout)


def read_text(path: Path, text: str, layout: Layout) -> pd.DataFrame:
    """`read_rows` of `text`, the contents of `path` (named in the messages)."""
    header, rows, lines = _records(path, text)
    _check_header(path, header, layout)
    for rec, line in zip(rows, lines, strict=True):
        if len(rec) != len(header):
            short = "the row is cut short" if len(rec) < len(header) else "too many"
            raise ResultsError(
                f"{path}: line {line}: {len(rec)} fields, the header has {len(header)}: {short}"
            )
    raw = pd.DataFrame(rows, columns=header, dtype=object).astype(str)
    out = pd.DataFrame(index=raw.index)
    for col in header:
        dtype = layout.schema.get(col, "string")
        out[col] = _typed_column(path, col, dtype, raw[col], lines, layout)
    _check_keys(path, out, lines, layout)
    return out


def _cell_problem(col: str, dtype: str, value: str, layout: Layout) -> str:
    """What is wrong with one cell by `layout` ("" if nothing): `_typed_column`'s rules,
    cell by cell, for a few rows (pandas' cost per column would dominate)."""
    v = value.strip()
    if dtype == "int64":
        if re.fullmatch(_INTEGER, value) is None:
            return "not an integer" if v else "empty, needs an integer"
        if abs(int(value)) > INT64_MAX:
            return "outside the 64-bit integer range"
        low = layout.minimum.get(col)
        return f"must be >= {low}" if low is not None and int(value) < low else ""
    if dtype == "float64":
        if v.lower() in _FLOAT_NA:
            return ""
        try:
            float(v.replace("_", "x"))  # pandas reads no digit separators
        except ValueError:
            return "not a number"
        return ""
    if dtype == "bool":
        return "" if v.lower() in ("true", "false") else "not a boolean (True or False)"
    if col in layout.not_blank and not v:
        return "empty"
    allowed = layout.allowed.get(col)
    return (
        f"not one of {', '.join(allowed)}" if allowed is not None and value not in allowed else ""
    )


def check_text(path: Path, text: str, layout: Layout) -> None:
    """`read_text`'s checks of `text` (a header and a few rows), cell by cell, without
    building a DataFrame; `ResultsError` naming `path` and the line of the first problem."""
    header, rows, lines = _records(path, text)
    _check_header(path, header, layout)
    seen: dict[tuple[str, ...], dict[tuple[str, ...], int]] = {}
    for rec, line in zip(rows, lines, strict=True):
        if len(rec) != len(header):
            short = "the row is cut short" if len(rec) < len(header) else "too many"
            raise ResultsError(
                f"{path}: line {line}: {len(rec)} fields, the header has {len(header)}: {short}"
            )
        for col, value in zip(header, rec, strict=True):
            why = _cell_problem(col, layout.schema.get(col, "string"), value, layout)
            if why:
                raise _bad(path, line, col, value, why)
        cells = dict(zip(header, rec, strict=True))
        for key in layout.keys:
            cols = tuple(c for c in key if c in cells)
            if not cols:
                continue
            values = tuple(cells[c] for c in cols)
            earlier = seen.setdefault(cols, {}).setdefault(values, line)
            if earlier != line:
                what = cols[0] if len(cols) == 1 else f"({', '.join(cols)})"
                raise ResultsError(
                    f"{path}: line {line}: the same {what} as line {earlier} "
                    f"({', '.join(shown(v) for v in values)}): each row must "
                    "have its own"
                )
