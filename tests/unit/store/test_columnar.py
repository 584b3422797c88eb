"""The columnar store (`bench run --store parquet`, issue 26 item 2): the same rows and
traces as runs.csv's, read by the report and `--resume`, a batch a part, nothing lost
when a writer is killed between parts, compaction that changes no row, and the
damaged-file rules of runs.csv (refused with the file and the row, never rewritten)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest

from mmbench.bench.cli.main import main as cli_main
from mmbench.bench.errors import ResultsError, UsageError
from mmbench.bench.report import build as report
from mmbench.bench.run.suite import run_suite
from mmbench.bench.store import columnar, columnar_writer, load_runs, load_trace
from mmbench.bench.store.columnar_compact import compact
from tests.parallel_helpers import assert_same_rows

pytest.importorskip("pyarrow")

METHODS, SCENARIO, SEEDS = "pinv_nullspace,qp_ik", "obstacle_field", (0, 1, 2)


def _run(out: Path, store: str | None, **kw) -> pd.DataFrame:
    return run_suite(METHODS, SCENARIO, seeds=SEEDS, out_dir=out, quiet=True, store=store, **kw)


@pytest.fixture(scope="module")
def csv_folder(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("csv")
    _run(out, "csv")
    return out


@pytest.fixture(scope="module")
def parquet_folder(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("parquet")
    _run(out, "parquet")
    return out


def _parts(folder: Path, kind: str) -> list[str]:
    return sorted(p.name for p in (folder / kind).glob("part-*.parquet"))


def test_the_columnar_store_holds_the_rows_and_traces_runs_csv_holds(csv_folder, parquet_folder):
    assert not (parquet_folder / "runs.csv").exists() and not (parquet_folder / "traces").exists()
    assert len(_parts(parquet_folder, columnar.ROWS_DIR)) == 1
    assert len(_parts(parquet_folder, columnar.TRACES_DIR)) == 1
    assert len(load_runs(parquet_folder)) == 6
    assert_same_rows(csv_folder, parquet_folder)  # every row, and every trace but timing


def _table_lines(md: str) -> list[str]:
    """The report's table rows without the step-time columns' cells (measured)."""
    return [
        "|".join(line.split("|")[:11])
        for line in md.splitlines()
        if line.startswith("| ") and ("pinv_nullspace" in line or "qp_ik" in line)
    ]


def test_a_process_pool_writes_the_same_store(csv_folder, tmp_path):
    """--jobs 2: the rows come from worker processes, the parent saves them alone."""
    out = tmp_path / "p"
    _run(out, "parquet", jobs=2)
    assert_same_rows(csv_folder, out)
    assert not list((out / columnar.ROWS_DIR).glob("journal-*"))  # flushed at the end


def test_the_report_reads_either_store_to_the_same_tables(csv_folder, parquet_folder, tmp_path):
    md_a = report.build_report(csv_folder, tmp_path / "a").markdown.read_text()
    md_b = report.build_report(parquet_folder, tmp_path / "b").markdown.read_text()
    lines = _table_lines(md_a)
    assert len(lines) >= 4 and lines == _table_lines(md_b)
    # the step times pooled from the traces: as many runs timed either way
    timed = [line.split("|")[-2].strip() for line in md_b.splitlines() if "| qp_ik " in line]
    assert "3" in timed


def test_resume_skips_the_rows_of_the_store(parquet_folder, tmp_path):
    out = tmp_path / "p"
    shutil.copytree(parquet_folder, out)
    df = _run(out, None, rerun=False)  # the folder's own store, chosen without --store
    assert df.empty and df.attrs["skipped"] == 6
    assert len(load_runs(out)) == 6


def test_a_part_holds_a_batch_and_a_rerun_is_its_newest_row(tmp_path, monkeypatch):
    monkeypatch.setattr(columnar_writer, "BATCH_RUNS", 4)
    out = tmp_path / "p"
    _run(out, "parquet")
    assert len(_parts(out, columnar.ROWS_DIR)) == 2  # 4 runs, then the last 2
    assert len(_parts(out, columnar.TRACES_DIR)) == 2
    first = load_runs(out)
    again = _run(out, None).set_index("run_id")  # a second writer, six rows again
    rows = load_runs(out).set_index("run_id")
    assert len(rows) == 6 and set(rows.index) == set(first["run_id"])
    # each run's row is the rerun's (its own creation time), not the first writer's
    assert (rows["created_utc"] == again.loc[rows.index, "created_utc"]).all()
    assert (rows["created_utc"] > first.set_index("run_id").loc[rows.index, "created_utc"]).all()
    for rid, row in rows.iterrows():
        row["run_id"] = rid
        assert row["trace"] == again.loc[rid, "trace"] and load_trace(out, row) is not None


def test_the_newest_row_wins_whatever_the_writers_names(tmp_path):
    """A writer that started first but saved a run last has that run's row."""
    out = tmp_path / "p"
    _run(out, "parquet")
    rows = load_runs(out)
    late = rows.iloc[[0]].copy()
    late["created_utc"] = "2999-01-01T00:00:00Z"
    late["message"] = "the later row"
    part = sorted((out / columnar.ROWS_DIR).glob("part-*"))[0]
    columnar.write_parquet(part.with_name("part-00000000T000000.000000-a-1-00000.parquet"), late)
    got = load_runs(out).set_index("run_id")
    assert got.loc[late["run_id"].iloc[0], "message"] == "the later row"
    assert len(got) == 6


def test_compact_waits_for_a_live_writer(parquet_folder, tmp_path):
    out = tmp_path / "p"
    shutil.copytree(parquet_folder, out)
    w = columnar_writer.Writer(out)
    w._take_lease()
    try:
        with pytest.raises(UsageError, match="held by a bench run still writing there"):
            compact(out)
    finally:
        w.close(None)  # nothing journaled: nothing to flush
    assert compact(out)[0] == 6


def test_compact_keeps_each_traces_columns_and_dtypes(tmp_path):
    """Whole traces and `--traces timing` ones in one folder: after compaction each run's
    trace has its own columns, in order, with their dtypes (a bool column stays bool)."""
    out = tmp_path / "p"
    _run(out, "parquet")
    run_suite("nmpc", SCENARIO, seeds=(0,), out_dir=out, quiet=True, traces="timing")
    rows = load_runs(out)
    before = {r["run_id"]: load_trace(out, r) for _, r in rows.iterrows()}
    assert {len(t.columns) for t in before.values()} > {4}
    compact(out)
    for _, r in load_runs(out).iterrows():
        pd.testing.assert_frame_equal(load_trace(out, r), before[r["run_id"]])


def test_a_killed_writer_loses_no_saved_run_and_compact_folds_it_in(
    parquet_folder, tmp_path, monkeypatch
):
    out = tmp_path / "p"
    shutil.copytree(parquet_folder, out)
    before = load_runs(out)
    # a second writer that saves two runs and dies before its part: journal and pending
    monkeypatch.setattr(columnar_writer, "close_writers", lambda layout: None)
    run_suite("lm_net", SCENARIO, seeds=(0, 1), out_dir=out, quiet=True)
    columnar_writer._WRITERS.clear()
    journals = list((out / columnar.ROWS_DIR).glob("journal-*.csv"))
    pending = list((out / columnar.TRACES_DIR / columnar.PENDING_DIR).glob("*.npz"))
    assert len(journals) == 1 and len(pending) == 2
    rows = load_runs(out)
    assert len(rows) == 8
    lm = rows[rows["method"] == "lm_net"]
    assert all(load_trace(out, r) is not None for _, r in lm.iterrows())
    traces_before = {r["run_id"]: load_trace(out, r) for _, r in rows.iterrows()}
    n_rows, n_traces, removed = compact(out)
    assert (n_rows, n_traces) == (8, 8) and removed == 1 + 1 + 1 + 2  # parts, journal, pending
    assert len(_parts(out, columnar.ROWS_DIR)) == 1 and len(_parts(out, columnar.TRACES_DIR)) == 1
    assert not list((out / columnar.ROWS_DIR).glob("journal-*"))
    after = load_runs(out)
    cols = [c for c in after.columns if c != "trace"]
    pd.testing.assert_frame_equal(
        after.set_index("run_id").sort_index()[cols[1:]],
        rows.set_index("run_id").sort_index()[cols[1:]],
    )
    for _, r in after.iterrows():
        pd.testing.assert_frame_equal(load_trace(out, r), traces_before[r["run_id"]])
    assert set(before["run_id"]) < set(after["run_id"])


def _damage_part(folder: Path, how: str) -> Path:
    part = folder / columnar.ROWS_DIR / _parts(folder, columnar.ROWS_DIR)[0]
    if how == "cut short":
        data = part.read_bytes()
        part.write_bytes(data[: len(data) // 2])
    else:
        frame = pd.read_parquet(part)
        if how == "unknown status":
            frame.loc[1, "status"] = "fine"
        elif how == "repeated run":
            frame.loc[1] = frame.loc[0]
        elif how == "seed of the wrong type":
            frame["seed"] = frame["seed"].astype(str)
        elif how == "missing column":
            frame = frame.drop(columns="status")
        frame.to_parquet(part, index=False)
    return part


@pytest.mark.parametrize(
    ("how", "said"),
    [
        ("cut short", "not a readable Parquet part"),
        ("unknown status", "row 2: status = 'fine': not one of ok"),
        ("repeated run", "row 2: the same run_id as an earlier row"),
        ("seed of the wrong type", "column 'seed' holds str, expected int64"),
        ("missing column", "missing columns status"),
    ],
)
def test_a_damaged_part_is_refused_with_its_file_and_row_and_left_as_it_is(
    parquet_folder, tmp_path, how, said, capsys
):
    out = tmp_path / "p"
    shutil.copytree(parquet_folder, out)
    part = _damage_part(out, how)
    data = part.read_bytes()
    with pytest.raises(ResultsError, match=str(part).replace(".", r"\.")) as err:
        load_runs(out)
    assert said in str(err.value)
    for argv in (["report", "--in", str(out)], ["compact", "--in", str(out)]):
        assert cli_main(argv) == 2
        assert said in capsys.readouterr().err
    code = cli_main(["run", "--method", "pinv_nullspace", "--scenario", "line", "--out", str(out)])
    assert code == 2 and said in capsys.readouterr().err
    assert part.read_bytes() == data  # never rewritten


def test_one_store_a_folder(csv_folder, parquet_folder, tmp_path, capsys):
    both = tmp_path / "both"
    shutil.copytree(parquet_folder, both)
    shutil.copy(csv_folder / "runs.csv", both / "runs.csv")
    with pytest.raises(ResultsError, match="holds both runs.csv and runs.parquet/"):
        load_runs(both)
    one = tmp_path / "one"
    shutil.copytree(csv_folder, one)
    argv = ["run", "--method", "pinv_nullspace", "--scenario", "line", "--store", "parquet"]
    assert cli_main([*argv, "--out", str(one)]) == 2
    assert "--store parquet: " in capsys.readouterr().err


def test_without_pyarrow_the_store_is_a_one_line_message(tmp_path, monkeypatch, capsys):
    import builtins

    real = builtins.__import__

    def no_pyarrow(name, *args, **kwargs):
        if name.startswith("pyarrow"):
            raise ImportError(name)
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pyarrow)
    argv = ["run", "--method", "pinv_nullspace", "--scenario", "line", "--store", "parquet"]
    assert cli_main([*argv, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "--store parquet needs pyarrow: pip install 'mmbench[parquet]'" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    with pytest.raises(UsageError):
        columnar.pyarrow_modules()
