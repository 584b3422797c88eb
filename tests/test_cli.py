"""The `bench` command: usage errors are one line on stderr, exit 2, no traceback."""

import subprocess
import sys

import pytest

from mmbench.bench.cli import main


def bench(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mmbench.bench", *args], capture_output=True, text=True, timeout=120
    )


@pytest.mark.parametrize(
    "args,fragment",
    [
        (["run", "--method", "nope", "--scenario", "line"], "unknown method 'nope' (available: "),
        (["run", "--method", "pinv_nullspace", "--scenario", "nope"], "unknown scenario 'nope'"),
        (
            ["run", "--method", "pinv_nullspace", "--scenario", "line", "--robot", "r2d2"],
            "unknown robot 'r2d2'",
        ),
        (
            ["run", "--method", "pinv_nullspace", "--scenario", "line", "--set", "kpp=1"],
            "unknown setting 'kpp'",
        ),
        (
            ["run", "--method", "pinv_nullspace", "--scenario", "line", "--set", "kp=fast"],
            "kp='fast'",
        ),
        (
            ["run", "--method", "pinv_nullspace", "--scenario", "line", "--set", "kp"],
            "expected KEY=VALUE",
        ),
        (["run", "--method", "pinv_nullspace", "--scenario", "missing.toml"], "missing.toml"),
        (["run", "--scenario", "line"], "required: --method"),
        (["frobnicate"], "invalid choice"),
        (["run", "--method", "pinv_nullspace", "--scenario", "line", "--seed", "3-1"], "range A-B"),
        (["run", "--method", "pinv_nullspace", "--scenario", "line", "--seed", "x"], "range A-B"),
        (
            ["run", "--method", "pinv_nullspace", "--scenario", "line", "--seed", "-1"],
            "non-negative integer",
        ),
        (
            ["run", "--method", "pinv_nullspace", "--scenario", "line", "--set", "kp=nan"],
            "finite number",
        ),
        (
            ["run", "--method", "pinv_nullspace", "--scenario", "line", "--out", "/dev/null"],
            "not a folder",
        ),
        (["perf", "--methods", "nope"], "unknown method 'nope'"),
        (["perf", "--repeats", "0"], "must be >= 1"),
        (["report", "--in", "/nonexistent_dir"], "/nonexistent_dir"),
    ],
)
def test_usage_errors_exit_2_with_one_line(args, fragment):
    r = bench(*args)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bench: error: ")
    assert fragment in lines[0]


def test_invalid_scenario_file_names_file_key_and_value(tmp_path, capsys):
    p = tmp_path / "typo.toml"
    p.write_text(
        'name = "typo"\nrobot = "paper_mm"\nduration = 1.0\ndt = 0.01\nobstacels = []\n'
        '[trajectory]\nkind = "line"\nstart = [1, 1, 0.2]\nend = [2, 2, 0.2]\n'
    )
    assert (
        main(["run", "--method", "pinv_nullspace", "--scenario", str(p), "--out", str(tmp_path)])
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert str(p) in err and "obstacels" in err and "unknown key" in err


def test_list_and_run(tmp_path, capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for heading in ("methods:", "scenarios:", "robots:"):
        assert heading in out
    assert "pinv_nullspace" in out and "obstacle_centered" in out and "paper_mm" in out
    assert (
        main(["run", "--method", "pinv_nullspace", "--scenario", "line", "--out", str(tmp_path)])
        == 0
    )
    out = capsys.readouterr().out
    assert "| pinv_nullspace | line" in out
    assert (tmp_path / "runs.csv").exists() and (tmp_path / "runs.meta.json").exists()


def test_several_seeds_are_several_rows(tmp_path, capsys):
    args = ["run", "--method", "pinv_nullspace", "--scenario", "line_noisy", "--seed", "0-1,5"]
    assert main([*args, "--out", str(tmp_path)]) == 0
    from mmbench.bench.results import load_runs

    runs = load_runs(tmp_path)
    assert sorted(runs["seed"]) == [0, 1, 5]
    assert runs["rms_error_m"].nunique() == 3  # the noise differs from seed to seed
    assert "| seed" in capsys.readouterr().out.replace("|   seed", "| seed")
