"""A real Dask cluster on localhost: `dask scheduler` and two `dask worker` processes
(separate processes, random ports), a campaign through `--executor dask --scheduler
ADDRESS`, one worker killed (SIGKILL, its whole process group) mid-campaign: every row
arrives once and equals the serial row, and every process the test started is gone."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from mmbench.bench.run.suite import run_suite
from mmbench.bench.store import load_runs
from mmbench.bench.store.runs_file import RUNS_FILE
from tests.parallel_helpers import METHODS, SCENARIO, assert_same_rows

# a cluster started, 30 runs twice; serial: its processes want the cores to themselves
pytestmark = [pytest.mark.slow, pytest.mark.serial]
SEEDS = tuple(range(10))
START_S = 60.0  # the scheduler's file and both workers, at most


def _dask() -> str:
    exe = shutil.which("dask") or str(Path(sys.executable).with_name("dask"))
    if not Path(exe).exists():
        pytest.skip("the dask command (distributed) is not installed")
    return exe


def _spawn(*args: str) -> subprocess.Popen[bytes]:
    """A process in its own session (so its whole group can be killed), silent."""
    return subprocess.Popen(
        args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )


def _until(what: str, ready, limit: float = START_S) -> None:
    end = time.monotonic() + limit
    while not ready():
        if time.monotonic() > end:
            raise AssertionError(f"the cluster: {what} not there after {limit:g} s")
        time.sleep(0.2)


@contextmanager
def cluster(folder: Path) -> Iterator[tuple[str, list[subprocess.Popen[bytes]]]]:
    """(scheduler address, the two workers' processes); everything ended on leaving."""
    pytest.importorskip("distributed")
    from distributed import Client

    dask, file = _dask(), folder / "scheduler.json"
    procs = [
        _spawn(dask, "scheduler", "--port", "0", "--no-dashboard", "--scheduler-file", str(file))
    ]
    try:
        _until("the scheduler's file", lambda: file.exists() and file.stat().st_size > 0)
        address = json.loads(file.read_text())["address"]
        workers = [
            _spawn(dask, "worker", address, "--nthreads", "1", "--no-dashboard", "--name", f"w{i}")
            for i in range(2)
        ]
        procs += workers
        with Client(address, timeout="20s") as client:
            _until("two workers", lambda: len(client.scheduler_info()["workers"]) == 2)
        yield address, workers
    finally:
        for p in procs:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait(timeout=30)


def _rows(out: Path) -> int:
    path = out / RUNS_FILE
    return max(0, len(path.read_text().splitlines()) - 1) if path.exists() else 0


def test_a_cluster_that_loses_a_worker_gives_every_row_once_equal_to_serial(tmp_path):
    serial = tmp_path / "serial"
    run_suite(METHODS, SCENARIO, seeds=SEEDS, out_dir=serial, quiet=True)
    out = tmp_path / "cluster"
    with cluster(tmp_path) as (address, workers):
        killed: list[int] = []

        def kill_one_mid_campaign() -> None:
            _until("the first rows", lambda: _rows(out) >= 3, limit=300)
            os.killpg(workers[0].pid, signal.SIGKILL)  # the worker and its nanny
            killed.append(_rows(out))

        killer = threading.Thread(target=kill_one_mid_campaign, daemon=True)
        killer.start()
        run_suite(
            METHODS,
            SCENARIO,
            seeds=SEEDS,
            out_dir=out,
            executor="dask",
            scheduler=address,
            quiet=True,
        )
        killer.join(timeout=60)
        assert killed and killed[0] < 3 * len(SEEDS), "the worker was not killed mid-campaign"
        assert workers[0].wait(timeout=30) is not None and workers[1].poll() is None
    runs = load_runs(out)
    assert len(runs) == 3 * len(SEEDS) and runs["run_id"].is_unique  # every row once
    assert_same_rows(serial, out)
    assert all(p.poll() is not None for p in workers)  # nothing left running
