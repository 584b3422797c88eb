"""pink_ik: Pink on the same robot, no sideways base velocity, its barriers, its failures."""

import numpy as np
import pytest

from tests.helpers import started

pytest.importorskip("pink")

from pink.exceptions import NoSolutionFound  # noqa: E402

import mmbench.methods.pink_ik as pink_ik  # noqa: E402
from mmbench.bench.run.plant import Plant  # noqa: E402
from mmbench.bench.run.single import run  # noqa: E402
from mmbench.bench.scenario.model import initial_state, load_scenario  # noqa: E402
from mmbench.methods.base import Observation  # noqa: E402
from mmbench.methods.registry import make_method  # noqa: E402
from mmbench.robots.model import load_robot  # noqa: E402


def test_tracks_the_line_within_its_measured_error():
    # 1.25 x the values measured on 2026-12-15 (RMS 3.2 um, final 4.7 um); the old bound
    # of 1 mm let a damping ten times too large (RMS 6.2 um) pass
    row = run("pink_ik", load_scenario("line")).row
    assert row["status"] == "ok"
    assert row["rms_error_m"] <= 4.0e-6 and row["final_error_m"] <= 5.9e-6


def test_the_base_never_slides_sideways_and_u_is_pinks_velocity(monkeypatch):
    # the circle needs the base to turn all the time: a sideways slip would be tempting
    st = started("pink_ik", "circle")
    sc, robot, method, s = st.scenario, st.robot, st.method, st.state.copy()
    seen = []
    real_solve = pink_ik.pink.solve_ik

    def spy(*args, **kwargs):
        v = real_solve(*args, **kwargs)
        seen.append(v.copy())
        return v

    monkeypatch.setattr(pink_ik.pink, "solve_ik", spy)
    lim = robot.limits
    plant = Plant(lim)
    for k in range(50):
        cmd = method.step(Observation(k, k * sc.dt, s.copy()))
        v = seen[-1]
        assert abs(v[1]) < 1e-9  # body-frame vy
        np.testing.assert_array_equal(cmd.u, np.clip(v[[0, 2, 3, 4, 5]], lim.u_lower, lim.u_upper))
        s = plant.step(s, cmd.u, sc.dt).state


def test_reset_does_not_touch_the_shared_robot_model():
    robot = load_robot("paper_mm")
    n_frames = robot.model.nframes
    sc = load_scenario("two_obstacles")
    method = make_method("pink_ik")
    method.reset(robot, sc.task(), initial_state(sc, robot))
    assert robot.model.nframes == n_frames
    assert method.model.nframes == n_frames + 2


@pytest.mark.parametrize("name", ["obstacle", "obstacle_centered"])
def test_pinks_spherical_barrier_keeps_the_margin_and_without_it_the_margin_is_entered(name):
    sc = load_scenario(name)
    with_barrier = run("pink_ik", sc).row
    assert with_barrier["status"] == "ok"
    assert with_barrier["min_obstacle_distance_m"] >= sc.ee_radius - 1e-3
    without = run("pink_ik", sc, overrides={"obstacles": False}).row
    assert without["min_obstacle_distance_m"] < 0.0  # straight through the sphere


def test_failed_solves_fall_back_to_zero_then_end_as_solver_failure(monkeypatch):
    def fail(*args, **kwargs):
        raise NoSolutionFound(None, None)

    monkeypatch.setattr(pink_ik.pink, "solve_ik", fail)
    res = run("pink_ik", load_scenario("line"), overrides={"max_failures": 3})
    assert res.row["status"] == "solver_failure"
    assert res.row["fallback_steps"] == 2
    np.testing.assert_array_equal(res.trace["u_v"].iloc[1:].to_numpy(), 0.0)


def test_only_consecutive_failures_end_the_run(monkeypatch):
    """Four failed solves in pairs, limit 3: a good solve in between resets the count."""
    real, calls = pink_ik.pink.solve_ik, {"n": 0}

    def flaky(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] in (20, 21, 40, 41):
            raise NoSolutionFound(None, None)
        return real(*args, **kwargs)

    monkeypatch.setattr(pink_ik.pink, "solve_ik", flaky)
    res = run("pink_ik", load_scenario("line"), overrides={"max_failures": 3})
    assert res.row["status"] == "ok", res.row["message"]
    assert res.row["fallback_steps"] == 4


@pytest.mark.parametrize("beyond", [0.005, 0.1])
def test_a_state_beyond_a_joint_limit_is_pulled_back_or_a_fallback_not_an_error(beyond):
    # theta2 past its upper limit: 5 mrad is within one period's rate (2 rad/s x 10 ms),
    # 0.1 rad is not (Pink's configuration limit then makes the QP infeasible)
    st = started("pink_ik", "line")
    sc, robot, method, s = st.scenario, st.robot, st.method, st.state.copy()
    s[4] = robot.limits.q_upper[1] + beyond
    cmd = method.step(Observation(0, 0.0, s))
    if beyond * 1.01 < robot.limits.u_upper[3] * sc.dt:
        assert cmd.info["fallback"] == 0.0
        assert cmd.u[3] <= -beyond / sc.dt + 1e-6  # back onto the limit in one period
    else:
        assert cmd.info["fallback"] == 1.0
        np.testing.assert_array_equal(cmd.u, 0.0)


def test_the_moving_sphere_barrier_is_pinks_own_plus_the_obstacles_velocity_term():
    st = started("pink_ik", "obstacle")
    method = st.method
    conf = method.configuration
    mine = method.barriers[0]
    assert isinstance(mine, pink_ik.MovingSphereBarrier)
    stock = pink_ik.BodySphericalBarrier(
        mine.frames, d_min=mine.d_min, gain=float(mine.gain[0]), safe_displacement_gain=0.0
    )
    G0, h0 = stock.compute_qp_inequalities(conf, 0.01)
    G, h = mine.compute_qp_inequalities(conf, 0.01)
    np.testing.assert_array_equal(G, G0)
    np.testing.assert_array_equal(h, h0)  # a standing obstacle: Pink's barrier exactly
    p = conf.get_transform_frame_to_world(mine.frames[0]).translation
    c = conf.get_transform_frame_to_world(mine.frames[1]).translation
    mine.velocity = 0.3 * (p - c) / np.linalg.norm(p - c)  # coming at the end-effector
    _, h_moving = mine.compute_qp_inequalities(conf, 0.01)
    np.testing.assert_allclose(h_moving, h0 - 0.6 * np.linalg.norm(p - c), rtol=1e-12)
    assert h_moving[0] < h0[0]  # less room: the end-effector must move away faster


@pytest.mark.parametrize("name", ["obstacle_crossing", "obstacle_head_on"])
def test_the_moving_sphere_barrier_keeps_the_margin_where_pinks_stock_one_does_not(name):
    # measured 2026-12-22: 105.4 and 106.5 mm with the velocity term; Pink's stock
    # barrier (the frame taken for standing) 65.3 and 81.6 mm, against R_E = 100 mm
    sc = load_scenario(name)
    row = run("pink_ik", sc).row
    assert row["status"] == "ok" and row["success"]
    assert row["min_obstacle_distance_m"] >= sc.ee_radius - 1e-3
    stock = run("pink_ik", sc, overrides={"obstacle_velocity": False}).row
    assert stock["min_obstacle_distance_m"] < sc.ee_radius - 0.01
