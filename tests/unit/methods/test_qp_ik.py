"""qp_ik: the QP's rows against finite differences, the unconstrained answer against damped
least squares, hard safety on a scenario built to push into an obstacle, solver failure."""

from pathlib import Path

import numpy as np
import pytest

from mmbench.bench.run import single
from mmbench.bench.run.perf import record_states
from mmbench.bench.run.plant import Plant
from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import load_scenario
from mmbench.methods.base import Observation
from mmbench.methods.common.qp import QpResult, QpStatus
from mmbench.methods.errors import MethodConfigError
from mmbench.methods.qp_ik import INF, QpIk
from mmbench.methods.registry import make_method, make_settings
from mmbench.robots.model import load_robot
from tests.helpers import started

SOLVERS = ["osqp", "daqp"]


def write_scenario(
    tmp_path: Path,
    name: str,
    obstacles: list[tuple[list[float], float]],
    dt: float = 0.01,
    duration: float = 10.0,
) -> Path:
    """The paper's line and start pose with the given spheres."""
    text = f"""
name = "{name}"
robot = "paper_mm"
duration = {duration}
dt = {dt}
[trajectory]
kind = "line"
start = [1.0, 1.0, 0.2]
end = [5.0, 5.0, 0.5]
[initial]
base = [0.3458, 0.1211, 0.7854]
arm = [0.2, 0.9273, -0.9273]
[safety]
ee_radius = 0.1
"""
    for c, r in obstacles:
        text += f"[[obstacles]]\ncenter = {c}\nradius = {r}\n"
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def reset_method(overrides: dict, scenario_path: Path | str) -> tuple[QpIk, object, np.ndarray]:
    st = started("qp_ik", scenario_path, overrides)
    return st.method, st.scenario, st.state


def test_obstacle_rows_match_finite_differences_of_the_distance(tmp_path):
    # one sphere inside the influence distance of the start point, one far away
    near = [1.25, 1.2, 0.3]
    path = write_scenario(tmp_path, "near", [(near, 0.2), ([4.0, 1.0, 0.3], 0.2)])
    method, sc, s0 = reset_method({}, path)
    robot = load_robot(sc.robot)
    plant = Plant(robot.limits)
    rng = np.random.default_rng(0)
    c = np.asarray(near)
    for trial in range(5):
        s = s0 + np.concatenate([rng.normal(0, 0.02, 3), rng.normal(0, 0.05, robot.n_arm)])
        method.build(Observation(trial, trial * sc.dt, s))
        r = method.r_obs
        assert method.active.tolist() == [True, False]
        assert method.l[r + 1] == -INF  # the far sphere's row is switched off
        row = method.A[r, : robot.nu]
        d = np.linalg.norm(robot.ee_position(s) - c)
        d_s = 0.2 + 0.1
        assert method.l[r] == pytest.approx(-method.damper.k * (d - d_s), rel=1e-12)
        for _ in range(4):
            u = rng.uniform(-0.5, 0.5, robot.nu)
            h = 1e-6
            d_plus = np.linalg.norm(robot.ee_position(plant.step(s, u, h).state) - c)
            d_minus = np.linalg.norm(robot.ee_position(plant.step(s, -u, h).state) - c)
            fd = (d_plus - d_minus) / (2 * h)
            assert row @ u == pytest.approx(fd, abs=1e-7)


def test_tracking_rows_are_the_jacobian_and_the_slack():
    method, sc, s0 = reset_method({}, "line")
    robot = load_robot("paper_mm")
    p = method.build(Observation(0, 0.0, s0))
    _, J = robot.ee_position_jacobian(s0)
    nu = robot.nu
    # CasADi's kinematics (compiled) against Pinocchio's: the same to rounding
    np.testing.assert_allclose(method.A[0:3, :nu], J, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(method.A[0:3, nu:], -np.eye(3))
    xd = (sc.reference.position(sc.dt) - sc.reference.position(0.0)) / sc.dt
    xd = xd + method.kp * (sc.reference.position(0.0) - p)
    np.testing.assert_allclose(method.l[0:3], xd, atol=1e-12)
    np.testing.assert_array_equal(method.l[0:3], method.u[0:3])


@pytest.mark.parametrize("overrides", [{"solver": "daqp"}, {"solver": "osqp", "polish": True}])
def test_without_active_constraints_the_answer_is_damped_least_squares(overrides):
    st = {"w_posture": 0.0, **overrides}
    method, sc, s0 = reset_method(st, "line")
    robot = load_robot("paper_mm")
    settings = method.settings
    rng = np.random.default_rng(1)
    for _ in range(5):
        # off the start point by a few mm so the feedback term matters
        s = s0 + np.concatenate([rng.normal(0, 0.003, 3), rng.normal(0, 0.003, robot.n_arm)])
        obs = Observation(0, 0.0, s)
        p = method.build(obs)
        res = method.solve()
        z = res.x
        assert z is not None and res.status is QpStatus.SOLVED and res.solved
        u = z[: robot.nu]
        _, J = robot.ee_position_jacobian(s)
        xd = method.l[0:3]
        w = np.array([settings.w_v, settings.w_omega, *[settings.w_arm] * robot.n_arm])
        Winv = np.diag(1.0 / w)
        u_dls = Winv @ J.T @ np.linalg.solve(J @ Winv @ J.T + settings.reg * np.eye(3), xd)
        assert np.all(np.abs(u_dls) < robot.limits.u_upper)  # no bound active
        assert 1e-3 < np.linalg.norm(sc.reference.position(0.0) - p) < 0.05
        np.testing.assert_allclose(u, u_dls, rtol=0, atol=1e-8)
        np.testing.assert_allclose(z[robot.nu :], J @ u - xd, atol=1e-8)


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("scenario", ["obstacle", "tiago_line"])
def test_the_unconstrained_first_answer_is_the_solvers_and_the_solver_takes_the_rest(
    solver, scenario
):
    """On the same states, each step's answer with `unconstrained_first` equals the
    solver's own (OSQP's to its tolerance, DAQP's to rounding); the solver is skipped on
    the steps with no constraint active and called on those with one."""
    base = {"solver": solver, "polish": True, "eps": 1e-9}
    first = started("qp_ik", scenario, base)
    only = started("qp_ik", scenario, {**base, "unconstrained_first": False})
    skipped = called = 0
    states, times = record_states("qp_ik", first.scenario, first.robot.name)
    for k, (t, s) in enumerate(zip(times, states, strict=True)):
        a = first.method.step(Observation(k, t, s.copy()))
        b = only.method.step(Observation(k, t, s.copy()))
        np.testing.assert_allclose(a.u, b.u, rtol=0, atol=1e-7)
        skipped += first.method.free_step
        called += not first.method.free_step
        assert not only.method.free_step
    assert skipped > called > 20  # both kinds, the solver's near the obstacle


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("dt", [0.01, 0.05])
def test_safety_margin_is_never_entered_when_the_reference_pushes_through(tmp_path, solver, dt):
    # a big sphere dead on the line: the reference runs 1.3 m through its safety sphere
    c, r_o = [3.0, 3.0, 0.35], 0.5
    path = write_scenario(tmp_path, "push", [(c, r_o)], dt=dt)
    method, sc, s = reset_method({"solver": solver}, path)
    robot = load_robot(sc.robot)
    plant = Plant(robot.limits)
    ref_d = np.linalg.norm(sc.reference.position(np.linspace(0, 10, 101)) - c, axis=1)
    assert ref_d.min() < r_o  # the reference really does go through the obstacle
    d_s = r_o + 0.1
    # OSQP stops at eps relative to the data (|xd| reaches ~10 m/s here): 1e-5 m/s on a row
    # is 1e-7 m over a period; DAQP's active set is exact
    tol = 1e-4 if solver == "osqp" else 1e-8
    dmin = np.inf
    for k in range(sc.steps):
        cmd = method.step(Observation(k, k * sc.dt, s.copy()))
        assert cmd.info["fallback"] == 0.0
        # the hard rows hold in the answer: no slack on safety
        for o in np.flatnonzero(method.active):
            row = method.r_obs + o
            assert method.A[row, : robot.nu] @ cmd.u >= method.l[row] - tol
        s = plant.step(s, cmd.u, sc.dt).state
        dmin = min(dmin, np.linalg.norm(robot.ee_position(s) - c))
    assert dmin >= d_s - 1e-3
    p_end = robot.ee_position(s)
    assert np.linalg.norm(p_end - sc.reference.position(sc.duration)) < 1e-3  # and it gets there


def test_tie_break_is_deterministic_and_goes_round_on_the_z_cross_n_side():
    sc = load_scenario("obstacle_centered")
    a = run("qp_ik", sc)
    b = run("qp_ik", sc)
    assert a.row["status"] == "ok"
    cols = ["ee_x", "ee_y", "ee_z"]
    np.testing.assert_array_equal(a.trace[cols].to_numpy(), b.trace[cols].to_numpy())
    # approaching (3, 3) from (1, 1): n = (-1, -1, 0)/sqrt(2), z x n = (1, -1, 0)/sqrt(2)
    rel = a.trace[cols].to_numpy() - [3.0, 3.0, 0.35]
    k = int(np.argmax(rel @ np.array([1.0, 1.0, 0.0]) > 0))  # first step past the centre
    assert rel[k] @ np.array([1.0, -1.0, 0.0]) / np.sqrt(2) > 0.25
    assert a.trace["info_active"].max() >= 1


def test_forced_solver_failure_falls_back_then_ends_as_solver_failure():
    over = {"max_iter": 1, "max_failures": 4, "unconstrained_first": False}
    res = run("qp_ik", load_scenario("line"), overrides=over)
    row, trace = res.row, res.trace
    assert row["status"] == "solver_failure"
    assert "4 consecutive failed solves" in row["message"]
    assert row["fallback_steps"] == 3  # the 4th failure ends the run instead
    assert row["steps"] == 3
    assert (trace["info_fallback"].iloc[1:] == 1.0).all()
    # one meaning per column: the common status (max_iter), OSQP's own code beside it
    assert (trace["info_qp_status"].iloc[1:] == QpStatus.MAX_ITER.code).all()
    assert (trace["info_solver_code"].iloc[1:] == 7.0).all()  # OSQP_MAX_ITER_REACHED
    np.testing.assert_array_equal(trace[["u_v", "u_omega"]].iloc[1:].to_numpy(), 0.0)


@pytest.fixture
def run_instance(monkeypatch):
    """`run` of a method instance the test has prepared: the runner makes each run's
    method from the registry, so here the registry hands it this instance."""

    def go(name, method, scenario):
        monkeypatch.setattr(single, "method_class", lambda _name: lambda _settings: method)
        return run(name, scenario, settings=method.settings)

    return go


def test_a_transient_failure_falls_back_to_zero_and_the_run_recovers(monkeypatch, run_instance):
    sc = load_scenario("line")
    method = make_method("qp_ik", {"max_failures": 3})
    real = method.solve
    calls = {"n": 0}

    def flaky():
        calls["n"] += 1
        if calls["n"] in (20, 21, 40, 41):
            return QpResult(None, QpStatus.INFEASIBLE, 3.0, 1.0)
        return real()

    monkeypatch.setattr(method, "solve", flaky)
    # four failures in all but never three in a row: a good solve resets the count
    res = run_instance("qp_ik", method, sc)
    assert res.row["status"] == "ok", res.row["message"]
    assert res.row["fallback_steps"] == 4
    fb = res.trace[res.trace["info_fallback"] == 1.0]
    assert fb["k"].tolist() == [20, 21, 40, 41]
    assert (fb[[c for c in res.trace.columns if c.startswith("u_")]].to_numpy() == 0.0).all()
    # back on the path: the final error is the undisturbed run's (18.0 um) within 1.25 x
    assert res.row["final_error_m"] < 2.25e-5


def test_unknown_solver_is_a_usage_error_listing_the_backends():
    with pytest.raises(MethodConfigError, match="solver = 'nope'.*osqp"):
        make_settings("qp_ik", {"solver": "nope"})
    assert make_settings("qp_ik_daqp").solver == "daqp"


def test_the_observer_adds_last_steps_overestimate_and_never_asks_more_than_holding_still(
    tmp_path,
):
    near = [1.25, 1.2, 0.3]
    path = write_scenario(tmp_path, "near", [(near, 0.2)])
    method, sc, s = reset_method({}, path)
    robot = load_robot(sc.robot)
    plant = Plant(robot.limits)
    c, d_s, r = np.asarray(near), 0.3, method.r_obs
    capped = 0
    for k in range(30):
        cmd = method.step(Observation(k, k * sc.dt, s.copy()))
        assert method.active[0]
        # here the real distance always exceeds the linear prediction (convexity beats the
        # path's curvature), so the correction would stay 0: pretend it overestimated
        method.d_pred[0] += [0.0, 1e-4, 1e-2][k % 3]
        predicted = method.d_pred[0]
        s = plant.step(s, cmd.u, sc.dt).state
        d = np.linalg.norm(robot.ee_position(s) - c)
        method.build(Observation(k + 1, (k + 1) * sc.dt, s.copy()))
        want = -method.damper.k * (d - d_s) + max(predicted - d, 0.0) / sc.dt
        if d >= d_s and want > 0.0:
            want, capped = 0.0, capped + 1
        assert method.l[r] == pytest.approx(want, rel=1e-9, abs=1e-12)
    assert capped >= 5
    # off the step sequence (a replayed or repeated state) there is nothing to correct
    method.build(Observation(5, 5 * sc.dt, s.copy()))
    d = np.linalg.norm(robot.ee_position(s) - c)
    assert method.l[r] == pytest.approx(-method.damper.k * (d - d_s), rel=1e-9)
