"""`bench run --executor dask`: runs go in batches; without `distributed` installed it is
one line with the install hint (that a LocalCluster's rows equal a serial run's:
`test_parallel_equal.py`)."""

from __future__ import annotations

import sys

from mmbench.bench.cli.main import main
from mmbench.bench.run.executors.dask_ import batch_size


def test_runs_go_in_batches():
    assert batch_size(12, 2) == 2
    assert batch_size(10_000, 2) == 32  # 313 tasks, not 10 000
    assert batch_size(1, 8) == 1


def test_missing_distributed_is_one_line_with_the_hint(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed: ImportError
    code = main(
        [
            "run",
            "--method",
            "pinv_nullspace",
            "--scenario",
            "line",
            "--executor",
            "dask",
            "--out",
            str(tmp_path),
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "dask.distributed" in err[0] and "pip install 'mmbench[dask]'" in err[0]
    assert not (tmp_path / "runs.csv").exists()
