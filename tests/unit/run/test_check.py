"""`bench check`: each method of tests/broken_methods.py fails the clause it breaks, with
its fault as evidence, and exits 1; `Toy` passes every clause and exits 0; an unknown
method or base type is a usage error (exit 2); and the check's parts (the command rule,
the trace comparison, the audit hook, the status mapping) fail when they should."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mmbench.bench.cli.main import main
from mmbench.bench.run import check_runs
from mmbench.bench.run import failures as failures_module
from mmbench.bench.run.check import CLAUSES, difference
from mmbench.bench.run.check_runs import Watch, command_problem
from mmbench.bench.run.single import RunResult
from mmbench.methods import registry
from mmbench.methods.base import Command
from mmbench.methods.errors import MethodFailure
from mmbench.methods.registry import MethodEntry

ROOT = Path(__file__).resolve().parents[3]
NAMES = [c.name for c in CLAUSES]

THREE_DIFFER = {
    "determinism": "seed 0 twice on paper_mm: trace column ee_x differs first at step 1 (",
    "leak_fresh": "a fresh instance after a run of obstacle on paper_mm: trace column ee_x "
    "differs first at step 1 (",
    "leak_reset": "the instance that ran obstacle, reset on paper_mm: trace column ee_x "
    "differs first at step 1 (",
}
# each broken class: the clauses it fails, and a piece of each one's evidence
BROKEN = {
    "WrongLength": {
        "command": "step 0 of line on paper_mm: u has 4 entries, expected 5 (the robot's inputs)",
        # its runs end at step 0 on the bad command: no state to time past the warm-up
        "timing": "paper_mm: no step timed past the 5 warm-up ones (the first run made 0 steps",
    },
    "NanCommand": {"command": "step 10 of line on paper_mm: u[1] = nan is not finite"},
    "LeakyReset": {"leak_reset": THREE_DIFFER["leak_reset"]},
    # a class attribute every run changes: no two runs alike
    "LeakyClass": THREE_DIFFER,
    "Unseeded": THREE_DIFFER,
    "RaisesValueError": {
        "exceptions": "step 10 of line on paper_mm: ValueError: gain matrix singular at step "
        "10 at broken_methods.py:"
    },
    "OpensFile": {"task_only": "open('/dev/null', 'r', "},
    "ClaimsHolonomic": {
        "command": "no step on paper_mm_holonomic (holonomic) returned a command: the first "
        "run ended error: out of domain: a holonomic base"
    },
    # a failure in reset is not a step-0 divergence: it cannot start, so nothing is skipped
    "FailsInReset": {
        "command": "no step on paper_mm (diff_drive) returned a command: the first run ended "
        "solver_failure: the solver would not build",
        # the raising subclass fails in reset too, before the step that would raise
        "statuses": "the run ended solver_failure (the solver would not build), documented "
        "diverged",
        "timing": "paper_mm: not timed: reset ended solver_failure",
    },
}


@pytest.fixture
def broken(monkeypatch: pytest.MonkeyPatch):
    """`broken("Class")` registers tests/broken_methods.py's class for this test and
    returns its name."""

    def register(cls: str) -> str:
        name = f"broken_{cls.lower()}"
        monkeypatch.setitem(registry.METHODS, name, MethodEntry(name, "tests.broken_methods", cls))
        return name

    return register


def lines(out: str) -> dict[str, tuple[str, str]]:
    """clause -> (PASS, FAIL or SKIP, evidence) of `bench check`'s output."""
    parsed = {}
    for line in out.splitlines():
        verdict, _, rest = line.partition("  ")
        if verdict in ("PASS", "FAIL", "SKIP"):
            name, _, evidence = rest.partition(" ")
            parsed[name] = (verdict, evidence.strip())
    return parsed


def checked(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, dict, str]:
    code = main(["check", *args])
    out = capsys.readouterr().out
    return code, lines(out), out


@pytest.mark.parametrize("cls", sorted(BROKEN))
def test_a_broken_method_fails_its_clause_with_the_fault_as_evidence(cls, broken, capsys):
    code, verdicts, out = checked(capsys, broken(cls))
    assert code == 1, out
    assert list(verdicts) == NAMES, out  # one line per clause, in order
    failed = {name for name, (v, _) in verdicts.items() if v == "FAIL"}
    assert failed == set(BROKEN[cls]), out
    for name, evidence in BROKEN[cls].items():
        assert evidence in verdicts[name][1], out
    assert out.splitlines()[-1].startswith(f"broken_{cls.lower()}: {len(failed)} of 8 clauses fail")


def test_a_method_that_keeps_the_contract_passes_every_clause(broken, capsys):
    code, verdicts, out = checked(capsys, broken("Toy"))
    assert code == 0, out
    assert verdicts.keys() == set(NAMES) and all(v == "PASS" for v, _ in verdicts.values()), out
    assert verdicts["command"][1].startswith(
        "450 steps on paper_mm (diff_drive), 450 steps on paper_mm_holonomic (holonomic): "
        "u has 5 / 6 entries, finite; info 1 scalars (error_m)"
    )
    assert "floor (FK + Jacobian) median" in verdicts["timing"][1]
    assert out.splitlines()[-1].startswith("broken_toy: every clause passes (8; ")


def test_a_method_that_fails_honestly_at_once_is_not_checkable_and_passes(broken, capsys):
    """Every run ends `diverged` at step 0: no command to check, no step to time (SKIP,
    with what ended them); the rest pass, and so does the check (exit 0)."""
    code, verdicts, out = checked(capsys, broken("DivergesAtOnce"))
    assert code == 0, out
    skipped = {name for name, (v, _) in verdicts.items() if v == "SKIP"}
    assert skipped == {"command", "timing"}, out
    assert all(v == "PASS" for n, (v, _) in verdicts.items() if n not in skipped), out
    ended = "every run on paper_mm ended diverged, step 0: the update blew up at step 0"
    assert ended in verdicts["command"][1] and ended in verdicts["timing"][1], out
    last = out.splitlines()[-1]
    assert last.startswith(
        "broken_divergesatonce: no clause fails, 6 of 8 pass; not checkable: command, timing"
    )


def test_settings_given_with_set_are_the_checked_ones(broken, capsys):
    """The toy with a NaN planted at step 20 by a setting: the check runs with it."""
    code, verdicts, out = checked(capsys, broken("Toy"), "--set", "nan_at=20")
    assert code == 1 and verdicts["command"][0] == "FAIL", out
    assert "step 20 of line on paper_mm: u[1] = nan is not finite" in verdicts["command"][1]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["no_such_method"], "unknown method 'no_such_method'"),
        (["qp_ik", "--set", "no_such_key=1"], "unknown setting 'no_such_key'"),
        (["qp_ik", "--set", "kp"], "expected KEY=VALUE"),
    ],
)
def test_an_unknown_method_or_setting_is_one_line_and_exit_2(args, message, capsys):
    assert main(["check", *args]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and message in captured.err and captured.err.count("\n") == 1


def test_a_base_type_no_robot_has_is_a_usage_error(broken, capsys):
    assert main(["check", broken("UnknownBase")]) == 2
    err = capsys.readouterr().err
    assert "base_types = ('tracks',): one or more of diff_drive, holonomic" in err


@pytest.mark.slow
def test_bench_check_takes_a_method_file_as_a_user_runs_it():
    """`python -m mmbench.bench check path/file.py:Class`, in its own process."""
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "mmbench.bench",
            "check",
            "tests/broken_methods.py:RaisesValueError",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert done.returncode == 1, done.stdout + done.stderr
    verdicts = lines(done.stdout)
    assert (
        verdicts["exceptions"][0] == "FAIL"
        and "ValueError: gain matrix singular" in (verdicts["exceptions"][1])
    )
    assert [n for n, (v, _) in verdicts.items() if v == "FAIL"] == ["exceptions"]


def test_the_status_clause_fails_if_a_failure_does_not_become_its_documented_status(
    broken, capsys, monkeypatch
):
    """The harness's rule broken on purpose (every failure an error): the clause sees it."""
    monkeypatch.setattr(failures_module, "failure", lambda exc: ("error", str(exc)))
    code, verdicts, out = checked(capsys, broken("Toy"))
    assert code == 1 and verdicts["statuses"][0] == "FAIL", out
    assert verdicts["statuses"][1].startswith(
        "MethodFailure('diverged') at step 3 of line on paper_mm: the run ended error"
    ), out
    assert "documented diverged" in verdicts["statuses"][1]


# --- the parts ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("cmd", "problem"),
    [
        (np.zeros(5), "returned ndarray, not a methods.base.Command"),
        (Command(np.zeros((5, 1))), "u has shape (5, 1), expected (5,)"),
        (Command(np.zeros(6)), "u has 6 entries, expected 5"),
        (Command(np.array([0, 0, np.inf, 0, 0.0])), "u[2] = inf is not finite (1 of 5"),
        (Command(["a"] * 5), "u is not numeric"),
        (Command(np.zeros(5), info=None), "info is a NoneType, not a dict of scalars"),
        (Command(np.zeros(5), info={"x": [1.0]}), "info['x'] = <list>"),
        (Command(np.zeros(5), info={1: 1.0}), "info[1] = 1.0: info maps strings to scalars"),
        (Command(np.zeros(5), info={"n": np.int64(3), "x": 1.0, "ok": True}), ""),
    ],
)
def test_the_command_rule_names_what_is_wrong(cmd, problem):
    assert command_problem(cmd, 5).startswith(problem) if problem else not command_problem(cmd, 5)


def _result(status: str = "ok", **columns: list) -> RunResult:
    trace = pd.DataFrame({"k": [0, 1, 2], "ee_x": [1.0, 1.1, 1.2], "step_time_us": [np.nan, 3, 4]})
    for name, values in columns.items():
        trace[name] = values
    return RunResult({"status": status, "message": ""}, trace)


def test_two_runs_are_the_same_to_the_last_bit_nan_equal_to_nan_the_step_time_aside():
    a = _result(info_x=[np.nan, 1.0, 2.0])
    b = _result(info_x=[np.nan, 1.0, 2.0])
    b.trace["step_time_us"] = [np.nan, 30, 40]
    assert difference(a, b) == ""
    c = _result(info_x=[np.nan, 1.0, 2.0])
    c.trace.loc[2, "ee_x"] = np.nextafter(1.2, 2.0)  # one bit
    c.trace.loc[1, "info_x"] = np.nan
    assert difference(a, c) == "trace column info_x differs first at step 1 (1.0 vs nan)"
    c.trace.loc[1, "info_x"] = 1.0
    assert difference(a, c) == (
        "trace column ee_x differs first at step 2 (1.2 vs 1.2000000000000002)"
    )
    assert difference(a, _result("diverged")) == "status 'ok' vs 'diverged'"
    assert difference(a, _result()) == "trace columns differ: ['info_x']"


def test_the_audit_hook_records_a_steps_file_access_but_not_an_import_or_outside_a_step(
    tmp_path, monkeypatch
):
    """An import inside a step reads code, not the task; a file read outside a step (a
    reset's) is not a step's."""
    (tmp_path / "check_lazy_module.py").write_text("X = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.chdir(tmp_path)  # a short path: the event shows at most 80 characters
    watch = Watch("test")
    check_runs._install_hook()
    with check_runs._calling(watch, 7):
        import check_lazy_module  # noqa: F401 (a lazy import inside a step)

        Path("data.txt").write_text("1")
    with check_runs._calling(watch, None):  # a reset
        (tmp_path / "data.txt").read_text()
    (tmp_path / "data.txt").read_text()  # no call of the method at all
    assert watch.n_events == 1, watch.events
    k, event = watch.events[0]
    assert k == 7 and event.startswith("open(") and "data.txt', 'w'" in event


def test_a_watched_call_records_the_methods_exception_and_re_raises_it():
    watch = Watch("test")
    with pytest.raises(MethodFailure), check_runs._calling(watch, 4):
        raise MethodFailure("diverged", "away")
    with pytest.raises(KeyboardInterrupt), check_runs._calling(watch, 5):
        raise KeyboardInterrupt  # the user's, not the method's
    assert [(where, type(e).__name__) for where, e in watch.raised] == [("step 4", "MethodFailure")]
