"""The report's campaign section: statistics that rank methods over many seeded instances.

A family, here, is a scenario name whose rows have several seeds (a family file run with
`--seed 0-99`, or a shipped scenario run over several seeds).  Its rows are summarised
per method, not run by run: success rate with a Wilson interval, medians and quartiles
of the errors and the clearance, the CVaR of the max error, the step times pooled over
all steps, performance profiles, and paired comparisons on the same seeds
(`report.stats` computes, `profiles` draws, this module formats).  What a figure or
table says of step times is marked per origin (`origin`), as everywhere else.
A scenario with one seed is not a family: today's sections report it, unchanged.

How to read it: docs/statistics.md.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path

import numpy as np
import pandas as pd

from mmbench.bench.errors import ResultsError
from mmbench.bench.report import formatting as rf
from mmbench.bench.report import profiles as prof
from mmbench.bench.report import stats, unsolved
from mmbench.bench.report.doc import Block, Heading, Image, Table, Text
from mmbench.bench.report.labels import swept_labels
from mmbench.bench.report.origin import Origins, mark
from mmbench.bench.report.settings import key_values
from mmbench.bench.report.styles import method_colours
from mmbench.bench.store import traces
from mmbench.bench.store.schema import COLUMNS
from mmbench.bench.store.traces import WARMUP_STEPS

PAIRED_METRIC = "rms_error_m"  # the metric of the paired comparison and the error profile
PAIRED_NAME = "RMS error"
MATRIX_MAX = 10  # most methods shown in the win matrix
ImageFn = Callable[[Path, str], Image]
Colours = dict[str, tuple[float, ...]]

# the columns shown as their spread over a family's ok runs (label and kind: the schema's)
SPREAD_COLUMNS = tuple(
    COLUMNS[name]
    for name in ("rms_error_m", "max_error_m", "tail_max_error_m", "min_obstacle_distance_m")
)


def split_campaign(runs: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(single, campaign): the rows of scenarios run with one seed, and of families."""
    seeds = runs.groupby("scenario")["seed"].transform("nunique")
    return runs[seeds <= 1], runs[seeds > 1]


def campaign_labels(rows: pd.DataFrame) -> pd.Series:
    """A family's method variants: the method, plus the values that tell its settings
    apart where it has several in the family (`qp_ik [kp=5]`, `swept_labels`), plus the
    robot where it has several robots."""
    labels = rows["method"].astype(str)
    for _, g in rows.groupby("method", sort=False):
        parts = []
        if g["settings"].nunique() > 1:
            parts.append(swept_labels(g["settings"]))
        if g["robot"].nunique() > 1:
            parts.append("robot " + g["robot"].astype(str))
        if parts:
            suffix = parts[0] if len(parts) == 1 else parts[0] + ", " + parts[1]
            labels.loc[g.index] = g["method"].astype(str) + " [" + suffix + "]"
    return labels


def step_times(folder: Path, row: pd.Series) -> np.ndarray | None:
    """The run's step times [us] from its trace, warm-up and the start row left out, as
    the row's own step-time columns count them; None without a readable trace."""
    try:
        trace = traces.load_columns(folder, row, (traces.STEP_TIME,))
    except (OSError, ValueError, EOFError, pd.errors.ParserError, ResultsError):
        return None
    if trace is None or traces.STEP_TIME not in trace:
        return None
    return np.asarray(trace[traces.STEP_TIME], dtype=float)[1:][WARMUP_STEPS:]


def _ranges(spreads: list[stats.Spread], kind: str) -> tuple[str, list[str]]:
    """(unit suffix, "median [q1, q3]" cells) of a column of spreads, one unit and one
    number of decimals for the column."""
    f = rf.column(
        [v for s in spreads for v in ((s.median, s.q1, s.q3) if s.n else (np.nan,) * 3)], kind
    )
    cells = []
    for i, s in enumerate(spreads):
        m, lo, hi = f.cells[3 * i : 3 * i + 3]
        cells.append(f"{m} [{lo}, {hi}]" if s.n else rf.NA)
    return f.unit.suffix(), cells


def _cost(rows: pd.DataFrame) -> pd.Series:
    return pd.Series(stats.charged(rows, PAIRED_METRIC), index=rows["seed"].to_numpy())


def ranking(rows: pd.DataFrame) -> list[str]:
    """Labels best first: highest success rate, then the lowest median of the charged
    PAIRED_METRIC (a run that is not a success is +inf), then by name."""
    keys = []
    for label, g in rows.groupby("label"):
        med = float(np.median(stats.charged(g, PAIRED_METRIC)))
        keys.append((-float(g["success"].mean()), med, str(label)))
    return [k[2] for k in sorted(keys)]


@dataclass(frozen=True)
class FamilyStats:
    """A family's table (formatted, best first) and what its other blocks need."""

    name: str
    rows: pd.DataFrame  # with `label`
    order: list[str]
    table: pd.DataFrame


def family_stats(name: str, rows: pd.DataFrame, times: dict[str, np.ndarray | None]) -> FamilyStats:
    """The per-method table of one family; `times`: step times by run_id."""
    order = ranking(rows)
    recs = []
    for label in order:
        g = rows[rows["label"] == label]
        ok = g[g["status"] == "ok"]
        rate = stats.success_rate(int(g["success"].sum()), len(g))
        pooled = stats.pooled_step_times([times.get(str(r)) for r in g["run_id"]])
        spreads = [stats.spread(ok[c.name]) for c in SPREAD_COLUMNS]
        recs.append(
            (label, len(g), rate, len(ok), spreads, stats.cvar(stats.charged_max_error(g)), pooled)
        )
    table = pd.DataFrame(
        {
            "rank": [str(i) for i in range(1, len(recs) + 1)],
            "method": [r[0] for r in recs],
            "runs": [str(r[1]) for r in recs],
        }
    )
    ci = rf.column([v for r in recs for v in (r[2].rate, r[2].low, r[2].high)], rf.RATE).cells
    table["success [%] [95 % Wilson CI]"] = [
        f"{ci[3 * i]} [{ci[3 * i + 1]}, {ci[3 * i + 2]}]" for i in range(len(recs))
    ]
    table["ok runs"] = [str(r[3]) for r in recs]
    for j, col in enumerate(SPREAD_COLUMNS):
        suffix, cells = _ranges([r[4][j] for r in recs], col.kind)
        table[f"{col.label}{suffix} median [q1, q3], ok runs"] = cells
    tails = [r[5] for r in recs]
    cv = rf.column([t if np.isfinite(t) else np.nan for t in tails], rf.LENGTH)
    table[f"CVaR {100 * stats.CVAR_ALPHA:g} % of max error{cv.unit.suffix()}, failures +inf"] = [
        "inf" if t == np.inf else c
        for t, c in zip(tails, cv.cells, strict=True)  # inf: failures in the tail
    ]
    med = rf.column([r[6].median for r in recs], rf.TIME_US)
    table["step time median [µs]"] = rf.best(med.cells)
    p99 = rf.column([r[6].p99 for r in recs], rf.TIME_US)
    table[f"step time p{stats.STEP_P:g} [µs]"] = rf.best(p99.cells)
    table["runs timed"] = [
        f"{r[6].runs}" + (f" ({r[6].skipped} without trace)" if r[6].skipped else "") for r in recs
    ]
    return FamilyStats(name, rows, order, table)


def _p(p: float) -> str:
    """A p-value for people: three decimals, `< 0.001` below (no scientific notation)."""
    if not np.isfinite(p):
        return "n/a"
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def paired_blocks(f: FamilyStats) -> list[Block]:
    """Adjacent pairs in the ranking with their tests, then the win matrix."""
    costs = {lb: _cost(f.rows[f.rows["label"] == lb]) for lb in f.order}
    rows = []
    for a, b in zip(f.order, f.order[1:], strict=False):
        r = stats.paired(costs[a], costs[b])
        rows.append(
            [
                f"{a} vs {b}",
                str(r.n),
                str(r.a_wins),
                str(r.b_wins),
                str(r.ties),
                _p(r.sign_p),
                _p(r.wilcoxon_p),
            ]
        )
    head = [
        "A vs B (next in rank)",
        "seeds",
        "A better",
        "B better",
        "ties",
        "sign test p",
        "Wilcoxon p",
    ]
    what = (
        f"{f.name}: paired comparison of the methods next to each other in the ranking, on "
        f"the same seeds, by {PAIRED_NAME} (lower is better; a run that is not a success "
        "counts +inf; two-sided p-values)"
    )
    blocks: list[Block] = [Table(what, pd.DataFrame(rows, columns=head))]
    shown = f.order[:MATRIX_MAX]
    if len(shown) > 2:
        m = pd.DataFrame("", index=shown, columns=shown)
        for a, b in combinations(shown, 2):
            r = stats.paired(costs[a], costs[b])
            m.loc[a, b], m.loc[b, a] = f"{r.a_wins}/{r.n}", f"{r.b_wins}/{r.n}"
        for a in shown:
            m.loc[a, a] = "-"
        m = m.reset_index(names="method")
        title = (
            f"{f.name}: on how many shared seeds the row's method beats the column's by "
            f"{PAIRED_NAME} (failures +inf)"
        )
        blocks.append(Table(title, m))
    return blocks


def _family_blocks(
    f: FamilyStats, origins: Origins, fig_dir: Path, image: ImageFn, colours: Colours
) -> list[Block]:
    seeds = f.rows["seed"].nunique()
    title = (
        f"{f.name}: per method over {seeds} seeds, best first (each column in the unit of its "
        "header; median and quartiles over the ok runs; step times over all steps of all "
        "runs; fastest in bold)"
    )
    table = f.table.copy()
    table = table[[c for c in table.columns if not (table[c] == "n/a").all()]]
    run_ids = {lb: [str(r) for r in g["run_id"]] for lb, g in f.rows.groupby("label")}
    marked = mark(table, run_ids, origins)
    blocks: list[Block] = [Heading(f.name, 3), Table(title, table)]
    if marked:
        blocks.append(Text(origins.note(pooled=True)))
    blocks += _unsolved_blocks(f)
    legend = {lb: lb + origins.tag(run_ids[lb]) for lb in f.order}
    err = pd.DataFrame({legend[lb]: _cost(f.rows[f.rows["label"] == lb]) for lb in f.order})
    tim = pd.DataFrame(
        {
            legend[lb]: pd.Series(
                stats.charged(g, "step_time_median_us"), index=g["seed"].to_numpy()
            )
            for lb in f.order
            for g in [f.rows[f.rows["label"] == lb]]
        }
    )
    methods = dict(zip(f.rows["label"], f.rows["method"], strict=True))
    colour = {legend[lb]: colours.get(methods[lb], (0.5, 0.5, 0.5, 1.0)) for lb in f.order}
    path = prof.profile_figure(
        f.name, err, tim, PAIRED_NAME, colour, fig_dir / f"profile_{_slug(f.name)}.png"
    )
    blocks.append(
        image(
            path,
            f"{f.name}: performance profiles of {PAIRED_NAME} and of the median "
            "step time per run (a run that is not a success never reaches 1)",
        )
    )
    dist = prof.distribution_figure(
        f.name, f.rows, f.order, colours, fig_dir / f"distribution_{_slug(f.name)}.png"
    )
    blocks.append(
        image(dist, f"{f.name}: distribution of each metric across the seeds, per method")
    )
    return blocks + paired_blocks(f)


def _unsolved_blocks(f: FamilyStats) -> list[Block]:
    """The seeds no method solved, with each method's reason; a warning above
    `unsolved.WARN_FRACTION` of the seeds."""
    seeds, n = unsolved.unsolved_seeds(f.rows), f.rows["seed"].nunique()
    if not seeds:
        return [Text(f"Every one of the {n} seeds of {f.name} was solved by some method.")]
    title = (
        f"{f.name}: the {len(seeds)} of {n} seeds no method solved, and why each method "
        "missed (its success_reason)"
    )
    blocks: list[Block] = [Table(title, unsolved.unsolved_table(f.rows, list(f.order)))]
    said = unsolved.warning(f.name, f.rows)
    if said:
        blocks.insert(0, Text(f"**Warning: {said}.**"))
    return blocks


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c == "_" else "-" for c in text.lower())


def campaign_blocks(
    campaign: pd.DataFrame, folder: Path, origins: Origins, fig_dir: Path, image: ImageFn
) -> tuple[list[Block], pd.DataFrame]:
    """The Campaigns section (nothing when no scenario has several seeds), and an
    overview: one row per family and method with its success rate."""
    if campaign.empty:
        return [], pd.DataFrame()
    colours = method_colours(sorted(campaign["method"].unique()))
    rows = campaign.copy()
    rows["label"] = pd.concat([campaign_labels(g) for _, g in rows.groupby("scenario")])
    times = {str(r["run_id"]): step_times(folder, r) for _, r in rows.iterrows()}
    names = sorted(rows["scenario"].unique())
    fams = [family_stats(n, rows[rows["scenario"] == n], times) for n in names]
    blocks: list[Block] = [Heading("Campaigns"), Text(_intro(fams))]
    parts = []
    for f in fams:
        part = f.table.iloc[:, [1, 3]].copy()
        mark(
            part, {lb: [str(r) for r in g["run_id"]] for lb, g in f.rows.groupby("label")}, origins
        )
        parts.append(part.assign(family=f.name))
    overview = pd.concat(parts)
    overview = overview[["family", *overview.columns[:2]]]
    wide = overview.pivot_table(
        index="method", columns="family", values=overview.columns[2], aggfunc="first"
    ).fillna("missing")
    order = sorted(wide.index, key=lambda m: (-_mean_rate(wide.loc[m]), str(m)))
    wide = wide.loc[order].reset_index()
    wide.columns = ["method", *[f"{c}: success [%] [95 % CI]" for c in wide.columns[1:]]]
    blocks.append(
        Table(
            "campaign overview: success rate per method and family with its 95 % "
            "Wilson interval, methods by their mean success rate",
            wide,
        )
    )
    for f in fams:
        blocks += _family_blocks(f, origins, fig_dir, image, colours)
    tags = rows[rows.groupby("method")["settings"].transform("nunique") > 1]
    if not tags.empty:
        first = tags.drop_duplicates("label").sort_values("label")
        blocks.append(
            Table(
                "settings of the method variants in the families",
                pd.DataFrame(
                    {
                        "method": first["label"].to_numpy(),
                        "settings": [key_values(x) for x in first["settings"].astype(str)],
                    }
                ),
                tuple(first["settings"].astype(str)),
            )
        )
    return blocks, overview.reset_index(drop=True)


def _mean_rate(cells: pd.Series) -> float:
    """The mean of the rates leading each "rate [low, high]" cell (missing: 0)."""
    vals = []
    for c in cells:
        try:
            vals.append(float(str(c).split(" ")[0]))
        except ValueError:
            vals.append(0.0)
    return float(np.mean(vals)) if vals else 0.0


def _intro(fams: list[FamilyStats]) -> str:
    listed = ", ".join(f"{f.name} ({f.rows['seed'].nunique()} seeds)" for f in fams)
    return (
        f"Scenarios run over several seeds: {listed}. Each is summarised per method over its "
        "seeds, best first (highest success rate, then the lowest median RMS error with a run that "
        "is not a success counted +inf). The success rate's interval is Wilson's at 95 %; "
        "medians and quartiles are over the runs whose status is ok; the CVaR is the mean of "
        "the worst 10 % of the max errors, a run whose status is not ok counted +inf; step times "
        "are pooled over every step of every run with a trace, warm-up excluded. How to read the "
        "profiles and the paired tests: docs/statistics.md."
    )


def grid_blocks(runs: pd.DataFrame, fig_dir: Path, image: ImageFn) -> list[Block]:
    """A figure of each metric against each swept setting, for every (scenario, method,
    robot) whose rows differ in their settings; nothing when none does."""
    blocks: list[Block] = []
    for (sc, method, robot), g in runs.groupby(["scenario", "method", "robot"], sort=True):
        if g["settings"].nunique() < 2:
            continue
        for key in stats.swept_keys(g["settings"]):
            name = f"grid_{_slug(str(sc))}_{_slug(str(method))}_{_slug(key)}.png"
            path = prof.grid_figure(str(sc), str(method), key, g, fig_dir / name)
            cap = (
                f"{sc}: {method} on {robot}, each metric against the swept setting {key} "
                "(median and quartiles over the seeds' ok runs; success with its 95 % Wilson interval)"
            )
            blocks.append(image(path, cap))
    return ([Heading("Settings grids")] + blocks) if blocks else []
