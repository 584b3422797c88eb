"""The runner and the suite: failures become rows, the other runs go on, rows merge."""

import json

import numpy as np
import pandas as pd
import pytest

from mmbench.bench.run.single import run
from mmbench.bench.run.suite import run_suite
from mmbench.bench.scenario.model import load_scenario
from mmbench.bench.store import SCHEMA, load_runs, load_trace


@pytest.fixture
def fakes(fake_methods):
    fake_methods(
        boom="Boom", nan_cmd="NanCommand", bare="BareArray", bad_info="BadInfo", odd="OddStatus"
    )


def test_a_method_that_raises_is_an_error_row_and_the_others_complete(fakes, tmp_path):
    df = run_suite("boom,pinv_nullspace,nan_cmd", "line", out_dir=tmp_path, quiet=True)
    by = df.set_index("method")
    assert by.loc["boom", "status"] == "error"
    assert "step 50: RuntimeError: boom" in by.loc["boom", "message"]
    assert by.loc["boom", "steps"] == 50
    assert by.loc["nan_cmd", "status"] == "diverged"
    assert by.loc["nan_cmd", "diverged_step"] == 50
    assert by.loc["pinv_nullspace", "status"] == "ok"
    assert by.loc["pinv_nullspace", "steps"] == 1000
    saved = load_runs(tmp_path)
    assert len(saved) == 3 and list(saved.columns[: len(SCHEMA)]) == list(SCHEMA)
    # the failed run's trace keeps what was computed before the failure
    boom = saved[saved["method"] == "boom"].iloc[0]
    trace = load_trace(tmp_path, boom)
    assert len(trace) == 51 and np.isfinite(trace["ee_x"]).all()


def test_rows_merge_by_key_and_settings_are_recorded(tmp_path):
    run_suite("pinv_nullspace", "line", out_dir=tmp_path, quiet=True)
    run_suite("pinv_nullspace", "line", out_dir=tmp_path, quiet=True)  # same key: replaced
    assert len(load_runs(tmp_path)) == 1
    run_suite("pinv_nullspace", "line", overrides={"kp": "5"}, out_dir=tmp_path, quiet=True)
    runs = load_runs(tmp_path)
    assert len(runs) == 2
    assert sorted(json.loads(s)["kp"] for s in runs["settings"]) == [5.0, 20.0]
    meta = json.loads((tmp_path / "runs.meta.json").read_text())
    env = meta["environments"][runs["env_id"].iloc[0]]
    assert env["packages"]["pin"] and env["cpu"]
    assert runs["commit"].iloc[0]


def test_malformed_commands_and_odd_statuses_are_error_rows(fakes, tmp_path):
    df = run_suite("bare,bad_info,odd,pinv_nullspace", "line", out_dir=tmp_path, quiet=True)
    by = df.set_index("method")
    assert (
        by.loc["bare", "status"] == "error"
        and "expected methods.base.Command" in by.loc["bare", "message"]
    )
    assert (
        by.loc["bad_info", "status"] == "error"
        and "dict of scalars" in by.loc["bad_info", "message"]
    )
    assert (
        by.loc["odd", "status"] == "error" and "not a runs.csv status" in by.loc["odd", "message"]
    )
    assert by.loc["pinv_nullspace", "status"] == "ok"
    assert len(load_runs(tmp_path)) == 4


def test_metrics_follow_design_definitions():
    sc = load_scenario("obstacle")
    res = run("pinv_nullspace", sc)
    tr = res.trace
    # recomputed from the end-effector and the reference, not from the runner's error column
    np.testing.assert_allclose(tr["t_s"], np.arange(len(tr)) * sc.dt)
    P = tr[["ee_x", "ee_y", "ee_z"]].to_numpy()
    e = np.linalg.norm(P - sc.reference.position(tr["t_s"].to_numpy()), axis=1)[1:]
    assert res.row["rms_error_m"] == pytest.approx(np.sqrt(np.mean(e**2)))
    assert res.row["final_error_m"] == pytest.approx(e[-1])
    p = tr[["ee_x", "ee_y", "ee_z"]].to_numpy()
    d = np.linalg.norm(p - np.array(sc.obstacles[0].center), axis=1) - sc.obstacles[0].radius
    assert res.row["min_obstacle_distance_m"] == pytest.approx(d[1:].min())
    assert res.row["steps"] == 1000 and res.row["dt_s"] == 0.01
    assert 0 <= res.row["deadline_miss_rate"] <= 1
    assert res.row["step_time_median_us"] > 0


def test_divergence_bound_ends_the_run(fakes):
    # a method that never moves falls behind the reference, past a tight bound
    import dataclasses

    sc = load_scenario("line")
    sc = dataclasses.replace(sc, success=dataclasses.replace(sc.success, diverge_error_m=0.05))
    res = run("boom", sc, overrides={"fail_at": 10**6})
    assert res.row["status"] == "diverged"
    assert "exceeds the bound 0.05 m" in res.row["message"]
    assert pd.notna(res.row["diverged_step"]) and res.row["steps"] < 1000


def test_measurement_noise_is_drawn_from_the_seed():
    sc = load_scenario("line_noisy")
    a = run("pinv_nullspace", sc, seed=1)
    b = run("pinv_nullspace", sc, seed=1)
    c = run("pinv_nullspace", sc, seed=2)
    np.testing.assert_array_equal(a.trace["ee_x"], b.trace["ee_x"])
    assert not np.array_equal(a.trace["ee_x"], c.trace["ee_x"])
    assert a.row["run_id"] != c.row["run_id"]
    clean = run("pinv_nullspace", load_scenario("line"), seed=1)
    assert clean.row["rms_error_m"] < a.row["rms_error_m"]


def test_a_run_that_makes_no_step_has_no_metrics(fakes):
    res = run("boom", load_scenario("obstacle"), overrides={"fail_at": 0})
    row = res.row
    assert row["status"] == "error" and row["steps"] == 0
    for key in ("rms_error_m", "final_error_m", "min_obstacle_distance_m", "step_time_median_us"):
        assert np.isnan(row[key]), key


def test_rows_merge_into_a_runs_csv_from_before_an_extension_column(tmp_path):
    run_suite("pinv_nullspace", "line", out_dir=tmp_path, quiet=True)
    old = pd.read_csv(tmp_path / "runs.csv").drop(columns=["tail_max_error_m"])
    old.to_csv(tmp_path / "runs.csv", index=False)
    run_suite("pinv_nullspace", "obstacle", out_dir=tmp_path, quiet=True)
    runs = load_runs(tmp_path).set_index("scenario")
    assert sorted(runs.index) == ["line", "obstacle"]
    assert np.isnan(runs.loc["line", "tail_max_error_m"])
    assert runs.loc["obstacle", "tail_max_error_m"] >= 0
