"""How much two runs of the same rows differ, machine to machine.

    python -m tests.machine_diff DIR_A DIR_B [--rtol R] [--by-key]

Reads DIR_A/runs.csv and DIR_B/runs.csv (two results folders: `bench run --out`, or the
baseline tests' `--baseline-rows DIR`), matches their rows by `run_id` and prints, as a
Markdown table: per compared column, the rows whose values differ beyond `--rtol`
relative (a changed status, success or count is always a difference) and the largest
relative difference, where; then the rows that differ in any column, and those whose
`saturation_rate` differs.  Timing and provenance columns are not compared
(`tests.parallel_helpers.NOT_COMPARED`).  `.ci/run` prints it for the baseline tests run
natively and under older OpenBLAS and numpy kernels (docs/portability.md).

With `--by-key`, rows are matched by (method, scenario, robot, seed) instead: for a change
that renames a setting, and so every run_id of that method, but must change no number.
Each folder must then hold one row per key; the rows whose `settings` differ are counted.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from mmbench.bench.errors import BenchError
from mmbench.bench.report.tables import VALUE_TOLERANCE
from mmbench.bench.store import load_runs
from tests.parallel_helpers import NOT_COMPARED

KEY = ("method", "scenario", "robot", "seed")
TEXT = ("trace", "scenario_source", "settings", "scenario_doc")  # inputs or paths


def _rel(a: pd.Series, b: pd.Series) -> np.ndarray:
    x, y = a.to_numpy(dtype=float), b.to_numpy(dtype=float)
    both_nan = np.isnan(x) & np.isnan(y)
    with np.errstate(invalid="ignore"):
        d = np.abs(x - y) / np.maximum(np.maximum(np.abs(x), np.abs(y)), 1e-300)
    d = np.where(x == y, 0.0, d)  # equal infinities too
    return np.where(both_nan, 0.0, np.where(np.isnan(x) != np.isnan(y), np.inf, d))


def differences(a: pd.DataFrame, b: pd.DataFrame, rtol: float) -> tuple[pd.DataFrame, pd.Series]:
    """(per column: rows beyond rtol, largest relative difference and where; per row:
    whether it differs anywhere), over the rows both frames have."""
    m = a.merge(b, on="run_id", suffixes=("_a", "_b"))
    cols = [
        c
        for c in a.columns
        if c in b.columns
        and c != "run_id"
        and c not in NOT_COMPARED
        and c not in TEXT
        and c not in KEY
    ]
    out, any_row = [], pd.Series(False, index=m.index)
    for c in cols:
        x, y = m[f"{c}_a"], m[f"{c}_b"]
        if pd.api.types.is_numeric_dtype(x) and not pd.api.types.is_bool_dtype(x):
            rel = _rel(x, y)
            beyond = rel > rtol
        else:
            rel = np.where(x.astype(str) != y.astype(str), np.inf, 0.0)
            beyond = rel > 0
        any_row |= beyond
        worst = int(np.argmax(rel)) if len(rel) else 0
        out.append(
            {
                "column": c,
                "rows differing": int(beyond.sum()),
                "largest relative difference": float(rel[worst]) if len(rel) else 0.0,
                "where": (
                    f"{m['method_a'].iloc[worst]} on {m['scenario_a'].iloc[worst]}"
                    if beyond.any()
                    else ""
                ),
            }
        )
    return pd.DataFrame(out), any_row.set_axis(m["run_id"])


def _keyed(runs: pd.DataFrame, where: Path) -> pd.DataFrame:
    """The rows with run_id replaced by their key (method, scenario, robot, seed)."""
    key = runs[list(KEY)].astype(str).agg("|".join, axis=1)
    if key.duplicated().any():
        raise SystemExit(f"machine_diff: {where}: --by-key needs one row per {KEY}")
    return runs.assign(run_id=key)


def report(dir_a: Path, dir_b: Path, rtol: float = VALUE_TOLERANCE, by_key: bool = False) -> str:
    a, b = load_runs(dir_a), load_runs(dir_b)
    if by_key:
        a, b = _keyed(a, dir_a), _keyed(b, dir_b)
    table, differs = differences(a, b, rtol)
    both = set(a["run_id"]) & set(b["run_id"])
    sat = table.set_index("column").loc["saturation_rate", "rows differing"]
    m = a.merge(b, on="run_id", suffixes=("_a", "_b"))
    sat_rows = m[_rel(m["saturation_rate_a"], m["saturation_rate_b"]) > rtol]
    lines = [
        f"A = {dir_a}, B = {dir_b}: {len(both)} row(s) in both, {len(a) - len(both)} only "
        f"in A, {len(b) - len(both)} only in B; relative tolerance {rtol:g}.",
        "",
        f"**{int(differs.sum())} of {len(both)} rows differ in some column; "
        f"{int(sat)} in saturation_rate.**",
        "",
        table.to_markdown(index=False, floatfmt=".3g"),
    ]
    if by_key:
        s = a.merge(b, on="run_id", suffixes=("_a", "_b"))
        renamed = s[s["settings_a"] != s["settings_b"]]
        lines += ["", f"Matched by {', '.join(KEY)}; `settings` differs in {len(renamed)} row(s)."]
    if len(sat_rows):
        lines += ["", "saturation_rate, A and B:", ""]
        lines += [
            f"- {r.method_a} on {r.scenario_a}: {r.saturation_rate_a:g} / {r.saturation_rate_b:g}"
            for r in sat_rows.itertuples()
        ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m tests.machine_diff",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("dir_a", type=Path)
    p.add_argument("dir_b", type=Path)
    p.add_argument(
        "--rtol",
        type=float,
        default=VALUE_TOLERANCE,
        help="relative tolerance (default: bench report --compare's, 1e-6)",
    )
    p.add_argument(
        "--by-key",
        action="store_true",
        help="match rows by (method, scenario, robot, seed), not run_id (a renamed setting)",
    )
    args = p.parse_args(argv)
    try:
        print(report(args.dir_a, args.dir_b, args.rtol, args.by_key))
    except BenchError as e:  # a missing or damaged folder: one line, exit 2
        print(f"machine_diff: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
