"""`bench run --executor dask`: a LocalCluster makes the rows a serial run makes; without
`distributed` installed it is one line with the install hint."""

from __future__ import annotations

import sys

import pytest

from mmbench.bench.cli import main
from mmbench.bench.executors.dask_ import batch_size
from mmbench.bench.results import load_runs
from mmbench.bench.suite import run_suite
from tests.parallel_helpers import METHODS, SCENARIO, assert_same_rows

SEEDS = tuple(range(4))


def test_local_cluster_rows_equal_a_serial_run(tmp_path):
    pytest.importorskip("distributed")
    run_suite(METHODS, SCENARIO, seeds=SEEDS, out_dir=tmp_path / "serial", quiet=True)
    run_suite(METHODS, SCENARIO, seeds=SEEDS, out_dir=tmp_path / "dask", executor="dask",
              jobs=2, quiet=True)  # fmt: skip
    assert_same_rows(tmp_path / "serial", tmp_path / "dask")
    assert set(load_runs(tmp_path / "dask")["jobs"]) == {2}


def test_runs_go_in_batches():
    assert batch_size(12, 2) == 2
    assert batch_size(10_000, 2) == 32  # 313 tasks, not 10 000
    assert batch_size(1, 8) == 1


def test_missing_distributed_is_one_line_with_the_hint(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed: ImportError
    code = main(["run", "--method", "pinv_nullspace", "--scenario", "line", "--executor", "dask",
              "--out", str(tmp_path)])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "dask.distributed" in err[0] and "pip install 'mmbench[dask]'" in err[0]
    assert not (tmp_path / "runs.csv").exists()
