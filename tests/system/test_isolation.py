"""Crashes and hangs isolated (`bench run --jobs N`, `--isolate`): a run whose worker
process dies (segfault, abort, the out-of-memory killer's SIGKILL) is a `crashed` row
with the signal, a run stuck past `--timeout` where no alarm reaches it is a `timeout`
row, its worker killed; the other runs go on in fresh workers and no worker is left."""

from __future__ import annotations

import multiprocessing as mp
from pathlib import Path

import pytest

from mmbench.bench.run.executors.pool import death
from mmbench.bench.run.suite import run_suite
from mmbench.bench.store import load_runs

pytestmark = pytest.mark.serial  # hang limits measured on the clock: .ci/run runs it alone

CRASHER = f"{Path(__file__).parents[1] / 'fake_methods.py'}:Crasher"


@pytest.mark.parametrize(
    "how, status, fragment",
    [
        ("segfault", "crashed", "its worker process was killed by SIGSEGV during the run"),
        ("abort", "crashed", "its worker process was killed by SIGABRT during the run"),
        ("killed", "crashed", "killed by SIGKILL (as the kernel's out-of-memory killer"),
        pytest.param(
            "hang", "timeout", "stuck in native code, its worker killed", marks=pytest.mark.slow
        ),  # the limit waited out: 3 s
    ],
)
def test_a_run_that_takes_its_worker_down_is_a_row_and_the_campaign_goes_on(
    tmp_path, short_scenario, how, status, fragment
):
    short = short_scenario.write(tmp_path, "short", 0.3)
    out = tmp_path / "out"
    # seed 1 crashes; seeds 0 and 2 of it and every pinv_nullspace run finish
    df = run_suite(
        "crasher,pinv_nullspace".replace("crasher", CRASHER),
        str(short),
        seeds=(0, 1, 2),
        overrides={"crasher.how": how, "crasher.seed_only": "1"},
        out_dir=out,
        jobs=2,
        timeout_s=1.0,
        quiet=True,
    )
    runs = load_runs(out)
    assert len(df) == len(runs) == 6  # every run a row, once
    bad = runs[runs["status"] != "ok"]
    assert len(bad) == 1, runs[["method", "seed", "status", "message"]]
    row = bad.iloc[0]
    assert (row["method"], int(row["seed"]), row["status"]) == ("crasher", 1, status)
    assert fragment in row["message"]
    assert not row["success"] and int(row["steps"]) == 0
    assert not mp.active_children()  # no worker left behind


def test_isolate_gives_jobs_1_the_same_isolation(tmp_path, short_scenario):
    short = short_scenario.write(tmp_path, "short", 0.3)
    df = run_suite(
        CRASHER,
        str(short),
        seeds=(0, 1),
        overrides={"crasher.how": "abort", "crasher.seed_only": "0"},
        out_dir=tmp_path / "out",
        isolate=True,
        quiet=True,
    )
    assert sorted(df["status"]) == ["crashed", "ok"]
    assert not mp.active_children()


def test_a_worker_s_death_is_told_by_its_signal_or_code():
    assert death(-11) == "its worker process was killed by SIGSEGV"
    assert death(3) == "its worker process exited with code 3"
    assert death(None) == "its worker process died"


@pytest.mark.slow
def test_on_dask_a_run_that_kills_its_workers_is_a_crashed_row(tmp_path, short_scenario):
    """The scheduler makes a task again when its worker dies; a batch that keeps killing
    them is made run by run, and the run that still does is `crashed`."""
    pytest.importorskip("distributed")
    short = short_scenario.write(tmp_path, "short", 0.3)
    df = run_suite(
        CRASHER,
        str(short),
        seeds=(0, 1, 2, 3),
        overrides={"crasher.how": "abort", "crasher.seed_only": "2"},
        out_dir=tmp_path / "out",
        executor="dask",
        jobs=2,
        quiet=True,
    )
    runs = load_runs(tmp_path / "out")
    assert len(df) == len(runs) == 4
    status = dict(zip(runs["seed"].astype(int), runs["status"], strict=True))
    assert status == {0: "ok", 1: "ok", 2: "crashed", 3: "ok"}
    assert "its Dask worker died during the run" in runs.set_index("seed").loc[2, "message"]
