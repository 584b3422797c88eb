"""`--timeout`: a run past its wall-time limit ends as status `timeout`, its row kept
(the steps made, the metrics over them, the limit in the message), and the campaign
goes on; a step that never returns is cut by the alarm; Ctrl-C is still no row."""

from __future__ import annotations

import signal

import numpy as np
import pytest

from mmbench.bench.cli.main import main
from mmbench.bench.run.single import DEFAULT_TIMEOUT_S
from mmbench.bench.run.suite import run_suite
from mmbench.bench.store import STATUSES, load_runs, load_trace


@pytest.fixture
def fakes(fake_methods):
    fake_methods(hang="Hang", intr="Interrupter")


def test_a_slow_run_ends_as_timeout_with_its_row_and_the_next_run_goes_on(fakes, tmp_path):
    df = run_suite(
        "hang,pinv_nullspace",
        "line",
        out_dir=tmp_path,
        timeout_s=0.3,
        quiet=True,
        overrides={"hang.sleep_ms": "20", "hang.at": "100000"},
    )
    by = df.set_index("method")
    hang = by.loc["hang"]
    assert hang["status"] == "timeout" and "timeout" in STATUSES
    assert 0 < hang["steps"] < hang["steps_planned"] == 1000
    assert hang["message"].endswith("past the time limit of 0.3 s (--timeout)")
    assert np.isfinite(hang["rms_error_m"]) and np.isfinite(hang["step_time_median_us"])
    assert not hang["success"] and "timeout" in hang["success_reason"]
    assert by.loc["pinv_nullspace", "status"] == "ok"
    saved = load_runs(tmp_path)  # the timeout status is read back
    row = saved[saved["method"] == "hang"].iloc[0]
    assert row["status"] == "timeout" and len(load_trace(tmp_path, row)) == hang["steps"] + 1


@pytest.mark.parametrize(
    "at, form, steps, when",
    [
        (2, "hang", 2, "at step 2 of 1000"),  # sleeps an hour: the alarm cuts it
        (-1, "hang", 0, "during setup"),
        (2, "wrap", 2, "at step 2 of 1000"),  # a library turns the alarm into its error
        (2, "swallow", 3, "at step 3 of 1000"),  # ... or eats it and returns a command
    ],
)
def test_a_step_that_never_returns_is_cut_by_the_alarm(fakes, tmp_path, at, form, steps, when):
    df = run_suite(
        "hang",
        "line",
        out_dir=tmp_path,
        timeout_s=0.2,
        quiet=True,
        overrides={"hang.at": str(at), "hang.form": form},
    )
    row = df.iloc[0]
    assert (row["status"], row["steps"]) == ("timeout", steps)
    assert row["message"] == f"{when}: past the time limit of 0.2 s (--timeout)"
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)  # no alarm left behind


def test_ctrl_c_under_a_time_limit_is_an_interrupt_not_a_timeout(fakes, tmp_path):
    with pytest.raises(KeyboardInterrupt):
        run_suite(
            "intr",
            "line",
            out_dir=tmp_path,
            timeout_s=0.2,
            quiet=True,
            overrides={"intr.form": "signal"},
        )
    assert not (tmp_path / "runs.csv").exists()


def test_the_cli_timeout_option(fakes, short_scenario, tmp_path, capsys):
    short = short_scenario.write(tmp_path, "short", 0.5)
    args = [
        "run",
        "--method",
        "hang,pinv_nullspace",
        "--scenario",
        str(short),
        "--out",
        str(tmp_path),
        "--timeout",
        "0.2",
    ]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "  hang on short: timeout: at step 2 of 50: past the time limit of 0.2 s" in out
    assert "2 run(s) written" in out


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "1e7", "soon"])
def test_a_bad_timeout_is_one_line(value, tmp_path, capsys):
    args = [
        "run",
        "--method",
        "pinv_nullspace",
        "--scenario",
        "line",
        "--timeout",
        value,
        "--out",
        str(tmp_path),
    ]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("bench: error: run: argument --timeout: ") and err.count("\n") == 1
    assert not (tmp_path / "runs.csv").exists()


def test_the_default_limit_is_documented(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert (
        f"ends as status timeout, its row kept, the others going on (default {DEFAULT_TIMEOUT_S:g}"
        in text
    )
