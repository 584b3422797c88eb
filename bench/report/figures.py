"""The report's PNG figures (matplotlib, Agg, no pyplot state).

Comparison figures (per scenario, every method overlaid: tracking error over time, X-Y
paths with the obstacles, step-time distribution; and the step-time distribution over
all scenarios), and the panels the paper's figure set for one run shares with them (in
`run_figures`).

A method keeps one colour in every figure: the colour is fixed by the method's place in
the sorted registry, not by which methods a report happens to contain.  The colours are
Paul Tol's "muted" scheme, nine colours told apart by colour-blind readers; a tenth
method and on repeats them with another line style.  Methods whose curves are identical
(within `IDENTICAL_TOL_M`) get distinct line styles and a note saying so; noisy traces
are drawn as a rolling median with a 10-90 % band; box plots of step times always leave
out the warm-up steps and show their sample counts.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # before anything imports pyplot; we use Figure objects directly

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from mmbench.bench.report.figure_xy import xy_panel  # noqa: E402
from mmbench.bench.report.styles import (  # noqa: E402
    IDENTICAL_REL,
    IDENTICAL_TOL_M,
    RunTrace,
    Style,
    _legend_name,
    distinguish,
    identical_groups,
    save,
    styles,
)
from mmbench.bench.scenario.model import Scenario  # noqa: E402
from mmbench.bench.store import traces  # noqa: E402
from mmbench.bench.store.traces import WARMUP_STEPS  # noqa: E402

NOISY_WINDOW_S = 0.5  # rolling window of the median and band of a noisy error trace [s]


def steps_times(trace: pd.DataFrame) -> np.ndarray:
    """The timed steps after the warm-up: none of a run that ended within its warm-up."""
    t = trace[traces.STEP_TIME].to_numpy(dtype=float)[1:]  # row 0 is t = 0, no command
    t = t[WARMUP_STEPS:]
    return t[np.isfinite(t) & (t > 0)]


def _rolling(e: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    s = pd.Series(e)
    roll = s.rolling(n, center=True, min_periods=1)
    return (roll.median().to_numpy(), roll.quantile(0.1).to_numpy(), roll.quantile(0.9).to_numpy())


# --- comparison figures ------------------------------------------------------------


def _error_panel(
    ax: Axes,
    runs: list[RunTrace],
    st: dict[str, Style],
    noisy: bool = False,
    identical: list[list[str]] | None = None,
) -> None:
    """Error over time (log); a noisy scenario's traces as a rolling median with a
    10-90 % band; what is not drawn and which curves coincide said in the legend."""
    ended = False
    for r in runs:
        if r.trace is None or len(r.trace) < 2:
            continue
        t = r.trace[traces.TIME].to_numpy()[1:]
        e = r.trace[traces.ERROR].to_numpy()[1:] * 1e3
        s = st[r.label]
        if noisy:
            n = max(3, int(round(NOISY_WINDOW_S / r.dt)))
            med, lo, hi = _rolling(e, n)
            lo = np.where(lo > 0, lo, np.nan)
            ax.fill_between(t, lo, hi, color=s.colour, alpha=0.15, lw=0)
            e = med
        e = np.where(e > 0, e, np.nan)  # log axis: an exact zero has no place on it
        ax.plot(t, e, color=s.colour, ls=s.linestyle, lw=s.width, label=_legend_name(r))
        if r.status != "ok":
            ax.plot(t[-1:], e[-1:], "x", color=s.colour, ms=9, mew=2)
            ended = True
    undrawn = [
        _legend_name(r) + (" (no trace)" if r.trace is None else " (no step)")
        for r in runs
        if r.trace is None or len(r.trace) < 2
    ]
    ax.set_yscale("log")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("tracking error |p_EE - p_ref| [mm]")
    title = "tracking error over time"
    if noisy:
        title += f"\n(noisy: rolling median over {NOISY_WINDOW_S:g} s, band 10-90 %)"
    if ended:
        title += " (x: run ended early)"
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    extra = []
    if undrawn:
        extra.append(Line2D([], [], ls="none", label="not drawn: " + ", ".join(undrawn)))
    for g in identical or []:
        extra.append(
            Line2D(
                [],
                [],
                ls="none",
                label="identical within "
                f"{IDENTICAL_TOL_M * 1e6:g} µm or {100 * IDENTICAL_REL:g} %: " + " = ".join(g),
            )
        )
    if ax.lines or extra:
        handles, _ = ax.get_legend_handles_labels()
        ax.legend(
            handles=handles + extra,
            fontsize=7,
            loc="upper left",
            bbox_to_anchor=(0, -0.14),
            ncol=2,
            frameon=False,
        )


def _step_time_panel(
    ax: Axes, runs: list[RunTrace], st: dict[str, Style], deadline_us: float | None, title: str
) -> None:
    labels = sorted({r.label for r in runs})
    data: dict[str, list[np.ndarray]] = {lab: [] for lab in labels}
    for r in runs:
        if r.trace is not None:
            data[r.label].append(steps_times(r.trace))
    pooled = {lab: np.concatenate(v) if v else np.array([]) for lab, v in data.items()}
    pos = [i for i, lab in enumerate(labels, start=1) if pooled[lab].size]
    counts = {lab: pooled[lab].size for lab in labels}
    if pos:
        bp = ax.boxplot(
            [pooled[labels[i - 1]] for i in pos],
            positions=pos,
            whis=(5, 95),
            showfliers=False,
            patch_artist=True,
            widths=0.6,
        )
        for patch, i in zip(bp["boxes"], pos, strict=True):
            patch.set_facecolor(st[labels[i - 1]].colour)
            patch.set_alpha(0.7)
        for line in bp["medians"]:
            line.set_color("k")
    for i, lab in enumerate(labels, start=1):
        if not pooled[lab].size:
            why = "no steps after warm-up" if data[lab] else "no trace"
            # vertical: neighbouring notes never run into each other
            ax.text(
                i,
                0.5,
                why,
                transform=ax.get_xaxis_transform(),
                ha="center",
                va="center",
                rotation=90,
                fontsize=8,
                color="0.35",
            )
    if deadline_us is not None:
        ax.axhline(
            deadline_us, color="#BB0000", ls=":", lw=1.2, label=f"deadline dt = {deadline_us:g} µs"
        )
        ax.legend(fontsize=8, loc="upper left")
    ax.set_xticks(range(1, len(labels) + 1))
    ax.set_xticklabels(
        [f"{lab} (n={counts[lab]})" for lab in labels], rotation=25, ha="right", fontsize=8
    )
    ax.set_xlim(0.4, len(labels) + 0.6)
    ax.set_yscale("log")
    ax.set_ylabel("method.step wall time [µs]")
    ax.set_title(
        title + f"\nwarm-up ({WARMUP_STEPS} steps) excluded, n = steps timed\n"
        "box 25-75 %, whiskers 5-95 %, line: median",
        fontsize=9,
    )
    ax.grid(True, axis="y", which="both", alpha=0.3)


def comparison_figures(
    scenario_name: str,
    runs: list[RunTrace],
    scenario: Scenario | None,
    colours: dict[str, tuple[float, ...]],
    stem: Path,
) -> list[tuple[Path, str]]:
    """Every method on one scenario, one PNG per panel (`stem`_error, _xy, _steps.png), so
    that a narrow page stacks them and a wide one sets them side by side: error over
    time (log), X-Y paths with the obstacles, step-time distribution (log)."""
    same = identical_groups(runs)
    st = distinguish(styles(runs, colours), same)
    noisy = scenario is not None and scenario.noise.active
    out: list[tuple[Path, str]] = []

    fig = Figure(figsize=(7.6, 6.4), layout="constrained")
    _error_panel(fig.subplots(), runs, st, noisy, same)
    fig.suptitle(f"{scenario_name}: tracking error, all methods", fontsize=12)
    out.append(
        (
            save(fig, stem.with_name(stem.name + "_error.png")),
            f"{scenario_name}: tracking error over time, all methods",
        )
    )

    fig = Figure(figsize=(6.6, 6.4), layout="constrained")
    xy_panel(fig.subplots(), runs, st, scenario)
    fig.suptitle(f"{scenario_name}: X-Y paths, all methods", fontsize=12)
    out.append(
        (
            save(fig, stem.with_name(stem.name + "_xy.png")),
            f"{scenario_name}: X-Y paths of end-effector and platform, all methods",
        )
    )

    fig = Figure(figsize=(6.6, 6.4), layout="constrained")
    dts = {r.dt for r in runs}
    deadline = dts.pop() * 1e6 if len(dts) == 1 else None
    _step_time_panel(fig.subplots(), runs, st, deadline, "step time per method (log scale)")
    fig.suptitle(f"{scenario_name}: step times, all methods", fontsize=12)
    out.append(
        (
            save(fig, stem.with_name(stem.name + "_steps.png")),
            f"{scenario_name}: step-time distribution per method",
        )
    )
    return out


def step_time_figure(
    runs: list[RunTrace], colours: dict[str, tuple[float, ...]], path: Path
) -> Path:
    """Step-time distribution per method, all scenarios pooled."""
    st = styles(runs, colours)
    fig = Figure(figsize=(max(6.0, 1.1 * len(st) + 2), 4.5), layout="constrained")
    ax = fig.subplots()
    dts = {r.dt for r in runs}
    deadline = dts.pop() * 1e6 if len(dts) == 1 else None
    n_sc = len({r.scenario for r in runs})
    _step_time_panel(
        ax, runs, st, deadline, f"step time per method over {n_sc} scenario(s) (log scale)"
    )
    return save(fig, path)
