"""The report's tables, as pandas DataFrames of formatted strings.

Pure functions of `runs.csv` (and `runs.meta.json`): no files, no plotting.  Every
number printed comes from one `runs.csv` cell, shown as its schema column says
(`store.schema.Column`: label, unit, kind; rendered by `formatting`), so a reader (and a
test) can trace it back.  A cell that
has no value is never blank: a run that is not in `runs.csv` shows `missing`, a metric
that does not apply or could not be measured shows `n/a`, and a failed run keeps its
status.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from mmbench.bench.report import formatting as rf
from mmbench.bench.report.labels import settings_tag
from mmbench.bench.store.schema import COLUMNS, Column

MISSING = "missing"
NA = "n/a"

# shift of the shifted geometric mean of step times [us] and the factor of the charge
# for a failed or missing run (times the largest median step time observed)
SGM_SHIFT_US = 10.0
FAILURE_PENALTY_FACTOR = 10.0


# the metric columns of the per-scenario tables, in order (label, unit, kind and which
# end is best: the schema's)
SCENARIO_METRICS: tuple[Column, ...] = tuple(
    COLUMNS[name]
    for name in (
        "rms_error_m",
        "max_error_m",
        "tail_max_error_m",
        "final_error_m",
        "min_obstacle_distance_m",
        "saturation_rate",
        "step_time_median_us",
        "step_time_p95_us",
        "deadline_miss_rate",
    )
)


def real_time(verdict: object) -> str:
    """A row's `real_time` (`run.metrics.real_time`) as a cell: `yes`, `no`, or `n/a` (not
    measured: no step timed, or a row made before the verdict was recorded)."""
    return str(verdict) if verdict in ("yes", "no") else NA


def metric_columns(
    rows: pd.DataFrame, metrics: tuple[Column, ...], present: list[bool]
) -> dict[str, list[str]]:
    """header -> cells of each metric over `rows` (one unit and decimals per column;
    `present[i]` False: the row is a missing run)."""
    out: dict[str, list[str]] = {}
    for m in metrics:
        vals = [rows.iloc[i][m.name] if present[i] else MISSING for i in range(len(rows))]
        header, cells = rf.shown(m, vals)
        out[header] = cells
    return out


def scenario_table(
    runs: pd.DataFrame, scenario: str, labels: list[str], obstacles: bool = True
) -> pd.DataFrame:
    """One row per label: status, success, real-time and the metrics of its run on
    `scenario`, ordered by success, then RMS error; a label with no run there is a row
    of `missing`, last.  Without obstacles there is no clearance column."""
    metrics = tuple(m for m in SCENARIO_METRICS if obstacles or m.name != "min_obstacle_distance_m")
    sub = runs[runs["scenario"] == scenario]
    have = sub.drop_duplicates("label").set_index("label")
    ran = [lb for lb in labels if lb in have.index]
    ran.sort(
        key=lambda lb: (
            not bool(have.loc[lb, "success"]),
            have.loc[lb, "status"] != "ok",
            _num(have.loc[lb, "rms_error_m"]),
            lb,
        )
    )
    order = ran + [lb for lb in labels if lb not in have.index]
    present = [lb in have.index for lb in order]
    rows = (
        pd.DataFrame([have.loc[lb] if lb in have.index else have.iloc[0] for lb in order])
        if len(have)
        else pd.DataFrame()
    )
    table = pd.DataFrame({"method": order})
    table["status"] = [
        str(have.loc[lb, "status"]) if p else MISSING for lb, p in zip(order, present, strict=True)
    ]
    table["success"] = [
        ("yes" if bool(have.loc[lb, "success"]) else "no") if p else MISSING
        for lb, p in zip(order, present, strict=True)
    ]
    table["real-time"] = [
        real_time(have.loc[lb, "real_time"]) if p else MISSING
        for lb, p in zip(order, present, strict=True)
    ]
    if len(have):
        for header, cells in metric_columns(rows, metrics, present).items():
            table[header] = cells
    return table


def _num(x: object) -> float:
    try:
        v = float(x)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.inf
    return v if math.isfinite(v) else math.inf


@dataclass(frozen=True)
class Aggregate:
    """The aggregate table and the penalty [us] charged for each run that is not a success."""

    table: pd.DataFrame
    penalty_us: float


def shifted_geometric_mean(values: np.ndarray, shift: float = SGM_SHIFT_US) -> float:
    """exp(mean(log(values + shift))) - shift: a mean of ratios that one outlier or one
    tiny value does not dominate."""
    v = np.asarray(values, dtype=float)
    return float(np.exp(np.mean(np.log(v + shift))) - shift)


def aggregate_table(runs: pd.DataFrame, labels: list[str], scenarios: list[str]) -> Aggregate:
    """Per label, over `scenarios`: how many runs failed or are missing, the success
    rate (missing counts as not a success), how many runs kept every deadline, the median
    of the median step times of its successful runs, and apart from them the penalised
    score: the shifted geometric mean of the median step time with every run that is not
    a success (failed, thresholds missed or missing) charged the penalty, as qpbenchmark
    charges a solver's failures.  Rows by successes, then the median step time."""
    observed = runs["step_time_median_us"].to_numpy(dtype=float)
    observed = observed[np.isfinite(observed)]
    biggest = float(observed.max()) if observed.size else 1.0
    penalty = FAILURE_PENALTY_FACTOR * biggest
    recs = []
    for label in labels:
        sub = runs[runs["label"] == label].set_index("scenario")
        times, n_ok, n_fail, n_missing, n_success, n_rt = [], 0, 0, 0, 0, 0
        good: list[float] = []
        for sc in scenarios:
            if sc not in sub.index:
                n_missing += 1
                times.append(penalty)
                continue
            r = sub.loc[sc]
            ok, success = r["status"] == "ok", bool(r["success"])
            n_ok, n_fail, n_success = n_ok + ok, n_fail + (not ok), n_success + success
            n_rt += real_time(r["real_time"]) == "yes" and ok
            t = float(r["step_time_median_us"])
            times.append(t if success and math.isfinite(t) else penalty)
            if success and math.isfinite(t):
                good.append(t)
        sgm = shifted_geometric_mean(np.array(times))
        med = float(np.median(good)) if good else np.nan
        recs.append((label, n_success, n_ok, n_fail, n_missing, n_rt, med, sgm))
    recs.sort(key=lambda r: (-r[1], r[6] if math.isfinite(r[6]) else math.inf, r[0]))
    n = len(scenarios)
    table = pd.DataFrame({"method": [r[0] for r in recs]})
    top = max((r[1] for r in recs), default=0)
    table["successes"] = [rf.bold(f"{r[1]}/{n}") if r[1] == top else f"{r[1]}/{n}" for r in recs]
    table["success rate [%]"] = rf.column([r[1] / n if n else np.nan for r in recs], rf.RATE).cells
    table["failed"] = [str(r[3]) for r in recs]
    table["missing"] = [str(r[4]) for r in recs]
    top_rt = max((r[5] for r in recs), default=0)
    table["real-time"] = [rf.bold(f"{r[5]}/{n}") if r[5] == top_rt else f"{r[5]}/{n}" for r in recs]
    med_cells = rf.column([r[6] for r in recs], rf.TIME_US).cells
    table["step time median, successful runs [µs]"] = rf.best(med_cells)
    sgm_cells = rf.column([r[7] for r in recs], rf.TIME_US).cells
    table["penalised score [µs]"] = rf.best(sgm_cells)
    return Aggregate(table, penalty)


def failures_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Every run whose status is not ok, with the runner's message."""
    bad = runs[runs["status"] != "ok"].sort_values(["scenario", "label"])
    return pd.DataFrame(
        {
            "method": bad["label"].astype(str).to_numpy(),
            "scenario": bad["scenario"].astype(str).to_numpy(),
            "status": bad["status"].astype(str).to_numpy(),
            "steps done": [
                f"{s}/{p}" for s, p in zip(bad["steps"], bad["steps_planned"], strict=True)
            ],
            "message": [one_line(m, limit=None) for m in bad["message"]],
        }
    )


MESSAGE_CHARS = 140  # a message cut to one line: the report's failure table, bench run's summary


def one_line(text: object, limit: int | None = MESSAGE_CHARS) -> str:
    s = "" if text is None or text is pd.NA else str(text)
    s = " ".join(s.split()).replace("|", "/")  # a pipe would end the Markdown cell
    return s if limit is None or len(s) <= limit else s[: limit - 3] + "..."


# --- compare --------------------------------------------------------------------------

# the metrics of the scenario tables but the tail error, timings last (the noisy ones);
# each shown in its kind's unit for a value alone (`formatting.unit_for` of no values)
COMPARE_METRICS: tuple[Column, ...] = tuple(
    sorted(
        (m for m in SCENARIO_METRICS if m.name != "tail_max_error_m"),
        key=lambda c: c.name.startswith("step_time"),
    )
)
# A change below these is not reported.  Wall-clock times differ between any two runs on
# a shared machine (the p95 more than the median); the other metrics are deterministic and
# runs.csv keeps 9 significant digits.
VALUE_TOLERANCE = 1e-6  # relative
TIMING_TOLERANCE: dict[str, float] = {
    "step_time_median_us": 0.10,
    "step_time_p95_us": 0.25,
}  # relative
DEADLINE_MISS_TOLERANCE = 0.01  # absolute, a fraction of the steps

COMPARE_KEY = ["method", "scenario", "robot", "seed"]


@dataclass(frozen=True)
class Comparison:
    """`summary`: one row per (method, scenario, robot, seed) in either folder with what
    happened to it; `changes`: one row per metric that changed."""

    summary: pd.DataFrame
    changes: pd.DataFrame


def _differs(col: str, a: float, b: float) -> bool:
    fa, fb = math.isfinite(a), math.isfinite(b)
    if not (fa and fb):
        return fa != fb
    if col == "deadline_miss_rate":
        return abs(b - a) > DEADLINE_MISS_TOLERANCE
    tol = TIMING_TOLERANCE.get(col, VALUE_TOLERANCE)
    return abs(b - a) > tol * max(abs(a), abs(b), 1e-12)


def _change(a: float, b: float, scale: float) -> str:
    if not (math.isfinite(a) and math.isfinite(b)):
        return NA
    d = (b - a) * scale
    rel = f" ({100.0 * (b - a) / abs(a):+.3g} %)" if a != 0 else ""
    return f"{d:+.{rf.VALUE_DIGITS}g}{rel}"


def _keyed(runs: pd.DataFrame) -> pd.DataFrame:
    """Runs keyed by COMPARE_KEY; where one folder holds several settings of the same
    key, the settings join the key so that each run still finds its counterpart."""
    out = runs.copy()
    dup = out.duplicated(COMPARE_KEY, keep=False)
    out["variant"] = np.where(dup, out["settings"].astype(str).map(settings_tag), "")
    return out


def compare_runs(a: pd.DataFrame, b: pd.DataFrame) -> Comparison:
    ka, kb = _keyed(a), _keyed(b)
    key = [*COMPARE_KEY, "variant"]
    m = ka.merge(kb, on=key, how="outer", suffixes=("_a", "_b"), indicator=True)
    m = m.sort_values(["scenario", "method", "robot", "seed", "variant"]).reset_index(drop=True)
    summary_rows, change_rows = [], []
    for _, r in m.iterrows():
        name = str(r["method"]) + (f" [settings {r['variant']}]" if r["variant"] else "")
        ident = [name, str(r["scenario"]), str(r["robot"]), str(r["seed"])]
        if r["_merge"] != "both":
            side = "only in A (removed)" if r["_merge"] == "left_only" else "only in B (added)"
            st = r["status_a"] if r["_merge"] == "left_only" else r["status_b"]
            summary_rows.append([*ident, side, str(st), "whole run"])
            continue
        changed = []
        for c in COMPARE_METRICS:
            va, vb = float(r[f"{c.name}_a"]), float(r[f"{c.name}_b"])
            if _differs(c.name, va, vb):
                unit = rf.unit_for(c.kind, ())
                header = c.label + unit.suffix()
                changed.append(header)
                a_cell, b_cell = rf.significant(va, unit.scale), rf.significant(vb, unit.scale)
                change_rows.append([*ident, header, a_cell, b_cell, _change(va, vb, unit.scale)])
        status = (
            f"{r['status_a']} -> {r['status_b']}"
            if r["status_a"] != r["status_b"]
            else str(r["status_a"])
        )
        if r["status_a"] != r["status_b"] or bool(r["success_a"]) != bool(r["success_b"]):
            sa, sb = ("yes" if bool(r[f"success_{s}"]) else "no" for s in "ab")
            change_rows.append(
                [
                    *ident,
                    "status / success",
                    f"{r['status_a']} / {sa}",
                    f"{r['status_b']} / {sb}",
                    "changed",
                ]
            )
            changed.insert(0, "status / success")
        if str(r["settings_a"]) != str(r["settings_b"]):
            changed.append("settings")
            change_rows.append(
                [
                    *ident,
                    "settings",
                    one_line(r["settings_a"]),
                    one_line(r["settings_b"]),
                    "changed",
                ]
            )
        what = "changed" if changed else "unchanged"
        summary_rows.append([*ident, what, status, ", ".join(changed) or "nothing"])
    ident_cols = ["method", "scenario", "robot", "seed"]
    summary = pd.DataFrame(summary_rows, columns=[*ident_cols, "result", "status", "what changed"])
    changes = pd.DataFrame(change_rows, columns=[*ident_cols, "metric", "A", "B", "B - A"])
    return Comparison(summary, changes)
