"""The report's `bench perf` section: the table of `perf.csv` beside runs.csv, every cell
from it, headers from its schema."""

from __future__ import annotations

from pathlib import Path

from mmbench.bench import report_tables as tables
from mmbench.bench.report_doc import Block, Heading, Table, Text
from mmbench.bench.results.perf_file import read_perf
from mmbench.bench.results.schema import FLOOR, PEER, PERF_BY_NAME

# shown, in this order; the header is each column's schema label and unit
SHOWN = ("method", "status", "step_time_median_us", "step_time_p95_us", "ratio_to_floor",
         f"ratio_to_{PEER}", "samples")  # fmt: skip
_TEXT = ("method", "status")


def perf_blocks(folder: Path) -> list[Block]:
    """The `bench perf` table, when `perf.csv` sits beside runs.csv (a damaged one is a
    `ResultsError`, as a damaged runs.csv is)."""
    read = read_perf(folder)
    if read is None:
        return []
    perf = read.frame
    table = perf[list(SHOWN)].copy()
    for col in SHOWN:
        if col not in _TEXT:
            table[col] = table[col].map(tables.fmt)
    first = perf.iloc[0]
    title = (
        f"median and p95 step time of every method in one process, {int(perf['samples'].max())} timed "
        f"steps each on the same states of scenario {first['scenario']} on robot "
        f"{first['robot']}, interleaved (from perf.csv, commit {str(first['commit'])[:12]})"
    )
    headers = {c: PERF_BY_NAME[c].header() for c in SHOWN}
    return [
        Heading("Step time, interleaved (`bench perf`)"),
        Text(
            f"`{FLOOR}` is Pinocchio's forward kinematics plus frame Jacobian, the least a "
            "Jacobian-based method computes; ratios are of medians in the same run."
        ),
        Table(title, table.rename(columns=headers)),
    ]
