"""runs.csv grows by appending rows with new keys (a save's cost does not grow with the
table), and holds exactly what a full merge would: the same rows, once each, whoever
wrote the file last; trace files: .npz, and the old .csv.gz still read."""

from __future__ import annotations

import multiprocessing as mp

import numpy as np
import pandas as pd
import pytest

from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import load_scenario
from mmbench.bench.store import load_runs, runs_append, save_runs
from mmbench.bench.store.runs_file import RUNS_FILE, run_id
from mmbench.bench.store.traces import load_trace, read_trace_file, save_trace


def _rows(n: int, first_seed: int = 0, rms: float = 0.001) -> pd.DataFrame:
    sc = load_scenario("line")
    res = run("pinv_nullspace", sc)
    base = pd.DataFrame([res.row] * n)
    base["seed"] = np.arange(first_seed, first_seed + n)
    base["run_id"] = [
        run_id(r.method, r.settings, r.scenario, r.robot, r.seed) for r in base.itertuples()
    ]
    base["rms_error_m"] = rms
    return base


def _by_id(df: pd.DataFrame) -> pd.DataFrame:
    return df.set_index("run_id").sort_index()


def test_appends_equal_a_full_merge(tmp_path):
    rows = _rows(6)
    for i in range(6):  # one save per row, as bench run makes them
        save_runs(tmp_path / "a", rows.iloc[[i]])
    runs_append.forget(tmp_path / "a" / RUNS_FILE)
    save_runs(tmp_path / "b", rows)  # one full write
    a, b = load_runs(tmp_path / "a"), load_runs(tmp_path / "b")
    assert list(a["seed"]) == [0, 1, 2, 3, 4, 5]  # appended, in save order
    pd.testing.assert_frame_equal(_by_id(a), _by_id(b))


def test_a_replaced_key_rewrites_and_keeps_one_row(tmp_path):
    save_runs(tmp_path, _rows(3))
    save_runs(tmp_path, _rows(1, first_seed=1, rms=0.5))  # same key as seed 1
    runs = load_runs(tmp_path)
    assert len(runs) == 3 and runs["run_id"].is_unique
    assert runs.set_index("seed").loc[1, "rms_error_m"] == 0.5


def _save_elsewhere(folder, rows) -> None:
    save_runs(folder, rows)


@pytest.mark.slow
def test_a_file_another_process_wrote_is_read_again(tmp_path):
    save_runs(tmp_path, _rows(2))
    other = mp.get_context("spawn").Process(
        target=_save_elsewhere, args=(tmp_path, _rows(2, first_seed=2))
    )
    other.start()
    other.join()
    assert other.exitcode == 0
    save_runs(tmp_path, _rows(1, first_seed=2, rms=0.25))  # the other's key: replaced
    runs = load_runs(tmp_path)
    assert sorted(runs["seed"]) == [0, 1, 2, 3] and runs["run_id"].is_unique
    assert runs.set_index("seed").loc[2, "rms_error_m"] == 0.25


def test_a_file_without_the_jobs_column_reads_as_serial_and_gains_it(tmp_path):
    save_runs(tmp_path, _rows(2))
    runs_append.forget(tmp_path / RUNS_FILE)
    old = pd.read_csv(tmp_path / RUNS_FILE, dtype=str, keep_default_na=False)
    old.drop(columns="jobs").to_csv(tmp_path / RUNS_FILE, index=False)
    assert list(load_runs(tmp_path)["jobs"]) == [1, 1]
    save_runs(tmp_path, _rows(1, first_seed=5))
    assert "jobs" in pd.read_csv(tmp_path / RUNS_FILE, nrows=0).columns
    assert len(load_runs(tmp_path)) == 3


def test_trace_npz_round_trip_and_old_csv_gz(tmp_path):
    res = run("pinv_nullspace", load_scenario("line"))
    rel = save_trace(tmp_path, "abc", res.trace)
    assert rel == "traces/abc.npz"
    back = load_trace(tmp_path, pd.Series({"trace": rel}))
    pd.testing.assert_frame_equal(back, res.trace)  # every column, dtype and bit
    res.trace.to_csv(tmp_path / "old.csv.gz", index=False, float_format="%.9g")
    old = read_trace_file(tmp_path / "old.csv.gz")
    assert list(old.columns) == list(res.trace.columns)
    np.testing.assert_allclose(old["error_m"], res.trace["error_m"], rtol=1e-8)


def test_environments_of_rows_made_elsewhere_are_recorded(tmp_path):
    from mmbench.bench.store import read_meta

    rows = _rows(1)
    rows["env_id"] = "remote000001"
    save_runs(tmp_path, rows, {"remote000001": {"python": "3.12.1", "packages": {}}})
    envs = read_meta(tmp_path)["environments"]
    assert envs["remote000001"]["python"] == "3.12.1" and len(envs) == 2
