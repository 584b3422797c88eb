"""The metrics maths: the per-step tracking error and clearance a trace records, and
traces -> the metric columns of a row.  Pure functions, no simulation, no plotting.

Each metric function takes the run's trace and scenario and returns its columns (named
as in `store.schema.RUNS`); `METRICS` lists them and `metric_columns` merges them.  A
new metric is one function here, added to `METRICS`, and its schema entry.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from mmbench.bench import tolerances
from mmbench.bench.scenario.model import Scenario
from mmbench.bench.store import traces
from mmbench.bench.store.traces import WARMUP_STEPS

TAIL_FRACTION = 0.2
# a run is real-time when this percentile of its steps' wall times is within the control
# period and no step's CPU time exceeds it (`real_time`): one step preempted by another
# process on a shared machine does not make it "no", a step that computes too long does
REAL_TIME_PERCENTILE = 99.9
Array = npt.NDArray[np.float64]

# a metric function: a run's trace and scenario -> some of its row's columns (each one
# described once, by its `store.schema.Column`; `row.build_row` refuses any other)
MetricFunction = Callable[[pd.DataFrame, Scenario], dict[str, Any]]


def tracking_error(p_ee: Array, p_ref: Array) -> Array:
    """|p_EE - p_ref| [m] along the last axis: of one step (3,) -> () or of every row of a
    trace (n, 3) -> (n,); the same sum either way (dx^2 + dy^2, then + dz^2), which the
    runner's divergence check makes in floats, so it and the trace's `error_m` agree to
    the bit."""
    return np.linalg.norm(np.asarray(p_ee) - p_ref, axis=-1)


def obstacle_distances(ee: Array, scenario: Scenario, t: Array | None = None) -> Array:
    """Per row of `ee` (n, 3) [m], min over obstacles of |p_EE - c(t)| - R_o [m], a moving
    obstacle's centre taken at the row's time t [s] (n,) (needed when one moves); all NaN
    without obstacles."""
    if not scenario.obstacles:
        return np.full(len(ee), np.nan)
    d = [np.linalg.norm(ee - _centres(o, t), axis=1) - o.radius for o in scenario.obstacles]
    return np.min(np.vstack(d), axis=0)


def _centres(o: Any, t: Array | None) -> Array:
    """An obstacle's centre [m]: (3,) standing, (n, 3) at the times t of a moving one."""
    if not o.moving:
        return np.asarray(o.center)
    if t is None:
        raise ValueError("a moving obstacle's distances need the rows' times")
    return o.positions(t)


def _steps(trace: pd.DataFrame, column: str) -> np.ndarray:
    """A trace column over the steps: row 0 (t = 0, the scenario's start) excluded."""
    return trace[column].to_numpy()[1:]


def error_metrics(trace: pd.DataFrame, scenario: Scenario | None = None) -> dict[str, float]:
    """RMS, max and final tracking error [m] over the steps (the t = 0 row excluded), and
    the max over the last 20 % of the steps (has the method rejoined the reference?)."""
    e = _steps(trace, traces.ERROR)
    if e.size == 0:
        return dict.fromkeys(
            ("rms_error_m", "max_error_m", "final_error_m", "tail_max_error_m"), np.nan
        )
    tail = e[int(np.floor((1 - TAIL_FRACTION) * e.size)) :]
    return {
        "rms_error_m": float(np.sqrt(np.mean(e**2))),
        "max_error_m": float(np.max(e)),
        "final_error_m": float(e[-1]),
        "tail_max_error_m": float(np.max(tail)),
    }


def tail_metrics(trace: pd.DataFrame, scenario: Scenario) -> dict[str, Any]:
    """The tail error where tracking is possible: the max error over the steps of the
    last 20 % whose reference point is outside every detection sphere (R_o + R_E, less
    `tolerances.DISTANCE_TOL_M`; a moving sphere where it is at each row's time) from
    the success rule's `settle_s` before the step to `settle_s` after it (counted in
    steps): a method may end its detour late, and start it early, as a method with an
    influence zone or a horizon does; and how many steps that is.  Without obstacles
    every step counts: the plain tail max.  NaN with no such step."""
    e = _steps(trace, traces.ERROR)
    n = e.size
    tail_start = int(np.floor((1 - TAIL_FRACTION) * n))
    settled = np.ones(n, dtype=bool)
    if scenario.obstacles and n:
        t = trace[traces.TIME].to_numpy()
        d = obstacle_distances(trace[list(traces.REF)].to_numpy(), scenario, t)
        clear = d >= scenario.ee_radius - tolerances.DISTANCE_TOL_M
        k = np.arange(len(t))
        far = 10 * len(t) + 10  # a row index no window reaches
        last_blocked = np.maximum.accumulate(np.where(clear, -far, k))
        next_blocked = np.minimum.accumulate(np.where(clear, far, k)[::-1])[::-1]
        settle = int(np.ceil(scenario.success.settle_s / scenario.dt - 1e-9))
        settled = ((k - last_blocked > settle) & (next_blocked - k > settle))[1:]  # as `e`
    judged = e[tail_start:][settled[tail_start:]]
    return {
        "tail_tracked_max_error_m": float(np.max(judged)) if judged.size else np.nan,
        "tail_tracked_steps": int(judged.size),
    }


def steps_metrics(trace: pd.DataFrame, scenario: Scenario) -> dict[str, float]:
    """Steps made, and the steps the scenario asks for."""
    return {"steps": int(len(trace) - 1), "steps_planned": scenario.steps}


def obstacle_metrics(trace: pd.DataFrame, scenario: Scenario) -> dict[str, float]:
    """Min over the steps of the distance to the nearest obstacle surface [m] (the start
    pose is the scenario's, not the method's); NaN without obstacles or steps."""
    d = _steps(trace, traces.OBSTACLE_DISTANCE)
    return {
        "min_obstacle_distance_m": (
            float(np.nanmin(d)) if scenario.obstacles and d.size else np.nan
        )
    }


def obstacle_active_rate(trace: pd.DataFrame, scenario: Scenario) -> dict[str, float]:
    """Fraction of the steps with the end-effector inside some obstacle's detection sphere
    R_d = R_o + R_E by more than `tolerances.DISTANCE_TOL_M` (|p_EE - c| - R_o < R_E -
    1 um: where an avoidance term acts; a method holding its margin sits on R_E to about
    0.1 um, from either side); NaN without obstacles or steps."""
    d = _steps(trace, traces.OBSTACLE_DISTANCE)
    if not scenario.obstacles or d.size == 0:
        return {"obstacle_active_rate": np.nan}
    inside = d < scenario.ee_radius - tolerances.DISTANCE_TOL_M
    return {"obstacle_active_rate": float(np.mean(inside))}


def step_time_stats(
    step_time_us: npt.ArrayLike, dt: float | None = None, warmup: int = WARMUP_STEPS
) -> dict[str, float]:
    """The one step-time statistic (a run's row and `bench perf` both take theirs from
    it): from the step times [us] of `method.step` alone, the first `warmup` steps
    excluded, their median, p95, p99, p99.9 (`REAL_TIME_PERCENTILE`), max and mean [us]
    (NaN when there were no more steps than that), how many were timed (`samples`) and,
    given the control period `dt` [s], the fraction slower than it
    (`deadline_miss_rate`)."""
    us = np.asarray(step_time_us, dtype=float)[warmup:]
    stats: dict[str, float] = dict.fromkeys(STEP_TIME_STATS, np.nan)
    if dt is not None:
        stats["deadline_miss_rate"] = np.nan
    stats["samples"] = int(us.size)
    if us.size == 0:
        return stats
    stats.update(
        step_time_median_us=float(np.median(us)),
        step_time_p95_us=float(np.percentile(us, 95)),
        step_time_p99_us=float(np.percentile(us, 99)),
        step_time_p999_us=float(np.percentile(us, REAL_TIME_PERCENTILE)),
        step_time_max_us=float(np.max(us)),
        step_time_mean_us=float(np.mean(us)),
    )
    if dt is not None:
        stats["deadline_miss_rate"] = float(np.mean(us > dt * 1e6))
    return stats


STEP_TIME_STATS = (
    "step_time_median_us",
    "step_time_p95_us",
    "step_time_p99_us",
    "step_time_p999_us",
    "step_time_max_us",
    "step_time_mean_us",
)
# the runs.csv columns of `step_time_stats` (perf.csv has its own: `perf.step_stats`)
RUN_TIMING_COLUMNS = (
    "step_time_median_us",
    "step_time_p95_us",
    "step_time_max_us",
    "deadline_miss_rate",
    "step_time_p999_us",
)


def real_time(p999_us: float, cpu_max_us: float, dt: float) -> str:
    """The real-time verdict: "yes" if the p99.9 of the step's wall time
    (`REAL_TIME_PERCENTILE`) and the largest step CPU time are both within the control
    period `dt` [s], "no" if either is not, "" if either was not measured."""
    if not (np.isfinite(p999_us) and np.isfinite(cpu_max_us)):
        return ""
    return "yes" if max(p999_us, cpu_max_us) <= dt * 1e6 else "no"


def timing_metrics(
    step_time_us: npt.ArrayLike,
    dt: float,
    warmup: int = WARMUP_STEPS,
    step_cpu_us: npt.ArrayLike | None = None,
) -> dict[str, Any]:
    """The runs.csv step-time columns of `step_time_stats` (`RUN_TIMING_COLUMNS`), the
    largest step CPU time [us] (`step_cpu_us`, warm-up excluded; NaN if not given) and
    the `real_time` verdict."""
    stats = step_time_stats(step_time_us, dt, warmup)
    out: dict[str, Any] = {c: stats[c] for c in RUN_TIMING_COLUMNS}
    cpu = np.asarray([] if step_cpu_us is None else step_cpu_us, dtype=float)[warmup:]
    out["step_cpu_max_us"] = float(np.max(cpu)) if cpu.size else np.nan
    out["real_time"] = real_time(out["step_time_p999_us"], out["step_cpu_max_us"], dt)
    return out


def step_time_metrics(trace: pd.DataFrame, scenario: Scenario) -> dict[str, Any]:
    """`timing_metrics` of the trace's step wall and CPU times."""
    cpu = _steps(trace, traces.STEP_CPU) if traces.STEP_CPU in trace.columns else None
    return timing_metrics(_steps(trace, traces.STEP_TIME), scenario.dt, step_cpu_us=cpu)


def plant_metrics(trace: pd.DataFrame, scenario: Scenario) -> dict[str, float]:
    """Fraction of the steps whose command the plant saturated, and the steps a method
    answered with its fallback (its info `fallback` nonzero)."""
    sat = _steps(trace, traces.SATURATED)
    col = traces.info_column("fallback")
    fb = _steps(trace, col).astype(float) if col in trace.columns else np.zeros(0)
    return {
        "saturation_rate": float(np.mean(sat)) if sat.size else np.nan,
        "fallback_steps": int(np.count_nonzero(np.nan_to_num(fb, nan=0.0))),
    }


METRICS: tuple[MetricFunction, ...] = (
    steps_metrics,
    error_metrics,
    tail_metrics,
    obstacle_metrics,
    step_time_metrics,
    plant_metrics,
    obstacle_active_rate,
)


def metric_columns(trace: pd.DataFrame, scenario: Scenario) -> dict[str, float]:
    """Every metric column of a run, from its trace."""
    out: dict[str, float] = {}
    for metric in METRICS:
        out.update(metric(trace, scenario))
    return out


def success_columns(row: dict, scenario: Scenario) -> dict[str, object]:
    """`success` (status ok and every criterion of `Success.criteria` met) and
    `success_reason`: "" for a success, else what failed, e.g. "clearance 76.3 mm <
    99 mm (R_E - 1 mm)".  The row's metric columns must be filled already."""
    if row["status"] != "ok":
        return {"success": False, "success_reason": f"status {row['status']}"}
    crits = scenario.success.criteria(bool(scenario.obstacles), scenario.ee_radius)
    missed = []
    for c in crits:
        value = float(row[c.column])
        if c.optional and np.isnan(value):  # nothing to judge: not applied
            continue
        if not tolerances.meets(value, c.bound, c.at_least):  # a NaN is never a pass
            missed.append(c.describe(value))
    return {"success": not missed, "success_reason": "; ".join(missed)}
