"""`nmpc` (class NmpcRti): the condensed, move-blocked real-time iteration (`nmpc.condensed`, `nmpc.rti`).

Its problem is `nmpc_ms`'s with the inputs blocked and the states eliminated: unblocked it
has the same optimum; its joint rows at the block ends keep every node within the
limits; its obstacle rows hold at every node; a QP DAQP does not solve falls back to the
shifted plan, and enough of them in a row end the run.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

from mmbench.bench.run.plant import Plant
from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import initial_state, load_scenario
from mmbench.methods.base import Observation
from mmbench.methods.errors import MethodConfigError, SolverFailure
from mmbench.methods.nmpc.condensed import block_lengths, block_shift
from mmbench.methods.nmpc.ocp import build_ocp
from mmbench.methods.nmpc.rti import NmpcRti
from mmbench.methods.nmpc.settings import NmpcSettings
from mmbench.methods.nmpc.shift import shift_maps
from mmbench.methods.registry import make_method, make_settings
from mmbench.robots.model import load_robot
from tests.helpers import drive, scenario_slice
from tests.unit.methods.nmpc_plans import last_plan


def test_blocks_cover_the_horizon_first_interval_alone_then_growing():
    for N in range(1, 61):
        for nb in range(1, N + 1):
            lengths = block_lengths(N, nb)
            assert lengths.sum() == N and len(lengths) == nb and lengths.min() >= 1
            if nb > 1:
                assert lengths[0] == 1 and np.all(np.diff(lengths[1:]) >= 0), (N, nb, lengths)
    assert block_lengths(20, 6).tolist() == [1, 1, 3, 4, 5, 6]  # the default


def test_unblocked_shift_is_the_multiple_shooting_shift():
    sc = load_scenario("line")
    st = NmpcSettings()
    ocp = build_ocp(load_robot(sc.robot), sc.task(), st)
    blocks = np.arange(st.horizon)
    assert block_shift(ocp.tau, blocks, sc.dt).tolist() == shift_maps(ocp, sc.dt).intervals.tolist()
    # the default blocks [1, 1, 3, 4, 5, 6] on tau = 0, 0.01, 0.06, ...: each new block's
    # midpoint one period later falls in the old block after it, but the first's
    default = np.repeat(np.arange(6), block_lengths(20, 6))
    assert block_shift(ocp.tau, default, sc.dt).tolist() == [1, 1, 2, 3, 4, 5]


@pytest.mark.parametrize(
    ("scenario", "tol"), [("line", 1e-5), pytest.param("tiago_line", 2e-4, marks=pytest.mark.slow)]
)
def test_unblocked_condensed_problem_has_the_multiple_shooting_optimum(scenario, tol):
    """With as many blocks as intervals (no blocking) the primed plan (30 real-time
    iterations at t = 0) is nmpc_ipopt's converged plan of the multiple-shooting OCP.
    Measured (2026-12-17): 3.0e-7 on line, 5.7e-5 on tiago_line (inputs, m/s and rad/s)."""
    sc = load_scenario(scenario)
    robot = load_robot(sc.robot)
    plans = []
    # the virtual machine: a compile of the unblocked TIAGo problem is not worth a test
    for name, settings in (
        ("nmpc", {"blocks": 20, "codegen": False}),
        ("nmpc_ipopt", {"tol": 1e-10}),
    ):
        method = make_method(name, settings)
        method.reset(robot, sc.task(), initial_state(sc, robot))
        plans.append(last_plan(method))
    rti, ipopt = plans
    assert np.max(np.abs(ipopt.inputs)) > 0.3  # a plan that moves
    np.testing.assert_allclose(rti.inputs, ipopt.inputs, rtol=0, atol=tol)
    np.testing.assert_allclose(rti.states, ipopt.states, rtol=0, atol=tol)


@pytest.mark.slow
def test_joint_limits_hold_at_every_node_though_rows_are_at_block_ends_only():
    """Without the posture and limit terms, TIAGo's joints reach their limits on
    tiago_line (from step ~400): every node of every plan stays within them, since a
    joint moves monotonically within a block."""
    sc = load_scenario("tiago_line")
    robot = load_robot(sc.robot)
    lo, hi = robot.limits.q_lower, robot.limits.q_upper
    method = make_method("nmpc", {"w_posture": 0.0, "w_limits": 0.0, "codegen": False})
    worst, closest = -np.inf, np.inf
    for _k, _cmd in drive(method, sc, 600, start=300):
        q = last_plan(method).states[1:, 3:]
        worst = max(worst, float(np.max(np.maximum(q - hi, lo - q))))
        closest = min(closest, float(np.min(np.minimum(hi - q, q - lo))))
    assert closest < 1e-6  # a joint really is at its limit in the plans
    assert worst < 1e-9


def test_obstacle_rows_hold_at_every_node_of_the_returned_plans():
    sc = load_scenario("obstacle")
    (o,) = sc.obstacles
    c, r_d = np.asarray(o.center), sc.detection_radius(o)
    method = make_method("nmpc")
    worst_node, worst_node1, active = np.inf, np.inf, 0
    for _k, cmd in drive(method, sc, 520, start=420):  # passing the obstacle
        plan = last_plan(method)
        assert plan.ee.shape == (method.N + 1, 3) and plan.inputs.shape == (method.N, method.nu)
        d = np.linalg.norm(plan.ee[1:] - c, axis=1) - r_d
        active += int(np.min(d) < 1e-3)
        worst_node = min(worst_node, float(np.min(d)))
        worst_node1 = min(worst_node1, float(d[0]))
        assert cmd.info["fallback"] == 0.0 and cmd.info["slack_max"] < 1e-6
    assert active > 50
    # the linearisation error of the real-time iterations, measured (2026-12-17) on the
    # whole run: -0.017 mm at node 1, -0.7 mm at the far nodes (-152 mm with no trust
    # region, -186 mm with one iteration and none)
    assert worst_node1 > -method.settings.feas_tol
    assert worst_node > -1.5e-3


def test_slack_is_used_only_when_the_start_is_inside_the_margin():
    from mmbench.bench.scenario.model import Obstacle

    base = scenario_slice("line", 0.4)
    robot = load_robot(base.robot)
    p0 = robot.ee_position(initial_state(base, robot))
    inside = Obstacle(center=tuple(p0 + [0.0, 0.0, 0.25]), radius=0.2)  # 0.05 m inside
    res = run("nmpc", dataclasses.replace(base, obstacles=(inside,)))
    tr = res.trace
    assert res.row["status"] == "ok"
    assert tr["info_slack_max"].iloc[1] > 1e-3
    assert tr["info_slack_max"].iloc[-1] < 1e-9
    d = tr["obstacle_distance_m"].to_numpy()
    assert d[-1] >= base.ee_radius - 1e-4 and d[-1] > d[0]


def test_an_unsolved_qp_falls_back_to_the_shifted_plan_then_ends_the_run(monkeypatch):
    """From step 10 on every QP fails: each step applies the previous plan shifted by one
    period (here: its second block, see the shift test), and the fifth failure in a row
    ends the run."""
    fail_from = 10
    orig = NmpcRti._iterate

    def iterate(self):
        return None if getattr(self, "_k", 0) >= fail_from else orig(self)  # priming: k = 0

    def step(self, obs, _orig=NmpcRti.step):
        self._k = obs.k
        return _orig(self, obs)

    monkeypatch.setattr(NmpcRti, "_iterate", iterate)
    monkeypatch.setattr(NmpcRti, "step", step)
    method = make_method("nmpc", {"max_failures": 5})
    sc = scenario_slice("line", 0.5)
    plans, cmds = [], []
    with pytest.raises(SolverFailure, match="5 consecutive failed solves"):
        for _k, cmd in drive(method, sc, sc.steps):
            plans.append(last_plan(method))
            cmds.append(cmd)
    assert len(cmds) == fail_from + 4  # four fallbacks, the fifth failure ends it
    assert [c.info["fallback"] for c in cmds[fail_from - 1 :]] == [0.0, 1.0, 1.0, 1.0, 1.0]
    shift = np.repeat([1, 1, 2, 3, 4, 5], block_lengths(20, 6))  # old block per interval
    first = np.repeat(np.arange(6), block_lengths(20, 6))
    for k in range(fail_from, fail_from + 4):
        old_blocks = plans[k - 1].inputs[np.searchsorted(first, np.arange(6))]
        np.testing.assert_allclose(plans[k].inputs, old_blocks[shift], atol=1e-12)
        np.testing.assert_allclose(cmds[k].u, old_blocks[1], atol=1e-12)
    assert np.abs(cmds[fail_from].u).max() > 0.1  # a plan that moves, not rest


def test_a_qp_past_its_iteration_limit_is_a_failed_solve():
    """DAQP allowed one active-set iteration solves no QP: priming fails, every step
    falls back, and the fifth failure ends the run with DAQP's exit flag."""
    row = run("nmpc", scenario_slice("line", 0.5), overrides={"qp_max_iter": 1}).row
    assert row["status"] == "solver_failure"
    assert row["fallback_steps"] == 4 and row["steps"] == 4
    assert "consecutive failed solves" in row["message"] and "DAQP exit flag" in row["message"]


def test_a_problem_without_rows_runs():
    """No obstacle and no finite joint limit: no QP row (DAQP gets a row of zeros)."""
    sc = scenario_slice("line", 0.3)
    robot = load_robot(sc.robot)
    inf = np.full_like(robot.limits.q_lower, np.inf)
    free = copy.copy(robot)
    free.limits = dataclasses.replace(robot.limits, q_lower=-inf, q_upper=inf)
    method = make_method("nmpc")
    s = initial_state(sc, robot)
    method.reset(free, sc.task(), s.copy())
    plant = Plant(free.limits)
    for k in range(sc.steps):
        cmd = method.step(Observation(k, k * sc.dt, s.copy()))
        assert cmd.info["fallback"] == 0.0
        s = plant.step(s, cmd.u, sc.dt).state
    assert (
        np.linalg.norm(
            free.ee_position(s) - sc.task().reference.position(np.array([sc.duration]))[0]
        )
        < 1e-3
    )


def test_tracks_a_linescenario_slice():
    row = run("nmpc", scenario_slice("line", 1.0)).row
    assert row["status"] == "ok" and row["fallback_steps"] == 0
    assert row["rms_error_m"] < 1e-6 and row["final_error_m"] < 1e-6


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("blocks", "0"),
        ("blocks", "201"),
        ("qp_max_iter", "0"),
        ("max_iter", "0"),
        ("feas_tol", "0"),
        ("trust_region_first", "2"),
    ],
)
def test_bad_settings_are_settings_errors(field, value):
    with pytest.raises(MethodConfigError, match=field):
        make_settings("nmpc", {field: value})
