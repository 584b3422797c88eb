"""Behaviours that no other test pinned down, found by the mutation check
(`python -m tests.mutation`): each test here is named in tests/mutation/mutations.py as
the one that catches a mutation which the rest of the suite let through."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from mmbench.bench.run import metrics
from mmbench.bench.run.plant import Plant
from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import initial_state, load_scenario
from mmbench.bench.store import traces
from mmbench.methods.base import Observation
from mmbench.methods.common.obstacle_damper import (
    side_direction,
    side_direction_xy,
    side_sign,
    signed_side_direction,
)
from mmbench.methods.lm_net import learning, network_inputs
from mmbench.methods.lm_net.control import Heading
from mmbench.methods.lm_net.network import ONES, Nodes, Weights
from mmbench.methods.lm_net.objective import Sphere, TieBreak
from mmbench.methods.pinv_nullspace import PinvNullspace, PinvSettings
from mmbench.robots.model import load_robot
from tests.helpers import started, task_velocity

E_Z = np.array([0.0, 0.0, 1.0])


# --- the plant ------------------------------------------------------------------------
def test_a_clamped_joint_reports_the_rate_it_actually_moved():
    """A joint stopped at its limit moved by (limit - q) / dt, and that is the applied
    rate recorded; the state is always the start plus the applied rates times dt."""
    robot = load_robot("paper_mm")
    lim = robot.limits
    plant = Plant(lim)
    dt = 0.01
    s = robot.state([0, 0, 0], [0.2, lim.q_upper[1] - 1e-4, lim.q_lower[2] + 2e-4])
    step = plant.step(s, np.array([0.1, 0.0, 0.5, 1.0, -1.0]), dt)
    assert step.joint_clamped.tolist() == [False, True, True]
    np.testing.assert_allclose(step.u_applied[2:], [0.5, 1e-4 / dt, -2e-4 / dt], rtol=1e-9)
    np.testing.assert_allclose(step.state[3:], s[3:] + step.u_applied[2:] * dt, atol=1e-15)
    assert not step.input_saturated.any()  # clamping is not input saturation


# --- metrics --------------------------------------------------------------------------
@pytest.fixture
def boom(fake_methods):
    fake_methods(boom="Boom")


def test_the_divergence_check_uses_the_reference_after_the_step(boom):
    """After step k the state is at t = (k+1) dt: the run diverges at the first step whose
    resulting end-effector is further than the bound from the reference at (k+1) dt."""
    sc = load_scenario("line")
    bound = 0.05
    sc = dataclasses.replace(sc, success=dataclasses.replace(sc.success, diverge_error_m=bound))
    robot = load_robot(sc.robot)
    p0 = robot.ee_position(initial_state(sc, robot))  # "boom" holds still: p stays p0
    t_after = (np.arange(sc.steps) + 1) * sc.dt
    err = np.linalg.norm(sc.reference.position(t_after) - p0, axis=1)
    k_expected = int(np.argmax(err > bound))
    assert 0 < k_expected < sc.steps - 1 and err[k_expected - 1] <= bound
    row = run("boom", sc, overrides={"fail_at": 10**6}).row
    assert row["status"] == "diverged"
    assert row["diverged_step"] == k_expected
    assert row["message"].startswith(f"step {k_expected}: tracking error")


def _trace(**cols) -> pd.DataFrame:
    return pd.DataFrame(cols)


def test_error_metrics_on_a_known_error_sequence():
    """Row 0 (the start) is excluded; the tail is the last 20 % of the steps."""
    e = [9.0, 1.0, 1.0, 5.0, 1.0, 1.0, 1.0, 1.0, 1.0, 3.0, 2.0]  # row 0 first, 10 steps
    out = metrics.error_metrics(_trace(**{traces.ERROR: e}))
    steps = np.array(e[1:])
    assert out["rms_error_m"] == pytest.approx(np.sqrt(np.mean(steps**2)))
    assert out["max_error_m"] == 5.0
    assert out["final_error_m"] == 2.0
    assert out["tail_max_error_m"] == 3.0  # max of the last 2 of 10 steps, not of the 5


def test_clearance_is_to_the_nearest_of_several_obstacles():
    sc = load_scenario("two_obstacles")
    assert len(sc.obstacles) >= 2
    points, want = [], []
    for i, o in enumerate(sc.obstacles):
        gap = 0.05 + 0.01 * i
        points.append(np.asarray(o.center) + (o.radius + gap) * np.array([0.0, 0.0, 1.0]))
        want.append(gap)
    ee = np.array(points)
    d_all = [np.linalg.norm(ee - np.asarray(o.center), axis=1) - o.radius for o in sc.obstacles]
    np.testing.assert_allclose(np.min(d_all, axis=0), want, atol=1e-12)  # each point's nearest
    assert np.all(np.max(d_all, axis=0) > np.array(want) + 0.1)  # and the others are far
    np.testing.assert_allclose(metrics.obstacle_distances(ee, sc), want, atol=1e-12)


def test_timing_excludes_the_warm_up_steps():
    w = metrics.WARMUP_STEPS
    assert w >= 1
    times = [1e6] * w + [100.0] * 20  # slow first steps (caches, lazy set-up)
    out = metrics.timing_metrics(times, dt=0.01)
    assert out["step_time_max_us"] == 100.0 and out["step_time_median_us"] == 100.0
    assert out["deadline_miss_rate"] == 0.0
    assert np.isnan(metrics.timing_metrics([1e6] * w, dt=0.01)["step_time_median_us"])


# --- the tie-break, shared ------------------------------------------------------------
def test_side_sign_of_a_head_on_approach_is_plus_b():
    """b = e_z x n (left of n seen from above); with no lean either way the side is +b."""
    n = np.array([-1.0, 0.0, 0.0])
    np.testing.assert_allclose(side_direction(n), np.cross(E_Z, n))
    assert side_direction_xy(-1.0, 0.0) == pytest.approx(tuple(np.cross(E_Z, n)[:2]))
    assert side_sign(0.0) == 1.0 and side_sign(-0.5e-9) == 1.0 and side_sign(1e-3) == 1.0
    assert side_sign(-1e-3) == -1.0
    np.testing.assert_allclose(signed_side_direction(n, np.zeros(3)), np.cross(E_Z, n))
    lean = -1e-3 * np.cross(E_Z, n)  # leaning to -b: go round that way
    np.testing.assert_allclose(signed_side_direction(n, lean), -np.cross(E_Z, n))


def test_lm_net_tie_break_moves_a_head_on_target_to_the_z_cross_n_side():
    """End-effector at the origin, a sphere ahead on +x, the reference straight behind
    it: the target moves by v_around dt along b = e_z x n = -y (n = -x)."""
    tmin = 0.003
    tie = TieBreak(tmin, 1)
    nodes = Nodes(*([0.0] * len(Nodes._fields)))
    sphere = Sphere(0.25, 0.0, 0.0, 0.3, 5.0, 0.0)
    target = tie.target(nodes, (1.0, 0.0, 0.0), (sphere,))
    assert target == pytest.approx((1.0, -tmin, 0.0), abs=1e-15)
    assert tie.sides == [1.0]


def test_pinv_nullspace_goes_round_a_head_on_obstacle_on_the_z_cross_n_side():
    """obstacle_centered: approaching (3, 3) from (1, 1), n = (-1, -1, 0) / sqrt(2) and
    z x n = (1, -1, 0) / sqrt(2): pinv_nullspace passes on that side (measured 0.297 m
    off the line where it passes the centre), as qp_ik does."""
    sc = load_scenario("obstacle_centered")
    res = run("pinv_nullspace", sc)
    assert res.row["status"] == "ok"
    rel = res.trace[list(traces.EE)].to_numpy() - np.asarray(sc.obstacles[0].center)
    k = int(np.argmax(rel @ np.array([1.0, 1.0, 0.0]) > 0))  # first step past the centre
    assert rel[k] @ np.array([1.0, -1.0, 0.0]) / np.sqrt(2) > 0.25


@pytest.mark.parametrize("bearing", [0.3, 2.0, 4.0])
def test_pinv_tie_break_tops_the_tangential_speed_up_to_v_around(bearing):
    """Inside R_d with a task pushing in and 0.1 m/s along b, the tie-break raises the
    tangential speed to v_around (0.3 m/s), not by it; the obstacle row still holds."""
    sc = load_scenario("obstacle")
    robot = load_robot(sc.robot)
    (o,) = sc.obstacles
    c, r_d = np.asarray(o.center), sc.detection_radius(o)
    s = initial_state(sc, robot).copy()
    p = robot.ee_position(s)
    rho = np.sqrt((0.8 * r_d) ** 2 - (p[2] - c[2]) ** 2)
    s[:2] += c[:2] + rho * np.array([np.cos(bearing), np.sin(bearing)]) - p[:2]
    p = robot.ee_position(s)
    n = (p - c) / np.linalg.norm(p - c)
    b = side_direction(n)
    st = PinvSettings(scale_to_limits=False)
    method = PinvNullspace(st)
    method.reset(robot, sc.task(), s)
    method.grid.pair = task_velocity(robot, s, -0.2 * n + 0.1 * b)
    u = method.step(Observation(k=0, t=0.0, state=s)).u
    _, J = robot.ee_position_jacobian(s)
    v = J @ u
    d_s = r_d + st.margin  # the damper's safety distance
    rate = min(st.k_obstacle, 0.5 / sc.dt) * (d_s - np.linalg.norm(p - c))
    assert v @ n == pytest.approx(rate, rel=1e-6)
    # within 1 %, not exactly: the tracking solve in the obstacle row's null space,
    # A = Jw N, has rank 2 of 3, so its smallest singular value is 0 and the full damping
    # applies (measured 0.2992 to 0.2997 m/s); topping up by v_around instead gives 0.4
    assert v @ b == pytest.approx(st.v_around, rel=0.01)
    assert v @ np.cross(n, b) == pytest.approx(0.0, abs=0.003)


# --- qp_ik ----------------------------------------------------------------------------
def test_qp_ik_arm_rate_bounds_come_from_the_rate_limits_and_the_joint_range():
    """Near a joint limit the rate bound is what reaches the limit in one period (the plant
    integrates the arm exactly), elsewhere the rate limit; and the answer never needs a
    clamp."""
    st = started("qp_ik", "line")
    method, robot = st.method, st.robot
    lim = robot.limits
    dt = st.scenario.dt
    arm = np.array([0.2, lim.q_upper[1] - 1e-3, lim.q_lower[2] + 1e-3])
    s = robot.state(st.state[:3], arm)
    method.build(Observation(0, 0.0, s))
    nu = robot.nu
    lo, hi = method.l[5 : 3 + nu], method.u[5 : 3 + nu]
    np.testing.assert_allclose(lo, np.maximum(lim.u_lower[2:], (lim.q_lower - arm) / dt))
    np.testing.assert_allclose(hi, np.minimum(lim.u_upper[2:], (lim.q_upper - arm) / dt))
    assert hi[1] == pytest.approx(0.1) and lo[2] == pytest.approx(-0.1)  # the range binds
    assert lo[0] == lim.u_lower[2] and hi[0] == lim.u_upper[2]  # the rate limit binds
    # and the answers keep the joints in range: the plant never has to clamp them
    plant = Plant(lim)
    for k in range(5):
        cmd = method.step(Observation(k, k * dt, s))
        step = plant.step(s, cmd.u, dt)
        assert not step.joint_clamped.any()
        s = step.state


# --- lm_net ---------------------------------------------------------------------------
def test_lm_training_accepts_only_steps_that_improve_the_current_iterate(monkeypatch):
    """Iteration 1 improves E_p from 1.0 to 0.5; iteration 2's trial (0.8) is better than
    the start but worse than the current iterate: the corrected rule rejects it."""
    st = started("lm_net", "line", {"iterations": 2})
    method = st.method
    rule = method.rule
    rule._compiled = None  # the Python loop (the compiled one is held to it elsewhere)
    q = network_inputs(st.state, method.geometry.d)
    trials = iter([Weights(1.01, 1.0, 1.0, 1.0, 1.0), Weights(1.02, 1.0, 1.0, 1.0, 1.0)])
    monkeypatch.setattr(rule, "proposal", lambda *args: next(trials))
    costs = iter([1.0, 0.5, 0.8])  # E_start, then each trial's E_p
    monkeypatch.setattr(learning, "cost", lambda *args: next(costs))
    mu0 = rule.mu = 0.2
    heading = Heading(np.cos(st.state[2]), np.sin(st.state[2]))
    w, _, E, E_start = rule.train(q, (1.0, 1.0, 0.2), ONES, (), heading)
    assert E_start == 1.0 and E == 0.5
    assert w == Weights(1.01, 1.0, 1.0, 1.0, 1.0)
    s = rule.settings
    assert rule.mu == pytest.approx(max(mu0 * s.mu_dec, s.mu0) * s.mu_inc, rel=1e-12)
