"""Issue 11, defects 2 and 4: every input has a documented limit (bench/limits.py), and a
value past it is one clear line and exit 2 before any run, never a traceback, an
overflow, a hang or a silently wrong row."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mmbench.bench import limits
from mmbench.bench.cli.main import main
from mmbench.bench.cli.options import max_steps_type, parse_sets
from mmbench.bench.errors import ScenarioError, UsageError
from mmbench.bench.scenario.cases import resolve_sources
from mmbench.bench.scenario.model import load_scenario, load_scenario_file, parse_scenario
from mmbench.bench.scenario.select import check_seeds, seed_type
from mmbench.bench.store import load_runs
from mmbench.methods.errors import MethodConfigError
from mmbench.methods.registry import make_settings


@pytest.fixture
def tiny(short_scenario):
    """`tiny(name, ...)`: the text of the short scenario 0.05 s long (5 steps), named
    "tiny" with no description unless told otherwise."""

    def text(name: str = "tiny", duration: float = 0.05, description: str = "", **values):
        return short_scenario.text(name, duration, description=description, **values)

    return text


def cli(capsys, *args: str) -> tuple[int, str, str]:
    """`bench ARGS` in process: exit status, stdout, stderr."""
    capsys.readouterr()
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(code: int, err: str, *fragments: str) -> None:
    assert code == 2, err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("bench: error: "), err
    assert "Traceback" not in err
    for f in fragments:
        assert f in lines[0], (f, lines[0])


def run_args(scenario: str, out: Path, *more: str) -> list[str]:
    return ["run", "--method", "pinv_nullspace", "--scenario", scenario, "--out", str(out), *more]


# --- defect 2: rows lost or stored wrong ----------------------------------------------


def test_two_files_with_one_name_are_a_usage_error_naming_both(tiny, tmp_path, capsys):
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text(tiny("same"))
    b.write_text(tiny("same", description="another file"))
    out = tmp_path / "out"
    code, _, err = cli(capsys, *run_args(f"{a},{b}", out))
    assert_one_line_error(code, err, str(a), str(b), "'same'")
    assert not (out / "runs.csv").exists()


def test_the_same_file_twice_runs_once(tiny, tmp_path):
    a = tmp_path / "a.toml"
    a.write_text(tiny("same"))
    assert [sc.name for sc in resolve_sources(f"{a},{a},line")] == ["same", "line"]


@pytest.mark.parametrize(
    "seed,fragment",
    [
        ("9223372036854775808", "<= 4294967295"),  # was stored as -9223372036854775808
        ("99999999999999999999", "<= 4294967295"),  # was a traceback after the run
        ("4294967296", "<= 4294967295"),
        ("0-999999999", "1000000000 seeds; at most 10000"),  # was 10^9 seeds until killed
        ("0-5000,6000-11000", "10002 seeds; at most 10000"),
        ("1" * 5000, "<= 4294967295"),
    ],
)
def test_seeds_out_of_range_or_too_many_are_refused_before_any_run(
    tmp_path, capsys, seed, fragment
):
    out = tmp_path / "out"
    t0 = time.perf_counter()
    code, _, err = cli(capsys, *run_args("line", out, "--seed", seed))
    assert time.perf_counter() - t0 < 10  # no list of a billion seeds is built
    assert_one_line_error(code, err, "--seed", fragment)
    assert not out.exists()  # nothing computed, no orphaned trace


def test_seed_limits_at_their_edges():
    assert seed_type("4294967295") == (limits.MAX_SEED,)
    assert len(seed_type("0-9999")) == limits.MAX_SEEDS
    assert seed_type("3-5,4-7,1") == (3, 4, 5, 6, 7, 1)  # overlaps counted once
    assert len(seed_type("0-9999,0-9999")) == limits.MAX_SEEDS
    for bad in ("-1", "+1", "1.5", "", "3-1", "\u0663"):
        with pytest.raises(UsageError, match="non-negative integer"):
            seed_type(bad)
    for bad in ([], [2**63], [-1], [0.5], list(range(limits.MAX_SEEDS + 1))):
        with pytest.raises(UsageError):
            check_seeds(bad)


def test_resume_reruns_a_row_whose_scenario_file_changed(tiny, tmp_path, capsys):
    sc = tmp_path / "t.toml"
    sc.write_text(tiny("t"))
    out = tmp_path / "out"
    assert cli(capsys, *run_args(str(sc), out, "--seed", "0,1"))[0] == 0
    first = load_runs(out).set_index("seed")["scenario_sha256"]

    # unchanged: both rows kept, nothing rerun
    code, _, err = cli(capsys, *run_args(str(sc), out, "--seed", "0,1", "--resume"))
    assert code == 0 and "different scenario file" not in err

    sc.write_text(tiny("t", description="edited since"))
    code, _, err = cli(
        capsys, *run_args(str(sc), out, "--seed", "0,1", "--resume", "--keep-changed")
    )
    assert code == 0 and "different scenario file" not in err
    assert load_runs(out).set_index("seed")["scenario_sha256"].equals(first)

    code, _, err = cli(capsys, *run_args(str(sc), out, "--seed", "0,1", "--resume"))
    assert code == 0
    notes = [line for line in err.splitlines() if "different scenario file" in line]
    assert len(notes) == 2 and all(n.startswith("bench: note: ") for n in notes), err
    now = load_runs(out)
    assert len(now) == 2 and (now["scenario_sha256"] != first.iloc[0]).all()


# --- defect 4: limits on every input --------------------------------------------------


@pytest.mark.parametrize(
    "old,new,key,fragment",
    [
        ("duration = 0.05", "duration = 1" + "0" * 400, "duration", "in (0, 3600] s"),
        ("duration = 0.05", "duration = 1e9", "duration", "in (0, 3600] s"),
        ("duration = 0.05", "duration = 1e5", "duration", "in (0, 3600] s"),
        ("dt = 0.01", "dt = 1e-7", "dt", "in [0.0001, 1] s"),
        ("dt = 0.01", "dt = 2.0", "dt", "in [0.0001, 1] s"),
        ('name = "tiny"', 'name = "' + "t" * 5000 + '"', "name", "[a-z0-9_]{1,64}"),
        ('name = "tiny"', 'name = "' + "t" * 65 + '"', "name", "[a-z0-9_]{1,64}"),
        ('name = "tiny"', 'name = "t\\n"', "name", "[a-z0-9_]{1,64}"),
        ('description = ""', 'description = "two\\nlines"', "description", "one line"),
        ('description = ""', 'description = "' + "d" * 301 + '"', "description", "at most 300"),
        (
            "start = [1.0, 1.0, 0.2]",
            "start = [1e4, 1.0, 0.2]",
            "trajectory.start[0]",
            "[-1000, 1000] m",
        ),
        (
            "end = [1.02, 1.02, 0.2015]",
            "end = [1.02, 1.02, -1e300]",
            "trajectory.end[2]",
            "[-1000, 1000] m",
        ),
    ],
)
def test_numbers_names_and_strings_have_ranges(tiny, old, new, key, fragment):
    text = tiny().replace(old, new)
    assert text != tiny()
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "x.toml")
    msg = str(info.value)
    assert info.value.key == key and fragment in msg and "\n" not in msg
    assert len(msg) < 300  # a 5000-character value is shown shortened


def test_a_value_that_is_long_is_kept_whole_as_evidence(tiny):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(tiny().replace('"tiny"', '"' + "t" * 5000 + '"'), "x.toml")
    assert info.value.value == "t" * 5000 and "(5002 characters)" in str(info.value)


TRAJECTORY = 'kind = "line"\nstart = [1.0, 1.0, 0.2]\nend = [1.1, 1.05, 0.2]\n'


@pytest.mark.parametrize(
    "trajectory_and_more,key,fragment",
    [
        (
            'kind = "circle"\ncenter = [0, 0, 0.3]\nradius = 0.0\n',
            "trajectory.radius",
            "(0, 100] m",
        ),
        (
            'kind = "circle"\ncenter = [0, 0, 0.3]\nradius = 101\n',
            "trajectory.radius",
            "(0, 100] m",
        ),
        (
            'kind = "circle"\ncenter = [0, 0, 0.3]\nradius = 1\nturns = 1e6\n',
            "trajectory.turns",
            "(0, 1000]",
        ),
        ('kind = "waypoints"\npoints = []\n', "trajectory.points", "2 to 10000"),
        ('kind = "waypoints"\npoints = [[1, 1, 0.2]]\n', "trajectory.points", "2 to 10000"),
        (
            TRAJECTORY + "[[obstacles]]\ncenter = [1, 1, 1]\nradius = 1e3\n",
            "obstacles[0].radius",
            "(0, 100]",
        ),
        (TRAJECTORY + "[safety]\nee_radius = 1e9\n", "safety.ee_radius", "[0, 100] m"),
        (TRAJECTORY + "[noise]\njoints = 1e3\n", "noise.joints", "[0, 10]"),
        (TRAJECTORY + "[success]\nfinal_error_m = 1e300\n", "success.final_error_m", "[0, 1000] m"),
        (TRAJECTORY + "[success]\ndiverge_error_m = 0\n", "success.diverge_error_m", "(0, 1000] m"),
        (TRAJECTORY + "[initial]\nbase = [0, 0, 1e4]\narm = [0, 0, 0]\n", "initial.base[2]", "rad"),
        (
            TRAJECTORY + "[[obstacles]]\ncenter = [1, 1, 1]\nradius = 0.1\n" * 101,
            "obstacles",
            "0 to 100",
        ),
    ],
)
def test_every_table_has_its_ranges(tiny, trajectory_and_more, key, fragment):
    head = tiny().split("[trajectory]")[0]
    with pytest.raises(ScenarioError) as info:
        parse_scenario(head + "[trajectory]\n" + trajectory_and_more, "x.toml")
    assert info.value.key == key and fragment in str(info.value)


def test_the_number_of_steps_is_limited_and_settable(tiny, tmp_path, capsys):
    long = tiny("long", duration=3600.0, end=[5.0, 5.0, 0.5])  # 360 000 steps
    with pytest.raises(
        ScenarioError,
        match=r"duration = 3600.0: .*360000 steps; at most 200000 \(bench run --max-steps N",
    ):
        parse_scenario(long, "x.toml")
    assert parse_scenario(long, "x.toml", max_steps=360_000).steps == 360_000
    p = tmp_path / "long.toml"
    p.write_text(long)
    assert resolve_sources(str(p), max_steps=400_000)[0].steps == 360_000
    code, _, err = cli(capsys, *run_args(str(p), tmp_path / "out"))
    assert_one_line_error(code, err, "360000 steps; at most 200000")
    code, _, err = cli(capsys, *run_args(str(p), tmp_path / "out", "--max-steps", "1000"))
    assert_one_line_error(code, err, "at most 1000")
    for bad in ("0", "x", "1e6", str(limits.MAX_STEPS_CEILING + 1), "9" * 5000):
        with pytest.raises(UsageError, match=r"--max-steps .*\[1, 10000000\]"):
            max_steps_type(bad)
    assert max_steps_type("1000") == 1000


@pytest.mark.parametrize(
    "text,fragment",
    [
        ("a = " + "[" * 100_000 + "]" * 100_000, "nested too deeply"),  # was a RecursionError
        ("a = " + "{b = " * 3000 + "1" + "}" * 3000, "nested too deeply"),
        ("duration = 1" + "0" * 5000, "not valid TOML: Exceeds the limit (4300 digits)"),
    ],
)
def test_what_tomllib_itself_cannot_take_is_a_file_error(text, fragment):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "x.toml")
    assert str(info.value).startswith("x.toml: ") and fragment in str(info.value)
    assert info.value.key is None and "\n" not in str(info.value)


def test_files_that_are_too_big_or_not_regular_are_refused_before_reading(tiny, tmp_path):
    big = tmp_path / "big.toml"
    big.write_text(tiny() + "#" * limits.MAX_SCENARIO_BYTES)
    with pytest.raises(ScenarioError, match=r"big.toml: is \d+ bytes; at most 1048576"):
        load_scenario_file(big)
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    with pytest.raises(ScenarioError, match="folder.toml: is a folder"):
        load_scenario_file(folder)
    with pytest.raises(ScenarioError, match="/dev/null: is not a regular file"):
        load_scenario_file(Path("/dev/null"))
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    with pytest.raises(ScenarioError, match="fifo.toml: is not a regular file"):
        load_scenario_file(fifo)  # opened without blocking: no writer needed to return


@pytest.mark.slow
def test_a_fifo_scenario_ends_the_command_at_once(tmp_path):
    """The real command, as a user runs it: a FIFO used to block forever."""
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    proc = subprocess.run(
        [sys.executable, "-m", "mmbench.bench", *run_args(str(fifo), tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert_one_line_error(proc.returncode, proc.stderr, "fifo.toml: is not a regular file")


@pytest.mark.parametrize(
    "scenario,fragment",
    [
        ("x" * 300, "unknown scenario 'xxxxxxxx"),  # was OSError: File name too long
        ("x" * 300 + ".toml", "File name too long"),
        ("Line", "a name matches [a-z0-9_]{1,64}"),
        ("li ne", "unknown scenario 'li ne'"),
    ],
)
def test_scenario_arguments_that_cannot_be_names_or_paths(tmp_path, capsys, scenario, fragment):
    code, _, err = cli(capsys, *run_args(scenario, tmp_path / "out"))
    assert_one_line_error(code, err, fragment)
    assert len(err) < 600


@pytest.mark.parametrize(
    "method,setting,fragment",
    [
        ("lm_net", "iterations=100000000", "iterations = 100000000 must be in [1, 1000]"),
        ("lm_net", "iterations=" + "9" * 30, "must be an integer within +-(2**63 - 1)"),
        ("nmpc_ms", "horizon=100000", "horizon = 100000 must be in [1, 200]"),
        ("nmpc_ms", "max_iter=100000", "max_iter = 100000 must be in [0, 1000]"),
        ("nmpc_ipopt", "ipopt_max_iter=10000000", "must be in [0, 10000]"),
        ("qp_ik", "max_iter=100000000", "max_iter = 100000000 must be in [1, 100000]"),
        ("qp_ik", "solver=" + "s" * 150, "solver = 'sss"),
        ("pinv_nullspace", "kp=" + "1" * 400, "at most 200 characters"),
        ("pinv_nullspace", "kp=1e400", "finite number"),
    ],
)
def test_settings_have_upper_limits(tmp_path, capsys, method, setting, fragment):
    t0 = time.perf_counter()
    args = [
        "run",
        "--method",
        method,
        "--scenario",
        "line",
        "--out",
        str(tmp_path),
        "--set",
        setting,
    ]
    code, _, err = cli(capsys, *args)
    assert time.perf_counter() - t0 < 30  # refused up front, never run for minutes
    assert_one_line_error(code, err, fragment)
    assert len(err) < 400


def test_settings_limits_in_the_api_and_defaults_unchanged():
    with pytest.raises(MethodConfigError, match=r"iterations=<1329-bit int>"):
        make_settings("lm_net", {"iterations": 10**400})
    with pytest.raises(MethodConfigError, match="must be a number"):
        make_settings("pinv_nullspace", {"kp": 10**400})
    assert make_settings("lm_net", {"iterations": 1000}).iterations == 1000
    assert make_settings("nmpc_ms", {"horizon": 200}).horizon == 200
    # the defaults are inside the new limits (the default suite's numbers do not move)
    for name in ("lm_net", "lm_net_paper", "nmpc_ms", "nmpc_ipopt", "qp_ik", "pinv_nullspace"):
        make_settings(name)


def test_set_values_are_bounded_in_length():
    assert parse_sets(["kp=" + "1" * 200]) == {"kp": "1" * 200}
    with pytest.raises(UsageError, match="at most 200 characters"):
        parse_sets(["kp=" + "1" * 201])
    with pytest.raises(UsageError, match="at most 200 characters"):
        parse_sets(["k" * 201 + "=1"])


def test_every_shipped_scenario_is_within_the_limits():
    from mmbench.bench.scenario.model import scenario_names

    for name in scenario_names():
        sc = load_scenario(name)
        assert sc.steps <= limits.MAX_STEPS and limits.NAME_RE.match(sc.name)


def test_the_limits_are_documented_in_the_help(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    text = capsys.readouterr().out
    for fragment in (
        "limits (",
        "at most 1 MiB",
        "[a-z0-9_]{1,64}",
        "--max-steps N",
        "--keep-changed",
    ):
        assert fragment in text, fragment
