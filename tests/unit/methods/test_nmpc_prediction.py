"""The nmpc family predicts each obstacle along the horizon: node k sees it where its
observed velocity takes it, c + v tau_k (constant velocity from what the method sees at
the step: never its future path), so it keeps R_E against moving spheres."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import Obstacle, initial_state, load_scenario
from mmbench.methods.nmpc.ocp import OBSTACLE_PARAMS, obstacle_at, param_indices, parameters
from mmbench.methods.registry import make_method
from mmbench.robots.kinematics import nominal_step
from mmbench.robots.model import load_robot

NMPC = ["nmpc", pytest.param("nmpc_ms", marks=pytest.mark.slow)]
NMPC += [pytest.param("nmpc_ipopt", marks=pytest.mark.slow)]


def test_a_node_sees_the_obstacle_where_its_velocity_takes_it():
    par = parameters(nx=6, nu=5, N=4, no=2)
    _, idx = param_indices(6, 5, 4, 2)
    assert idx.shape == (2, OBSTACLE_PARAMS)
    c, r = obstacle_at(par, 1, 0.3)
    f = ca.Function("at", [par.p], [c, r])
    p = np.zeros(par.p.numel())
    p[idx[1]] = [1.0, 2.0, 0.5, 0.2, -0.1, 0.0, 0.25]  # centre, velocity, R_d
    centre, r_d = (np.asarray(x).ravel() for x in f(p))
    np.testing.assert_allclose(centre, [1.06, 1.97, 0.5], rtol=0, atol=1e-15)
    assert r_d == pytest.approx(0.25)


@pytest.mark.parametrize("method", NMPC)
@pytest.mark.parametrize("scenario", ["obstacle_crossing", "obstacle_head_on"])
def test_the_margin_is_kept_against_a_moving_sphere(method, scenario):
    """Without the prediction the margin was short by what the sphere moves in a period
    (97.0 and 97.7 mm against R_E = 100 mm, 2026-12-16)."""
    sc = load_scenario(scenario)
    assert any(o.moving for o in sc.obstacles)
    row = run(method, sc).row
    assert row["status"] == "ok" and row["success"], row["success_reason"]
    assert row["min_obstacle_distance_m"] >= sc.ee_radius - 1e-3


def test_a_fallback_next_to_a_sphere_takes_the_input_that_stays_out():
    """All solves rejected beside a margin: the shifted plan's input would drive the
    end-effector in; the fallback takes the least deep input (here the escape) and,
    clear of every margin, the shifted plan's as before (crossing_obstacles seed 26:
    nmpc_ms's one fallback went 4.8 mm in, 95.2 mm against R_E = 100 mm, 2026-12-21)."""
    base = load_scenario("obstacle")
    robot = load_robot(base.robot)
    s0 = initial_state(base, robot)
    p0 = robot.ee_position(s0)
    r_d = 0.1 + base.ee_radius
    beside = Obstacle(center=tuple(p0 + [r_d + 0.002, 0.0, 0.0]), radius=0.1)
    sc = dataclasses.replace(base, obstacles=(beside,))
    method = make_method("nmpc_ms", None)  # the multiple-shooting SQP: the Nmpc class
    method.reset(robot, sc.task(), s0.copy())
    ahead = [(np.asarray(beside.center), r_d)]
    toward = -method._escape_input(s0, ahead)  # straight at the sphere at full rate
    dt = sc.dt

    def depth(u):
        p = robot.ee_position(nominal_step(robot.limits, s0, u, dt))
        return max(r_d - float(np.linalg.norm(p - ahead[0][0])), 0.0)

    assert depth(toward) > 1e-3  # the shifted plan's input would go in
    chosen = method._fallback_input(s0, 0.0, [toward])
    assert depth(chosen) == 0.0
    away = method._escape_input(s0, ahead)
    np.testing.assert_array_equal(method._fallback_input(s0, 0.0, [0.5 * away]), 0.5 * away)
