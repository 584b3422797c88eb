"""The `bench` command: usage errors are one line on stderr, exit 2, no traceback; the
conventions (version, help with examples, one flag name per concept, a closed pipe)."""

import re
import subprocess
import sys

import pytest

from mmbench.bench.cli.main import main
from mmbench.bench.errors import UsageError


def bench(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mmbench.bench", *args], capture_output=True, text=True, timeout=120
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    "args,fragment",
    [
        (["run", "--method", "nope", "--scenario", "line"], "unknown method 'nope' (available: "),
        (
            ["run", "--method", "nmpc_rti", "--scenario", "line"],
            "unknown method 'nmpc_rti': it is nmpc since 2026-12-22 (the old nmpc is nmpc_ms)",
        ),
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
    from mmbench.bench.store import load_runs

    runs = load_runs(tmp_path)
    assert sorted(runs["seed"]) == [0, 1, 5]
    assert runs["rms_error_m"].nunique() == 3  # the noise differs from seed to seed
    assert "| seed" in capsys.readouterr().out.replace("|   seed", "| seed")


# --- conventions: version, bare command, flag names, help, clean messages ----------


SUBCOMMANDS = ("list", "run", "perf", "report", "compact", "scenario", "new", "check")


def _subparsers() -> dict:
    import argparse

    from mmbench.bench.cli.main import build_parser

    (action,) = (a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


@pytest.mark.slow
def test_version_comes_from_the_installed_metadata():
    from importlib import metadata

    r = bench("--version")
    assert r.returncode == 0 and r.stderr == ""
    assert r.stdout.strip() == f"bench (mmbench) {metadata.version('mmbench')}"
    assert re.fullmatch(r"bench \(mmbench\) \d+\.\d+\.\d+\S*", r.stdout.strip())


@pytest.mark.slow
def test_bare_bench_prints_the_help_and_exits_0():
    r = bench()
    assert r.returncode == 0 and r.stderr == ""
    assert r.stdout.startswith("usage: bench")
    assert all(name in r.stdout for name in SUBCOMMANDS)


def test_every_subcommand_is_registered():
    """Imported directly: a subcommand is never dropped because its import failed."""
    assert tuple(_subparsers()) == SUBCOMMANDS


@pytest.mark.parametrize("flag", ["--method", "--methods"])
def test_method_flag_and_its_alias_on_run_and_perf(flag):
    from mmbench.bench.cli.main import build_parser

    parser = build_parser()
    args = parser.parse_args(["run", flag, "qp_ik,nmpc_ms", "--scenario", "line"])
    assert args.method == "qp_ik,nmpc_ms"
    args = parser.parse_args(["perf", flag, "pinv_nullspace"])
    assert args.methods == "pinv_nullspace"
    assert parser.parse_args(["perf"]).methods == "all"


@pytest.mark.slow
@pytest.mark.parametrize("name", SUBCOMMANDS)
def test_every_subcommand_help_has_a_description_and_examples(name):
    r = bench(name, "--help")
    assert r.returncode == 0, r.stderr
    head, _, examples = r.stdout.partition("\nexamples:\n")
    description = head.split("\n\n")[1]  # after the usage block
    assert len(description.split()) >= 10 and not description.startswith("options")
    lines = [ln for ln in examples.splitlines() if ln.startswith(f"  bench {name}")]
    assert 2 <= len(lines) <= 3, examples
    assert max(len(ln) for ln in r.stdout.splitlines()) <= 80


@pytest.mark.slow
def test_run_help_shows_examples_and_documents_set_scoping():
    out = bench("run", "--help").stdout
    assert "examples:\n  bench run --method " in out
    assert "--set METHOD.KEY=VALUE  applies to METHOD only" in out
    assert "--set KEY=VALUE         applies to every selected method" in out


def test_the_documented_examples_parse():
    from mmbench.bench.cli.main import build_parser
    from mmbench.bench.cli.run_cmd import HELP as RUN_HELP

    parser = build_parser()
    examples = RUN_HELP[1].partition("examples:\n")[2].replace("\\\n", " ")
    for line in examples.splitlines():
        args = parser.parse_args(line.split()[1:])
        assert args.command == "run"


def test_set_scoping_is_the_documented_rule():
    from mmbench.bench.run.grid import settings_grid
    from mmbench.methods.errors import MethodConfigError

    def method_settings(overrides, methods):
        return dict(settings_grid(overrides, {}, methods))

    both = ["pinv_nullspace", "qp_ik"]
    for overrides in ({"pinv_nullspace.kp": "7", "kp": "5"}, {"kp": "5", "pinv_nullspace.kp": "7"}):
        s = method_settings(overrides, both)
        assert s["pinv_nullspace"].kp == 7.0 and s["qp_ik"].kp == 5.0
    with pytest.raises(
        MethodConfigError, match="unknown setting 'solver' for method 'pinv_nullspace'"
    ):
        method_settings({"solver": "daqp"}, both)  # qp_ik has it, pinv_nullspace does not
    assert method_settings({"qp_ik.solver": "daqp"}, both)["qp_ik"].solver == "daqp"
    with pytest.raises(UsageError, match="method 'nmpc_ms' is not selected"):
        method_settings({"nmpc_ms.horizon": "5"}, both)


@pytest.mark.slow
@pytest.mark.parametrize(
    "text,fragment",
    [("name = \n", "not valid TOML: "), (b"name = '\xff'\n", "not UTF-8 text")],
)
def test_a_broken_file_is_one_clean_line(tmp_path, text, fragment):
    p = tmp_path / "broken.toml"
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    r = bench("run", "--method", "pinv_nullspace", "--scenario", str(p), "--out", str(tmp_path))
    assert r.returncode == 2
    assert r.stderr.startswith(f"bench: error: {p}: {fragment}")
    assert "(file)" not in r.stderr and "(TOML)" not in r.stderr and " = '" not in r.stderr


@pytest.mark.slow
def test_a_missing_file_is_one_clean_line(tmp_path):
    p = tmp_path / "missing.toml"
    r = bench("run", "--method", "pinv_nullspace", "--scenario", str(p))
    assert r.returncode == 2
    assert r.stderr.startswith(f"bench: error: {p}: cannot read: No such file or directory (")
    assert "(file)" not in r.stderr


def _with_stdout_closed_early(*args: str) -> tuple[int, str]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "mmbench.bench", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    proc.stdout.close()  # before the command prints anything
    err = proc.stderr.read()
    return proc.wait(timeout=120), err


@pytest.mark.slow
def test_a_closed_pipe_ends_quietly():
    """`bench list | head -3`: the reader leaves early; no traceback, SIGPIPE's status."""
    code, err = _with_stdout_closed_early("list")
    assert code == 141, err  # the write did meet the closed pipe
    assert err == ""


@pytest.mark.slow
@pytest.mark.parametrize("args", [["--help"], ["run", "--help"], ["--version"]])
def test_a_closed_pipe_after_help_ends_quietly(args):
    # argparse swallows the failed write itself (exit 0); what matters is the silence
    code, err = _with_stdout_closed_early(*args)
    assert code in (0, 141) and err == ""


@pytest.mark.slow
def test_a_missing_optional_extra_is_named_with_its_hint_when_used(tmp_path):
    """Without pin-pink, every command still works; choosing pink_ik says what to install."""
    code = (
        "import sys; sys.modules['pink'] = None\n"  # `import pink` now fails
        "from mmbench.bench.cli.main import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )

    def without_pink(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120
        )

    r = without_pink("list")
    assert r.returncode == 0 and "pip install 'mmbench[peers]'" in r.stdout
    r = without_pink("run", "--method", "pink_ik", "--scenario", "line", "--out", str(tmp_path))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert "method 'pink_ik' is unavailable" in line and "pip install 'mmbench[peers]'" in line
