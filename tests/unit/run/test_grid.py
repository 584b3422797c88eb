"""Settings grids (issue 12, item 5): `--grid KEY=V1,V2,...` runs the product of its
values as ordinary rows, scoped like `--set`, checked before any run."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from mmbench.bench.cli.main import main
from mmbench.bench.errors import UsageError
from mmbench.bench.limits import MAX_GRID_POINTS, MAX_GRID_VALUES
from mmbench.bench.run.grid import parse_grid, settings_grid
from mmbench.bench.store import load_runs
from mmbench.methods.errors import MethodConfigError

BOTH = ["pinv_nullspace", "qp_ik"]


def points(variants, method, *keys):
    return [tuple(getattr(s, k) for k in keys) for m, s in variants if m == method]


def test_the_product_is_every_combination_first_key_slowest():
    grid = parse_grid(["kp=5,10,20", "solver=osqp,daqp"])
    variants = settings_grid({}, grid, ["qp_ik"])
    assert points(variants, "qp_ik", "kp", "solver") == [
        (5.0, "osqp"),
        (5.0, "daqp"),
        (10.0, "osqp"),
        (10.0, "daqp"),
        (20.0, "osqp"),
        (20.0, "daqp"),
    ]


def test_without_a_grid_one_settings_object_per_method_as_before():
    variants = settings_grid({"kp": "7"}, {}, BOTH)
    assert [m for m, _ in variants] == BOTH
    assert all(s.kp == 7.0 for _, s in variants)


def test_scoping_is_the_set_rule():
    variants = settings_grid({}, parse_grid(["qp_ik.kp=5,10"]), BOTH)
    assert points(variants, "pinv_nullspace", "kp") == [(20.0,)]  # its default, once
    assert points(variants, "qp_ik", "kp") == [(5.0,), (10.0,)]
    # a scoped key wins over an unscoped one, whichever flag gives it
    variants = settings_grid({"kp": "3"}, parse_grid(["qp_ik.kp=5,10"]), BOTH)
    assert points(variants, "pinv_nullspace", "kp") == [(3.0,)]
    assert points(variants, "qp_ik", "kp") == [(5.0,), (10.0,)]
    variants = settings_grid({"qp_ik.kp": "3"}, parse_grid(["kp=5,10"]), BOTH)
    assert points(variants, "pinv_nullspace", "kp") == [(5.0,), (10.0,)]
    assert points(variants, "qp_ik", "kp") == [(3.0,)]
    # combined with --set of another key
    variants = settings_grid({"qp_ik.solver": "daqp"}, parse_grid(["kp=5,10"]), BOTH)
    assert points(variants, "qp_ik", "kp", "solver") == [(5.0, "daqp"), (10.0, "daqp")]


@pytest.mark.parametrize(
    "sets,grid,error,fragment",
    [
        (
            {},
            ["solver=osqp,daqp"],
            MethodConfigError,
            "unknown setting 'solver' for method 'pinv_nullspace' (valid: ",
        ),
        (
            {},
            ["qp_ik.kp=5,fast"],
            MethodConfigError,
            "setting kp='fast' for qp_ik: must be a number",
        ),
        (
            {},
            ["nmpc_ms.horizon=5,10"],
            UsageError,
            "--grid nmpc_ms.horizon=5,10: method 'nmpc_ms' is not selected (pinv_nullspace, qp_ik)",
        ),
        ({"kp": "3"}, ["kp=5,10"], UsageError, "--set kp=3 and --grid kp=5,10: the same setting"),
        (
            {},
            ["kp=5,5.0"],
            UsageError,
            "--grid: kp=5 and kp=5.0 give pinv_nullspace the same settings",
        ),
    ],
)
def test_bad_grids_are_one_line_before_any_run(sets, grid, error, fragment):
    with pytest.raises(error) as info:
        settings_grid(sets, parse_grid(grid), BOTH)
    assert fragment in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize(
    "items,fragment",
    [
        (["kp"], "expected KEY=V1,V2,... (no empty value)"),
        (["kp="], "expected KEY=V1,V2,..."),
        (["=5,6"], "expected KEY=V1,V2,..."),
        (["kp=5,,10"], "no empty value"),
        (["kp=5,5"], "a value is repeated"),
        (["kp=5", "kp=10"], "--grid kp: given twice"),
        ([f"kp={','.join(map(str, range(MAX_GRID_VALUES + 1)))}"], f"at most {MAX_GRID_VALUES}"),
        ([f"kp=1,{'9' * 300}"], "at most 200 characters"),
    ],
)
def test_malformed_grid_options(items, fragment):
    with pytest.raises(UsageError, match="--grid") as info:
        parse_grid(items)
    assert fragment in str(info.value) and len(str(info.value)) < 200


def test_a_grid_too_large_is_refused():
    n = 40  # 40 ** 2 > MAX_GRID_POINTS
    assert n * n > MAX_GRID_POINTS
    values = ",".join(str(v) for v in range(1, n + 1))
    grid = parse_grid([f"kp={values}", f"k_obstacle={values}"])
    with pytest.raises(
        UsageError, match=f"1600 settings of pinv_nullspace.*at most {MAX_GRID_POINTS}"
    ):
        settings_grid({}, grid, ["pinv_nullspace"])


def test_bench_run_grid_rows(tmp_path, capsys):
    out = tmp_path / "out"
    args = [
        "run",
        "--method",
        "qp_ik",
        "--scenario",
        "obstacle",
        "--grid",
        "kp=5,10",
        "--grid",
        "solver=osqp,daqp",
        "--out",
        str(out),
    ]
    assert main(args) == 0
    runs = load_runs(out)
    got = sorted((json.loads(s)["kp"], json.loads(s)["solver"]) for s in runs["settings"])
    assert got == [(5.0, "daqp"), (5.0, "osqp"), (10.0, "daqp"), (10.0, "osqp")]
    assert runs["run_id"].is_unique and set(runs["scenario"]) == {"obstacle"}
    # rerun with --resume: every point already has its row
    assert main([*args, "--resume"]) == 0
    assert len(load_runs(out)) == 4


def test_bench_run_grid_on_a_family_with_seeds(tmp_path):
    out = tmp_path / "out"
    args = [
        "run",
        "--method",
        "pinv_nullspace",
        "--scenario",
        "lines",
        "--seed",
        "0-1",
        "--grid",
        "kp=5,10",
        "--out",
        str(out),
    ]
    assert main(args) == 0
    runs = load_runs(out)
    got = sorted((int(r.seed), json.loads(r.settings)["kp"]) for r in runs.itertuples())
    assert got == [(0, 5.0), (0, 10.0), (1, 5.0), (1, 10.0)]


@pytest.mark.slow
def test_a_bad_grid_exits_2_with_nothing_written(tmp_path):
    out = tmp_path / "out"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "mmbench.bench",
            "run",
            "--method",
            "qp_ik",
            "--scenario",
            "obstacle",
            "--grid",
            "kp=5,x",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and len(r.stderr.splitlines()) == 1
    assert r.stderr.startswith("bench: error: setting kp='x' for qp_ik: must be a number")
    assert not (out / "runs.csv").exists()


def test_run_help_documents_the_grid():
    from mmbench.bench.cli.run_cmd import HELP as RUN_HELP

    assert "--grid [METHOD.]KEY=V1,V2,..." in RUN_HELP[1]
    assert "--grid kp=5,10,20 --grid solver=osqp,daqp" in RUN_HELP[1]
