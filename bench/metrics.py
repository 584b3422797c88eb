"""Traces -> one row of metrics.  Pure functions, no simulation, no plotting."""

from __future__ import annotations

import numpy as np
import pandas as pd

from mmbench.bench.scenario import Scenario

TAIL_FRACTION = 0.2


def error_metrics(trace: pd.DataFrame) -> dict[str, float]:
    """RMS, max and final tracking error [m] over the steps (the t = 0 row excluded), and
    the max over the last 20 % of the steps (has the method rejoined the reference?)."""
    e = trace["error_m"].to_numpy()[1:]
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


def obstacle_distances(trace: pd.DataFrame, scenario: Scenario) -> np.ndarray:
    """Per row, min over obstacles of |p_EE - c| - R_o [m]; all NaN if no obstacles."""
    if not scenario.obstacles:
        return np.full(len(trace), np.nan)
    p = trace[["ee_x", "ee_y", "ee_z"]].to_numpy()
    d = [np.linalg.norm(p - np.asarray(o.center), axis=1) - o.radius for o in scenario.obstacles]
    return np.min(np.vstack(d), axis=0)


WARMUP_STEPS = 5  # the first steps' times (caches, lazy set-up) are not the steady state


def timing_metrics(
    step_time_ns: np.ndarray, dt: float, warmup: int = WARMUP_STEPS
) -> dict[str, float]:
    """Step-time statistics [us] of `method.step` alone, the first `warmup` steps excluded
    (NaN when the run had no more steps than that)."""
    t = step_time_ns[warmup:]
    if t.size == 0:
        return {
            "step_time_median_us": np.nan,
            "step_time_p95_us": np.nan,
            "step_time_max_us": np.nan,
            "deadline_miss_rate": np.nan,
        }
    us = t / 1e3
    return {
        "step_time_median_us": float(np.median(us)),
        "step_time_p95_us": float(np.percentile(us, 95)),
        "step_time_max_us": float(np.max(us)),
        "deadline_miss_rate": float(np.mean(us > dt * 1e6)),
    }


def is_success(row: dict, scenario: Scenario) -> bool:
    s = scenario.success
    if row["status"] != "ok":
        return False
    ok = row["rms_error_m"] <= s.rms_error_m and row["final_error_m"] <= s.final_error_m
    if scenario.obstacles:
        ok = ok and row["min_obstacle_distance_m"] >= s.min_obstacle_distance_m
    return bool(ok)
