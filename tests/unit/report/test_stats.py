"""bench.stats against hand-checked small cases and against scipy itself."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from mmbench.bench.report import stats

INF = math.inf


@pytest.mark.parametrize(("k", "n"), [(0, 10), (7, 10), (10, 10), (1, 1), (37, 50)])
def test_wilson_interval_is_scipys(k: int, n: int) -> None:
    ci = sps.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    r = stats.success_rate(k, n)
    assert (r.k, r.n, r.rate) == (k, n, k / n)
    assert r.low == pytest.approx(ci.low, abs=1e-12)
    assert r.high == pytest.approx(ci.high, abs=1e-12)


def test_wilson_by_hand_and_empty() -> None:
    # 7/10: p = 0.7, z = 1.959964; centre (p + z^2/2n) / (1 + z^2/n), half-width
    # z sqrt(p(1-p)/n + z^2/4n^2) / (1 + z^2/n)
    z, p, n = 1.959963985, 0.7, 10
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    r = stats.success_rate(7, 10)
    assert (r.low, r.high) == pytest.approx((centre - half, centre + half), abs=1e-8)
    assert (r.low, r.high) == pytest.approx((0.3968, 0.8922), abs=1e-4)
    empty = stats.success_rate(0, 0)
    assert empty.n == 0 and math.isnan(empty.low) and math.isnan(empty.rate)


def test_spread_median_quartiles_leave_out_nan() -> None:
    s = stats.spread([4.0, 1.0, 3.0, 2.0, np.nan])
    assert (s.n, s.median, s.q1, s.q3) == (4, 2.5, 1.75, 3.25)
    assert s.iqr == pytest.approx(sps.iqr([1, 2, 3, 4]))
    odd = stats.spread([5, 1, 9, 3, 7])
    assert (odd.median, odd.q1, odd.q3) == (5.0, 3.0, 7.0)
    none = stats.spread([np.nan])
    assert none.n == 0 and math.isnan(none.median)


def test_cvar_mean_of_worst_tenth() -> None:
    v = list(range(1, 21))  # 20 values: the worst 10 % is {19, 20}
    assert stats.cvar(v) == 19.5
    assert stats.cvar(list(range(1, 12))) == 10.5  # 11 values: ceil(1.1) = 2 worst
    assert stats.cvar(list(range(1, 11))) == 10.0  # 10 values: exactly 1
    assert stats.cvar([3.0]) == 3.0
    assert stats.cvar([1.0, 2.0, 3.0, 4.0], alpha=0.5) == 3.5
    assert stats.cvar([*range(1, 20), INF]) == INF  # a failure among the worst
    assert stats.cvar([*range(1, 40), INF, np.nan]) == INF
    assert math.isnan(stats.cvar([]))


def test_failures_are_charged() -> None:
    f = pd.DataFrame(
        {
            "status": ["ok", "diverged", "ok"],
            "success": [True, False, False],
            "max_error_m": [0.1, 0.2, 0.3],
            "rms_error_m": [0.01, 0.02, 0.03],
        }
    )
    assert list(stats.charged_max_error(f)) == [0.1, INF, 0.3]  # status decides
    assert list(stats.charged(f, "rms_error_m")) == [0.01, INF, INF]  # success decides


def test_pooled_step_times_skip_and_count_missing() -> None:
    p = stats.pooled_step_times([np.array([np.nan, 1.0, 2.0, 3.0]), None, np.arange(4.0, 101.0)])
    assert (p.runs, p.skipped, p.steps) == (2, 1, 100)
    assert p.median == 50.5
    assert p.p99 == pytest.approx(np.percentile(np.arange(1.0, 101.0), 99))
    none = stats.pooled_step_times([None])
    assert none.skipped == 1 and none.steps == 0 and math.isnan(none.median)


def test_performance_profile_by_hand() -> None:
    # seeds x methods; A fails on seed 2, B has no run on seed 3, all fail on seed 4
    t = pd.DataFrame(
        {"A": [1.0, 4.0, INF, 2.0, INF], "B": [2.0, 2.0, 3.0, np.nan, INF]}, index=range(5)
    )
    r = stats.performance_ratios(t)
    assert list(r["A"]) == [1.0, 2.0, INF, 1.0, INF]
    assert list(r["B"]) == [2.0, 1.0, 1.0, INF, INF]
    rho = stats.performance_profile(r, [1.0, 1.5, 2.0, 1e9])
    assert list(rho["A"]) == [0.4, 0.4, 0.6, 0.6]
    assert list(rho["B"]) == [0.4, 0.4, 0.6, 0.6]
    assert (rho.to_numpy() < 1).all()  # a failure never reaches 1
    ok = stats.performance_profile(stats.performance_ratios(t.iloc[:2]), [1.0, 2.0])
    assert list(ok["A"]) == [0.5, 1.0] and list(ok["B"]) == [0.5, 1.0]


def test_performance_ratio_with_zero_cost() -> None:
    r = stats.performance_ratios(pd.DataFrame({"A": [0.0], "B": [1.0]}))
    assert list(r.iloc[0]) == [1.0, INF]


def test_paired_sign_and_wilcoxon() -> None:
    # A better on seeds 0-6 and 9, B on 7 and 8 (B fails on 9), both fail on seed 10: a tie
    a = pd.Series([1.0, 2, 3, 4, 5, 6, 7, 9, 9, 1, INF, 5])
    b = pd.Series([1.5, 3, 3.5, 5, 7, 6.5, 8, 8, 8.5, INF, INF], index=range(11))
    r = stats.paired(a, b)
    assert (r.n, r.a_wins, r.b_wins, r.ties) == (11, 8, 2, 1)  # seed 11: A only, left out
    assert r.sign_p == pytest.approx(sps.binomtest(8, 10, 0.5).pvalue)
    assert r.sign_p == pytest.approx(2 * (1 + 10 + 45) / 1024)  # P(X <= 2) twice, by hand
    d = np.array([-0.5, -1, -0.5, -1, -2, -0.5, -1, 1, 0.5, -INF])
    assert r.wilcoxon_p == pytest.approx(sps.wilcoxon(d).pvalue)
    same = stats.paired(pd.Series([1.0, 2.0]), pd.Series([1.0, 2.0]))
    assert same.ties == 2 and math.isnan(same.sign_p) and math.isnan(same.wilcoxon_p)


def test_paired_all_one_side_is_significant() -> None:
    a, b = pd.Series(np.arange(1.0, 11.0)), pd.Series(np.arange(1.0, 11.0) + 0.5)
    r = stats.paired(a, b)
    assert (r.a_wins, r.b_wins) == (10, 0)
    assert r.sign_p == pytest.approx(2 / 1024)
    assert r.wilcoxon_p == pytest.approx(2 / 1024)  # exact: all ten ranks one sign


def test_swept_keys() -> None:
    s = pd.Series(
        [
            '{"kp":5.0,"solver":"osqp","w":1}',
            '{"kp":10.0,"solver":"osqp","w":1}',
            '{"kp":5.0,"solver":"daqp","w":1}',
        ]
    )
    assert stats.swept_keys(s) == ["kp", "solver"]
    assert list(stats.settings_values(s)["kp"]) == [5.0, 10.0, 5.0]
