"""`bench report`: the comparison report of a results folder, and `--compare` of two.

    bench report [--in DIR] [--out DIR] [--figures METHOD:SCENARIO ...]
    bench report --compare DIR_A DIR_B [--out DIR]

The report is generated from `runs.csv` (plus `runs.meta.json` and the traces beside
it) alone: `report.md` (tables under one-line titles, so two reports diff),
`report.html` (the same blocks as one page that opens from disk, figures by relative
path) and the PNG figures in `figures/`.  Every file is read through its owner in
`bench.store`, and what is said and drawn of a scenario comes from the copy its rows
recorded (`scenario_section`), never from a scenario file.  The header, contents and
reading notes are built in `intro`, the headline tables (one per question) in
`headline`, the other tables in `tables` and `settings`, every
number through `formatting`, figures in `figures` and `run_figures`,
the `bench perf` section in `perf`, `--compare` in `compare`, rendering
in `doc`; this module decides what goes in, in which order, and writes the files.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from mmbench.bench.errors import ResultsError, UsageError
from mmbench.bench.report import figures as figs
from mmbench.bench.report import formatting as rf
from mmbench.bench.report import labels, tables, unsolved
from mmbench.bench.report.campaign import campaign_blocks, grid_blocks, split_campaign
from mmbench.bench.report.doc import (
    Block,
    Heading,
    Image,
    Row,
    Table,
    Text,
    to_html,
    to_markdown,
)
from mmbench.bench.report.headline import perf_speed, questions
from mmbench.bench.report.intro import header_blocks, provenance_blocks, reading_blocks
from mmbench.bench.report.origin import Origins, mark, origins
from mmbench.bench.report.perf import perf_blocks
from mmbench.bench.report.run_figures import run_figures
from mmbench.bench.report.runs import read_runs, run_trace
from mmbench.bench.report.scenario_section import Geometry, scenario_geometry, scenario_text
from mmbench.bench.report.settings import settings_table
from mmbench.bench.report.styles import method_colours
from mmbench.bench.store.folder import Part, check_out_dir
from mmbench.bench.store.meta_file import read_meta
from mmbench.bench.store.perf_file import read_perf
from mmbench.bench.store.runs_file import rows_name
from mmbench.bench.store.traces import STEP_TIME

REPORT_MD = "report.md"
REPORT_HTML = "report.html"
FIGURE_DIR = "figures"
DEFAULT_FIGURES = (("lm_net", "line"), ("lm_net", "obstacle"))
_OUR_FIGURES = (
    "compare_*.png",
    "run_*.png",
    "step_times.png",
    "profile_*.png",
    "grid_*.png",
    "distribution_*.png",
)
# what `bench report` writes into its --out folder (each replaced whole, unread)
REPORT_PARTS = (Part(REPORT_MD), Part(REPORT_HTML), Part(FIGURE_DIR, folder=True))


@dataclass(frozen=True)
class ReportFiles:
    """What `build_report` wrote, and how long it took [s]."""

    markdown: Path
    html: Path
    figures: tuple[Path, ...]
    seconds: float
    aggregate: pd.DataFrame
    origins: Origins
    warnings: tuple[str, ...] = ()  # what `bench report` says before the files it wrote


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9_]+", "-", text.lower()).strip("-")


def parse_figure_specs(specs: list[str] | None, runs: pd.DataFrame) -> list[pd.Series]:
    """METHOD:SCENARIO -> the run rows to draw the paper's figure set for.

    METHOD is a method name or a label of `run_labels`; explicit specs must exist, the
    default (lm_net on line and obstacle) is drawn for whichever of those runs exist."""
    chosen: list[pd.Series] = []
    if specs is None:
        pairs, explicit = list(DEFAULT_FIGURES), False
    else:
        pairs, explicit = [], True
        for spec in specs:
            m, sep, s = spec.rpartition(":")
            if not sep or not m or not s:
                raise UsageError(f"--figures {spec!r}: expected METHOD:SCENARIO")
            pairs.append((m, s))
    for m, s in pairs:
        hit = runs[((runs["label"] == m) | (runs["method"] == m)) & (runs["scenario"] == s)]
        if hit.empty:
            if explicit:
                raise UsageError(
                    f"--figures {m}:{s}: no such run in runs.csv (methods: "
                    f"{', '.join(sorted(runs['label'].unique()))}; scenarios: "
                    f"{', '.join(sorted(runs['scenario'].unique()))})"
                )
            continue
        chosen.append(hit.sort_values("label").iloc[0])
    return chosen


# --- the report -------------------------------------------------------------------------


@dataclass
class _Inputs:
    """What every section of a report reads (built once in `build_report`)."""

    in_dir: Path
    out_dir: Path
    runs: pd.DataFrame  # runs.csv with a `label` column
    labels: list[str]
    scenarios: list[str]
    traces: dict[str, figs.RunTrace]  # by run_id
    geometry: dict[str, Geometry]  # by scenario
    colours: dict[str, tuple[float, ...]]
    origins: Origins
    written: list[Path]
    campaign: pd.DataFrame | None = None  # rows of scenarios run over several seeds

    @property
    def fig_dir(self) -> Path:
        return self.out_dir / FIGURE_DIR

    def image(self, path: Path, caption: str) -> Image:
        self.written.append(path)
        return Image(path.relative_to(self.out_dir).as_posix(), caption)

    def label_runs(self, rows: pd.DataFrame) -> dict[str, list[str]]:
        """label -> the run_ids of `rows` it stands for."""
        return {str(k): [str(r) for r in g] for k, g in rows.groupby("label")["run_id"]}


def _headline_blocks(x: _Inputs) -> list[Block]:
    """The answer first: a table per question (headline)."""
    times = {
        rid: figs.steps_times(r.trace)
        for rid, r in x.traces.items()
        if r.trace is not None and STEP_TIME in r.trace.columns
    }
    qs = questions(x.runs, x.labels, x.scenarios, x.geometry, times)
    if not qs:
        return []
    blocks: list[Block] = [
        Heading("Headline results"),
        Text(
            "One table per question, a row per method, ordered by successes, then by the "
            "question's error; the best value of each column is in bold. `real-time`: "
            "how many runs (status ok) were real-time, their step time's p99.9 and their "
            "largest step CPU time both within the control period. The per-scenario tables "
            "are under Scenarios."
        ),
    ]
    for q in qs:
        table = q.table.copy()
        marked = mark(table, x.label_runs(x.runs[x.runs["scenario"].isin(q.scenarios)]), x.origins)
        blocks += [Heading(q.heading, 3), Table(q.title, table)]
        if marked:
            blocks.append(Text(x.origins.note(pooled=True)))
        if q.heading == "Speed":
            read = read_perf(x.in_dir)
            if read is not None and not read.frame.empty:
                blocks.append(
                    Table(
                        "speed measured alone by `bench perf` (every method in one "
                        "process on the same states): median and p99 step time per "
                        "robot, fastest first; details under Step time, interleaved",
                        perf_speed(read.frame),
                    )
                )
    return blocks


def _summary_blocks(x: _Inputs, problems: list[str]) -> tuple[list[Block], pd.DataFrame]:
    agg = tables.aggregate_table(x.runs, x.labels, x.scenarios)
    title = (
        f"success and step time per method over {len(x.scenarios)} scenario(s); penalised "
        "score: see below"
    )
    marked = mark(agg.table, x.label_runs(x.runs), x.origins)
    explain = Text(
        f"The penalised score is the shifted geometric mean of the median step times over "
        f"every scenario (shift {tables.SGM_SHIFT_US:g} µs), a run that is not a success "
        f"(failed, missed a threshold, or missing) charged {tables.FAILURE_PENALTY_FACTOR:g} x "
        f"the largest median observed = {rf.value(agg.penalty_us, rf.TIME_US)}: it ranks speed "
        "and reliability together, as qpbenchmark does, so a method fast where it runs but "
        "failing elsewhere scores badly. For speed alone read the median over successful runs."
    )
    blocks: list[Block] = [Heading("Summary"), Table(title, agg.table), explain]
    if marked:
        blocks.append(Text(x.origins.note(pooled=True)))
    all_runs = list(x.traces.values())
    if any(r.trace is not None for r in all_runs):
        p = figs.step_time_figure(all_runs, x.colours, x.fig_dir / "step_times.png")
        caption = "step-time distribution per method, all scenarios pooled (log scale)"
        if x.origins.mixed:
            caption += ", one box per method and origin"
        blocks.append(x.image(p, caption))
    if problems:
        blocks.append(Text("Not drawn, no usable trace: " + "; ".join(sorted(problems)) + "."))
    fail = tables.failures_table(x.runs)
    if not fail.empty:
        blocks += [
            Heading("Failures"),
            Table("runs whose status is not ok, with the runner's message", fail),
        ]
    return blocks, agg.table


def _scenario_blocks(x: _Inputs) -> list[Block]:
    blocks: list[Block] = [Heading("Scenarios")]
    for sc in x.scenarios:
        rows = x.runs[x.runs["scenario"] == sc]
        g = x.geometry[sc].scenario
        obstacles = g is None or bool(g.obstacles)
        title = f"scenario {sc}: one row per method, by success then RMS error; best in bold"
        table = tables.scenario_table(x.runs, sc, x.labels, obstacles)
        marked = mark(table, x.label_runs(rows), x.origins)
        blocks += [
            Heading(sc, 3),
            Text(scenario_text(sc, x.geometry[sc], rows)),
            Table(title, table),
        ]
        if marked:
            blocks.append(Text(x.origins.note()))
        sc_runs = [x.traces[str(rid)] for rid in rows.sort_values("label")["run_id"]]
        if any(r.trace is not None for r in sc_runs):
            made = figs.comparison_figures(
                sc, sc_runs, x.geometry[sc].scenario, x.colours, x.fig_dir / f"compare_{_slug(sc)}"
            )
            tag = " ([origin N]: see above)" if marked else ""
            blocks.append(Row(tuple(x.image(p, cap + tag) for p, cap in made)))
    return blocks


def _run_blocks(x: _Inputs, chosen: list[pd.Series], explicit: bool) -> list[Block]:
    if not chosen:
        if explicit:
            return []
        return [
            Text(
                "No lm_net runs on line or obstacle: single-run figures skipped "
                "(choose runs with `--figures METHOD:SCENARIO`)."
            )
        ]
    blocks: list[Block] = [Heading("Figures of single runs (the paper's figure set)")]
    for row in chosen:
        r = x.traces[str(row["run_id"])]
        blocks.append(Heading(f"{r.label} on {r.scenario}", 3))
        made = run_figures(
            r,
            x.geometry[r.scenario].scenario,
            x.colours,
            x.fig_dir,
            f"run_{_slug(r.label)}_{_slug(r.scenario)}",
        )
        if not made:
            blocks.append(Text("No trace for this run: nothing to draw."))
        if made:
            blocks.append(Row(tuple(x.image(p, caption) for p, caption in made)))
    return blocks


def build_report(
    in_dir: Path, out_dir: Path | None = None, figure_specs: list[str] | None = None
) -> ReportFiles:
    """Write report.md, report.html and figures/*.png for the runs in `in_dir` (into
    `out_dir`, default `in_dir`)."""
    t0 = time.perf_counter()
    in_dir = Path(in_dir)
    out_dir = Path(out_dir) if out_dir is not None else in_dir
    read = read_runs(in_dir)  # every file read is checked: a damaged one is refused
    raw = read.frame
    if raw.empty:
        raise ResultsError(f"{in_dir / rows_name(in_dir)}: no runs")
    meta = read_meta(in_dir)
    read_perf(in_dir)
    single, campaign = split_campaign(raw)  # several seeds: the Campaigns section
    runs = labels.with_labels(single)
    chosen = parse_figure_specs(figure_specs, runs)  # a bad spec fails before any drawing
    check_out_dir(out_dir, REPORT_PARTS)  # before anything is drawn
    origin = origins(raw)

    traces: dict[str, figs.RunTrace] = {}
    problems: list[str] = []
    for _, row in runs.iterrows():
        rid = str(row["run_id"])
        # a run of another origin is its own line and box in the figures, and says so
        shown = row.copy()
        shown["label"] = f"{row['label']}{origin.tag([rid])}"
        traces[rid], problem = run_trace(in_dir, shown)
        if problem:
            problems.append(f"{row['label']} on {row['scenario']} ({problem})")
    scenarios = sorted(runs["scenario"].unique())
    x = _Inputs(
        in_dir=in_dir,
        out_dir=out_dir,
        runs=runs,
        labels=sorted(runs["label"].unique()),
        scenarios=scenarios,
        traces=traces,
        geometry={sc: scenario_geometry(runs[runs["scenario"] == sc]) for sc in scenarios},
        colours=method_colours(sorted(runs["method"].unique())),
        origins=origin,
        written=[],
        campaign=campaign,
    )
    x.fig_dir.mkdir(parents=True, exist_ok=True)
    for pattern in _OUR_FIGURES:  # figures of an earlier report must not linger
        for old in x.fig_dir.glob(pattern):
            old.unlink()

    summary, aggregate = _summary_blocks(x, problems) if len(runs) else ([], pd.DataFrame())
    camp, overview = campaign_blocks(campaign, in_dir, origin, x.fig_dir, x.image)
    blocks = header_blocks(raw, meta, origin) + read.note(in_dir)
    blocks += _headline_blocks(x) if len(runs) else []
    blocks += reading_blocks(x) + camp + summary + (_scenario_blocks(x) if len(runs) else [])
    blocks += perf_blocks(in_dir)
    blocks += _run_blocks(x, chosen, explicit=figure_specs is not None or not len(runs))
    blocks += grid_blocks(raw, x.fig_dir, x.image)
    if len(runs):
        st = settings_table(runs)
        blocks += [
            Heading("Settings"),
            Table(
                "settings of each method's runs, and where it ran (the full JSON under each)",
                st.frame,
                st.json,
            ),
        ]
    blocks += provenance_blocks(raw, meta, in_dir)
    blocks += _not_run_blocks(raw)

    md, page = out_dir / REPORT_MD, out_dir / REPORT_HTML
    md.write_text(to_markdown(blocks))
    page.write_text(to_html(blocks, f"mmbench report: {in_dir}"))
    aggregate = aggregate if len(runs) else overview
    said = tuple(
        w for name, g in campaign.groupby("scenario") if (w := unsolved.warning(str(name), g))
    )
    return ReportFiles(
        md, page, tuple(x.written), time.perf_counter() - t0, aggregate, origin, said
    )


def _not_run_blocks(runs: pd.DataFrame) -> list[Block]:
    from mmbench.methods.registry import METHODS

    absent = sorted(set(METHODS) - set(runs["method"]))
    if not absent:
        return []
    return [Text("Registered methods with no run in runs.csv: " + ", ".join(absent) + ".")]
