"""The campaign section's figures: Dolan-More performance profiles of a family, and each
metric against a swept setting (a `--grid`).  Matplotlib Figure objects on Agg, as in
`figures`; the numbers come from `report.stats`."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from mmbench.bench.report import formatting as rf
from mmbench.bench.report import stats
from mmbench.bench.report.figures import save
from mmbench.bench.store.schema import COLUMNS


def _axis(name: str) -> tuple[str, str, float]:
    """(runs.csv column, axis label, scale) of a figure's panel: the schema's label, in the
    unit its kind is shown in (lengths in mm, whatever their size, so panels compare)."""
    col = COLUMNS[name]
    unit = rf.MM if col.kind == rf.LENGTH else rf.unit_for(col.kind, [])
    return name, col.label + unit.suffix(), unit.scale


# the grid figure's panels after the success rate
GRID_METRICS = tuple(
    _axis(c)
    for c in (
        "rms_error_m",
        "max_error_m",
        "tail_max_error_m",
        "min_obstacle_distance_m",
        "step_time_median_us",
    )
)


def _taus(ratios: pd.DataFrame) -> np.ndarray:
    finite = ratios.to_numpy(dtype=float)
    finite = finite[np.isfinite(finite)]
    top = max(2.0, float(finite.max()) * 1.1) if finite.size else 2.0
    return np.unique(np.concatenate([[1.0, top], finite]))


def _profile_panel(ax: Axes, costs: pd.DataFrame, what: str, colours: dict) -> None:
    ratios = stats.performance_ratios(costs)
    taus = _taus(ratios)
    rho = stats.performance_profile(ratios, taus)
    for i, col in enumerate(rho.columns):
        ax.step(
            taus,
            rho[col],
            where="post",
            lw=2.4 - 0.2 * min(i, 8),
            label=str(col),
            color=colours.get(col),
            ls=("-", "--", "-.", ":")[i % 4],
        )
    ax.set_xscale("log", base=2)
    ax.set_xlim(1.0, taus[-1])
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel(r"$\tau$: within this factor of the best method on the seed (log$_2$ scale)")
    ax.set_ylabel("fraction of seeds")
    ax.set_title(f"{what} ({len(costs)} seeds)", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)


def profile_figure(
    family: str,
    errors: pd.DataFrame,
    times: pd.DataFrame,
    error_name: str,
    colours: dict[str, tuple[float, ...]],
    path: Path,
) -> Path:
    """Two profiles side by side: `errors` (tracking error [m]) and `times` (median step
    time per run [us]), each one row per seed, one column per method, +inf a failure;
    `colours`: by column."""
    fig = Figure(figsize=(12, 4.6))
    left, right = fig.subplots(1, 2)
    _profile_panel(left, errors, f"{error_name} [mm], as a ratio to the best", colours)
    _profile_panel(right, times, "median step time per run [µs], as a ratio to the best", colours)
    right.legend(fontsize=8, loc="lower right")
    fig.suptitle(
        f"{family}: performance profiles of the methods (Dolan-Moré; a run that is "
        "not a success never reaches 1)"
    )
    fig.tight_layout()
    return save(fig, path)


def _positions(values: pd.Series) -> list[object]:
    """The swept values in order: numerically where they all are numbers."""
    uniq = list(dict.fromkeys(values.tolist()))
    try:
        return sorted(uniq, key=float)
    except (TypeError, ValueError):
        return sorted(uniq, key=str)


def grid_figure(scenario: str, method: str, key: str, rows: pd.DataFrame, path: Path) -> Path:
    """Success rate and each metric of GRID_METRICS against the setting `key`; one line
    per combination of the other settings swept."""
    values = stats.settings_values(rows["settings"])
    others = [k for k in stats.swept_keys(rows["settings"]) if k != key]
    series = values[others].astype(str).agg(", ".join, axis=1) if others else None
    xs = _positions(values[key])
    metrics = [m for m in GRID_METRICS if np.isfinite(rows[m[0]].to_numpy(dtype=float)).any()]
    fig = Figure(figsize=(3.4 * (len(metrics) + 1), 3.8))
    axes = np.atleast_1d(fig.subplots(1, len(metrics) + 1))
    groups = [("", rows.index)] if series is None else list(rows.groupby(series).groups.items())
    for name, idx in groups:
        sub, v = rows.loc[idx], values.loc[idx, key]
        lab = ", ".join(f"{k}={p}" for k, p in zip(others, str(name).split(", "), strict=False))
        _grid_lines(axes, sub, v, xs, metrics, lab or method)
    for ax in axes:
        ax.set_xticks(range(len(xs)), [str(x) for x in xs])
        ax.set_xlabel(key)
        ax.grid(True, alpha=0.3)
    if series is not None:
        axes[0].legend(fontsize=7)
    fig.suptitle(
        f"{scenario}: {method}, each metric against {key} "
        f"({rows['seed'].nunique()} seed(s) per value)"
    )
    fig.tight_layout()
    return save(fig, path)


def _grid_lines(
    axes: np.ndarray,
    rows: pd.DataFrame,
    key_values: pd.Series,
    xs: list[object],
    metrics: Sequence[tuple[str, str, float]],
    label: str,
) -> None:
    pos: list[int] = []
    rate: list[float] = []
    lo: list[float] = []
    hi: list[float] = []
    for i, x in enumerate(xs):
        g = rows[(key_values == x).to_numpy()]
        if g.empty:
            continue
        r = stats.success_rate(int(g["success"].sum()), len(g))
        pos.append(i)
        rate.append(100 * r.rate)
        lo.append(100 * r.low)
        hi.append(100 * r.high)
    axes[0].errorbar(
        pos,
        rate,
        yerr=[np.subtract(rate, lo), np.subtract(hi, rate)],
        marker="o",
        capsize=3,
        label=label,
    )
    axes[0].set_ylabel("success [%] (95 % Wilson CI)")
    axes[0].set_ylim(-3, 103)
    for ax, (col, name, scale) in zip(axes[1:], metrics, strict=True):
        med: list[float] = []
        q1: list[float] = []
        q3: list[float] = []
        at: list[int] = []
        for i, x in enumerate(xs):
            g = rows[(key_values == x).to_numpy() & (rows["status"] == "ok").to_numpy()]
            s = stats.spread(g[col].to_numpy(dtype=float) * scale)
            if s.n:
                at.append(i)
                med.append(s.median)
                q1.append(s.q1)
                q3.append(s.q3)
        ax.errorbar(
            at,
            med,
            yerr=[np.subtract(med, q1), np.subtract(q3, med)],
            marker="o",
            capsize=3,
            label=label,
        )
        ax.set_ylabel(name + ", median (q1-q3)")


# the distribution figure's panels (a run's step time: its median)
DISTRIBUTION_METRICS = tuple(
    _axis(c)
    for c in ("rms_error_m", "tail_max_error_m", "min_obstacle_distance_m", "step_time_median_us")
)


def distribution_figure(
    family: str,
    rows: pd.DataFrame,
    order: list[str],
    colours: dict[str, tuple[float, ...]],
    path: Path,
) -> Path:
    """Box plots across the seeds, one box per method (best first, `order`), of each
    metric of DISTRIBUTION_METRICS that applies: over the runs with status ok, with the
    count n of each box under it (log scale where the values span more than 100x)."""
    ok = rows[rows["status"] == "ok"]
    metrics = [m for m in DISTRIBUTION_METRICS if np.isfinite(ok[m[0]].to_numpy(dtype=float)).any()]
    fig = Figure(figsize=(4.2 * max(1, len(metrics)), 4.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, max(1, len(metrics))))
    for ax, (col, name, scale) in zip(axes, metrics, strict=False):
        data, pos, ticks = [], [], []
        for i, label in enumerate(order, start=1):
            v = ok[ok["label"] == label][col].to_numpy(dtype=float) * scale
            v = v[np.isfinite(v)]
            ticks.append(f"{label} (n={v.size})")
            if v.size:
                data.append(v)
                pos.append(i)
        if data:
            bp = ax.boxplot(
                data, positions=pos, whis=(5, 95), showfliers=False, patch_artist=True, widths=0.6
            )
            for patch, i in zip(bp["boxes"], pos, strict=True):
                method = str(rows[rows["label"] == order[i - 1]]["method"].iloc[0])
                patch.set_facecolor(colours.get(method, (0.5, 0.5, 0.5, 1.0)))
                patch.set_alpha(0.75)
            for line in bp["medians"]:
                line.set_color("k")
            allv = np.concatenate(data)
            pos_v = allv[allv > 0]
            if pos_v.size == allv.size and pos_v.size and pos_v.max() > 100 * pos_v.min():
                ax.set_yscale("log")
        ax.set_xticks(range(1, len(order) + 1), ticks, rotation=30, ha="right", fontsize=7)
        ax.set_xlim(0.4, len(order) + 0.6)
        ax.set_ylabel(name)
        ax.set_title(name.split(" [")[0], fontsize=10)
        ax.grid(True, axis="y", which="both", alpha=0.3)
    fig.suptitle(
        f"{family}: distribution across seeds, runs with status ok (box 25-75 %, "
        "whiskers 5-95 %, line: median; n = runs)",
        fontsize=11,
    )
    return save(fig, path)
