"""The report's answer first: one headline table per question a reader brings.

- tracking: the scenarios with no obstacle and nothing that perturbs the run;
- obstacle avoidance: every scenario with obstacles (clearance against R_E, tail error);
- robustness: the scenarios with measurement noise, a plant that differs from the model
  (`[plant]`: delay, scales, slip) or moving obstacles, where there are any;
- speed: the step time of the successful runs and the deadline misses (and `bench
  perf`'s median and p99 where `perf.csv` is beside runs.csv).

A scenario is put under a question by what its recorded copy holds (`Geometry`), never
by its name.  Rows are methods, ordered by successes, then by the question's error;
the best value of each column is in bold.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from mmbench.bench.report import formatting as rf
from mmbench.bench.report.scenario_section import Geometry
from mmbench.bench.scenario.model import Scenario
from mmbench.bench.store.schema import COLUMNS


@dataclass(frozen=True)
class Traits:
    """What a scenario asks of a method, from its recorded copy."""

    obstacles: bool
    moving: bool
    noise: bool
    plant: tuple[str, ...]  # the [plant] entries that differ from the exact plant

    @property
    def perturbed(self) -> bool:
        return self.noise or self.moving or bool(self.plant)

    def words(self) -> list[str]:
        out = ["measurement noise"] if self.noise else []
        out += [f"plant {p}" for p in self.plant]
        return out + (["moving obstacles"] if self.moving else [])


def _moving(sc: Scenario) -> bool:
    for o in sc.obstacles:
        v = getattr(o, "velocity", None)
        if v is not None and np.any(np.asarray(v, dtype=float) != 0.0):
            return True
        if getattr(o, "path", None):
            return True
    return False


def _plant(sc: Scenario) -> tuple[str, ...]:
    """The `[plant]` fields that differ from their defaults (an exact plant: none)."""
    plant = getattr(sc, "plant", None)
    if plant is None:
        return ()
    try:
        default = type(plant)()
    except TypeError:
        return ("mismatch",)
    fields = getattr(plant, "__dataclass_fields__", {})
    return tuple(
        f"{k}={getattr(plant, k)}" for k in fields if getattr(plant, k) != getattr(default, k)
    )


def traits(g: Geometry) -> Traits | None:
    """The scenario's traits, None when the runs carry no copy of it."""
    sc = g.scenario
    if sc is None:
        return None
    noise = sc.noise.active if hasattr(sc.noise, "active") else False
    return Traits(bool(sc.obstacles), _moving(sc), bool(noise), _plant(sc))


@dataclass(frozen=True)
class Question:
    """One question the report answers: its table, the table's title, its heading and
    the scenarios it covers."""

    title: str
    heading: str
    scenarios: list[str]
    table: pd.DataFrame


@dataclass(frozen=True)
class Col:
    """A headline column: its header, how to get it from a label's rows, and its kind."""

    label: str
    kind: str
    get: Callable[[pd.DataFrame], float]
    better: str | None = "low"  # "low", "high" or None (no best marked)


def _of(name: str, how: str, get: Callable[[pd.DataFrame], float]) -> Col:
    """The headline column of runs.csv's `name` taken `how` over a label's runs (its
    label, kind and best end: the schema's)."""
    c = COLUMNS[name]
    return Col(f"{c.label}, {how}" if how else c.label, c.kind, get, c.better)


def _ok(rows: pd.DataFrame) -> pd.DataFrame:
    return rows[rows["status"] == "ok"]


def _median(col: str, success_only: bool = False) -> Callable[[pd.DataFrame], float]:
    def f(rows: pd.DataFrame) -> float:
        sub = rows[rows["success"].astype(bool)] if success_only else _ok(rows)
        v = sub[col].to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        return float(np.median(v)) if v.size else np.nan

    return f


def _worst(
    col: str, lowest: bool = False, success_only: bool = False
) -> Callable[[pd.DataFrame], float]:
    def f(rows: pd.DataFrame) -> float:
        sub = rows[rows["success"].astype(bool)] if success_only else _ok(rows)
        v = sub[col].to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        if not v.size:
            return np.nan
        return float(v.min() if lowest else v.max())

    return f


def _margin(rows: pd.DataFrame, ee: dict[str, float]) -> float:
    ok = _ok(rows)
    v = [
        float(d) - ee[s]
        for d, s in zip(ok["min_obstacle_distance_m"], ok["scenario"], strict=True)
        if np.isfinite(float(d)) and s in ee
    ]
    return min(v) if v else np.nan


def _counts(rows: pd.DataFrame, n: int) -> tuple[str, str, int, int]:
    """(successes "k/n", real-time "k/n", k successes, k real-time)."""
    k = int(rows["success"].astype(bool).sum())
    miss = rows["deadline_miss_rate"].to_numpy(dtype=float)
    rt = int(((rows["status"] == "ok").to_numpy() & np.isfinite(miss) & (miss == 0)).sum())
    return f"{k}/{n}", f"{rt}/{n}", k, rt


def question_table(
    runs: pd.DataFrame, labels: list[str], scenarios: list[str], cols: list[Col], order_by: int
) -> pd.DataFrame:
    """One row per label over `scenarios`: successes, runs within every deadline, then
    `cols`; ordered by successes, then by `cols[order_by]` (lower first)."""
    sub = runs[runs["scenario"].isin(scenarios)]
    n = len(scenarios)
    recs = []
    for label in labels:
        rows = sub[sub["label"] == label]
        if rows.empty:
            continue
        succ, rt, k, k_rt = _counts(rows, n)
        vals = [c.get(rows) for c in cols]
        recs.append((label, succ, rt, k, k_rt, vals))
    key = [(-r[3], r[5][order_by] if np.isfinite(r[5][order_by]) else np.inf, r[0]) for r in recs]
    recs = [r for _, r in sorted(zip(key, recs, strict=True), key=lambda kr: kr[0])]
    out = pd.DataFrame({"method": [r[0] for r in recs]})
    ks = [r[3] for r in recs]
    out["successes"] = [rf.bold(r[1]) if r[3] == max(ks) else r[1] for r in recs]
    rts = [r[4] for r in recs]
    out["real-time"] = [rf.bold(r[2]) if r[4] == max(rts) else r[2] for r in recs]
    for j, c in enumerate(cols):
        f = rf.column([r[5][j] for r in recs], c.kind)
        cells = f.cells
        if c.better is not None:
            cells = rf.best(cells, lower_is_better=c.better == "low")
        out[c.label + f.unit.suffix()] = cells
    return out


def _listing(names: list[str], tr: dict[str, Traits]) -> str:
    parts = []
    for s in names:
        w = tr[s].words()
        parts.append(f"{s} ({', '.join(w)})" if w else s)
    return ", ".join(parts)


def _pooled_p99(times: dict[str, np.ndarray]) -> Callable[[pd.DataFrame], float]:
    """The p99 of every step (warm-up excluded) of a label's successful runs with a trace."""

    def f(rows: pd.DataFrame) -> float:
        good = rows[rows["success"].astype(bool)]
        parts = [times[str(r)] for r in good["run_id"] if str(r) in times]
        v = np.concatenate(parts) if parts else np.array([])
        return float(np.percentile(v, 99.0)) if v.size else np.nan

    return f


def questions(
    runs: pd.DataFrame,
    labels: list[str],
    scenarios: list[str],
    geometry: dict[str, Geometry],
    step_times: dict[str, np.ndarray] | None = None,
) -> list[Question]:
    """The headline questions this report's scenarios can answer; `step_times`: each
    run's timed steps [µs] by run_id (from its trace), for the speed question's p99."""
    tr = {s: t for s in scenarios if (t := traits(geometry[s])) is not None}
    tracking = [s for s in scenarios if s in tr and not tr[s].obstacles and not tr[s].perturbed]
    obstacle = [s for s in scenarios if s in tr and tr[s].obstacles]
    robust = [s for s in scenarios if s in tr and tr[s].perturbed]
    out: list[Question] = []
    if tracking:
        cols = [
            _of("rms_error_m", "median", _median("rms_error_m")),
            _of("tail_max_error_m", "worst", _worst("tail_max_error_m")),
            _of("final_error_m", "worst", _worst("final_error_m")),
            _of("step_time_median_us", "", _median("step_time_median_us", True)),
        ]
        out.append(
            Question(
                f"tracking: {len(tracking)} scenario(s) without obstacles or perturbations "
                f"({', '.join(tracking)}); errors over the runs with status ok, step time over the "
                "successful ones; best in bold",
                "Tracking",
                tracking,
                question_table(runs, labels, tracking, cols, 0),
            )
        )
    if obstacle:
        out.append(_obstacle_question(runs, labels, obstacle, geometry, tr))
    if robust:
        cols = [
            _of("tail_max_error_m", "worst", _worst("tail_max_error_m")),
            _of("rms_error_m", "median", _median("rms_error_m")),
            _of("final_error_m", "worst", _worst("final_error_m")),
            _of("step_time_median_us", "", _median("step_time_median_us", True)),
        ]
        out.append(
            Question(
                f"robustness: {len(robust)} scenario(s) where the run is perturbed "
                f"({_listing(robust, tr)}); best in bold",
                "Robustness",
                robust,
                question_table(runs, labels, robust, cols, 0),
            )
        )
    if scenarios:
        out.append(_speed_question(runs, labels, list(scenarios), step_times or {}))
    return out


def _obstacle_question(
    runs: pd.DataFrame,
    labels: list[str],
    obstacle: list[str],
    geometry: dict[str, Geometry],
    tr: dict[str, Traits],
) -> Question:
    """Obstacle avoidance: clearance and its margin to R_E first, then tracking and speed."""
    ee = {s: geometry[s].scenario.ee_radius for s in obstacle}  # type: ignore[union-attr]
    radii = sorted(set(ee.values()))
    r_e = ", ".join(rf.value(r, rf.CLEARANCE) for r in radii)
    cols = [
        _of("min_obstacle_distance_m", "worst", _worst("min_obstacle_distance_m", lowest=True)),
        Col("clearance - R_E, worst", rf.CLEARANCE, lambda r: _margin(r, ee), None),
        _of("tail_max_error_m", "worst", _worst("tail_max_error_m")),
        _of("rms_error_m", "median", _median("rms_error_m")),
        _of("step_time_median_us", "", _median("step_time_median_us", True)),
    ]
    return Question(
        f"obstacle avoidance: {len(obstacle)} scenario(s) with obstacles "
        f"({_listing(obstacle, tr)}); clearance = distance of the end-effector point to the "
        f"obstacle surface, to be kept above R_E = {r_e} (a negative clearance - R_E entered "
        "the margin); best in bold",
        "Obstacle avoidance",
        obstacle,
        question_table(runs, labels, obstacle, cols, 2),
    )


def _speed_question(
    runs: pd.DataFrame, labels: list[str], scenarios: list[str], step_times: dict[str, np.ndarray]
) -> Question:
    """Speed over every scenario: medians, the pooled p99 of all steps, the worst tails."""
    cols = [
        _of("step_time_median_us", "", _median("step_time_median_us", True)),
        Col("step time p99, all steps", rf.TIME_US, _pooled_p99(step_times)),
        _of("step_time_p95_us", "worst", _worst("step_time_p95_us", success_only=True)),
        _of("step_time_max_us", "worst", _worst("step_time_max_us", success_only=True)),
        _of("deadline_miss_rate", "worst", _worst("deadline_miss_rate")),
    ]
    return Question(
        f"speed: over all {len(scenarios)} scenario(s) and the successful runs, the median "
        "of the runs' median step times, the p99 of all their steps (from the traces, warm-up "
        "excluded), the worst p95 and max; deadline misses = steps slower than the control "
        "period (worst run with status ok); best in bold",
        "Speed",
        scenarios,
        question_table(runs, labels, scenarios, cols, 0),
    )


def perf_speed(perf: pd.DataFrame) -> pd.DataFrame:
    """Per method, `bench perf`'s median and p99 on each robot (floor included), fastest first."""
    robots = list(dict.fromkeys(perf["robot"]))
    methods = list(dict.fromkeys(perf["method"]))
    out = pd.DataFrame({"method": methods})
    first = perf[perf["robot"] == robots[0]].set_index("method")["step_time_median_us"]
    out = out.assign(_key=[float(first.get(m, np.inf)) for m in methods]).sort_values("_key")
    out = out.drop(columns="_key").reset_index(drop=True)
    for r in robots:
        sub = perf[perf["robot"] == r].set_index("method")
        for col, name in (("step_time_median_us", "median"), ("step_time_p99_us", "p99")):
            vals = [
                float(sub[col].get(m, np.nan)) if m in sub.index else np.nan for m in out["method"]
            ]
            f = rf.column(vals, rf.TIME_US)
            out[f"{name} on {r}{f.unit.suffix()}"] = [
                rf.MISSING if m not in sub.index else c
                for m, c in zip(out["method"], f.cells, strict=True)
            ]
        if "p99_within_period" in sub.columns:
            out[f"p99 within period on {r}"] = [
                ("yes" if bool(sub.loc[m, "p99_within_period"]) else "no")
                if m in sub.index
                and pd.notna(sub.loc[m, "dt_s"])
                and pd.notna(sub.loc[m, "step_time_p99_us"])
                else rf.NA
                for m in out["method"]
            ]
    return out
