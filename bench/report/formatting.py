"""How the report (and `bench run`'s summary, `bench perf`'s table) prints numbers: one
unit and one number of decimals per column.

A column is described once, in `bench.store.schema` (its label, stored unit and `kind`);
`shown` renders a results column from that descriptor.  A column of a table is
formatted as a whole (`column`): its unit is chosen by its kind for the range of its
values (an error column whose values are all below a millimetre in µm, else in mm;
clearances always in mm; rates in %; step times in µs), and every cell gets the same
number of decimals, chosen so that the column's typical value shows about `SIGNIFICANT`
significant digits.  No cell is in scientific notation.  A value shown alone, beside
another it is compared with (`bench report --compare`), keeps `VALUE_DIGITS`
significant digits instead (`significant`).  The Markdown and the HTML report are
rendered from the same strings, so they read the same.

A cell that has no value is never blank: `n/a` (does not apply, not measured) or
`missing` (no such run).  `best` marks a column's best value (`**...**`, bold in both
renderings).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import pandas as pd

# the kinds of the schema's columns, by which a column is shown (re-exported: `rf.LENGTH`)
from mmbench.bench.store.schema import CLEARANCE as CLEARANCE
from mmbench.bench.store.schema import KINDS as KINDS
from mmbench.bench.store.schema import LENGTH as LENGTH
from mmbench.bench.store.schema import RATE as RATE
from mmbench.bench.store.schema import RATIO as RATIO
from mmbench.bench.store.schema import TIME_US as TIME_US
from mmbench.bench.store.schema import Column

MISSING = "missing"
NA = "n/a"
SIGNIFICANT = 3  # significant digits of a column's typical value
MAX_DECIMALS = 3
VALUE_DIGITS = 4  # significant digits of a value shown alone (`significant`)


@dataclass(frozen=True)
class Unit:
    """A shown unit: its name in headers ("" for none) and the factor from the stored one."""

    name: str
    scale: float

    def suffix(self) -> str:
        return f" [{self.name}]" if self.name else ""


UM, MM, PERCENT = Unit("µm", 1e6), Unit("mm", 1e3), Unit("%", 100.0)
US, NONE = Unit("µs", 1.0), Unit("", 1.0)


def _finite(values: Iterable[object]) -> np.ndarray:
    out = []
    for v in values:
        try:
            x = float(v)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            continue
        if math.isfinite(x):
            out.append(x)
    return np.asarray(out, dtype=float)


def unit_for(kind: str, values: Iterable[object]) -> Unit:
    """The unit a column of `kind` is shown in, given its stored values."""
    if kind == LENGTH:
        v = np.abs(_finite(values))
        return UM if v.size and float(v.max()) < 1e-3 else MM
    if kind == CLEARANCE:
        return MM
    if kind == RATE:
        return PERCENT
    if kind == TIME_US:
        return US
    if kind == RATIO:
        return NONE
    raise ValueError(f"unknown kind {kind!r} (allowed: {', '.join(KINDS)})")


def decimals_for(shown: np.ndarray, kind: str) -> int:
    """Decimals that give the column's median magnitude `SIGNIFICANT` digits (rates: 1)."""
    if kind in (RATE, CLEARANCE):
        return 1  # rates in %, clearances in mm: a tenth is what a reader compares
    v = np.abs(shown[np.isfinite(shown)])
    v = v[v > 0]
    if not v.size:
        return 0
    typical = float(np.median(v))
    d = SIGNIFICANT - 1 - math.floor(math.log10(typical))
    top = 1 if kind == TIME_US else MAX_DECIMALS
    return max(0, min(top, d))


def number(x: float, decimals: int) -> str:
    """`x` with exactly `decimals` decimals, never in scientific notation; `n/a` if not finite."""
    if not math.isfinite(x):
        return NA
    text = f"{x:.{decimals}f}"
    if float(text) == 0.0:
        text = text.lstrip("-")  # "-0.0" reads as a sign that is not there
    return text


@dataclass(frozen=True)
class Formatted:
    """A column as printed: its unit and its cells."""

    unit: Unit
    cells: list[str]
    decimals: int


def column(values: Iterable[object], kind: str, unit: Unit | None = None) -> Formatted:
    """Every value of a column in one unit with one number of decimals (`None`, NaN ->
    `n/a`; the string `missing` stays)."""
    raw = list(values)
    u = unit if unit is not None else unit_for(kind, raw)
    shown = _finite(raw) * u.scale
    d = decimals_for(shown, kind)
    cells = []
    for v in raw:
        if isinstance(v, str) and v in (MISSING, NA):
            cells.append(v)
            continue
        try:
            x = float(v) * u.scale  # type: ignore[arg-type]
        except (TypeError, ValueError):
            cells.append(NA)
            continue
        cells.append(number(x, d))
    return Formatted(u, cells, d)


def shown(col: Column, values: Iterable[object], mark_best: bool = True) -> tuple[str, list[str]]:
    """The results column `col` as a table shows it: its header (its label and the shown
    unit) and its cells, the best value in bold where `col.better` says which end is
    best (and `mark_best`)."""
    f = column(values, col.kind)
    cells = f.cells if col.better is None or not mark_best else best(f.cells, col.better == "low")
    return col.label + f.unit.suffix(), cells


def significant(value: object, scale: float = 1.0, digits: int = VALUE_DIGITS) -> str:
    """`value * scale` to `digits` significant digits; `n/a` when there is no number."""
    if value is None or value is pd.NA:
        return NA
    x = float(value) * scale  # type: ignore[arg-type]
    if not math.isfinite(x):
        return NA
    text = f"{x:.{digits}g}"
    rounded = float(text)
    if 10**digits <= abs(rounded) < 1e9:  # 40770 reads better than 4.077e+04, same digits
        return f"{rounded:.0f}"
    return text


def value(x: object, kind: str, unit: Unit | None = None) -> str:
    """One number alone (in a sentence) in the unit its kind takes, with the unit."""
    f = column([x], kind, unit)
    cell = f.cells[0]
    return cell if cell in (NA, MISSING) or not f.unit.name else f"{cell} {f.unit.name}"


def bold(cell: str) -> str:
    return f"**{cell}**"


def plain(cell: str) -> str:
    """A cell without its best-value mark."""
    return cell[2:-2] if cell.startswith("**") and cell.endswith("**") else cell


def best(cells: list[str], lower_is_better: bool = True) -> list[str]:
    """`cells` with the best number(s) in bold; cells that are not numbers stay."""
    nums = []
    for c in cells:
        try:
            nums.append(float(c))
        except ValueError:
            nums.append(math.nan)
    arr = np.asarray(nums)
    if not np.isfinite(arr).any():
        return cells
    target = np.nanmin(arr) if lower_is_better else np.nanmax(arr)
    return [bold(c) if n == target else c for c, n in zip(cells, arr, strict=True)]
