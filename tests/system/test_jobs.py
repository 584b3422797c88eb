"""`bench run --jobs N`: the trace policies, one-line option errors, and a kill -9 of the
parent loses only the runs in progress: `--resume` keeps every row saved before, once
each (that its rows equal a serial run's: `test_parallel_equal.py`)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from mmbench.bench.cli.main import main
from mmbench.bench.run.suite import run_suite
from mmbench.bench.store import load_runs, load_trace
from mmbench.bench.store.traces import WARMUP_STEPS
from tests.parallel_helpers import METHODS, SCENARIO


@pytest.mark.slow
def test_traces_policy(tmp_path):
    """--traces none keeps no trace file, failed only those of runs not a success."""
    run_suite(
        "pinv_nullspace",
        SCENARIO,
        seeds=(0, 1),
        out_dir=tmp_path / "n",
        jobs=2,
        traces="none",
        quiet=True,
    )
    runs = load_runs(tmp_path / "n")
    assert list(runs["trace"]) == ["", ""] and not any((tmp_path / "n" / "traces").glob("*"))
    run_suite(
        "pinv_nullspace", SCENARIO, seeds=(0,), out_dir=tmp_path / "f", traces="failed", quiet=True
    )
    row = load_runs(tmp_path / "f").iloc[0]
    assert bool(row["success"]) == (row["trace"] == "")


def test_timing_traces_keep_the_step_times_only(tmp_path):
    """--traces timing keeps every run's k, t_s and step_time_us: the same step times
    the row's step-time columns were computed from, and what the campaign pools."""
    run_suite("pinv_nullspace", SCENARIO, seeds=(0,), out_dir=tmp_path, traces="timing", quiet=True)
    row = load_runs(tmp_path).iloc[0]
    trace = load_trace(tmp_path, row)
    assert list(trace.columns) == ["k", "t_s", "step_time_us", "step_cpu_us"]
    assert len(trace) == int(row["steps"]) + 1
    steady = trace["step_time_us"].to_numpy()[1:][WARMUP_STEPS:]
    assert np.median(steady) == pytest.approx(float(row["step_time_median_us"]), rel=1e-9)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--jobs", "0"], "--jobs 0: must be at least 1"),
        (["--scheduler", "tcp://h:8786"], "--scheduler needs --executor dask"),
    ],
)
def test_bad_parallel_options_are_one_line(tmp_path, capsys, argv, message):
    code = main(
        ["run", "--method", "pinv_nullspace", "--scenario", "line", "--out", str(tmp_path), *argv]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0]


def _bench(out: Path, *extra: str, seeds: str = "0-7") -> list[str]:
    return [
        sys.executable,
        "-m",
        "mmbench.bench",
        "run",
        "--method",
        METHODS,
        "--scenario",
        SCENARIO,
        "--seed",
        seeds,
        "--jobs",
        "2",
        "--out",
        str(out),
        *extra,
    ]


def _rows_now(out: Path) -> int:
    try:
        return len(load_runs(out))
    except Exception:  # not written yet
        return 0


@pytest.mark.slow
def test_kill_9_of_jobs_2_then_resume_keeps_every_saved_row(tmp_path):
    psutil = pytest.importorskip("psutil")
    out = tmp_path / "out"
    proc = subprocess.Popen(_bench(out), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    left: list = []
    try:
        deadline = time.monotonic() + 120
        while _rows_now(out) < 4 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        helpers = psutil.Process(proc.pid).children(recursive=True)  # forkserver, workers
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        _, left = psutil.wait_procs(helpers, timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
        for p in left:  # (this test's own processes, ended whatever the verdict)
            p.kill()
    assert not left, f"processes left running after the kill: {left}"
    killed = proc.pid
    before = load_runs(out)
    assert 4 <= len(before) < 24, "the kill came too late to test anything"
    done = subprocess.run(_bench(out, "--resume"), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    after = load_runs(out)
    assert len(after) == 24 and after["run_id"].is_unique
    kept = after.set_index("run_id").loc[before["run_id"]].reset_index()
    assert kept[before.columns].equals(before.reset_index(drop=True))
    assert f"{len(before)} skipped" in done.stdout
    # the killed call's pool folder (its finished, unsaved runs) went with the next pool
    assert not list(Path(tempfile.gettempdir()).glob(f"mmbench-pool-{killed}-*"))


def _sigint(cmd: list[str], wait, timeout_s: float) -> tuple[int, str, list]:
    """Start `cmd`, call `wait(proc)`, send SIGINT: (exit status, stderr, the processes it
    had started by then)."""
    psutil = pytest.importorskip("psutil")
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        wait(proc)
        workers = psutil.Process(proc.pid).children(recursive=True)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=timeout_s)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, err, workers


def _none_left(workers: list) -> None:
    import psutil

    _, alive = psutil.wait_procs(workers, timeout=20)
    assert not alive, f"processes left running: {alive}"


@pytest.mark.slow
def test_ctrl_c_of_jobs_2_exits_130_ends_the_workers_and_saves_only_finished_runs(tmp_path):
    out = tmp_path / "out"

    def two_rows(proc):
        deadline = time.monotonic() + 120
        while _rows_now(out) < 2 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)

    code, err, workers = _sigint(_bench(out), two_rows, 60)
    assert code == 130, err
    assert "unfinished: no row for them" in err
    _none_left(workers)
    runs = load_runs(out)
    assert 2 <= len(runs) < 24 and runs["run_id"].is_unique
    assert (runs["steps"] == runs["steps_planned"]).all()  # each row a whole run


@pytest.mark.slow
@pytest.mark.parametrize("after_s", [0.2, 0.7, 1.2, 1.8, 2.5, 3.5])
def test_ctrl_c_at_any_moment_of_jobs_2_exits_130_with_one_line(tmp_path, after_s):
    """SIGINT `after_s` into a 96-run `bench run --jobs 2` (its imports take ~1.5 s here,
    its runs ~10 s): in the imports, while the pool starts, while workers send their
    results.  Each time: exit 130 within 30 s, `bench: interrupted` last and no
    traceback, no worker left, and only whole rows.  (A worker killed while it sent a
    result through the pool's pipe once left the pool's result thread waiting for ever.)"""
    out = tmp_path / "out"
    code, err, workers = _sigint(_bench(out, seeds="0-31"), lambda _: time.sleep(after_s), 30)
    assert code == 130, err
    assert "Traceback" not in err and err.strip().splitlines()[-1] == "bench: interrupted", err
    _none_left(workers)
    if _rows_now(out):
        runs = load_runs(out)
        assert runs["run_id"].is_unique and (runs["steps"] == runs["steps_planned"]).all()
