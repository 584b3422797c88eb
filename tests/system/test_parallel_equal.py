"""`--jobs 2` rows equal `--jobs 1` rows, and a Dask LocalCluster's rows equal both, on 20
instances of the obstacle-field family for three methods: every column but timing and
provenance, and every trace column but the step times."""

from __future__ import annotations

from pathlib import Path

import pytest

from mmbench.bench.run.suite import run_suite
from mmbench.bench.store import load_runs
from tests.parallel_helpers import METHODS, assert_same_rows

FAMILY = "obstacle_field"  # 1 to 4 spheres near a random line: each seed a new instance
SEEDS = tuple(range(20))
RUNS = 3 * len(SEEDS)

pytestmark = pytest.mark.slow  # 60 runs three ways, worker processes and a LocalCluster


@pytest.fixture(scope="module")
def serial(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("jobs1")
    run_suite(METHODS, FAMILY, seeds=SEEDS, out_dir=out, quiet=True)
    return out


def test_serial_rows_are_distinct_instances(serial):
    runs = load_runs(serial)
    assert len(runs) == RUNS and set(runs["jobs"]) == {1}
    assert runs["scenario_sha256"].nunique() == len(SEEDS)


def test_jobs_2_rows_equal_jobs_1(serial, tmp_path):
    run_suite(METHODS, FAMILY, seeds=SEEDS, out_dir=tmp_path, jobs=2, quiet=True)
    assert_same_rows(serial, tmp_path)
    runs = load_runs(tmp_path)
    assert len(runs) == RUNS and set(runs["jobs"]) == {2}


def test_local_cluster_rows_equal_jobs_1(serial, tmp_path):
    pytest.importorskip("distributed")
    run_suite(METHODS, FAMILY, seeds=SEEDS, out_dir=tmp_path, executor="dask", jobs=2, quiet=True)
    assert_same_rows(serial, tmp_path)
    runs = load_runs(tmp_path)
    assert len(runs) == RUNS and set(runs["jobs"]) == {2}
