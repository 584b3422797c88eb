"""Statistics of a campaign: many seeded instances of one family, several methods.

Pure functions on numbers and DataFrames (no files, no plotting, no formatting), built on
`scipy.stats` wherever it has the statistic.  How failures count (docs/statistics.md):

- medians and quartiles (`spread`) are over the runs whose status is `ok`, and say n;
- the tail measure (`cvar`, on `charged_max_error`) charges a run whose status is not
  `ok` a max error of +inf: it stopped early, so the error it reached is a lower bound
  only, and any finite charge would be an arbitrary number that lets a method buy a
  better tail by failing.  A CVaR that is +inf says: failures are among the worst 10 %;
- performance profiles and paired comparisons (`charged`) give a run that is not a
  success (and an instance a method has no run on) +inf: it did not do the task, so its
  ratio never reaches 1 (Dolan and More, as qpbenchmark and CTBenchmarks.jl do).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy import stats

LEVEL = 0.95  # confidence level of the success-rate interval
CVAR_ALPHA = 0.90  # CVaR level: the mean of the worst 1 - alpha of the runs
STEP_P = 99.0  # percentile of the pooled step times

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Rate:
    """k successes in n runs, with a Wilson interval [low, high] at `LEVEL` (fractions)."""

    k: int
    n: int
    low: float
    high: float

    @property
    def rate(self) -> float:
        return self.k / self.n if self.n else math.nan


def success_rate(k: int, n: int, level: float = LEVEL) -> Rate:
    """The Wilson score interval of k successes in n trials (NaN bounds when n = 0)."""
    if n == 0:
        return Rate(0, 0, math.nan, math.nan)
    ci = stats.binomtest(int(k), int(n)).proportion_ci(confidence_level=level, method="wilson")
    return Rate(int(k), int(n), float(ci.low), float(ci.high))


@dataclass(frozen=True)
class Spread:
    """Median and quartiles of the n finite values given (NaN when n = 0)."""

    n: int
    median: float
    q1: float
    q3: float

    @property
    def iqr(self) -> float:
        return self.q3 - self.q1


def spread(values: npt.ArrayLike) -> Spread:
    """Median, first and third quartile (linear interpolation, numpy's default) of the
    finite values; NaN (a metric that does not apply, e.g. clearance without obstacles)
    is left out and not counted in n."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return Spread(0, math.nan, math.nan, math.nan)
    q1, med, q3 = np.percentile(v, [25.0, 50.0, 75.0])
    return Spread(int(v.size), float(med), float(q1), float(q3))


def cvar(values: npt.ArrayLike, alpha: float = CVAR_ALPHA) -> float:
    """Conditional value at risk of the upper tail: the mean of the ceil((1 - alpha) n)
    largest values (at least one), +inf if one of them is +inf; NaN values (no run) are
    left out; NaN when nothing is left.  scipy.stats has no CVaR; this is its discrete
    definition on the empirical distribution, without interpolating a fractional run."""
    v = np.asarray(values, dtype=float)
    v = v[~np.isnan(v)]
    if v.size == 0:
        return math.nan
    m = max(1, math.ceil((1.0 - alpha) * v.size - 1e-9))
    worst = np.sort(v)[::-1][:m]
    return math.inf if np.isinf(worst).any() else float(np.mean(worst))


def charged_max_error(frame: pd.DataFrame) -> Array:
    """max_error_m per row, +inf for a row whose status is not ok (see the module)."""
    ok = frame["status"].astype(str).to_numpy() == "ok"
    return np.where(ok, frame["max_error_m"].to_numpy(dtype=float), np.inf)


def charged(frame: pd.DataFrame, metric: str) -> Array:
    """`metric` per row, +inf for a row that is not a success (or has no value)."""
    v = frame[metric].to_numpy(dtype=float)
    good = frame["success"].to_numpy(dtype=bool) & np.isfinite(v)
    return np.where(good, v, np.inf)


@dataclass(frozen=True)
class Pooled:
    """Step times pooled over all the steps of several runs [us]."""

    runs: int  # runs whose step times were pooled
    skipped: int  # runs given without step times (no trace)
    steps: int
    median: float
    p99: float


def pooled_step_times(per_run: list[Array | None], p: float = STEP_P) -> Pooled:
    """Median and p-th percentile over every step of every run; None is a run without a
    trace (skipped and counted); NaN entries (the start row) are left out."""
    arrays = [np.asarray(a, dtype=float) for a in per_run if a is not None]
    v = np.concatenate(arrays) if arrays else np.empty(0)
    v = v[np.isfinite(v)]
    skipped = sum(a is None for a in per_run)
    if v.size == 0:
        return Pooled(len(arrays), skipped, 0, math.nan, math.nan)
    med, hi = np.percentile(v, [50.0, p])
    return Pooled(len(arrays), skipped, int(v.size), float(med), float(hi))


# --- performance profiles (Dolan and More 2002) ------------------------------------------


def performance_ratios(values: pd.DataFrame) -> pd.DataFrame:
    """r[p, s] = t[p, s] / min over s of t[p, s] for a table of costs (lower is better),
    one row per instance p, one column per method s.  A failure (+inf, or NaN: no run)
    has ratio +inf; so do all methods on an instance where every one failed.  A best
    cost of 0 gives ratio 1 to the methods at 0 and +inf to the others."""
    t = values.astype(float).fillna(np.inf)
    best = t.min(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = t.div(best, axis=0)
    r = r.where(np.isfinite(t), np.inf)
    zero = best == 0
    if zero.any():
        r.loc[zero] = np.where(t.loc[zero] == 0, 1.0, np.inf)
    r.loc[~np.isfinite(best)] = np.inf
    return r


def performance_profile(ratios: pd.DataFrame, taus: npt.ArrayLike) -> pd.DataFrame:
    """rho_s(tau): the fraction of the instances on which method s is within a factor
    tau of the best, one row per tau, one column per method.  A failure's ratio is +inf,
    so a method that fails on some instance never reaches 1."""
    tau = np.asarray(taus, dtype=float)
    r = ratios.to_numpy(dtype=float)
    n = max(len(ratios), 1)
    rho = (r[None, :, :] <= tau[:, None, None]).sum(axis=1) / n
    return pd.DataFrame(rho, index=pd.Index(tau, name="tau"), columns=ratios.columns)


# --- paired comparison ---------------------------------------------------------------


@dataclass(frozen=True)
class Paired:
    """A against B on the instances both were given (lower is better).

    a_wins, b_wins, ties: instances where A is lower, B is lower, equal (both failed is
    a tie).  sign_p: two-sided sign test (binomial, p = 1/2) of a_wins against b_wins;
    wilcoxon_p: two-sided Wilcoxon signed-rank test of the differences (ties dropped,
    a failure is +inf, so only its rank counts).  NaN when there is nothing to test."""

    n: int
    a_wins: int
    b_wins: int
    ties: int
    sign_p: float
    wilcoxon_p: float


def paired(a: pd.Series, b: pd.Series) -> Paired:
    """Compare A's and B's costs per instance (Series indexed by instance, +inf a
    failure); instances missing from either side are left out."""
    both = pd.concat([a.rename("a"), b.rename("b")], axis=1, join="inner").astype(float)
    x, y = both["a"].to_numpy(), both["b"].to_numpy()
    a_wins, b_wins = int(np.sum(x < y)), int(np.sum(y < x))
    ties = len(both) - a_wins - b_wins
    sign_p = math.nan
    if a_wins + b_wins:
        sign_p = float(stats.binomtest(a_wins, a_wins + b_wins, 0.5).pvalue)
    with np.errstate(invalid="ignore"):  # inf - inf: both failed, a tie (0), not NaN
        d = np.where(x == y, 0.0, x - y)
    d = d[d != 0]
    wil_p = math.nan
    if d.size:
        wil_p = float(stats.wilcoxon(d).pvalue)
    return Paired(len(both), a_wins, b_wins, ties, sign_p, wil_p)


# --- settings grids ------------------------------------------------------------------


def settings_values(settings: pd.Series) -> pd.DataFrame:
    """The settings JSON of each row as columns (one per key, values as parsed)."""
    parsed: list[Any] = [json.loads(str(s)) if str(s).strip() else {} for s in settings]
    return pd.DataFrame(parsed, index=settings.index)


def swept_keys(settings: pd.Series) -> list[str]:
    """The settings keys whose values differ between the rows (sorted); a key some rows
    lack differs."""
    values = settings_values(settings)
    return sorted(k for k in values.columns if values[k].map(str).nunique(dropna=False) > 1)
