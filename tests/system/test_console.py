"""What `bench run` prints: the report's words and units (yes/no, n/a, saturated steps
[%]), each run that did not end ok with its message, how many runs --resume skipped, a
note when the seeds change nothing, and a progress bar only on a terminal."""

from __future__ import annotations

import io
import sys
from pathlib import Path

import pytest

from mmbench.bench.cli.main import main
from mmbench.bench.cli.summary import MESSAGE_CHARS, outcome_text
from mmbench.bench.report.labels import with_labels
from mmbench.bench.report.tables import scenario_table
from mmbench.bench.run.suite import run_suite
from mmbench.bench.store import load_runs


@pytest.fixture
def fakes(fake_methods):
    fake_methods(boom="Boom", chatty="Chatty")


def bench_run(methods, scenarios, **kwargs):
    """`run_suite`, then what `bench run` prints on stdout."""
    df = run_suite(methods, scenarios, **kwargs)
    print(outcome_text(df, kwargs["out_dir"], skipped=df.attrs["skipped"]))


@pytest.fixture
def short(short_scenario, tmp_path):
    return str(short_scenario.write(tmp_path, "short", 0.8))


def test_the_summary_uses_the_reports_words(fakes, results_dir, capsys):
    bench_run("pinv_nullspace,boom", "line", out_dir=results_dir)
    table = capsys.readouterr().out.split("\n\n")[0]
    header, _, *lines = table.splitlines()
    cells = [[c.strip() for c in line.strip("|").split("|")] for line in lines]
    names = [c.strip() for c in header.strip("|").split("|")]
    success = names.index("success")
    assert sorted(c[success] for c in cells) == ["no", "yes"]
    assert "True" not in table and "False" not in table and "nan" not in table
    report = scenario_table(with_labels(load_runs(results_dir)), "line", ["boom"])
    for word in ("saturated steps [%]", "clearance [mm]", "step time median [µs]", "real-time"):
        assert word in names and word in report.columns
    assert "n/a" in cells[[c[0] for c in cells].index("boom")]  # no obstacle: not measured


def test_each_run_that_did_not_end_ok_is_one_line_under_the_table(fakes, short, tmp_path, capsys):
    bench_run(
        "boom,chatty,pinv_nullspace",
        short,
        out_dir=tmp_path,
        overrides={"boom.fail_at": "3", "chatty.fail_at": "3"},
    )
    out = capsys.readouterr().out
    table, failed, count = out.strip().split("\n\n")
    lines = failed.splitlines()
    assert lines[0] == "runs that did not end ok (whole messages in runs.csv):"
    assert lines[1].startswith("  boom on short: error: step 3: RuntimeError: boom at ")
    chatty = lines[2]
    assert chatty.startswith("  chatty on short: error: step 3: RuntimeError: first line second")
    assert chatty.endswith("...") and len(chatty.split(": ", 2)[2]) == MESSAGE_CHARS
    assert len(lines) == 3  # the ok run is not listed
    assert count == f"3 run(s) written to {tmp_path / 'runs.csv'}"


def test_resume_says_how_many_runs_it_skipped(short, tmp_path, capsys):
    bench_run("pinv_nullspace,qp_ik", short, out_dir=tmp_path)
    capsys.readouterr()
    bench_run("pinv_nullspace,qp_ik", short, out_dir=tmp_path, rerun=False)
    out = capsys.readouterr().out
    assert out.strip() == (
        f"0 run(s) written to {tmp_path / 'runs.csv'}; 2 skipped, their rows already there "
        "(--resume)"
    )


def test_seeds_on_a_scenario_without_noise_get_one_note(short_scenario, tmp_path, capsys):
    quiet_line = short_scenario.write(tmp_path, "still", 0.1)
    noisy = short_scenario.write(tmp_path, "noisy", 0.1, base="line_noisy")
    run_suite(
        "pinv_nullspace", f"{quiet_line},{noisy}", seeds=(0, 1, 2), out_dir=tmp_path, quiet=True
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("bench: note: the 3 seeds change nothing for ")
    assert "'still'" in err[0] and "'noisy'" not in err[0]
    run_suite("pinv_nullspace", str(quiet_line), out_dir=tmp_path, quiet=True)  # one seed
    run_suite("pinv_nullspace", str(noisy), seeds=(0, 1), out_dir=tmp_path, quiet=True)
    assert capsys.readouterr().err == ""


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize("stream, drawn", [(io.StringIO, False), (_Terminal, True)])
def test_the_progress_bar_is_drawn_only_on_a_terminal(monkeypatch, short, tmp_path, stream, drawn):
    err = stream()
    monkeypatch.setattr(sys, "stderr", err)
    run_suite("pinv_nullspace,qp_ik", short, out_dir=tmp_path, quiet=False)
    assert ("\r" in err.getvalue()) is drawn
    assert ("runs:" in err.getvalue()) is drawn
    assert ("failed 0, last " in err.getvalue()) is drawn  # failures so far, then the run


def test_the_progress_bar_counts_the_runs_that_did_not_end_ok(monkeypatch, tmp_path):
    err = _Terminal()
    monkeypatch.setattr(sys, "stderr", err)
    boom = f"{Path(__file__).parents[1] / 'fake_methods.py'}:Boom"
    run_suite(f"pinv_nullspace,{boom}", "line", out_dir=tmp_path, quiet=False)
    assert "failed 1, last " in err.getvalue()


@pytest.mark.parametrize("stream, drawn", [(io.StringIO, False), (_Terminal, True)])
def test_the_perf_bar_is_drawn_only_on_a_terminal(monkeypatch, short, tmp_path, stream, drawn):
    err = stream()
    monkeypatch.setattr(sys, "stderr", err)
    argv = [
        "perf",
        "--method",
        "pinv_nullspace",
        "--scenario",
        short,
        "--repeats",
        "1",
        "--out",
        str(tmp_path),
    ]
    assert main(argv) == 0
    assert ("perf:" in err.getvalue()) is drawn


def test_a_run_that_ended_ok_but_is_no_success_says_why_under_the_table(tmp_path, capsys):
    # pinv_nullspace with its damper acting only inside the safety sphere cuts into it
    unsafe = {"pinv_nullspace.influence": "0", "pinv_nullspace.margin": "0"}
    sets = [a for k, v in unsafe.items() for a in ("--set", f"{k}={v}")]
    argv = ["run", "--method", "pinv_nullspace,qp_ik", "--scenario", "obstacle", "--out"]
    assert main([*argv, str(tmp_path), *sets]) == 0
    out = capsys.readouterr().out
    table, missed, count = out.strip().split("\n\n")
    assert missed.splitlines() == [
        "runs that ended ok but are not a success:",
        "  pinv_nullspace on obstacle: clearance 64.47 mm < 99 mm (R_E - 1 mm)",
    ]  # qp_ik keeps the margin: not listed
