"""The report's `bench perf` section: the table of `perf.csv` beside runs.csv, every cell
from it, headers from its schema."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from mmbench.bench.report import formatting as rf
from mmbench.bench.report.doc import Block, Heading, Table, Text
from mmbench.bench.store.perf_file import read_perf
from mmbench.bench.store.schema import FLOOR, PERF_BY_NAME, PERF_SHOWN


def perf_table(perf: pd.DataFrame, mark_best: bool = True) -> pd.DataFrame:
    """perf.csv's rows as the report and `bench perf` show them: the `PERF_SHOWN` columns
    in order, each under its schema column's header and formatted by its kind (the best
    step times in bold with `mark_best`)."""
    table = pd.DataFrame(index=range(len(perf)))
    for name in PERF_SHOWN:
        col = PERF_BY_NAME[name]
        values = perf[name].tolist()
        if name == "p99_within_period":
            cells = [
                ("yes" if v else "no") if pd.notna(dt) else rf.NA
                for v, dt in zip(values, perf["dt_s"], strict=True)
            ]
            table[col.header()] = cells
        elif col.dtype == "int64":
            table[col.header()] = [str(int(v)) if pd.notna(v) else rf.NA for v in values]
        elif col.kind:
            header, cells = rf.shown(col, values, mark_best)
            table[header] = cells
        else:
            table[col.header()] = [str(v) for v in values]
    return table


def _robot_table(perf: pd.DataFrame) -> Table:
    first = perf.iloc[0]
    period = f", control period {first['dt_s'] * 1e3:g} ms" if pd.notna(first["dt_s"]) else ""
    title = (
        f"robot {first['robot']}: step time of every method in one process, "
        f"{int(perf['samples'].max())} timed steps each on the same states of scenario "
        f"{first['scenario']}{period}, interleaved; median, worst case and ratios of medians "
        f"(from perf.csv, commit {str(first['commit'])[:12]})"
    )
    return Table(title, perf_table(perf.reset_index(drop=True)))


def _robots_side_by_side(perf: pd.DataFrame) -> Table:
    """Median and p99 per method, a column pair per robot, and the ratio between robots
    of the first two (a method's cost of more DOF)."""
    robots = list(dict.fromkeys(perf["robot"]))
    wide = perf.pivot_table(
        index="method",
        columns="robot",
        values=["step_time_median_us", "step_time_p99_us"],
        aggfunc="first",
    )
    out = pd.DataFrame(index=list(dict.fromkeys(perf["method"])))
    for r in robots:
        for col, name in (("step_time_median_us", "median"), ("step_time_p99_us", "p99")):
            vals = wide[col][r].reindex(out.index).tolist()
            out[f"{name} on {r} [µs]"] = rf.column(vals, rf.TIME_US).cells
    a, b = robots[0], robots[1]
    ratio = (wide["step_time_median_us"][b] / wide["step_time_median_us"][a]).reindex(out.index)
    out[f"median {b} / {a}"] = rf.column(ratio.tolist(), rf.RATIO).cells
    out = out.rename_axis("method").reset_index()
    return Table(f"step time per robot, each robot's own bench perf run: {', '.join(robots)}", out)


def perf_blocks(folder: Path) -> list[Block]:
    """The `bench perf` tables, one per robot (and the robots side by side), when
    `perf.csv` sits beside runs.csv (a damaged one is a `ResultsError`, as a damaged
    runs.csv is)."""
    read = read_perf(folder)
    if read is None:
        return []
    perf = read.frame
    blocks: list[Block] = [
        Heading("Step time, interleaved (`bench perf`)"),
        Text(
            f"`{FLOOR}` is Pinocchio's forward kinematics plus frame Jacobian, the least a "
            "Jacobian-based method computes; ratios are of medians in the same run. A "
            "controller is real-time only if its worst steps fit in the control period: "
            "the p99 column says whether they do."
        ),
    ]
    blocks += [_robot_table(g) for _, g in perf.groupby("robot", sort=False)]
    if perf["robot"].nunique() > 1:
        blocks.append(_robots_side_by_side(perf))
    return blocks
