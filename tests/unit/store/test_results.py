"""The results files' owners: the schema, the one row builder, the scenario copy each
row carries, and the readers of older files."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mmbench.bench.errors import ResultsError
from mmbench.bench.run import metrics
from mmbench.bench.run import row as rows
from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import (
    load_scenario,
    scenario_for_robot,
    scenario_names,
)
from mmbench.bench.store import perf_file, schema, traces
from mmbench.bench.store.runs_file import RUNS_FILE, load_runs, read_runs_file, save_runs
from mmbench.bench.store.scenario_doc import doc_robot, from_doc, to_doc
from mmbench.bench.tolerances import DISTANCE_TOL_M


@pytest.fixture(scope="module")
def obstacle_run():
    # the damper acting only inside the safety sphere: the end-effector enters it
    return run(
        "pinv_nullspace", load_scenario("obstacle"), overrides={"influence": "0", "margin": "0"}
    )


@pytest.mark.parametrize("columns", [schema.RUNS, schema.PERF], ids=["runs", "perf"])
def test_every_column_has_a_known_dtype_a_meaning_and_a_header(columns):
    for c in columns:
        assert c.dtype in ("string", "int64", "float64", "bool"), c.name
        assert c.meaning and "\n" not in c.meaning, c.name
        assert c.header() == (f"{c.label} [{c.unit}]" if c.unit else c.label)
    md = schema.schema_markdown(columns).splitlines()
    assert len(md) == 2 + len(columns)
    assert all(line.startswith("| `") and line.count("|") == 5 for line in md[2:])


def _doc_columns() -> dict[str, tuple[str, str, str]]:
    """docs/runs_csv.md's column table: name -> (type, unit, meaning) as the doc says."""
    doc = (Path(__file__).resolve().parents[3] / "docs" / "runs_csv.md").read_text()
    table = doc.split("<!-- columns:begin -->")[1].split("<!-- columns:end -->")[0]
    out = {}
    for line in table.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[0].startswith("`"):
            out[cells[0].split("`")[1]] = (cells[1], cells[2], cells[3])
    return out


def test_the_docs_column_table_is_the_schema():
    """Each column of docs/runs_csv.md has the schema's type, unit and meaning, in the
    schema's order (regenerate it: python -m mmbench.bench.tools.readme_block)."""
    doc = _doc_columns()
    assert list(doc) == [c.name for c in schema.RUNS]
    for c in schema.RUNS:
        assert doc[c.name] == (c.dtype, c.unit or "-", c.meaning.replace("|", "/")), c.name


def test_every_shown_column_has_a_kind_a_label_and_a_best_end_that_exist():
    for c in (*schema.RUNS, *schema.PERF):
        assert c.kind in ("", *schema.KINDS), c.name
        assert c.better in (None, "low", "high"), c.name
        if c.kind:  # a number shown: its stored unit is the one its kind is shown from
            assert c.dtype == "float64" and c.label, c.name
            assert c.unit == {"length": "m", "clearance": "m", "time_us": "us"}.get(c.kind, "")


def test_the_schemas_start_with_the_design_contracts():
    names = [c.name for c in schema.RUNS]
    assert tuple(names[: len(schema.CONTRACT_COLUMNS)]) == schema.CONTRACT_COLUMNS
    perf = tuple(c.name for c in schema.PERF)
    assert perf[:6] == (
        "method",
        "robot",
        "step_time_median_us",
        "step_time_p95_us",
        "step_time_p99_us",
        "step_time_max_us",
    )
    assert f"ratio_to_{schema.PEER}" in perf


def test_a_row_has_exactly_the_schema_columns_in_order(obstacle_run):
    assert list(obstacle_run.row) == list(schema.SCHEMA)


def test_a_metric_without_a_schema_entry_is_refused(obstacle_run, monkeypatch):
    def extra(trace, scenario):
        return {"not_in_the_schema": 1.0}

    monkeypatch.setattr(metrics, "METRICS", (*metrics.METRICS, extra))
    sc = load_scenario("obstacle")
    who = rows.Identity("x", "m", "{}", sc.name, sc.robot, 0)
    with pytest.raises(ResultsError, match="not_in_the_schema"):
        rows.build_row(who, rows.Outcome("ok", "", math.nan, 0.0), sc, obstacle_run.trace)


@pytest.mark.parametrize(
    ("policy", "outcome", "kept"),
    [
        ("all", "ok", True),
        ("timing", "ok", True),
        ("none", "error", False),
        ("failed", "ok", False),
        ("failed", "error", True),
    ],
)
def test_the_row_is_whole_when_built_its_trace_named_only_if_the_policy_keeps_it(
    policy, outcome, kept
):
    line = load_scenario("line")
    done = run("pinv_nullspace", line)  # a success: `failed` keeps no trace of it
    assert done.row["success"]
    who = rows.Identity("rid", "m", "{}", line.name, line.robot, 0)
    end = rows.Outcome(outcome, "", math.nan, 0.0)
    row = rows.build_row(who, end, line, done.trace, rows.Context(jobs=3, traces=policy))
    assert row["success"] == (outcome == "ok") and row["jobs"] == 3
    assert row["trace"] == (traces.trace_file("rid") if kept else "")
    assert traces.trace_file("rid") == "traces/rid.npz"
    # made outside `bench run` (no context): alone, its trace its caller's to keep
    assert done.row["jobs"] == 1 and done.row["trace"] == ""


def test_obstacle_active_rate_is_the_fraction_of_steps_inside_a_detection_sphere(obstacle_run):
    sc = load_scenario("obstacle")
    p = obstacle_run.trace[list(traces.EE)].to_numpy()[1:]
    inside = np.zeros(len(p), dtype=bool)
    for o in sc.obstacles:
        gap = sc.detection_radius(o) - np.linalg.norm(p - np.asarray(o.center), axis=1)
        inside |= gap > DISTANCE_TOL_M
    rate = obstacle_run.row["obstacle_active_rate"]
    assert rate == pytest.approx(inside.mean()) and 0 < rate < 1
    assert math.isnan(run("pinv_nullspace", load_scenario("line")).row["obstacle_active_rate"])


def test_a_step_on_the_detection_sphere_within_a_micrometre_is_not_inside():
    """A method holding its margin sits on R_E to ~0.1 um from either side, and the side
    is a last-bit matter: only a step deeper than DISTANCE_TOL_M (1 um) counts as inside."""
    sc = load_scenario("obstacle")
    r_e = sc.ee_radius
    d = np.array([np.nan, r_e, r_e - 1e-15, r_e - 0.9e-6, r_e - 1.1e-6, r_e - 0.05, r_e + 1e-9])
    trace = pd.DataFrame({traces.OBSTACLE_DISTANCE: d})  # row 0 is the start
    assert metrics.obstacle_active_rate(trace, sc)["obstacle_active_rate"] == 2 / 6


@pytest.mark.parametrize("name", scenario_names())
def test_the_scenario_copy_turns_back_into_the_same_scenario(name):
    sc = load_scenario(name)
    for resolved in (sc, scenario_for_robot(sc, "tiago" if sc.robot != "tiago" else "paper_mm")):
        doc = to_doc(resolved)
        assert from_doc(doc, resolved.source, resolved.sha256) == resolved
        assert doc_robot(doc) == sc.robot and "\n" not in doc


def test_a_row_records_its_resolved_scenario(obstacle_run):
    doc = json.loads(obstacle_run.row["scenario_doc"])
    sc = load_scenario("obstacle")
    assert doc["dt"] == sc.dt and doc["safety"]["ee_radius"] == sc.ee_radius
    assert [tuple(o["center"]) for o in doc["obstacles"]] == [o.center for o in sc.obstacles]


def test_a_runs_csv_from_before_scenario_doc_is_read_with_it_empty(obstacle_run, tmp_path):
    row = dict(obstacle_run.row)
    stale = dict(row, run_id="stale0000000", seed=1, scenario_sha256="f" * 64)
    save_runs(tmp_path, pd.DataFrame([row, stale]))
    old = pd.read_csv(tmp_path / RUNS_FILE).drop(columns=["scenario_doc", "obstacle_active_rate"])
    old.to_csv(tmp_path / RUNS_FILE, index=False)
    runs, lacking = read_runs_file(tmp_path)
    assert set(lacking) == {"scenario_doc", "obstacle_active_rate"}
    by = runs.set_index("run_id")
    assert (by["scenario_doc"] == "").all()  # no scenario file is read to fill it
    assert np.isnan(by["obstacle_active_rate"]).all()
    assert len(load_runs(tmp_path)) == 2


def test_an_old_perf_csv_is_read_with_its_new_columns_empty(tmp_path):
    assert perf_file.read_perf(tmp_path) is None
    pd.DataFrame(
        {"method": ["floor"], "robot": ["paper_mm"], "step_time_median_us": [2.5], "samples": [10]}
    ).to_csv(tmp_path / perf_file.PERF_FILE, index=False)
    read = perf_file.read_perf(tmp_path)
    assert "step_time_p99_us" in read.lacking and "samples" not in read.lacking
    assert list(read.frame.columns) == list(schema.PERF_SCHEMA)
    assert read.frame.loc[0, "samples"] == 10 and np.isnan(read.frame.loc[0, "step_time_p99_us"])
    pd.DataFrame({"robot": ["x"]}).to_csv(tmp_path / perf_file.PERF_FILE, index=False)
    with pytest.raises(ResultsError, match="method"):
        perf_file.read_perf(tmp_path)
