"""A method's view of a run: the narrow `Task`, never the harness's scenario."""

from __future__ import annotations

import numpy as np
import pytest

from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import load_scenario, scenario_names
from mmbench.methods.errors import SolverFailure
from mmbench.methods.failures import FailureCounter
from mmbench.methods.task import Task
from tests.fake_methods import Recorder


@pytest.fixture
def recorder(fake_methods):
    fake_methods(recorder="Recorder")
    Recorder.seen.clear()
    return Recorder.seen


def test_the_runner_hands_a_method_its_task_and_seed(recorder):
    sc = load_scenario("two_obstacles")
    run("recorder", sc, seed=7)
    (task,) = recorder
    assert type(task) is Task  # not the Scenario: no success thresholds, no plant table
    assert (task.dt, task.steps, task.seed, task.ee_radius) == (sc.dt, sc.steps, 7, sc.ee_radius)
    assert not hasattr(task, "success") and not hasattr(task, "noise")
    np.testing.assert_array_equal(task.reference.position(1.234), sc.reference.position(1.234))
    centers, r_d = task.obstacle_arrays(0.0)
    assert centers.shape == (len(sc.obstacles), 3)
    for o, c, r, now in zip(sc.obstacles, centers, r_d, task.obstacles_at(0.0), strict=True):
        np.testing.assert_array_equal(c, o.center)
        assert r == o.radius + sc.ee_radius == now.detection_radius
        assert now.radius == o.radius


@pytest.mark.parametrize("name", scenario_names())
def test_every_scenario_gives_a_task_with_its_obstacles(name):
    sc = load_scenario(name)
    task = sc.task(3)
    assert len(task.obstacles_at(0.0)) == len(sc.obstacles)
    centers, r_d = task.obstacle_arrays(0.0)
    assert centers.shape == (len(sc.obstacles), 3) and r_d.shape == (len(sc.obstacles),)


def test_failure_counter_ends_the_run_only_after_consecutive_failures():
    c = FailureCounter(3, "osqp")
    c.failed("last status 1")
    c.failed("last status 1")
    c.succeeded()  # a good solve in between resets the count
    c.failed("a")
    c.failed("b")
    with pytest.raises(
        SolverFailure, match=r"^solver_failure: osqp: 3 consecutive failed solves \(c\)$"
    ):
        c.failed("c")
    with pytest.raises(ValueError, match="max_failures"):
        FailureCounter(0)
