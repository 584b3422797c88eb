"""`bench check METHOD`: the `Method` contract, clause by clause, each with its evidence.

The method runs on a short scenario of each base type it claims (`Method.base_types`:
`check_runs.CASES`, a shipped robot of each, the paper's line cut to its first
second), through the harness's own loop, watched (`check_runs`).  Each run is made
once and read by every clause that needs it; a clause that needs its own runs makes
them (`check_probes`).  `CLAUSES` is the list, as data: a name, what it checks, and the
function that judges it, returning (passed, evidence).  docs/check.md explains each.

The determinism clauses compare traces exactly (`==`, NaN equal to NaN): both runs are
the same code on the same machine in one process, so any difference is the method's.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mmbench.bench.run.check_probes import statuses, timing
from mmbench.bench.run.check_runs import (
    SEED,
    CaseRuns,
    Checked,
    Runs,
    Subject,
    case_runs,
    subject_of,
    valid_failure,
)
from mmbench.bench.run.failures import METHOD_STATUSES, describe
from mmbench.bench.run.single import RunResult
from mmbench.bench.store import traces
from mmbench.methods.errors import MethodFailure

__all__ = ["CLAUSES", "Clause", "Report", "Verdict", "check_method"]


# a judge's verdict: True (passes), False (fails) or None (not checkable: every run
# ended, honestly, before the clause had anything to judge), with its evidence
Judge = Callable[[Subject, Runs], tuple[bool | None, str]]


@dataclass(frozen=True)
class Clause:
    """One clause of the contract: its name, what it checks, and its judge."""

    name: str
    checks: str
    judge: Judge


@dataclass(frozen=True)
class Verdict:
    """A clause's outcome: `passed` True or False, or None if it could not be checked
    (`SKIP`: every run ended with the method's own failure before the clause had
    anything to judge; the `exceptions` clause judges those failures)."""

    clause: str
    passed: bool | None
    evidence: str

    @property
    def word(self) -> str:
        return {True: "PASS", False: "FAIL", None: "SKIP"}[self.passed]

    def line(self) -> str:
        """`PASS  name         evidence`, as `bench check` prints it."""
        return f"{self.word}  {self.clause:<12} {self.evidence}"


@dataclass(frozen=True)
class Report:
    """A method's check: its verdicts, in `CLAUSES`' order, and the wall time [s]."""

    ref: str
    verdicts: tuple[Verdict, ...]
    seconds: float

    @property
    def passed(self) -> bool:
        """No clause fails (a clause that could not be checked does not)."""
        return not any(v.passed is False for v in self.verdicts)

    def summary(self) -> str:
        """One closing line: how many clauses failed, and which; and which could not be
        checked."""
        failed = [v.clause for v in self.verdicts if v.passed is False]
        skipped = [v.clause for v in self.verdicts if v.passed is None]
        n, took = len(self.verdicts), f"{self.seconds:.1f} s"
        unchecked = f"; not checkable: {', '.join(skipped)}" if skipped else ""
        if failed:
            return f"{self.ref}: {len(failed)} of {n} clauses fail: {', '.join(failed)}{unchecked} ({took})"
        if skipped:
            return (
                f"{self.ref}: no clause fails, {n - len(skipped)} of {n} pass{unchecked} ({took})"
            )
        return f"{self.ref}: every clause passes ({n}; {took})"


# --- the clauses ----------------------------------------------------------------------


def command(subject: Subject, runs: Runs) -> tuple[bool | None, str]:
    """Every step returned a `Command` of the robot's size, finite, info scalars only;
    and on every claimed robot at least one did (not checkable if every run raised a
    method's failure at step 0)."""
    for r in runs.all:
        if r.watch.bad is not None:
            n = sum(1 for x in runs.all if x.watch.bad is not None)
            k, problem = r.watch.bad
            return False, f"step {k} of {r.watch.label}: {problem}; in {n} of {len(runs.all)} runs"
    stops = [c.honest_stop() for c in runs.cases]  # "" where commands were returned
    if all(stops):
        return None, f"no command to check: {stops[0]}"
    seen = []
    for c, stop in zip(runs.cases, stops, strict=True):
        n = sum(r.watch.commands for r in c.runs)
        if stop:
            continue
        if n == 0:
            row = c.first.result.row
            return False, (
                f"no step on {c.robot.name} ({c.case.base}) returned a command: the first "
                f"run ended {row['status']}: {row['message']}"
            )
        seen.append((n, c))
    unchecked = "".join(f"; {stop}" for stop in stops if stop)
    steps = ", ".join(f"{n} steps on {c.robot.name} ({c.case.base})" for n, c in seen)
    sizes = " / ".join(str(c.robot.nu) for _, c in seen)
    keys = sorted({k for r in runs.all for k in r.watch.info_keys})
    info = f"info {len(keys)} scalars ({', '.join(keys)})" if keys else "no info"
    return True, f"{steps}: u has {sizes} entries, finite; {info}{unchecked}"


def difference(a: RunResult, b: RunResult) -> str:
    """Where run `b` first differs from run `a`: its status and message, then every
    trace column but the step time, compared exactly (NaN equal to NaN); "" if nowhere."""
    for key in ("status", "message"):
        if a.row[key] != b.row[key]:
            return f"{key} {a.row[key]!r} vs {b.row[key]!r}"
    ta, tb = (r.trace.drop(columns=list(traces.MEASURED), errors="ignore") for r in (a, b))
    if list(ta.columns) != list(tb.columns):
        odd = sorted(set(ta.columns) ^ set(tb.columns)) or "the same, in another order"
        return f"trace columns differ: {odd}"
    if len(ta) != len(tb):
        return f"{len(ta) - 1} vs {len(tb) - 1} steps"
    first: tuple[int, str] | None = None
    for c in ta.columns:
        x, y = ta[c], tb[c]
        differs = (x != y) & ~(x.isna() & y.isna())
        if differs.any():
            i = int(differs.to_numpy().argmax())
            first = (i, c) if first is None or i < first[0] else first
    if first is None:
        return ""
    i, c = first
    shown = f"{_value(ta[c].iloc[i])} vs {_value(tb[c].iloc[i])}"
    return f"trace column {c} differs first at step {ta[traces.STEP].iloc[i]} ({shown})"


def _n(n: int, thing: str) -> str:
    """`1 row`, `2 rows`."""
    return f"{n} {thing}" if n == 1 else f"{n} {thing}s"


def _value(v: Any) -> str:
    """A trace value in evidence: a float to its last digit (the shortest repr that
    reads back the same), anything else as it prints."""
    return repr(float(v)) if isinstance(v, float) else str(v)


def _same(
    runs: Runs, pick: Callable[[CaseRuns], tuple[Checked, Checked]], what: Callable[[CaseRuns], str]
) -> tuple[bool, str]:
    """Whether the two runs `pick` takes from each case are identical; the evidence
    says `what` was compared."""
    for c in runs.cases:
        a, b = pick(c)
        diff = difference(a.result, b.result)
        if diff:
            return False, f"{what(c)} on {c.robot.name}: {diff}"
    c0 = runs.cases[0]
    rows, cols = len(c0.first.result.trace), len(c0.first.result.trace.columns) - 1
    robots = ", ".join(c.robot.name for c in runs.cases)
    return True, f"{what(c0)} on {robots}: identical, {_n(rows, 'row')} x {cols} trace columns"


def determinism(subject: Subject, runs: Runs) -> tuple[bool, str]:
    """Two fresh instances, the same scenario and seed: identical traces."""
    return _same(runs, lambda c: (c.first, c.again), lambda c: f"seed {SEED} twice")


def leak_fresh(subject: Subject, runs: Runs) -> tuple[bool, str]:
    """A fresh instance after a run of another scenario: the first run's trace."""
    return _same(
        runs,
        lambda c: (c.first, c.fresh_after),
        lambda c: f"a fresh instance after a run of {c.other.result.row['scenario']}",
    )


def leak_reset(subject: Subject, runs: Runs) -> tuple[bool, str]:
    """The instance that ran another scenario, reset: the first run's trace."""
    return _same(
        runs,
        lambda c: (c.first, c.reset_after),
        lambda c: f"the instance that ran {c.other.result.row['scenario']}, reset",
    )


def task_only(subject: Subject, runs: Runs) -> tuple[bool, str]:
    """No file, network or process event while a step ran."""
    events: dict[str, list[tuple[int, str]]] = {}  # each event, where it happened
    for r in runs.all:
        for k, e in r.watch.events:
            events.setdefault(e, []).append((k, r.watch.label))
    if events:
        n = sum(r.watch.n_events for r in runs.all)
        shown = "; ".join(
            f"{e} at step {seen[0][0]} of {seen[0][1]} ({_n(len(seen), 'time')})"
            for e, seen in list(events.items())[:3]
        )
        return False, f"{_n(n, 'file, network or process event')} during step: {shown}"
    steps = sum(r.watch.steps for r in runs.all)
    return True, f"no file, network or process event in {_n(steps, 'step')} of {len(runs.all)} runs"


def exceptions(subject: Subject, runs: Runs) -> tuple[bool, str]:
    """Every exception the method raised in the check's runs is a `MethodFailure` with
    a status a method may claim."""
    raised = [(r.watch.label, where, exc) for r in runs.all for where, exc in r.watch.raised]
    for label, where, exc in raised:
        if not valid_failure(exc):
            why = (
                f"status {exc.status!r} is none of {', '.join(METHOD_STATUSES)}"
                if isinstance(exc, MethodFailure)
                else "not a MethodFailure"
            )
            return False, f"{where} of {label}: {describe(exc)} ({why})"
    if not raised:
        return True, f"no exception in {len(runs.all)} runs"
    label, where, exc = raised[0]
    first = f"{type(exc).__name__} ({exc.status if isinstance(exc, MethodFailure) else ''})"
    return True, (
        f"{len(raised)} MethodFailures in {len(runs.all)} runs, each with a method's "
        f"status; the first: {first} at {where} of {label}"
    )


CLAUSES: tuple[Clause, ...] = (
    Clause(
        "command",
        "reset and step take the documented types; step returns a "
        "Command of the robot's input size, finite, info scalars only",
        command,
    ),
    Clause("determinism", "two runs with the same seed give identical traces", determinism),
    Clause(
        "leak_fresh",
        "a fresh instance after a run of another scenario gives the "
        "first run's trace (no class- or module-level state)",
        leak_fresh,
    ),
    Clause(
        "leak_reset",
        "the same instance reset after a run of another scenario gives "
        "the first run's trace (reset clears what step changes)",
        leak_reset,
    ),
    Clause("task_only", "no file, network or process access during step", task_only),
    Clause(
        "exceptions", "every exception raised is a MethodFailure with a method's status", exceptions
    ),
    Clause(
        "statuses",
        "MethodFailure, SolverFailure and OutOfDomain raised from step "
        "end the run with the documented status",
        statuses,
    ),
    Clause(
        "timing",
        "step time median and p99 beside the harness floor (informational: "
        "fails only if no step could be timed)",
        timing,
    ),
)


def check_method(ref: str, overrides: dict[str, Any] | None = None) -> Report:
    """Check method `ref` (a registry reference: a name, `package.module:Class`,
    `path/file.py:Class`) with settings `overrides`; `MethodConfigError` if it is
    unknown, unavailable or its settings are bad."""
    t0 = time.perf_counter()
    subject = subject_of(ref, overrides)
    runs = Runs(tuple(case_runs(subject, c) for c in subject.cases))
    verdicts = tuple(Verdict(c.name, *c.judge(subject, runs)) for c in CLAUSES)
    return Report(ref, verdicts, time.perf_counter() - t0)
