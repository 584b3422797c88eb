"""`bench check`'s runs: a method run on a short scenario through the harness's own loop,
watched: what each `reset` and `step` raised and returned, and what a step did outside
its task.

The method runs inside `Watched`, a `Method` that calls it and records, per run, in a
`Watch`: each exception the method raised (re-raised: the harness makes its row as
always), the first command the contract does not allow (a `Command` whose `u` has the
robot's `nu` finite entries and whose `info` maps strings to scalars), and the file,
network and process events the interpreter's audit hooks report (`sys.addaudithook`)
while a `step` runs.

The audit hook is installed once per process, by the first watched run, and cannot be
removed: it records only while a watched step runs (a module-level slot holds that
run's `Watch`) and is one test of that slot otherwise.  Loading code is not reading
the task: an event raised inside the import system or `linecache` (a lazy import, the
source line of a warning or a traceback) is not recorded.  Native code that opens a
file itself (C's `fopen`) raises no audit event and is not seen.
"""

from __future__ import annotations

import dataclasses
import linecache
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from types import FrameType
from typing import Any

import numpy as np

from mmbench.bench.run import interrupts, single
from mmbench.bench.run.failures import METHOD_STATUSES
from mmbench.bench.run.single import RunResult, RunSpec
from mmbench.bench.scenario.model import (
    Scenario,
    initial_state,
    load_scenario,
    scenario_for_robot,
)
from mmbench.methods.base import Command, Method, Observation
from mmbench.methods.errors import MethodConfigError, MethodFailure
from mmbench.methods.registry import make_settings, method_class
from mmbench.methods.task import Task
from mmbench.robots.model import Robot, load_robot
from mmbench.robots.spec import BASE_TYPES

SEED = 0  # every checked run's seed
DURATION_S = 1.0  # the scenario cut to its first second: 100 steps at dt = 0.01 s
OTHER_DURATION_S = 0.5  # the other scenario, run in between
RUN_TIMEOUT_S = 120.0  # one checked run's wall time [s], setup (a solver's compile) and steps
MAX_EVENTS = 20  # the audit events a run keeps as evidence (all are counted)


@dataclass(frozen=True)
class Case:
    """One base type's check: a shipped robot of that base, the short scenario every
    clause runs and another one, run in between to expose state a run leaves behind."""

    base: str
    robot: str
    scenario: str
    other: str


# one shipped robot per base type, with the paper's line and its obstacle case
CASES: dict[str, Case] = {
    "diff_drive": Case("diff_drive", "paper_mm", "line", "obstacle"),
    "holonomic": Case("holonomic", "paper_mm_holonomic", "line_holonomic", "obstacle_holonomic"),
}


@dataclass(frozen=True)
class Subject:
    """The method under check: how it was named, its class and its settings."""

    ref: str
    cls: type[Method]
    settings: Any

    @property
    def cases(self) -> tuple[Case, ...]:
        """The cases of the base types its class claims (`Method.base_types`)."""
        return tuple(CASES[b] for b in self.cls.base_types)

    def make(self) -> Method:
        """A fresh instance."""
        return self.cls(self.settings)


def subject_of(ref: str, overrides: dict[str, Any] | None = None) -> Subject:
    """The method `ref` (a registry reference) with its settings; `MethodConfigError` for
    an unknown method, a bad setting or a `base_types` that names no base type."""
    cls = method_class(ref)
    settings = make_settings(ref, overrides)
    claimed = getattr(cls, "base_types", ())
    if not claimed or not all(b in BASE_TYPES and b in CASES for b in claimed):
        raise MethodConfigError(
            f"method {ref!r}: base_types = {claimed!r}: one or more of {', '.join(CASES)}"
        )
    return Subject(ref, cls, settings)


def short(name: str, robot: Robot, duration: float) -> Scenario:
    """Shipped scenario `name` as run on `robot`, cut to its first `duration` [s]."""
    return dataclasses.replace(
        scenario_for_robot(load_scenario(name), robot.name), duration=duration
    )


@dataclass
class Watch:
    """What one watched run saw of its method.

    Attributes:
        label: The run as evidence names it ("line on paper_mm").
        steps: Steps the method was called for.
        commands: Steps that returned a command the contract allows.
        bad: The first one it does not allow: (step, what is wrong), e.g. (3, "u has 4
            entries, expected 5"); None if none.
        raised: (where, exception) of each exception the method raised ("reset",
            "step 3").
        events: The first `MAX_EVENTS` audit events during a step: (step, event), e.g.
            (0, "open('/tmp/x', 'r', 524288)").
        n_events: How many there were in all.
        info_keys: The keys of the commands' info.
    """

    label: str
    steps: int = 0
    commands: int = 0
    bad: tuple[int, str] | None = None
    raised: list[tuple[str, Exception]] = field(default_factory=list)
    events: list[tuple[int, str]] = field(default_factory=list)
    n_events: int = 0
    info_keys: set[str] = field(default_factory=set)
    k: int = -1  # the step running now

    def event(self, name: str, args: tuple[Any, ...]) -> None:
        self.n_events += 1
        if len(self.events) < MAX_EVENTS:
            self.events.append((self.k, f"{name}({', '.join(map(_shown, args))})"))

    def returned(self, k: int, cmd: object, nu: int) -> None:
        problem = command_problem(cmd, nu)
        if not problem:
            self.commands += 1
            self.info_keys.update(cmd.info if isinstance(cmd, Command) else ())
        elif self.bad is None:
            self.bad = (k, problem)


def _shown(arg: object) -> str:
    """An audit event's argument in evidence: a plain value's repr (cut short), a path's
    as a string, another object's type."""
    if isinstance(arg, os.PathLike):
        arg = os.fspath(arg)
    if isinstance(arg, str | bytes | int | float | tuple | type(None)):
        text = repr(arg)
        return text if len(text) <= 80 else f"{text[:70]}..."
    return f"<{type(arg).__name__}>"


_SCALARS = (int, float, np.integer, np.floating)  # what the harness takes as an info value


def command_problem(cmd: object, nu: int) -> str:
    """What the contract does not allow in a step's return value on a robot of `nu`
    inputs ("" if nothing)."""
    if not isinstance(cmd, Command):
        return f"returned {type(cmd).__name__}, not a methods.base.Command"
    try:
        u = np.asarray(cmd.u, dtype=float)
    except (TypeError, ValueError) as exc:
        return f"u is not numeric ({exc})"
    if u.ndim != 1:
        return f"u has shape {u.shape}, expected ({nu},)"
    if u.size != nu:
        return f"u has {u.size} entries, expected {nu} (the robot's inputs)"
    bad = np.flatnonzero(~np.isfinite(u))
    if bad.size:
        return f"u[{bad[0]}] = {u[bad[0]]} is not finite ({bad.size} of {nu} entries)"
    if not isinstance(cmd.info, dict):
        return f"info is a {type(cmd.info).__name__}, not a dict of scalars"
    for key, value in cmd.info.items():
        if not isinstance(key, str) or not isinstance(value, _SCALARS):
            return f"info[{key!r}] = {_shown(value)}: info maps strings to scalars"
    return ""


# --- the audit hook -------------------------------------------------------------------

_watching: Watch | None = None  # the run whose method's step is running, while one runs
_hooked = False
_EVENTS = {"open", "sqlite3.connect"}  # and every event under these prefixes:
_EVENT_PREFIXES = (
    "os.",
    "socket.",
    "subprocess.",
    "shutil.",
    "glob.",
    "tempfile.",
    "urllib.",
    "http.client.",
    "ftplib.",
    "smtplib.",
    "webbrowser.",
    "mmap.",
)
_LINECACHE = linecache.__file__


def _loading_code(frame: FrameType | None) -> bool:
    """Whether the frame or a caller is the import system or `linecache`."""
    while frame is not None:
        name = frame.f_code.co_filename
        if name.startswith(("<frozen importlib", "<frozen zipimport")) or name == _LINECACHE:
            return True
        frame = frame.f_back
    return False


def _audit(event: str, args: tuple[Any, ...]) -> None:
    watch = _watching
    if watch is None or not (event in _EVENTS or event.startswith(_EVENT_PREFIXES)):
        return
    if not _loading_code(sys._getframe(1)):
        watch.event(event, args)


def _install_hook() -> None:
    global _hooked
    if not _hooked:
        sys.addaudithook(_audit)
        _hooked = True


@contextmanager
def _calling(watch: Watch, k: int | None) -> Iterator[None]:
    """A call of the method, `reset` (k None) or step k: its exception recorded (an
    interrupt's or the time limit's is not the method's) and re-raised; a step's audit
    events recorded."""
    global _watching
    where = "reset" if k is None else f"step {k}"
    if k is not None:
        watch.k, _watching = k, watch
    try:
        yield
    except Exception as exc:
        if interrupts.cause(exc) is None:
            watch.raised.append((where, exc))
        raise
    finally:
        _watching = None


class Watched(Method):
    """A method watched into `watch`: the instance `inner`, or one `make` makes at the
    first `reset` (so an exception of its constructor is recorded as the reset's)."""

    def __init__(self, make: Callable[[], Method], watch: Watch, inner: Method | None) -> None:
        super().__init__()
        self.make, self.watch, self.inner = make, watch, inner
        self.nu = 0

    def reset(self, robot: Robot, task: Task, state: np.ndarray) -> None:
        self.nu = robot.nu
        with _calling(self.watch, None):
            if self.inner is None:
                self.inner = self.make()
            self.inner.reset(robot, task, state)

    def step(self, obs: Observation) -> Command:
        assert self.inner is not None  # the harness resets before it steps
        self.watch.steps += 1
        with _calling(self.watch, obs.k):
            cmd = self.inner.step(obs)
        self.watch.returned(obs.k, cmd, self.nu)
        return cmd


@dataclass(frozen=True)
class Checked:
    """One watched run: its row and trace, what its watch saw, and the method instance
    (None if it could not be made), for a reset after it."""

    result: RunResult
    watch: Watch
    method: Method | None


def run_method(subject: Subject, sc: Scenario, robot: Robot, method: Method) -> RunResult:
    """`method` (an instance of the subject's class, or one watching it) run on `sc` by
    the harness's loop, as `bench run` runs it, for at most `RUN_TIMEOUT_S`."""
    spec = RunSpec(subject.ref, subject.settings, sc, robot.name, SEED)
    s0 = initial_state(sc, robot)
    with interrupts.guarded(), interrupts.TimeLimit(RUN_TIMEOUT_S) as limit:
        return single._loop(spec, method, sc, robot, s0, limit, None)


def watched_run(
    subject: Subject, sc: Scenario, robot: Robot, inner: Method | None = None
) -> Checked:
    """A watched run of `inner`, or of a fresh instance, on `sc`."""
    _install_hook()
    watch = Watch(f"{sc.name} on {robot.name}")
    method = Watched(subject.make, watch, inner)
    result = run_method(subject, sc, robot, method)
    return Checked(result, watch, method.inner)


def valid_failure(exc: Exception) -> bool:
    """Whether `exc` is a `MethodFailure` with a status a method may claim."""
    return isinstance(exc, MethodFailure) and exc.status in METHOD_STATUSES


@dataclass(frozen=True)
class CaseRuns:
    """One case's watched runs, in the order they were made."""

    case: Case
    robot: Robot
    scenario: Scenario
    first: Checked  # a fresh instance on the scenario
    again: Checked  # another fresh instance on it, the same seed
    other: Checked  # a fresh instance on the other scenario
    fresh_after: Checked  # a fresh instance on the scenario, after `other`
    reset_after: Checked  # `other`'s instance reset on the scenario

    @property
    def runs(self) -> tuple[Checked, ...]:
        return (self.first, self.again, self.other, self.fresh_after, self.reset_after)

    def honest_stop(self) -> str:
        """If every run ended at its first step by the method's own failure with a
        method's status (raised in step 0, not in reset), what ended the first; else "".
        Such a case has no command to check and no step to time."""
        for r in self.runs:
            if r.watch.commands or len(r.watch.raised) != 1:
                return ""
            where, exc = r.watch.raised[0]
            if where != "step 0" or not valid_failure(exc):
                return ""
        row = self.first.result.row
        return f"every run on {self.robot.name} ended {row['status']}, {row['message']}"


def case_runs(subject: Subject, case: Case) -> CaseRuns:
    """The watched runs of one case."""
    robot = load_robot(case.robot)
    sc = short(case.scenario, robot, DURATION_S)
    first = watched_run(subject, sc, robot)
    again = watched_run(subject, sc, robot)
    other = watched_run(subject, short(case.other, robot, OTHER_DURATION_S), robot)
    fresh_after = watched_run(subject, sc, robot)
    reset_after = watched_run(subject, sc, robot, other.method)
    return CaseRuns(case, robot, sc, first, again, other, fresh_after, reset_after)


@dataclass(frozen=True)
class Runs:
    """Every case's watched runs."""

    cases: tuple[CaseRuns, ...]

    @property
    def all(self) -> tuple[Checked, ...]:
        return tuple(r for c in self.cases for r in c.runs)
