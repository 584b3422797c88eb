"""Ctrl-C is never a row: however a method's library hands the interrupt on, the call
ends with KeyboardInterrupt (`bench run`: exit 130), the interrupted run leaves no row
and no trace, and the rows saved before it stay."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from mmbench.bench.cli.main import main
from mmbench.bench.run import interrupts
from mmbench.bench.run.suite import run_suite
from mmbench.bench.store import load_runs
from mmbench.bench.store.runs_file import RUNS_FILE
from mmbench.methods.registry import available_methods
from tests.run_helpers import scenario_copy, trace_files

FORMS = ("plain", "system_error", "runtime_text", "while_handling", "signal", "swallowed")


@pytest.fixture
def interrupter(fake_methods):
    fake_methods(intr="Interrupter")


@pytest.mark.parametrize("at", [-1, 3], ids=["in_reset", "at_step_3"])
@pytest.mark.parametrize("form", FORMS)
def test_an_interrupt_in_any_form_ends_the_suite_and_is_no_row(
    interrupter, short_scenario, results_dir, tmp_path, form, at
):
    short = short_scenario.write(tmp_path, "short", 0.2)
    with pytest.raises(KeyboardInterrupt):
        run_suite(
            "pinv_nullspace,intr,qp_ik",
            str(short),
            out_dir=results_dir,
            overrides={"intr.form": form, "intr.at": str(at)},
            quiet=True,
        )
    saved = load_runs(results_dir)
    assert list(saved["method"]) == ["pinv_nullspace"]  # kept; nothing after the interrupt
    assert trace_files(results_dir) == [saved["run_id"].iloc[0]]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


def test_an_interrupt_a_native_solver_took_for_itself_still_ends_the_suite(
    fake_methods, short_scenario, tmp_path
):
    """OSQP catches SIGINT with its own handler during a solve and reports only "solver
    interrupted" to the method, which goes on; the runner reads OSQP's flag."""
    fake_methods(osqp_intr="OsqpInterrupted")
    short = short_scenario.write(tmp_path, "short", 0.2)
    with pytest.raises(KeyboardInterrupt):
        run_suite(
            "pinv_nullspace,osqp_intr",
            str(short),
            out_dir=tmp_path,
            overrides={"osqp_intr.fail_at": "3"},
            quiet=True,
        )
    assert load_runs(tmp_path)["method"].tolist() == ["pinv_nullspace"]


def test_a_method_error_that_is_not_an_interrupt_is_still_a_row(
    interrupter, short_scenario, tmp_path
):
    short = short_scenario.write(tmp_path, "short", 0.2)
    df = run_suite(
        "intr", str(short), out_dir=tmp_path, overrides={"intr.form": "other"}, quiet=True
    )
    assert df["status"].tolist() == ["error"]
    assert "unknown form 'other'" in df["message"].iloc[0]


def test_the_cli_exits_130_with_one_line(interrupter, short_scenario, tmp_path, capsys):
    short = short_scenario.write(tmp_path, "short", 0.2)
    args = [
        "run",
        "--method",
        "pinv_nullspace,intr",
        "--scenario",
        str(short),
        "--set",
        "intr.form=system_error",
        "--out",
        str(tmp_path),
    ]
    assert main(args) == 130
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert "interrupted during intr on short: no row for it; 1 row(s)" in err
    assert err.strip().splitlines()[-1] == "bench: interrupted"
    assert len(load_runs(tmp_path)) == 1


@pytest.mark.parametrize(
    "exc, expected",
    [
        (RuntimeError("solver failed"), None),
        (SystemError("returned a result with an exception set"), None),
        (RuntimeError("... KeyboardInterrupt ..."), interrupts.INTERRUPT),
        (ValueError("x"), None),
    ],
)
def test_cause_reads_the_text_only_of_wrappers(exc, expected):
    assert interrupts.cause(exc) == expected


def _signal_default():
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # a test runner started with `&` ignores it


# lm_net_paper's runs end at step 0 or 1 (the printed rule diverges, by design): no signal
# from outside lands inside such a run, so its process sends itself the SIGINT from its
# second run's first step (a real signal still, with the method's step on the stack)
ENDS_AT_ONCE = {"lm_net_paper"}
SELF_INTERRUPT = """
import os, signal, sys
from mmbench.methods.registry import method_class
cls = method_class(sys.argv[1])
reset, step, resets = cls.reset, cls.step, []
def counting_reset(self, *args):
    resets.append(1)
    return reset(self, *args)
def interrupting_step(self, obs):
    if len(resets) == 2 and obs.k == 0:
        os.kill(os.getpid(), signal.SIGINT)
    return step(self, obs)
cls.reset, cls.step = counting_reset, interrupting_step
from mmbench.bench.cli.main import main
sys.exit(main(sys.argv[2:]))
"""


@pytest.mark.slow
@pytest.mark.parametrize("method", available_methods())
def test_sigint_to_a_real_bench_run_exits_130_and_writes_no_row(method, tmp_path, results_dir):
    """`bench run` in its own process: SIGINT during `method`'s run of a long scenario,
    after its run of a short one is saved: exit 130, no traceback, only the short row."""
    quick = scenario_copy(tmp_path, "obstacle", "sig_quick", duration=0.05)
    # the paper's speed and obstacle, 100 times as far: 100 000 steps, seconds for the
    # fastest method (a compiled step of a few us), minutes for the slowest
    long = scenario_copy(tmp_path, "obstacle", "sig_long", duration=1000.0, end=[401.0, 401.0, 0.5])
    out = results_dir
    args = ["run", "--method", method, "--scenario", f"{quick},{long}", "--out", str(out)]
    if method in ENDS_AT_ONCE:
        cmd = [sys.executable, "-c", SELF_INTERRUPT, method, *args]
    else:
        cmd = [sys.executable, "-m", "mmbench.bench", *args]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_signal_default
    )
    try:
        if method not in ENDS_AT_ONCE:
            _interrupt_the_second_run(proc, out)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert f"interrupted during {method} on sig_long: no row for it" in err
    runs = load_runs(out)
    assert runs["scenario"].tolist() == ["sig_quick"]
    assert trace_files(out) == [runs["run_id"].iloc[0]]


def _interrupt_the_second_run(proc: subprocess.Popen, out) -> None:
    deadline = time.monotonic() + 60
    while not (out / RUNS_FILE).exists():  # the quick run's row: the long run is next
        assert proc.poll() is None, proc.communicate()[1]
        assert time.monotonic() < deadline, "the quick run never finished"
        time.sleep(0.05)
    time.sleep(0.5)  # well inside the long run (in its setup or its steps)
    assert proc.poll() is None, proc.communicate()[1]
    proc.send_signal(signal.SIGINT)
