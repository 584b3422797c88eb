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

from mmbench.bench import report, report_compare, report_runs, report_tables
from mmbench.bench.cli import main as cli_main
from mmbench.bench.errors import ResultsError
from mmbench.bench.report_figures import method_colours
from mmbench.bench.results import RUNS_FILE, load_runs, save_runs, save_trace
from mmbench.bench.results.schema import PEER
from mmbench.bench.runner import run
from mmbench.bench.scenario import load_scenario_file
from mmbench.methods.registry import METHODS

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

TINY_OBS = """
name = "tiny_obs"
description = "short line past a small sphere"
robot = "paper_mm"
duration = 0.4
dt = 0.01

[trajectory]
kind = "line"
start = [1.0, 1.0, 0.2]
end = [1.16, 1.16, 0.212]

[[obstacles]]
center = [1.13, 1.04, 0.2]  # clear of the start: R_o + R_E = 0.13 m, 0.136 m away
radius = 0.03

[initial]
base = [0.3458, 0.1211, 0.7854]
arm = [0.2, 0.9273, -0.9273]
"""

TINY_LINE = (
    TINY_OBS.replace('"tiny_obs"', '"tiny_line"')
    .replace("past a small sphere", "")
    .split("[[obstacles]]")[0]
    + """
[initial]
base = [0.3458, 0.1211, 0.7854]
arm = [0.2, 0.9273, -0.9273]
"""
)


def _failed(row: dict, method: str, status: str, **changes: object) -> dict:
    out = dict(row)
    out.update(method=method, status=status, success=False, trace="", message=f"step 3: {status}")
    out.update(changes)
    out["run_id"] = f"{method}-{row['scenario']}"[:12]
    return out


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("report")
    (root / "scenarios").mkdir()
    out = root / "results"
    rows = []
    for name, text in (("tiny_obs", TINY_OBS), ("tiny_line", TINY_LINE)):
        path = root / "scenarios" / f"{name}.toml"
        path.write_text(text)
        res = run("pinv_nullspace", load_scenario_file(path))
        row = dict(res.row)
        row["trace"] = save_trace(out, row["run_id"], res.trace)
        rows.append(row)
    obs, line = rows
    nan = float("nan")
    rows.append(_failed(obs, "lm_net", "diverged", steps=0, rms_error_m=nan, max_error_m=nan,
                        final_error_m=nan, min_obstacle_distance_m=nan, step_time_median_us=nan,
                        step_time_p95_us=nan, deadline_miss_rate=nan, saturation_rate=nan))  # fmt: skip
    rows.append(_failed(line, "qp_ik", "solver_failure", rms_error_m=0.5))
    # a row from before scenario_doc, whose scenario file is gone: nothing to draw it from
    ghost = dict(obs, scenario="ghost", scenario_source=str(root / "gone" / "ghost.toml"),
                 scenario_doc="")  # fmt: skip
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
        "compare_tiny_obs.png",
        "compare_tiny_line.png",
        "compare_ghost.png",
    } <= names
    for kind in ("xyz", "xy", "joints", "3d"):
        assert f"run_pinv_nullspace_tiny_obs_{kind}.png" in names


def test_every_table_has_a_title_and_no_blank_cell(built: report.ReportFiles) -> None:
    tables = _tables(built.markdown.read_text())
    assert len(tables) >= 6
    for title, t in tables.items():
        assert title.strip()
        assert (t != "").all().all(), f"blank cell in table {title!r}"


def test_numbers_equal_runs_csv(built: report.ReportFiles, results: Path) -> None:
    runs = load_runs(results)
    tables = _tables(built.markdown.read_text())
    checked = 0
    for sc in ("tiny_obs", "tiny_line", "ghost"):
        t = _table(tables, f"scenario {sc}:")
        r = runs[(runs["scenario"] == sc) & (runs["method"] == "pinv_nullspace")].iloc[0]
        assert t.loc["pinv_nullspace", "status"] == "ok"
        assert t.loc["pinv_nullspace", "success"] == ("yes" if r["success"] else "no")
        for col in report_tables.SCENARIO_COLUMNS:
            cell, value = t.loc["pinv_nullspace", col.header], float(r[col.source])
            if math.isnan(value):
                assert cell == "n/a"
                continue
            assert float(cell) == pytest.approx(value * col.scale, rel=1e-3, abs=1e-12), col.header
            checked += 1
    assert checked >= 20
    # the scenario without obstacles has no obstacle distance, the one with has a number
    assert (
        _table(tables, "scenario tiny_line:").loc["pinv_nullspace", "min obstacle distance [m]"]
        == "n/a"
    )
    assert (
        _table(tables, "scenario tiny_obs:").loc["pinv_nullspace", "min obstacle distance [m]"]
        != "n/a"
    )


def test_failed_and_missing_runs_shown_as_such(built: report.ReportFiles) -> None:
    tables = _tables(built.markdown.read_text())
    obs = _table(tables, "scenario tiny_obs:")
    assert obs.loc["lm_net", "status"] == "diverged"
    assert obs.loc["lm_net", "success"] == "no"
    assert obs.loc["lm_net", "RMS error [mm]"] == "n/a"
    assert (obs.loc["qp_ik"] == "missing").all()
    line = _table(tables, "scenario tiny_line:")
    assert line.loc["qp_ik", "status"] == "solver_failure"
    assert float(line.loc["qp_ik", "RMS error [mm]"]) == pytest.approx(500.0)
    assert (line.loc["lm_net"] == "missing").all()
    fails = _table(tables, "runs whose status is not ok")
    assert set(fails.index) == {"lm_net", "qp_ik"}


def test_aggregate_charges_failures(built: report.ReportFiles, results: Path) -> None:
    runs = load_runs(results)
    tables = _tables(built.markdown.read_text())
    title = next(t for t in tables if t.startswith("success rate"))
    agg = _table(tables, "success rate")
    assert agg.loc["lm_net", "successes"] == "0/3"
    assert (agg.loc["lm_net", "failed"], agg.loc["lm_net", "missing"]) == ("1", "2")
    assert (agg.loc["qp_ik", "failed"], agg.loc["qp_ik", "missing"]) == ("1", "2")
    pinv = runs[runs["method"] == "pinv_nullspace"]
    assert agg.loc["pinv_nullspace", "successes"] == f"{int(pinv['success'].sum())}/3"
    penalty = 10.0 * np.nanmax(runs["step_time_median_us"])
    assert f"{penalty:.4g} us" in title
    times = [
        t if s else penalty
        for t, s in zip(pinv["step_time_median_us"], pinv["success"], strict=True)
    ]
    sgm = np.exp(np.mean(np.log(np.array(times) + 10.0))) - 10.0
    assert float(agg.loc["pinv_nullspace", "step time shifted geo. mean [us]"]) == pytest.approx(
        sgm, rel=1e-3
    )
    # a method charged the penalty everywhere is slower than one that succeeded somewhere
    assert float(agg.loc["lm_net", "relative to best"]) > 1.0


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


def _section(md: str, scenario: str) -> str:
    return md.split(f"### {scenario}", 1)[1].split("###", 1)[0]


def test_unrecorded_scenario_is_drawn_without_obstacles_and_said(built: report.ReportFiles) -> None:
    ghost = _section(built.markdown.read_text(), "ghost")
    assert "carry no copy of their scenario" in ghost and "without obstacles" in ghost
    assert "compare_ghost.png" in ghost  # the runs are still drawn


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
    df = pd.DataFrame({"method": ["a", "a", "b"], "settings": ['{"k":1}', '{"k":2}', "{}"],
                       "robot": ["r"] * 3, "seed": [0, 0, 0]})  # fmt: skip
    labels = report_tables.run_labels(df)
    assert labels[2] == "b"
    assert labels[0] != labels[1] and labels[0].startswith("a [settings ")


def test_default_figure_runs_are_lm_net_on_line_and_obstacle() -> None:
    runs = pd.DataFrame({"method": ["lm_net", "lm_net", "qp_ik"], "label": ["lm_net", "lm_net", "qp_ik"],
                         "scenario": ["line", "circle", "obstacle"]})  # fmt: skip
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
    row = pd.Series({"trace": "traces/old.csv.gz", "label": "m", "method": "m", "scenario": "s",
                     "status": "ok", "dt_s": 0.01})  # fmt: skip
    run_trace, problem = report_runs.run_trace(tmp_path, row)
    assert run_trace.trace is None and problem is not None and "base_phi" in problem


@pytest.mark.parametrize(
    ("value", "scale", "text"),
    [(0.0123456, 1e3, "12.35"), (40771.3, 1.0, "40770"), (9999.6, 1.0, "10000"), (3.1e-5, 1.0, "3.1e-05"),
     (0.0, 1.0, "0"), (float("nan"), 1.0, "n/a"), (None, 1.0, "n/a"), (float("inf"), 1.0, "n/a")],
)  # fmt: skip
def test_fmt_keeps_four_digits_and_never_blank(value: object, scale: float, text: str) -> None:
    assert report_tables.fmt(value, scale) == text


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
    assert row["step time median [us]"] == "41.25" and row[f"median / {PEER}"] == "n/a"
    # an older perf.csv has no control period: whether the p99 fits is not known
    assert row["p99 <= period"] == "n/a"


def test_perf_of_two_robots_side_by_side(results: Path, tmp_path: Path) -> None:
    """`bench perf` of a second robot keeps the first robot's rows; the report has a
    table per robot with the worst case and whether it fits the period, then both."""
    import shutil

    from mmbench.bench.perf import perf_rows
    from mmbench.bench.results.perf_file import read_perf, write_perf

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
    assert side[0].set_index("method").loc["qp_ik", "median tiago / paper_mm"] == "1.5"
