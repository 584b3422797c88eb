"""`bench report` on a small results folder written here: two short scenarios run by
pinv_nullspace through the runner, plus synthetic failed rows, a run of a method that is
missing on one scenario and a run whose scenario file is gone."""

from __future__ import annotations

import math
import re
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mmbench.bench.cli.main import main as cli_main
from mmbench.bench.errors import ResultsError
from mmbench.bench.report import build as report
from mmbench.bench.report import compare as report_compare
from mmbench.bench.report import figures as figs
from mmbench.bench.report import formatting as report_format
from mmbench.bench.report import labels as report_labels
from mmbench.bench.report import runs as report_runs
from mmbench.bench.report import styles as report_styles
from mmbench.bench.report import tables as report_tables
from mmbench.bench.report.styles import method_colours
from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import load_scenario_file
from mmbench.bench.store import RUNS_FILE, load_runs, save_runs, save_trace
from mmbench.bench.store.schema import PEER
from mmbench.methods.registry import METHODS

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

SPHERE = """[[obstacles]]
center = [1.13, 1.04, 0.2]  # clear of the start: R_o + R_E = 0.13 m, 0.136 m away
radius = 0.03
"""


def _failed(row: dict, method: str, status: str, **changes: object) -> dict:
    out = dict(row)
    out.update(method=method, status=status, success=False, trace="", message=f"step 3: {status}")
    out.update(changes)
    out["run_id"] = f"{method}-{row['scenario']}"[:12]
    return out


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory, short_scenario) -> Path:
    root = tmp_path_factory.mktemp("report")
    (root / "scenarios").mkdir()
    out = root / "results"
    rows = []
    for name, extra in (("tiny_obs", SPHERE), ("tiny_line", "")):
        about = "short line past a small sphere" if extra else "short line"
        path = short_scenario.write(root / "scenarios", name, 0.4, description=about, extra=extra)
        res = run("pinv_nullspace", load_scenario_file(path))
        row = dict(res.row)
        row["trace"] = save_trace(out, row["run_id"], res.trace)
        rows.append(row)
    obs, line = rows
    nan = float("nan")
    rows.append(
        _failed(
            obs,
            "lm_net",
            "diverged",
            steps=0,
            rms_error_m=nan,
            max_error_m=nan,
            final_error_m=nan,
            min_obstacle_distance_m=nan,
            step_time_median_us=nan,
            step_time_p95_us=nan,
            deadline_miss_rate=nan,
            saturation_rate=nan,
        )
    )
    rows.append(_failed(line, "qp_ik", "solver_failure", rms_error_m=0.5))
    # a row from before scenario_doc, whose scenario file is gone: nothing to draw it from
    ghost = dict(
        obs, scenario="ghost", scenario_source=str(root / "gone" / "ghost.toml"), scenario_doc=""
    )
    ghost["run_id"] = "ghost0000000"
    ghost["trace"] = "traces/ghost" + "".join(Path(obs["trace"]).suffixes)  # its format's
    shutil.copy(out / obs["trace"], out / ghost["trace"])
    rows.append(ghost)
    save_runs(out, pd.DataFrame(rows))
    return out


@pytest.fixture(scope="module")
def built(results: Path) -> report.ReportFiles:
    # written beside, not into, the results: --out must not need the traces next to it
    return report.build_report(results, results.parent / "report", ["pinv_nullspace:tiny_obs"])


def _tables(md: str) -> dict[str, pd.DataFrame]:
    """title -> table (cells as strings) of every `Table: title` block in the Markdown."""
    out: dict[str, pd.DataFrame] = {}
    lines = md.splitlines()
    i = 0
    while i < len(lines):
        if lines[i].startswith("|"):
            j = i
            while j < len(lines) and lines[j].startswith("|"):
                j += 1
            title_line = next(x for x in reversed(lines[:i]) if x.strip())
            assert title_line.startswith("Table: "), f"table without a title at line {i + 1}"
            cells = [[c.strip() for c in row.strip().strip("|").split("|")] for row in lines[i:j]]
            out[title_line[len("Table: ") :]] = pd.DataFrame(cells[2:], columns=cells[0])
            i = j
        else:
            i += 1
    return out


def _table(tables: dict[str, pd.DataFrame], prefix: str) -> pd.DataFrame:
    (hit,) = [t for title, t in tables.items() if title.startswith(prefix)]
    return hit.set_index(hit.columns[0])


def test_all_files_written(built: report.ReportFiles, results: Path) -> None:
    assert built.markdown == results.parent / "report" / "report.md" and built.markdown.exists()
    assert built.html.exists()
    names = {p.name for p in built.figures}
    assert {
        "step_times.png",
        *(
            f"compare_{sc}_{panel}.png"
            for sc in ("tiny_obs", "tiny_line", "ghost")
            for panel in ("error", "xy", "steps")
        ),
    } <= names
    for kind in ("xyz", "xy", "joints", "3d"):
        assert f"run_pinv_nullspace_tiny_obs_{kind}.png" in names


def test_every_table_has_a_title_and_no_blank_cell(built: report.ReportFiles) -> None:
    tables = _tables(built.markdown.read_text())
    assert len(tables) >= 6
    for title, t in tables.items():
        assert title.strip()
        assert (t != "").all().all(), f"blank cell in table {title!r}"


SHOWN_SCALE = {"µm": 1e6, "mm": 1e3, "%": 100.0, "µs": 1.0}


def _metric_cell(t: pd.DataFrame, label: str, metric: str) -> tuple[str, float]:
    """(cell without its best mark, scale of the shown unit) of the column `metric [unit]`."""
    (header,) = [h for h in t.columns if h.startswith(metric + " [")]
    unit = header[len(metric) + 2 : -1]
    return report_format.plain(t.loc[label, header]), SHOWN_SCALE[unit]


def test_numbers_equal_runs_csv(built: report.ReportFiles, results: Path) -> None:
    """Every number is its runs.csv cell in the column's unit, rounded to the column's
    decimals: within half its last digit, never in scientific notation."""
    runs = load_runs(results)
    tables = _tables(built.markdown.read_text())
    checked = 0
    for sc in ("tiny_obs", "tiny_line", "ghost"):
        t = _table(tables, f"scenario {sc}:")
        r = runs[(runs["scenario"] == sc) & (runs["method"] == "pinv_nullspace")].iloc[0]
        assert t.loc["pinv_nullspace", "status"] == "ok"
        assert t.loc["pinv_nullspace", "success"] == ("yes" if r["success"] else "no")
        miss = float(r["deadline_miss_rate"])
        assert t.loc["pinv_nullspace", "real-time"] == ("yes" if miss == 0 else "no")
        for m in report_tables.SCENARIO_METRICS:
            if m.name == "min_obstacle_distance_m" and sc == "tiny_line":
                assert not any(h.startswith(m.label) for h in t.columns)
                continue
            cell, scale = _metric_cell(t, "pinv_nullspace", m.label)
            value = float(r[m.name])
            if math.isnan(value):
                assert cell == "n/a"
                continue
            assert "e" not in cell, f"{m.label}: {cell} in scientific notation"
            decimals = len(cell.split(".")[1]) if "." in cell else 0
            assert abs(float(cell) - value * scale) <= 0.5 * 10**-decimals + 1e-9, m.label
            checked += 1
    assert checked >= 20
    # the scenario with obstacles has a clearance in mm
    cell, scale = _metric_cell(_table(tables, "scenario tiny_obs:"), "pinv_nullspace", "clearance")
    assert scale == 1e3 and cell != "n/a"


def test_failed_and_missing_runs_shown_as_such(built: report.ReportFiles) -> None:
    tables = _tables(built.markdown.read_text())
    obs = _table(tables, "scenario tiny_obs:")
    assert obs.loc["lm_net", "status"] == "diverged"
    assert obs.loc["lm_net", "success"] == "no"
    assert _metric_cell(obs, "lm_net", "RMS error")[0] == "n/a"
    assert (obs.loc["qp_ik"] == "missing").all()
    assert list(obs.index)[-1] == "qp_ik"  # missing runs last
    line = _table(tables, "scenario tiny_line:")
    assert line.loc["qp_ik", "status"] == "solver_failure"
    cell, scale = _metric_cell(line, "qp_ik", "RMS error")
    assert float(cell) / scale == pytest.approx(0.5, rel=1e-3)
    assert (line.loc["lm_net"] == "missing").all()
    fails = _table(tables, "runs whose status is not ok")
    assert set(fails.index) == {"lm_net", "qp_ik"}


def test_aggregate_charges_failures(built: report.ReportFiles, results: Path) -> None:
    runs = load_runs(results)
    md = built.markdown.read_text()
    tables = _tables(md)
    agg = _table(tables, "success and step time per method")
    plain = agg.map(report_format.plain)
    assert plain.loc["lm_net", "successes"] == "0/3"
    assert (agg.loc["lm_net", "failed"], agg.loc["lm_net", "missing"]) == ("1", "2")
    assert (agg.loc["qp_ik", "failed"], agg.loc["qp_ik", "missing"]) == ("1", "2")
    pinv = runs[runs["method"] == "pinv_nullspace"]
    assert plain.loc["pinv_nullspace", "successes"] == f"{int(pinv['success'].sum())}/3"
    assert list(agg.index)[0] == "pinv_nullspace"  # most successes first
    penalty = 10.0 * np.nanmax(runs["step_time_median_us"])
    # the penalty is explained below the table, in µs and without scientific notation
    assert f"= {penalty:.1f} µs" in md or f"= {penalty:.0f} µs" in md
    times = [
        t if s else penalty
        for t, s in zip(pinv["step_time_median_us"], pinv["success"], strict=True)
    ]
    sgm = np.exp(np.mean(np.log(np.array(times) + 10.0))) - 10.0
    assert float(plain.loc["pinv_nullspace", "penalised score [µs]"]) == pytest.approx(sgm, abs=0.5)
    # the step time of the successes alone is apart from the penalised score
    good = pinv[pinv["success"].astype(bool)]["step_time_median_us"]
    cell = plain.loc["pinv_nullspace", "step time median, successful runs [µs]"]
    assert float(cell) == pytest.approx(float(np.median(good)), abs=0.05)
    assert plain.loc["lm_net", "step time median, successful runs [µs]"] == "n/a"
    # a method charged the penalty everywhere is slower than one that succeeded somewhere
    assert float(plain.loc["lm_net", "penalised score [µs]"]) > float(
        plain.loc["pinv_nullspace", "penalised score [µs]"]
    )


def test_html_references_real_pngs(built: report.ReportFiles, results: Path) -> None:
    from matplotlib.image import imread

    page = built.html.read_text()
    srcs = re.findall(r'<img src="([^"]+)"', page)
    assert len(srcs) == len(built.figures)
    md_links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", built.markdown.read_text())
    assert sorted(md_links) == sorted(srcs)
    for src in srcs:
        assert not src.startswith(("/", "http")), src  # relative: the page opens from disk
        path = built.html.parent / src
        assert path.is_file(), src
        data = path.read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 10_000, src
        pixels = imread(path)
        assert pixels.shape[0] > 200 and pixels.std() > 0.05, f"{src} looks blank"
    assert "<table" in page and page.count('<p class="title">') == page.count("<table")
    # each table scrolls in its own box; each figure links to its full-size PNG
    assert page.count('<div class="table-box"><table>') == page.count("<table")
    assert '<meta name="viewport" content="width=device-width' in page
    assert sorted(re.findall(r'<a href="([^"]+)"><img src="\1"', page)) == sorted(srcs)


def test_every_heading_has_an_anchor_and_the_contents_link_them(built: report.ReportFiles) -> None:
    page = built.html.read_text()
    heads = re.findall(r"<h([1-3])( id=\"[^\"]+\")?>", page)
    assert heads and all(anchor for _, anchor in heads), "a heading without an id"
    ids = re.findall(r'<h[1-3] id="([^"]+)"', page)
    assert len(ids) == len(set(ids))
    toc = page.split('<nav class="toc">', 1)[1].split("</nav>", 1)[0]
    links = re.findall(r'href="#([^"]+)"', toc)
    assert set(links) == set(ids[1:])  # every section and scenario, nothing else
    assert {"headline-results", "tiny_obs", "summary", "settings"} <= set(links)
    # the Markdown report links the same anchors (GitHub's)
    md = built.markdown.read_text()
    assert set(re.findall(r"\]\(#([^)]+)\)", md)) == set(links)


def test_text_columns_left_numbers_right(built: report.ReportFiles) -> None:
    page = built.html.read_text()
    table = page.split("scenario tiny_obs:", 1)[1].split("</table>", 1)[0]
    head = re.findall(r"<th( class=\"num\")?>([^<]+)</th>", table)
    align = {name: bool(num) for num, name in head}
    assert not align["method"] and not align["status"] and not align["real-time"]
    assert align.get("RMS error [µm]") or align.get("RMS error [mm]")
    assert "text-align: left" in page.split("th, td {", 1)[1].split("}", 1)[0]


def _section(md: str, scenario: str) -> str:
    return md.split(f"### {scenario}", 1)[1].split("###", 1)[0]


def test_unrecorded_scenario_is_drawn_without_obstacles_and_said(built: report.ReportFiles) -> None:
    ghost = _section(built.markdown.read_text(), "ghost")
    assert "carry no copy of their scenario" in ghost and "without obstacles" in ghost
    assert "compare_ghost_error.png" in ghost  # the runs are still drawn


@pytest.mark.slow
def test_the_report_draws_the_recorded_scenario_not_the_file(results: Path, tmp_path: Path) -> None:
    folder = tmp_path / "moved"
    shutil.copytree(results, folder)
    runs = pd.read_csv(folder / RUNS_FILE, keep_default_na=False)
    obs = runs["scenario"] == "tiny_obs"
    # the file the runs read is gone: the report draws from the rows' own copy
    runs.loc[obs, "scenario_source"] = str(tmp_path / "gone.toml")
    runs.to_csv(folder / RUNS_FILE, index=False)
    md = report.build_report(folder, tmp_path / "out", []).markdown.read_text()
    text = _section(md, "tiny_obs")
    assert "1 obstacle(s), R_E = 0.1 m" in text and "Short line past a small sphere" in text
    assert "without obstacles" not in text


def test_compare_lists_changed_rows(results: Path, tmp_path: Path) -> None:
    b = tmp_path / "b"
    shutil.copytree(results, b)
    runs = load_runs(b)
    hit = (runs["method"] == "pinv_nullspace") & (runs["scenario"] == "tiny_obs")
    runs.loc[hit, "rms_error_m"] = runs.loc[hit, "rms_error_m"] * 2
    runs.loc[runs["method"] == "qp_ik", "status"] = "ok"
    line = (runs["method"] == "pinv_nullspace") & (runs["scenario"] == "tiny_line")
    runs.loc[line, "settings"] = '{"kp":1.0}'
    runs = runs[runs["scenario"] != "ghost"]
    runs.to_csv(b / RUNS_FILE, index=False)

    cmp = report_tables.compare_runs(load_runs(results), load_runs(b))
    s = cmp.summary.set_index(["method", "scenario"])["result"]
    assert s[("pinv_nullspace", "tiny_obs")] == "changed"
    assert s[("lm_net", "tiny_obs")] == "unchanged"
    assert s[("pinv_nullspace", "tiny_line")] == "changed"  # settings only: still matched
    assert s[("qp_ik", "tiny_line")] == "changed"
    assert s[("pinv_nullspace", "ghost")].startswith("only in A")
    changed = set(
        zip(cmp.changes["method"], cmp.changes["scenario"], cmp.changes["metric"], strict=True)
    )
    assert changed == {
        ("pinv_nullspace", "tiny_obs", "RMS error [mm]"),
        ("qp_ik", "tiny_line", "status / success"),
        ("pinv_nullspace", "tiny_line", "settings"),
    }

    assert cli_main(["report", "--compare", str(results), str(b)]) == 0
    text = (b / "compare.md").read_text()
    assert "RMS error [mm]" in text and "Table: " in text


def test_cli_errors_are_one_line(results: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for argv in (
        ["report", "--in", str(results), "--figures", "nosuch:tiny_obs"],
        ["report", "--in", str(results), "--figures", "no_colon"],
        ["report", "--in", str(results / "nowhere")],
    ):
        assert cli_main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("bench: error:") and "\n" not in err


def test_colours_fixed_by_registry() -> None:
    base = method_colours()
    assert list(base)[: len(METHODS)] == sorted(METHODS)
    assert len(set(base.values())) == len(base)
    assert method_colours(["zzz_new"])["pinv_nullspace"] == base["pinv_nullspace"]


def test_labels_tell_variants_apart() -> None:
    df = pd.DataFrame(
        {
            "method": ["a", "a", "b"],
            "settings": ['{"k":1}', '{"k":2}', "{}"],
            "robot": ["r"] * 3,
            "seed": [0, 0, 0],
        }
    )
    labels = report_labels.run_labels(df)
    assert labels[2] == "b"
    assert labels.tolist() == ["a [k=1]", "a [k=2]", "b"]


@pytest.mark.parametrize(
    ("settings", "labels"),
    [
        (['{"kp":5.0,"w":1}', '{"kp":10.0,"w":1}'], ["kp=5", "kp=10"]),
        (['{"kp":0.1,"s":"osqp"}', '{"kp":0.1,"s":"daqp"}'], ["s=osqp", "s=daqp"]),
        (['{"kp":1.0}', '{"kp":1.0,"on":true}'], ["on=-", "on=true"]),
        (['{"kp":0.30000000000000004}', '{"kp":0.3}'], ["kp=0.30000000000000004", "kp=0.3"]),
        (['{"a":1,"b":2.5}', '{"a":2,"b":0.5}'], ["a=1, b=2.5", "a=2, b=0.5"]),
        (["not json", "{}"], None),
    ],
)
def test_a_variant_is_named_by_the_values_that_tell_it_apart(settings, labels) -> None:
    got = report_labels.swept_labels(pd.Series(settings)).tolist()
    if labels is None:  # no key to name it by: the settings' tag
        assert all(g.startswith("settings ") for g in got) and got[0] != got[1]
    else:
        assert got == labels


def test_default_figure_runs_are_lm_net_on_line_and_obstacle() -> None:
    runs = pd.DataFrame(
        {
            "method": ["lm_net", "lm_net", "qp_ik"],
            "label": ["lm_net", "lm_net", "qp_ik"],
            "scenario": ["line", "circle", "obstacle"],
        }
    )
    chosen = report.parse_figure_specs(None, runs)
    assert [(r["method"], r["scenario"]) for r in chosen] == [
        ("lm_net", "line")
    ]  # obstacle: no lm_net run
    picked = report.parse_figure_specs(["qp_ik:obstacle", "lm_net:circle"], runs)
    assert [(r["method"], r["scenario"]) for r in picked] == [
        ("qp_ik", "obstacle"),
        ("lm_net", "circle"),
    ]


def test_unusable_traces_are_named_not_drawn(built: report.ReportFiles, tmp_path: Path) -> None:
    assert "lm_net on tiny_obs (trace file missing)" in built.markdown.read_text()
    (tmp_path / "traces").mkdir()
    pd.DataFrame({"t_s": [0.0, 0.01], "error_m": [0.0, 0.1]}).to_csv(
        tmp_path / "traces" / "old.csv.gz"
    )
    row = pd.Series(
        {
            "trace": "traces/old.csv.gz",
            "label": "m",
            "method": "m",
            "scenario": "s",
            "status": "ok",
            "dt_s": 0.01,
        }
    )
    run_trace, problem = report_runs.run_trace(tmp_path, row)
    assert run_trace.trace is None and problem is not None and "base_phi" in problem


@pytest.mark.parametrize(
    ("value", "scale", "text"),
    [
        (0.0123456, 1e3, "12.35"),
        (40771.3, 1.0, "40770"),
        (9999.6, 1.0, "10000"),
        (3.1e-5, 1.0, "3.1e-05"),
        (0.0, 1.0, "0"),
        (float("nan"), 1.0, "n/a"),
        (None, 1.0, "n/a"),
        (float("inf"), 1.0, "n/a"),
    ],
)
def test_significant_keeps_four_digits_and_never_blank(
    value: object, scale: float, text: str
) -> None:
    assert report_format.significant(value, scale) == text


def test_older_runs_csv_is_still_compared(results: Path, tmp_path: Path) -> None:
    old = tmp_path / "old"
    old.mkdir()
    runs = pd.read_csv(results / RUNS_FILE)
    runs.drop(columns=["tail_max_error_m", "fallback_steps"]).to_csv(old / RUNS_FILE, index=False)
    read = report_runs.read_runs(old)
    assert set(read.lacking) == {"tail_max_error_m", "fallback_steps"} and len(read.frame) == len(
        runs
    )
    text = report_compare.write_compare(old, results, tmp_path)[1]
    assert (
        "predates the columns" in text and "only in A (" not in text and "only in B (" not in text
    )
    # a contract column missing is still an error
    runs.drop(columns=["rms_error_m"]).to_csv(old / RUNS_FILE, index=False)
    with pytest.raises(ResultsError, match="rms_error_m"):
        report_runs.read_runs(old)


@pytest.mark.slow
def test_perf_csv_beside_runs_gets_its_table(results: Path, tmp_path: Path) -> None:
    perf = pd.DataFrame(
        {
            "method": ["floor", "pinv_nullspace"],
            "robot": "paper_mm",
            "scenario": "line",
            "step_time_median_us": [2.5, 41.25],
            "step_time_p95_us": [4.0, 90.0],
            "ratio_to_floor": [1.0, 16.5],
            f"ratio_to_{PEER}": [float("nan")] * 2,
            "samples": [995, 995],
            "status": "ok",
            "commit": "abc",
        }
    )
    import shutil

    folder = tmp_path / "with_perf"
    shutil.copytree(results, folder)
    perf.to_csv(folder / "perf.csv", index=False)
    built = report.build_report(folder, tmp_path / "out")
    md = built.markdown.read_text()
    found = [t for title, t in _tables(md).items() if "ratios of medians (from perf.csv" in title]
    assert len(found) == 1
    row = found[0].set_index("method").loc["pinv_nullspace"]
    cell = report_format.plain(row["step time median [µs]"])
    assert float(cell) == pytest.approx(41.25, abs=0.05) and row[f"median / {PEER}"] == "n/a"
    # an older perf.csv has no control period: whether the p99 fits is not known
    assert row["p99 <= period"] == "n/a"


@pytest.mark.slow
def test_perf_of_two_robots_side_by_side(results: Path, tmp_path: Path) -> None:
    """`bench perf` of a second robot keeps the first robot's rows; the report has a
    table per robot with the worst case and whether it fits the period, then both."""
    import shutil

    from mmbench.bench.run.perf import perf_rows
    from mmbench.bench.store.perf_file import read_perf, write_perf

    folder = tmp_path / "two"
    shutil.copytree(results, folder)
    ok = {"floor": ("ok", ""), "qp_ik": ("ok", "")}
    for robot, slow in (("paper_mm", 20_000), ("tiago", 30_000)):
        samples = {"floor": [2_000] * 200, "qp_ik": [slow] * 195 + [20_000_000] * 5}
        write_perf(folder, perf_rows(["qp_ik"], samples, ok, {}, robot, "line", 0.01))
    perf = read_perf(folder).frame.set_index(["robot", "method"])
    assert len(perf) == 4 and perf.loc[("tiago", "qp_ik"), "step_time_median_us"] == 30.0
    assert not perf.loc[("tiago", "qp_ik"), "p99_within_period"]  # 20 s steps at the tail
    assert perf.loc[("paper_mm", "floor"), "p99_within_period"]
    md = report.build_report(folder, tmp_path / "out").markdown.read_text()
    per_robot = [
        t for title, t in _tables(md).items() if "ratios of medians (from perf.csv" in title
    ]
    assert len(per_robot) == 2
    side = [t for title, t in _tables(md).items() if title.startswith("step time per robot")]
    assert side[0].set_index("method").loc["qp_ik", "median tiago / paper_mm"] == "1.50"


def test_headline_tables_answer_each_question(built: report.ReportFiles) -> None:
    md = built.markdown.read_text()
    # the answer comes first: the headline tables before the summary and the scenarios
    assert md.index("## Headline results") < md.index("## Summary") < md.index("## Scenarios")
    tables = _tables(md)
    track = _table(tables, "tracking:")
    obst = _table(tables, "obstacle avoidance:")
    speed = _table(tables, "speed:")
    assert "tiny_line" in next(t for t in tables if t.startswith("tracking:"))
    assert "tiny_obs" in next(t for t in tables if t.startswith("obstacle avoidance:"))
    assert not any(t.startswith("robustness:") for t in tables)  # nothing perturbed here
    assert {"clearance, worst [mm]", "clearance - R_E, worst [mm]"} <= set(obst.columns)
    # rows by successes first; the most successes are in bold
    succ = [int(report_format.plain(c).split("/")[0]) for c in track["successes"]]
    assert succ == sorted(succ, reverse=True)
    assert track["successes"].iloc[0].startswith("**")
    assert {"step time median [µs]", "deadline misses, worst [%]"} <= set(speed.columns)
    assert "step time p99, all steps [µs]" in speed.columns


def test_questions_key_on_what_the_scenario_holds_not_its_name() -> None:
    from types import SimpleNamespace

    from mmbench.bench.report.headline import traits
    from mmbench.bench.report.scenario_section import Geometry

    quiet = SimpleNamespace(active=False)
    still = SimpleNamespace(center=(0, 0, 0), radius=0.1, velocity=(0.0, 0.0, 0.0))
    moving = SimpleNamespace(center=(0, 0, 0), radius=0.1, velocity=(0.1, 0.0, 0.0))
    timed = SimpleNamespace(center=(0, 0, 0), radius=0.1, path=[[0, 0, 0, 0], [1, 1, 0, 0]])

    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Plant:
        delay_steps: int = 0
        base_speed_scale: float = 1.0

    def tr(**kw: object):
        base = {"obstacles": (), "noise": quiet}
        return traits(Geometry(SimpleNamespace(**{**base, **kw}), ""))  # type: ignore[arg-type]

    assert not tr().perturbed and not tr(obstacles=(still,)).perturbed
    assert tr(obstacles=(moving,)).moving and tr(obstacles=(timed,)).moving
    assert tr(noise=SimpleNamespace(active=True)).words() == ["measurement noise"]
    assert tr(plant=Plant()).plant == ()
    assert tr(plant=Plant(delay_steps=2)).words() == ["plant delay_steps=2"]
    assert traits(Geometry(None, "")) is None


def _run(label: str, errors: list[float], steps: list[float] | None = None) -> figs.RunTrace:
    n = len(errors)
    trace = pd.DataFrame(
        {
            "t_s": np.arange(n) * 0.01,
            "error_m": errors,
            "step_time_us": steps if steps is not None else [0.0] * n,
        }
    )
    return figs.RunTrace(label, label, "s", "ok", 0.01, trace)


def test_identical_curves_are_found_and_told_apart() -> None:
    a = _run("a", [0.1, 0.2, 0.3])
    b = _run("b", [0.1, 0.2005, 0.3])  # within 2 %
    c = _run("c", [0.1, 0.3, 0.3])
    assert report_styles.identical_groups([a, b, c]) == [["a", "b"]]
    st = report_styles.distinguish(
        report_styles.styles([a, b, c], method_colours(["a", "b", "c"])), [["a", "b"]]
    )
    assert st["a"].linestyle != st["b"].linestyle


def test_box_plots_always_leave_out_the_warm_up() -> None:
    from mmbench.bench.store.traces import WARMUP_STEPS

    short = _run("x", [0.0] * 4, [0.0, 140.0, 150.0, 160.0]).trace  # ended within warm-up
    assert figs.steps_times(short).size == 0
    n = WARMUP_STEPS + 4
    long = _run("y", [0.0] * n, [0.0] + [500.0] * WARMUP_STEPS + [40.0] * 3).trace
    assert figs.steps_times(long).tolist() == [40.0] * 3


def test_palette_is_the_colour_blind_one() -> None:
    from matplotlib.colors import to_rgba

    colours = method_colours()
    first = sorted(METHODS)[: len(report_styles.TOL_MUTED)]
    assert [colours[m] for m in first] == [
        to_rgba(c) for c in report_styles.TOL_MUTED[: len(first)]
    ]


def test_comparison_panels_sit_in_a_row_that_wraps(built: report.ReportFiles) -> None:
    page = built.html.read_text()
    rows = re.findall(r'<div class="fig-row">(.*?)</div>', page, flags=re.S)
    assert any(
        "compare_tiny_obs_error.png" in r and "compare_tiny_obs_steps.png" in r for r in rows
    )
    css = page.split(".fig-row {", 1)[1].split("}", 1)[0]
    assert "flex-wrap: wrap" in css


def test_anchors_are_githubs_and_unique() -> None:
    from mmbench.bench.report.doc import Heading, Toc, anchors, slug, to_html, to_markdown

    assert slug("Step time, interleaved (`bench perf`)") == "step-time-interleaved-bench-perf"
    assert slug("line_min_jerk") == "line_min_jerk"
    blocks = [Heading("report", 1), Toc(), Heading("Speed"), Heading("speed", 3), Heading("Speed")]
    assert list(anchors(blocks).values()) == ["report", "speed", "speed-1", "speed-2"]
    page, md = to_html(blocks, "t"), to_markdown(blocks)
    for a in ("speed", "speed-1", "speed-2"):
        assert f'id="{a}"' in page and f'href="#{a}"' in page and f"(#{a})" in md
