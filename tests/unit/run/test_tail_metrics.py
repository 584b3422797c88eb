"""The tail error the success rule judges: the steps of the last 20 % whose reference is
clear of every detection sphere from `settle_s` before to `settle_s` after
(docs/runs_csv.md#success), on hand-made traces whose every number is known."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from mmbench.bench.run.metrics import error_metrics, tail_metrics
from mmbench.bench.run.single import run
from mmbench.bench.scenario.cases import instance
from mmbench.bench.scenario.family import load_family
from mmbench.bench.scenario.model import load_scenario
from mmbench.bench.scenario.obstacles import Obstacle
from mmbench.bench.store import traces

DT = 0.01
N = 1000  # steps: the tail is steps 800-999 (rows 801-1000)


def _scenario(obstacles: tuple, settle_s: float = 1.0):
    sc = load_scenario("line")
    success = dataclasses.replace(sc.success, settle_s=settle_s)
    return dataclasses.replace(
        sc, duration=N * DT, dt=DT, obstacles=obstacles, ee_radius=0.1, success=success
    )


def _trace(error: np.ndarray) -> pd.DataFrame:
    """The reference along x at 1 m/s from the origin; the error given per row."""
    t = np.arange(N + 1) * DT
    return pd.DataFrame(
        {
            traces.TIME: t,
            "ref_x": t,
            "ref_y": np.zeros_like(t),
            "ref_z": np.zeros_like(t),
            traces.ERROR: error,
        }
    )


def _sphere_at(x: float, radius: float = 0.05) -> Obstacle:
    return Obstacle(center=(x, 0.0, 0.0), radius=radius)


def test_without_obstacles_it_is_the_plain_tail_max():
    e = np.linspace(0, 1, N + 1)
    out = tail_metrics(_trace(e), _scenario(()))
    assert out["tail_tracked_steps"] == 200
    assert out["tail_tracked_max_error_m"] == error_metrics(_trace(e))["tail_max_error_m"]


def test_the_steps_near_a_sphere_on_the_reference_are_not_judged():
    """A sphere at x = 9 (R_d = 0.15 m): the reference is inside it for t in (8.85,
    9.15); with settle 1 s every tail row (t 8.01 to 10) is within 1 s of it: none is
    judged."""
    e = np.full(N + 1, 0.001)
    e[880:921] = 0.3  # the detour, where the reference is in the sphere
    sc = _scenario((_sphere_at(9.0),))
    out = tail_metrics(_trace(e), sc)
    assert out["tail_tracked_steps"] == 0 and math.isnan(out["tail_tracked_max_error_m"])
    # a shorter settling time judges the steps that are clear either side by 0.3 s
    out = tail_metrics(_trace(e), _scenario((_sphere_at(9.0),), settle_s=0.3))
    # inside from row 886 to 914; blocked rows +- 30: 856-944 are out of the tail's 200
    assert out["tail_tracked_steps"] == 200 - (944 - 856 + 1)
    assert out["tail_tracked_max_error_m"] == 0.001


def test_a_detour_late_in_the_tail_is_not_an_error_but_lagging_after_it_is():
    e = np.full(N + 1, 0.001)
    e[840:861] = 0.3  # the detour (sphere at x = 8.5)
    e[990] = 0.05  # off the path 1.4 s after the reference left the sphere: judged
    out = tail_metrics(_trace(e), _scenario((_sphere_at(8.5),)))
    assert out["tail_tracked_max_error_m"] == 0.05
    assert error_metrics(_trace(e))["tail_max_error_m"] == 0.3


def test_a_moving_sphere_is_taken_where_it_is_at_each_time():
    """A sphere that crosses the reference's line only far ahead of the reference:
    never near the reference point, every tail step judged."""
    moving = Obstacle(center=(20.0, 0.0, 0.0), radius=0.05, velocity=(-1.0, 0.0, 0.0))
    # at time t it is at 20 - t, the reference at t: they meet at t = 10, the last row
    sc = _scenario((moving,))
    out = tail_metrics(_trace(np.full(N + 1, 0.001)), sc)
    assert 0 < out["tail_tracked_steps"] < 200  # the meeting at the end blocks the last second
    standing = tail_metrics(_trace(np.full(N + 1, 0.001)), _scenario((_sphere_at(20.0),)))
    assert standing["tail_tracked_steps"] == 200


@pytest.mark.parametrize("method", ["qp_ik_daqp", "pinv_nullspace"])
def test_a_method_keeping_its_margin_near_the_end_is_a_success(method):
    """obstacle_field seed 1: a sphere on the reference in the last 20 %; the plain tail
    max is ~200 mm (the detour), the judged one is below 1 mm, and the run succeeds."""
    row = run(method, instance(load_family("obstacle_field"), 1)).row
    assert row["tail_max_error_m"] > 0.1 and row["tail_tracked_max_error_m"] < 0.001
    assert row["min_obstacle_distance_m"] >= 0.099 and row["success"], row["success_reason"]
