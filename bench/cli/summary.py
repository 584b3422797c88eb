"""What `bench run` prints on stdout when its runs are done: the summary table in the
report's words and units, each run that did not end ok with its message, and the counts."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from mmbench.bench.report import formatting as rf
from mmbench.bench.report.perf import perf_table
from mmbench.bench.report.tables import MESSAGE_CHARS, one_line, real_time
from mmbench.bench.store.runs_file import rows_name
from mmbench.bench.store.schema import COLUMNS

# the runs.csv columns of the summary table, each shown as the report shows it (its
# schema column's label and kind)
SUMMARY_METRICS = (
    "rms_error_m",
    "max_error_m",
    "final_error_m",
    "min_obstacle_distance_m",
    "step_time_median_us",
    "saturation_rate",
)


def outcome_text(df: pd.DataFrame, out_dir: Path, *, skipped: int = 0) -> str:
    """What `bench run` prints on stdout: the summary table, each run that did not end
    ok with its message (one line; runs.csv has it whole), and the counts."""
    parts = []
    if not df.empty:
        parts.append(summary_table(df))
        with_seed = df["seed"].nunique() > 1

        def who(r: Any) -> str:
            return f"  {r.method} on {r.scenario}" + (f" seed {r.seed}" if with_seed else "")

        bad = df[df["status"] != "ok"]
        if not bad.empty:
            parts.append(
                "runs that did not end ok (whole messages in runs.csv):\n"
                + "\n".join(
                    f"{who(r)}: {r.status}: {one_line(r.message)}" for r in bad.itertuples()
                )
            )
        missed = df[(df["status"] == "ok") & ~df["success"].astype(bool)]
        if not missed.empty:
            parts.append(
                "runs that ended ok but are not a success:\n"
                + "\n".join(f"{who(r)}: {one_line(r.success_reason)}" for r in missed.itertuples())
            )
    count = f"{len(df)} run(s) written to {out_dir / rows_name(out_dir)}"
    if skipped:
        count += f"; {skipped} skipped, their rows already there (--resume)"
    parts.append(count)
    return "\n\n".join(parts)


def summary_table(df: pd.DataFrame) -> str:
    """The runs as the report shows them: its words (yes/no, n/a), its units and decimals."""
    text = ["method", "scenario", "seed", "status"]
    text = [c for c in text if c != "seed" or df["seed"].nunique() > 1]
    t = df[text].astype(str).reset_index(drop=True)
    t["success"] = ["yes" if bool(v) else "no" for v in df["success"]]  # the report's words
    t["real-time"] = [real_time(v) for v in df["real_time"]]
    for col in SUMMARY_METRICS:
        header, cells = rf.shown(COLUMNS[col], df[col].tolist(), mark_best=False)
        t[header] = cells
    # a failed run's metrics are not measured: `n/a`, never nan
    return t.to_markdown(index=False, disable_numparse=True)


def perf_text(df: pd.DataFrame, robot: str, scenario: str, path: Path) -> str:
    """What `bench perf` prints: its table as the report shows it (`report.perf`), each
    method that failed with its message, and where perf.csv went."""
    lines = [
        f"step time of every method on robot {robot}, states of {scenario!r} replayed, interleaved",
        perf_table(df.reset_index(drop=True), mark_best=False).to_markdown(
            index=False, disable_numparse=True
        ),
    ]
    failed = df[df["status"] != "ok"]
    lines += [f"{r['method']}: {r['status']}: {r['message']}" for _, r in failed.iterrows()]
    lines.append(f"\nwritten to {path}")
    return "\n".join(lines)


__all__ = ["MESSAGE_CHARS", "SUMMARY_METRICS", "outcome_text", "perf_text", "summary_table"]
