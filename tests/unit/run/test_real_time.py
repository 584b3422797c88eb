"""The real-time verdict (docs/runs_csv.md#real-time): the p99.9 of the step's wall time
and the largest step CPU time, both against the control period.  One step that waits
past the period (what preemption by another process looks like) leaves it `yes`; one
step that computes past it makes it `no`."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from mmbench.bench.run import metrics
from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import load_scenario
from mmbench.bench.store import traces

pytestmark = pytest.mark.serial  # the verdicts are measured on the clock: .ci/run runs it alone

DT = 0.01  # the line's control period [s]
PAST_MS = 15.0  # one step's wait or computation, past the 10 ms period


@pytest.fixture
def sleeper(fake_methods):
    fake_methods(sleeper="Sleeper")


def _line(steps: int):
    """The paper's line, `steps` long; the sleeper holds still, so the run's divergence
    bound is lifted past the line's length (the test is of the timing)."""
    sc = load_scenario("line")
    assert sc.dt == DT
    success = dataclasses.replace(sc.success, diverge_error_m=100.0)
    return dataclasses.replace(sc, duration=steps * sc.dt, success=success)


@pytest.mark.parametrize(
    ("p999_us", "cpu_max_us", "verdict"),
    [
        (40.0, 60.0, "yes"),
        (10_000.0, 10_000.0, "yes"),  # within: at most the period
        (10_001.0, 60.0, "no"),  # the wall time's p99.9
        (40.0, 10_001.0, "no"),  # one step's CPU time
        (math.nan, 60.0, ""),  # not measured
        (40.0, math.nan, ""),
    ],
)
def test_the_rule(p999_us, cpu_max_us, verdict):
    assert metrics.real_time(p999_us, cpu_max_us, DT) == verdict


def test_one_step_waiting_past_the_period_is_real_time(sleeper):
    """A 1000-step run with one step asleep for 15 ms: the wall max and the deadline
    misses show it, the p99.9 and the CPU time do not, and the verdict is yes."""
    result = run("sleeper", _line(1000), overrides={"sleep_ms": PAST_MS, "at": 500})
    row = result.row
    assert row["status"] == "ok" and row["steps"] == 1000
    assert row["step_time_max_us"] >= PAST_MS * 1e3 and row["deadline_miss_rate"] > 0
    assert row["step_time_p999_us"] < DT * 1e6 and row["step_cpu_max_us"] < DT * 1e6
    assert row["real_time"] == "yes"
    cpu = result.trace[traces.STEP_CPU].to_numpy()
    assert np.isnan(cpu[0]) and np.all(cpu[1:] >= 0)  # row 0 is the start: no step


def test_one_step_computing_past_the_period_is_not(sleeper):
    row = run("sleeper", _line(1000), overrides={"sleep_ms": PAST_MS, "spin": True, "at": 500}).row
    assert row["step_cpu_max_us"] >= PAST_MS * 1e3 and row["step_time_p999_us"] < DT * 1e6
    assert row["real_time"] == "no"


def test_many_steps_waiting_past_the_period_are_not(sleeper):
    """Every step waiting 15 ms: not preemption but the method; the p99.9 says no."""
    row = run("sleeper", _line(20), overrides={"sleep_ms": PAST_MS}).row
    assert row["step_time_p999_us"] >= PAST_MS * 1e3 and row["step_cpu_max_us"] < DT * 1e6
    assert row["real_time"] == "no"


def test_no_step_timed_is_not_measured(sleeper):
    row = run("sleeper", _line(traces.WARMUP_STEPS)).row
    assert row["real_time"] == "" and math.isnan(row["step_cpu_max_us"])
