"""`nmpc_ms` / `nmpc_ipopt` (class Nmpc): model, warm start, constraints, slack, failure handling.

Short scenario slices keep this file fast; the full scenarios run in test_baselines.py.
"""

from __future__ import annotations

import collections
import dataclasses

import casadi as ca
import numpy as np
import pytest

from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import Obstacle, initial_state, load_scenario
from mmbench.methods import nmpc
from mmbench.methods.errors import MethodConfigError
from mmbench.methods.nmpc import Nmpc, project_reference, transition
from mmbench.methods.registry import make_method, make_settings
from mmbench.robots.kinematics import unicycle_arc
from mmbench.robots.model import load_robot
from tests.helpers import drive, scenario_slice
from tests.unit.methods.nmpc_plans import last_plan

VARIANTS = ("nmpc_ms", "nmpc_ipopt")


def record_qp_tests(monkeypatch: pytest.MonkeyPatch) -> dict[int, tuple[float, ...]]:
    """The last (dual, primal, step, t) of each Nmpc's QP test (`Nmpc._qp_residuals`), by
    id(method): all NaN before its first."""
    last: dict[int, tuple[float, ...]] = collections.defaultdict(lambda: (np.nan,) * 4)

    def residuals(self, _orig=Nmpc._qp_residuals):
        last[id(self)] = r = _orig(self)
        return r

    monkeypatch.setattr(Nmpc, "_qp_residuals", residuals)
    return last


def test_transition_is_the_plant_exactly_and_smooth_through_omega_zero():
    s, u, h = ca.SX.sym("s", 6), ca.SX.sym("u", 5), 0.05
    f = ca.Function("f", [s, u], [transition(s, u, h), ca.jacobian(transition(s, u, h), u)])
    rng = np.random.default_rng(1)
    for omega in (0.0, 1e-9, 1e-4, 1e-3 * 0.999, 1e-3 * 1.001, 0.7, -2.0):
        s0 = rng.normal(size=6)
        u0 = np.concatenate([[rng.uniform(-1, 1), omega], rng.normal(size=3)])
        nxt, jac = (np.asarray(v) for v in f(s0, u0))
        want = unicycle_arc(s0[0], s0[1], s0[2], u0[0], u0[1], h)
        np.testing.assert_allclose(nxt.ravel()[:3], want, rtol=0, atol=1e-14)
        np.testing.assert_allclose(nxt.ravel()[3:], s0[3:] + h * u0[2:], rtol=0, atol=1e-14)
        assert np.all(np.isfinite(jac))


def test_reference_projection_moves_only_unreachable_points_and_breaks_ties_left():
    c, r_d = np.array([3.0, 3.0, 0.35]), 0.3
    line = np.array([3.0, 3.0, 0.35]) + np.outer(np.linspace(-0.5, 0.5, 11), [1.0, 0.0, 0.0])
    out = project_reference(line, [(c, r_d)], tie_break=0.3)
    d_in = np.linalg.norm(line - c, axis=1)
    outside = d_in >= r_d
    np.testing.assert_array_equal(out[outside], line[outside])
    np.testing.assert_allclose(np.linalg.norm(out[~outside] - c, axis=1), r_d, atol=1e-12)
    # through the centre, moving +x: the projection goes to the left (+y) side
    centre = out[np.argmin(d_in)]
    np.testing.assert_allclose(centre, c + [0.0, r_d, 0.0], atol=1e-12)


def test_unknown_solver_is_a_usage_error():
    with pytest.raises(MethodConfigError, match="solver"):
        make_settings("nmpc_ms", {"solver": "snopt"})
    assert make_settings("nmpc_ipopt").solver == "ipopt"


def test_the_real_time_variant_needs_an_iteration():
    """Zero SQP iterations would return the warm start as if it were a solution."""
    with pytest.raises(MethodConfigError, match="max_iter"):
        make_settings("nmpc_ms", {"max_iter": 0})
    assert make_settings("nmpc_ipopt", {"max_iter": 0}).max_iter == 0  # unused by IPOPT


def test_shift_map_on_the_default_grid():
    """dt = 0.01, h = 0.05: the new first period and second interval both lie in the old
    second interval; every later interval moves up by one; the last repeats."""
    sc = scenario_slice("line", 0.1)
    assert sc.dt == 0.01
    method = make_method("nmpc_ms")
    assert method.settings.mpc_dt == 0.05
    robot = load_robot(sc.robot)
    method.reset(robot, sc.task(), initial_state(sc, robot))
    N = method.settings.horizon
    assert method._jmap.tolist() == [1, 1, *range(2, N)]


@pytest.mark.slow
@pytest.mark.parametrize("variant", VARIANTS)
def test_shifted_warm_start_takes_fewer_iterations_than_a_cold_start(variant):
    sc = scenario_slice("line", 0.3)
    # the SQP to convergence (not the real-time budget) so iteration counts can differ
    extra = {"max_iter": 30} if variant == "nmpc_ms" else {}
    warm = run(variant, sc, overrides={**extra, "warm_start": True}).trace
    cold = run(variant, sc, overrides={**extra, "warm_start": False}).trace
    it_warm = warm["info_iterations"].iloc[2:].to_numpy()
    it_cold = cold["info_iterations"].iloc[2:].to_numpy()
    assert (warm["info_success"].iloc[1:] == 1).all() and (cold["info_success"].iloc[1:] == 1).all()
    # measured (2026-12-16): nmpc_ms 3 iterations a step warm against 5 cold
    assert it_warm.sum() < 0.65 * it_cold.sum()
    assert np.median(it_warm) < np.median(it_cold)


@pytest.mark.slow
@pytest.mark.parametrize("variant", VARIANTS)
def test_obstacle_constraint_holds_at_every_node_of_the_returned_plans(variant):
    sc = load_scenario("obstacle")
    (o,) = sc.obstacles
    c, r_d = np.asarray(o.center), sc.detection_radius(o)
    method = make_method(variant)
    worst_node, worst_node1, active = np.inf, np.inf, 0
    # steps 420..520 pass the obstacle (the reference crosses its detection sphere)
    for _k, cmd in drive(method, sc, 520, start=420):
        plan = last_plan(method)
        assert plan.ee.shape == (method.N + 1, 3) and plan.states.shape[0] == method.N + 1
        d = np.linalg.norm(plan.ee[1:] - c, axis=1) - r_d
        active += int(np.min(d) < 1e-3)
        worst_node = min(worst_node, float(np.min(d)))
        worst_node1 = min(worst_node1, float(d[0]))
        assert cmd.info["fallback"] == 0.0
        assert cmd.info["slack_max"] < 1e-6  # feasible: the slack stays unused
    assert active > 50  # the constraint really was active along the way
    # IPOPT converges; one real-time iteration leaves a linearisation error, which the
    # method bounds by feas_tol at node 1 (the next plant state)
    tol = 1e-6 if variant == "nmpc_ipopt" else method.settings.feas_tol
    assert worst_node1 > -tol
    # nmpc_ms's later nodes are a prediction after one real-time iteration: measured
    # -0.73 mm at node 19 on the step the obstacle enters the horizon (2026-12-16, with
    # the posture and limit weights of the IK methods' objective; -12 um before it)
    assert worst_node > -(1e-6 if variant == "nmpc_ipopt" else 1.5e-3)


@pytest.mark.slow
@pytest.mark.parametrize("variant", VARIANTS)
def test_slack_is_used_only_when_the_start_is_inside_the_margin(variant):
    base = scenario_slice("line", 0.4)
    robot = load_robot(base.robot)
    p0 = robot.ee_position(initial_state(base, robot))
    # an obstacle whose safety margin holds the start: 0.05 m from its surface
    inside = Obstacle(center=tuple(p0 + [0.0, 0.0, 0.25]), radius=0.2)
    sc = dataclasses.replace(base, obstacles=(inside,))
    res = run(variant, sc)
    tr = res.trace
    assert res.row["status"] == "ok"
    assert tr["info_slack_max"].iloc[1] > 1e-3  # infeasible at first: slack taken
    assert tr["info_slack_max"].iloc[-1] < 1e-9  # out of the margin: none
    d = tr["obstacle_distance_m"].to_numpy()
    assert d[-1] >= sc.ee_radius - 1e-4 and d[-1] > d[0]  # it left the margin


@pytest.mark.slow
@pytest.mark.parametrize("variant", VARIANTS)
def test_failed_solves_fall_back_to_the_shifted_plan_then_end_the_run(variant, monkeypatch):
    sc = scenario_slice("line", 0.5)
    fail_from = 10
    orig = Nmpc._accepted

    def accepted(self, stats):
        return orig(self, stats) and self._steps_seen < fail_from

    def step(self, obs, _orig=Nmpc.step):
        self._steps_seen = obs.k
        return _orig(self, obs)

    monkeypatch.setattr(Nmpc, "_accepted", accepted)
    monkeypatch.setattr(Nmpc, "step", step)
    method = make_method(variant, {"max_failures": 5})
    plans, cmds = [], []
    with pytest.raises(Exception) as err:
        for _k, cmd in drive(method, sc, sc.steps):
            plans.append(last_plan(method))
            cmds.append(cmd)
    assert type(err.value).__name__ == "SolverFailure"
    assert len(cmds) == fail_from + 4  # four fallbacks, the fifth failure ends it
    assert [c.info["fallback"] for c in cmds[fail_from - 1 :]] == [0.0, 1.0, 1.0, 1.0, 1.0]
    # a fallback applies the previous plan shifted by one period (grid: see
    # test_shift_map_on_the_default_grid)
    jmap = [1, 1, *range(2, method.N)]
    for k in range(fail_from, fail_from + 4):
        np.testing.assert_allclose(plans[k].inputs, plans[k - 1].inputs[jmap], atol=1e-12)
        np.testing.assert_allclose(cmds[k].u, plans[k - 1].inputs[jmap[0]], atol=1e-12)


def test_only_consecutive_failures_end_the_run(monkeypatch):
    """Four failed solves in pairs, limit 3: a good solve in between resets the count."""
    orig = Nmpc._accepted

    def accepted(self, stats):
        return orig(self, stats) and self._steps_seen not in (10, 11, 20, 21)

    def step(self, obs, _orig=Nmpc.step):
        self._steps_seen = obs.k
        return _orig(self, obs)

    monkeypatch.setattr(Nmpc, "_accepted", accepted)
    monkeypatch.setattr(Nmpc, "step", step)
    row = run("nmpc_ms", scenario_slice("line", 0.3), overrides={"max_failures": 3}).row
    assert row["status"] == "ok", row["message"]
    assert row["fallback_steps"] == 4


def test_forced_failure_through_a_setting_ends_as_solver_failure():
    """IPOPT allowed one iteration cannot converge: fallbacks, then solver_failure."""
    row = run("nmpc_ipopt", scenario_slice("line", 0.5), overrides={"ipopt_max_iter": 1}).row
    assert row["status"] == "solver_failure"
    assert row["fallback_steps"] == 4 and row["steps"] == 4
    assert "consecutive failed solves" in row["message"]


@pytest.mark.parametrize("variant", VARIANTS)
def test_tracks_a_linescenario_slice(variant):
    row = run(variant, scenario_slice("line", 1.0)).row
    assert row["status"] == "ok" and row["fallback_steps"] == 0
    # 3 x the measured 0.042 um (solver-noise sized); the old 0.1 mm bound let a tracking
    # weight ten times too small (0.42 um) pass
    assert row["rms_error_m"] < 1.25e-7 and row["final_error_m"] < 2.1e-7


@pytest.mark.slow
def test_wrong_qp_steps_are_retried_not_accepted(monkeypatch):
    """qrqp allowed one active-set iteration returns wrong steps with sqpmethod's usual
    real-time status.  Every step whose qrqp result differs from the fully solved QP's is
    retried with PIQP (or falls back), and what is applied is the right step: the QP's,
    up to the retry's backtracking (`piqp_step`)."""
    qp_tests = record_qp_tests(monkeypatch)
    sc = scenario_slice("obstacle", 5.2)
    robot = load_robot(sc.robot)
    # the reference solves each QP fully (qrqp to 100 iterations), built before qrqp is crippled
    monkeypatch.setitem(nmpc.QP_OPTIONS, "qrqp", {**nmpc.QP_OPTIONS["qrqp"], "max_iter": 100})
    reference = make_method("nmpc_ms")
    reference.reset(robot, sc.task(), initial_state(sc, robot))
    monkeypatch.setitem(nmpc.QP_OPTIONS, "qrqp", {**nmpc.QP_OPTIONS["qrqp"], "max_iter": 1})
    method = make_method("nmpc_ms", {"piqp_first": 0})  # every step tries qrqp first
    right_u0: list[np.ndarray] = []
    start_u0: list[np.ndarray] = []
    wrong: list[bool] = []
    t_applied: list[float] = []  # the step length the QP test fitted
    t_ref: list[float] = []
    stepping = []  # empty during reset's priming solves

    def step(self, obs, _orig=Nmpc.step):
        stepping.append(True)
        cmd = _orig(self, obs)
        t_applied.append(qp_tests[id(self)][3])
        return cmd

    def solve(self, x0, lam_x0, lam_g0, _orig=Nmpc._solve):
        stats = _orig(self, x0, lam_x0, lam_g0)
        if self is method and self._nlp is self._primary and stepping:
            ref = reference._primary
            for name in ("x0", "p", "lam_x0", "lam_g0"):
                ref.arg[name][:] = self._primary.arg[name]
            ref()
            reference._nlp = reference._primary
            iu0 = self.ocp.iu[0]
            right_u0.append(ref.res["x"][iu0].copy())
            start_u0.append(self._primary.arg["x0"][iu0].copy())
            # a step is wrong when it is not the QP's solution up to a line search (the
            # reference's step, undone of its own line search; qrqp at 100 iterations
            # is not always a solution either: then the step is not judged)
            solved = reference._qp_solved()
            x0_u = self._primary.arg["x0"][iu0]
            d = (ref.res["x"][iu0] - x0_u) / max(qp_tests[id(reference)][3], 1e-3)
            v = self._primary.res["x"][iu0] - x0_u
            t = float(np.dot(v, d) / np.dot(d, d)) if np.dot(d, d) > 0 else 0.0
            wrong.append(bool(np.max(np.abs(v - t * d)) > 1e-3) and solved)
            t_ref.append(qp_tests[id(reference)][3])  # sqpmethod's line search
        return stats

    monkeypatch.setattr(Nmpc, "_solve", solve)
    monkeypatch.setattr(Nmpc, "step", step)
    cmds = [cmd for _k, cmd in drive(method, sc, sc.steps)]
    assert len(wrong) == len(cmds)
    bad = [k for k, w in enumerate(wrong) if w]
    assert len(bad) >= 10  # the crippled QP really does go wrong
    for k in bad:
        info = cmds[k].info
        assert info["backup_qp"] == 1.0 or info["fallback"] == 1.0, k
        if info["fallback"] == 0.0:
            lim = robot.limits
            t = t_applied[k]
            d_qp = (right_u0[k] - start_u0[k]) / t_ref[k]
            want = np.clip(start_u0[k] + t * d_qp, lim.u_lower, lim.u_upper)
            np.testing.assert_allclose(cmds[k].u, want, atol=1e-3)
    assert sum(c.info["qp_rejects"] for c in cmds) >= 0.5 * len(bad)


@pytest.mark.slow
def test_the_piqp_retry_is_the_qp_solution_with_multipliers_that_pass_the_qp_test(monkeypatch):
    """On the steps of a run next to the obstacle, the PIQP step (no backtracking needed
    there) is the fully solved qrqp step, and its cleaned multipliers pass the QP test:
    a sign error or a multiplier left on an inactive row fails it."""
    monkeypatch.setitem(nmpc.QP_OPTIONS, "qrqp", {**nmpc.QP_OPTIONS["qrqp"], "max_iter": 100})
    qp_tests = record_qp_tests(monkeypatch)
    sc = scenario_slice("obstacle", 5.0)
    method = make_method("nmpc_ms")
    compared = []

    def solve(self, x0, lam_x0, lam_g0, _orig=Nmpc._solve):
        stats = _orig(self, x0, lam_x0, lam_g0)
        if self._nlp is self._primary and stats["iter_count"] == 1 and self._qp_solved():
            t_qrqp = qp_tests[id(self)][3]
            u_qrqp = self._primary.res["x"].copy()
            self._nlp = self._backup
            self._backup()
            assert self._qp_solved(), qp_tests[id(self)]
            if qp_tests[id(self)][3] == 1.0 and t_qrqp == 1.0:
                compared.append(np.max(np.abs(self._backup.res["x"] - u_qrqp)))
            self._nlp = self._primary
        return stats

    monkeypatch.setattr(Nmpc, "_solve", solve)
    list(drive(method, sc, sc.steps, start=0))
    assert len(compared) >= 50
    assert max(compared) < 1e-6


@pytest.mark.slow
def test_after_a_step_qrqp_failed_on_the_next_steps_start_with_piqp(monkeypatch):
    """qrqp crippled to one active-set iteration fails often next to the obstacle: each
    step PIQP rescues is followed by `piqp_first` steps that PIQP solves first, then the
    order returns to qrqp."""
    monkeypatch.setitem(nmpc.QP_OPTIONS, "qrqp", {**nmpc.QP_OPTIONS["qrqp"], "max_iter": 1})
    sc = scenario_slice("obstacle", 5.2)
    method = make_method("nmpc_ms", {"piqp_first": 3})
    infos = [cmd.info for _k, cmd in drive(method, sc, sc.steps)]
    rescued = [k for k, i in enumerate(infos) if i["backup_qp"] == 1.0 and i["piqp"] == 1.0]
    assert len(rescued) >= 5
    for k in rescued:
        after = infos[k + 1 : k + 4]
        for j, i in enumerate(after):
            if i["backup_qp"] == 1.0:  # a rejected PIQP-first step: qrqp first again
                break
            assert i["piqp"] == 1.0, (k, j)
    # and qrqp gets its turn again: steps it solves first follow the PIQP runs
    first_by_qrqp = [k for k, i in enumerate(infos) if i["piqp"] == 0.0 and i["backup_qp"] == 0.0]
    assert any(k > rescued[0] + 3 for k in first_by_qrqp)


def test_the_limit_repulsion_is_zero_inside_the_band_edges_and_counts_in_band_units():
    """b_j(q): 0 away from the limits, the penetration into the band of limit_margin x
    range next to a limit in units of that band (1 at the limit itself), squared as the
    residual (the cost is its fourth power)."""
    from mmbench.methods.nmpc.ocp import limit_penetration

    robot = load_robot("paper_mm")
    st = make_settings("nmpc_ms", {"limit_margin": 0.1})
    lo, hi = robot.limits.q_lower, robot.limits.q_upper
    edge = 0.1 * (hi - lo)
    q = ca.SX.sym("q", robot.n_arm)
    f = ca.Function("b", [q], [limit_penetration(robot, st, q)])
    np.testing.assert_allclose(np.asarray(f(0.5 * (lo + hi))).ravel(), 0.0, atol=0.0)
    np.testing.assert_allclose(np.asarray(f(lo + edge)).ravel(), 0.0, atol=1e-15)
    np.testing.assert_allclose(np.asarray(f(lo)).ravel(), 1.0, rtol=1e-12)  # (-1)^2
    np.testing.assert_allclose(np.asarray(f(hi - 0.5 * edge)).ravel(), 0.25, rtol=1e-12)


@pytest.mark.parametrize("margin", ["0", "0.5", "-0.1"])
def test_limit_margin_outside_its_range_is_a_settings_error(margin):
    with pytest.raises(MethodConfigError, match="limit_margin"):
        make_settings("nmpc_ms", {"limit_margin": margin})
