"""`bench check`'s clauses that make runs of their own: the failure statuses (the
method's class with a step that raises each failure, run by the harness) and the step
time beside the harness floor (`bench perf`'s own timing loop and floor)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from functools import partial
from typing import cast

from mmbench.bench.run.check_runs import SEED, CaseRuns, Runs, Subject, run_method
from mmbench.bench.run.failures import failure
from mmbench.bench.run.perf import FLOOR, Status, floor_step, step_stats, time_interleaved
from mmbench.bench.scenario.model import initial_state
from mmbench.bench.store import traces
from mmbench.bench.store.traces import WARMUP_STEPS
from mmbench.methods.base import Command, Method, Observation
from mmbench.methods.errors import MethodFailure, OutOfDomain, SolverFailure

STATUS_AT = 3  # the step the raising subclass raises at (sooner if the method's run ends sooner)
# each failure a method raises, and the status its run must end with (bench.run.failures)
FAILURES: tuple[tuple[str, Callable[[str], MethodFailure], str], ...] = (
    ("MethodFailure('diverged')", lambda m: MethodFailure("diverged", m), "diverged"),
    ("SolverFailure", lambda m: SolverFailure(m), "solver_failure"),
    ("OutOfDomain", lambda m: OutOfDomain(m), "error"),
)
REPEATS = 2  # passes over the first run's states
BLOCK = 50  # states a stepper takes in turn (`bench perf`'s default)
METHOD = "method"  # the timed method's key beside `FLOOR`


def raising(cls: type[Method], make: Callable[[], MethodFailure], at: int) -> type[Method]:
    """A subclass of `cls` whose step raises `make()` at step `at` and is `cls`'s
    before."""

    def step(self: Method, obs: Observation) -> Command:
        if obs.k == at:
            raise make()
        return cls.step(self, obs)

    return cast(type[Method], type(f"{cls.__name__}RaisingAt{at}", (cls,), {"step": step}))


def statuses(subject: Subject, runs: Runs) -> tuple[bool, str]:
    """Each of `FAILURES` raised from the method's step ends its run with the
    documented status, its message kept after the step."""
    c = runs.cases[0]
    at = min(STATUS_AT, int(c.first.result.row["steps"]))
    sc = dataclasses.replace(c.scenario, duration=(at + 2) * c.scenario.dt)
    seen = []
    for name, make, expected in FAILURES:
        message = f"raised by bench check at step {at}"
        cls = raising(subject.cls, partial(make, message), at)
        row = run_method(subject, sc, c.robot, cls(subject.settings)).row
        want = f"step {at}: {make(message).message}"
        if row["status"] != expected or row["message"] != want:
            return False, (
                f"{name} at step {at} of {sc.name} on {c.robot.name}: the run ended "
                f"{row['status']} ({row['message']}), documented {expected} ({want})"
            )
        seen.append(f"{name} -> {expected}")
    return True, f"{', '.join(seen)} (raised at step {at} of {sc.name} on {c.robot.name})"


def _us(x: float) -> str:
    return f"{x:.1f}" if x < 1000 else f"{x:.0f}"


def _observations(c: CaseRuns) -> list[Observation]:
    """The states the first run stepped from, in order (its last state, after the last
    step, was never stepped)."""
    tr = c.first.result.trace
    n = min(len(tr), c.scenario.steps)
    states = tr[traces.state_columns(tr)].to_numpy()[:n]
    times = tr[traces.TIME].to_numpy()[:n]
    return [Observation(k, float(t), s) for k, (s, t) in enumerate(zip(states, times, strict=True))]


def _timed(subject: Subject, c: CaseRuns) -> tuple[bool, str]:
    """(timed, evidence) of a fresh instance stepped through the first run's states,
    interleaved with the floor."""
    where = f"{c.robot.name}"
    if c.first.result.row["status"] == "timeout":
        return False, f"{where}: not timed: the first run {c.first.result.row['message']}"
    method = subject.make()
    try:
        method.reset(c.robot, c.scenario.task(SEED), initial_state(c.scenario, c.robot))
    except Exception as exc:  # the method's failure: its evidence
        status, message = failure(exc)
        return False, f"{where}: not timed: reset ended {status}: {message}"
    done: Status = {FLOOR: ("ok", ""), METHOD: ("ok", "")}
    steppers = {FLOOR: floor_step(c.robot), METHOD: method.step}
    samples = time_interleaved(steppers, _observations(c), REPEATS, BLOCK, done, quiet=True)
    m, f = step_stats(samples[METHOD]), step_stats(samples[FLOOR])
    stopped = "" if done[METHOD][0] == "ok" else f" (stopped, {done[METHOD][0]}: {done[METHOD][1]})"
    if not m["samples"]:
        row = c.first.result.row
        made = f"the first run made {row['steps']} steps, ended {row['status']}"
        why = stopped or (f" ({made}: {row['message']})" if row["message"] else f" ({made})")
        return False, f"{where}: no step timed past the {WARMUP_STEPS} warm-up ones{why}"
    med, floor = m["step_time_median_us"], f["step_time_median_us"]
    return True, (
        f"{where}: step median {_us(med)} µs, p99 {_us(m['step_time_p99_us'])} µs; floor "
        f"(FK + Jacobian) median {_us(floor)} µs, p99 {_us(f['step_time_p99_us'])} µs; "
        f"x{med / floor:.1f} the floor, {int(m['samples'])} steps{stopped}"
    )


def timing(subject: Subject, runs: Runs) -> tuple[bool | None, str]:
    """The step time's median and p99 beside the floor's, in the same loop, on each
    claimed robot; passes unless no step could be timed (not checkable if every run
    raised a method's failure at step 0)."""
    stops = [c.honest_stop() for c in runs.cases]
    if all(stops):
        return None, f"no step to time: {stops[0]}"
    results = [
        (True, f"{c.robot.name}: not timed: {s}") if s else _timed(subject, c)
        for c, s in zip(runs.cases, stops, strict=True)
    ]
    return any(ok for ok, _ in results), "; ".join(text for _, text in results)
