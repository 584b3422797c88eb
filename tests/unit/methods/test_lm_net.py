"""`lm_net` / `lm_net_paper`: the operation network, its backward pass, the corrected and
the printed learning rule, the low-level controllers and the domain guard."""

import math

import numpy as np
import pytest

from mmbench.bench.run.plant import Plant
from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import initial_state, load_scenario
from mmbench.methods.errors import OutOfDomain
from mmbench.methods.lm_net import (
    DOMAIN_MARGIN,
    LmNet,
    LmNetSettings,
    check_domain,
    network_inputs,
    paper_geometry,
)
from mmbench.methods.lm_net.control import Heading
from mmbench.methods.lm_net.network import ONES, Inputs, OperationNet, Weights
from mmbench.methods.lm_net.objective import Sphere, cost, output_error
from mmbench.robots import ROBOTS
from mmbench.robots.model import Robot, load_robot

L1, L2, L3 = 0.6, 0.5, 0.5
H = 1e-6  # central-difference step


def random_point(rng: np.random.Generator) -> tuple[Inputs, Weights]:
    """Inputs and weights with w11 theta, w22 theta2 well inside (0, pi)."""
    while True:
        q = Inputs(
            rng.uniform(0.3, 2.8),
            rng.uniform(0.3, 2.8),
            rng.uniform(-2.0, 2.0),
            rng.uniform(-5.0, 5.0),
            rng.uniform(-5.0, 5.0),
        )
        w = Weights(*rng.uniform(0.9, 1.1, size=5))
        if 0.2 < w.w11 * q.theta < math.pi - 0.2 and 0.2 < w.w22 * q.theta2 < math.pi - 0.2:
            return q, w


def outputs(net: OperationNet, q: Inputs, w: Weights) -> np.ndarray:
    n = net.forward(q, w)
    return np.array([n.x31, n.x32, n.x33])


def shifted(w: Weights, k: int, h: float) -> Weights:
    v = list(w)
    v[k] += h
    return Weights(*v)


def fd_gradient(f, w: Weights) -> np.ndarray:
    return np.array([(f(shifted(w, k, H)) - f(shifted(w, k, -H))) / (2 * H) for k in range(5)])


def kinematics(q: Inputs) -> np.ndarray:
    """Eq. (1) of the paper."""
    rho = L2 * math.cos(q.theta2) + L3 * math.cos(q.theta2 + q.theta3)
    return np.array(
        [
            q.xB + math.cos(q.theta) * rho,
            q.yB + math.sin(q.theta) * rho,
            L1 - L2 * math.sin(q.theta2) - L3 * math.sin(q.theta2 + q.theta3),
        ]
    )


# --- the network -------------------------------------------------------------------
def test_forward_is_the_kinematics_of_eq_1_inside_the_domain():
    rng = np.random.default_rng(0)
    net = OperationNet(L1, L2, L3)
    for _ in range(50):
        q, _ = random_point(rng)
        np.testing.assert_allclose(outputs(net, q, ONES), kinematics(q), atol=1e-12)


def test_backward_pass_equals_finite_differences_of_E_p():
    rng = np.random.default_rng(1)
    net = OperationNet(L1, L2, L3)
    for _ in range(50):
        q, w = random_point(rng)
        r = outputs(net, q, w) + rng.normal(scale=0.3, size=3)

        def E(wk: Weights, q: Inputs = q, r: np.ndarray = r) -> float:
            return float(np.sum((outputs(net, q, wk) - r) ** 2))

        n = net.forward(q, w)
        e = 2.0 * (np.array([n.x31, n.x32, n.x33]) - r)
        g = np.array(net.gradient(q, w, net.backward(n, *e)))
        np.testing.assert_allclose(g, fd_gradient(E, w), rtol=1e-6, atol=1e-6)


def test_jacobian_by_unit_backward_passes_equals_finite_differences():
    rng = np.random.default_rng(2)
    net = OperationNet(L1, L2, L3)
    for _ in range(20):
        q, w = random_point(rng)
        J = np.array(net.jacobian(q, w, net.forward(q, w)))
        J_fd = np.column_stack(
            [
                (outputs(net, q, shifted(w, k, H)) - outputs(net, q, shifted(w, k, -H))) / (2 * H)
                for k in range(5)
            ]
        )
        np.testing.assert_allclose(J, J_fd, atol=1e-7)


def test_jtj_diagonal_is_the_errata_closed_form_and_the_full_chain_column_norm():
    rng = np.random.default_rng(3)
    net = OperationNet(L1, L2, L3)
    for _ in range(20):
        q, w = random_point(rng)
        n = net.forward(q, w)
        D = np.array(net.jtj_diagonal(q, w, n))
        J = np.array(net.jacobian(q, w, n))
        np.testing.assert_allclose(D, np.sum(J**2, axis=0), rtol=1e-12, atol=1e-12)
        # docs/paper_errata.md's closed forms, stated at w = 1
        n1 = net.forward(q, ONES)
        closed = [
            q.theta**2 * n1.x22**2,
            q.theta2**2 * (L2**2 + L3**2 + 2 * L2 * L3 * math.cos(q.theta3)),
            L3**2 * q.theta3**2,
            q.xB**2,
            q.yB**2,
        ]
        np.testing.assert_allclose(net.jtj_diagonal(q, ONES, n1), closed, rtol=1e-12)


def test_printed_backward_pass_differs_only_in_the_sign_of_eq_12():
    rng = np.random.default_rng(4)
    good, printed = OperationNet(L1, L2, L3), OperationNet(L1, L2, L3, printed=True)
    for _ in range(20):
        q, w = random_point(rng)
        n = good.forward(q, w)
        eps3 = rng.normal(size=3)
        a, b = good.backward(n, *eps3), printed.backward(n, *eps3)
        for field in a._fields:
            if field != "eps12":
                assert getattr(a, field) == getattr(b, field), field
        # (12): +eps22 l2 (right) vs -eps22 l2 (printed)
        assert b.eps12 == pytest.approx(a.eps12 - 2.0 * a.eps22 * L2, abs=1e-12)
        assert a.eps12 != pytest.approx(b.eps12)


# --- the learning rules ------------------------------------------------------------
def make(rule: str = "corrected", scenario: str = "line", **kw) -> tuple[LmNet, np.ndarray]:
    sc = load_scenario(scenario)
    robot = load_robot("paper_mm")
    s0 = initial_state(sc, robot)
    m = LmNet(LmNetSettings(rule=rule, **kw))
    m.reset(robot, sc.task(), s0)
    return m, s0


def inputs(m: LmNet, s: np.ndarray) -> Inputs:
    return network_inputs(s, m.geometry.d)


def heading(s: np.ndarray) -> Heading:
    return Heading(math.cos(s[2]), math.sin(s[2]))


def error_signals(m: LmNet, n, r) -> tuple[float, float, float]:
    return output_error(n, r, m.obstacles, m.settings.alpha, m.paper)


def test_output_error_signals_corrected_is_dE_dx3_printed_is_its_negative():
    good, s0 = make()
    printed, _ = make("paper")
    q = inputs(good, s0)
    n = good.net.forward(q, ONES)
    r = (1.1, 0.95, 0.3)
    x3 = np.array([n.x31, n.x32, n.x33])
    np.testing.assert_allclose(error_signals(good, n, r), 2.0 * (x3 - np.array(r)), atol=1e-15)
    np.testing.assert_allclose(error_signals(printed, n, r), 2.0 * (np.array(r) - x3), atol=1e-15)


def test_corrected_diagonal_step_is_lm_with_the_full_chain_denominator():
    m, s0 = make(reach_limit=False)
    q = inputs(m, s0)
    n = m.net.forward(q, ONES)
    r = (n.x31 + 0.01, n.x32 - 0.02, n.x33 + 0.005)
    e = np.array([n.x31, n.x32, n.x33]) - np.array(r)
    J = np.array(m.net.jacobian(q, ONES, n))
    expected = 1.0 - (J.T @ e) / (np.sum(J**2, axis=0) + m.rule.mu)
    np.testing.assert_allclose(
        m.rule.proposal(q, ONES, n, r, (), heading(s0)), expected, rtol=1e-12
    )
    # the full option is the 5 x 5 LM step
    f, _ = make(full=True, reach_limit=False)
    full = 1.0 - np.linalg.solve(J.T @ J + f.rule.mu * np.eye(5), J.T @ e)
    np.testing.assert_allclose(f.rule.proposal(q, ONES, n, r, (), heading(s0)), full, rtol=1e-9)


def test_printed_step_is_eq_23_with_the_local_j_of_eq_24():
    m, s0 = make("paper")
    q = inputs(m, s0)
    n = m.net.forward(q, ONES)
    r = (n.x31 + 0.01, n.x32 - 0.02, n.x33 + 0.005)
    e = m.net.backward(n, *error_signals(m, n, r))
    j = [-q.theta * math.sin(q.theta), -q.theta2 * math.sin(q.theta2), q.theta3, q.xB, q.yB]
    eps = [e.eps11, e.eps12, e.eps14, e.eps31, e.eps32]
    expected = [1.0 - j[k] / (j[k] ** 2 + m.rule.mu) * eps[k] for k in range(5)]
    np.testing.assert_allclose(
        m.rule.proposal(q, ONES, n, r, (), heading(s0)), expected, rtol=1e-12
    )


# the corrected rule's loop: compiled (`lm_net.compiled`, where no obstacle is near) or
# `LmRule.train`'s Python loop; both must follow the rule
LOOPS = ["compiled", "python"]


def use_loop(m, loop: str) -> None:
    if loop == "python":
        m.rule._compiled = None


@pytest.mark.parametrize("loop", LOOPS)
def test_corrected_training_never_raises_E_p_and_keeps_mu_above_its_floor(loop):
    rng = np.random.default_rng(5)
    m, s0 = make()
    use_loop(m, loop)
    q0 = inputs(m, s0)
    for _ in range(30):
        r = tuple(np.array(kinematics(q0)) + rng.normal(scale=0.05, size=3))
        m.rule.mu = float(rng.uniform(0.05, 2.0))
        w, n, E, E_start = m.rule.train(q0, r, ONES, m.obstacles, heading(s0))
        assert E <= E_start
        assert m.rule.mu >= m.settings.mu0


@pytest.mark.parametrize("loop", LOOPS)
@pytest.mark.parametrize("rule", ["corrected", "paper"])
def test_mu_rule_per_iteration(rule, loop):
    """Corrected: improvement -> mu * 0.95 (floor mu0), failure -> mu * 1.05 and the step
    is rejected.  Printed: improvement -> mu * 1.05, failure -> mu * 0.95, no rejection.
    The printed rule climbs E_p from almost any reference a few cm away: only references
    metres away (scale 3 m) give it improving steps too, so both of its branches run."""
    rng = np.random.default_rng(7)
    scale = 0.3 if rule == "corrected" else 3.0
    m, s0 = make(rule, iterations=1, **({} if rule == "paper" else {"reach_limit": False}))
    use_loop(m, loop)
    q0 = inputs(m, s0)
    seen = set()
    for _ in range(60):
        r = tuple(np.array(kinematics(q0)) + rng.normal(scale=scale, size=3))
        mu = m.rule.mu = float(10.0 ** rng.uniform(-3.0, 1.0))
        w, n, E, E_start = m.rule.train(q0, r, ONES, m.obstacles, heading(s0))
        improved = E < E_start
        seen.add(improved)
        if rule == "corrected":
            want = max(mu * 0.95, 0.05) if improved else mu * 1.05
            if not improved:
                assert w == ONES and E == E_start
        else:
            want = mu * 1.05 if improved else mu * 0.95
        assert m.rule.mu == pytest.approx(want, rel=1e-12)
    assert seen == {True, False}  # both branches exercised, for either rule


def test_obstacle_cost_is_continuous_at_the_detection_sphere_only_when_corrected():
    good, _ = make(scenario="obstacle")
    printed, _ = make("paper", scenario="obstacle")
    ox, oy, oz, r_d, beta, _ = good.obstacles[0]
    net = good.net
    n_at = net.forward(Inputs(1.0, 1.0, -1.0, 1.0, 1.0), ONES)
    # place the network output just inside and just outside the sphere (shift xB)
    d_vec = np.array([n_at.x31 - ox, n_at.x32 - oy, n_at.x33 - oz])
    u = d_vec / np.linalg.norm(d_vec)
    costs = {}
    for name, m in (("good", good), ("printed", printed)):
        vals = []
        for rad in (r_d - 1e-9, r_d + 1e-9):
            target = np.array([ox, oy, oz]) + rad * u
            n = n_at._replace(x31=target[0], x32=target[1], x33=target[2])
            vals.append(cost(n, tuple(target), m.obstacles, m.settings.alpha))  # no tracking error
        costs[name] = vals
    assert costs["good"][0] == pytest.approx(costs["good"][1], abs=1e-8)
    assert costs["printed"][0] - costs["printed"][1] == pytest.approx(
        math.exp(-beta * r_d), rel=1e-6
    )


# --- low-level controllers -----------------------------------------------------------
def test_low_level_controllers_land_the_robot_on_the_reference_state():
    rng = np.random.default_rng(6)
    m, s0 = make()
    robot = load_robot("paper_mm")
    plant = Plant(robot.limits)
    for _ in range(20):
        s = s0 + np.concatenate([rng.normal(scale=0.05, size=3), rng.normal(scale=0.1, size=3)])
        q = inputs(m, s)
        dq = np.array([0.005, -0.005, 0.005, 0.003, -0.002]) * rng.uniform(-1, 1, size=5)
        q_next = Inputs(*(np.array(q) + dq))
        u = m.control.command(s, q, q_next, q)
        step = plant.step(s, u, m.dt)
        assert not step.saturated
        np.testing.assert_allclose(inputs(m, step.state), q_next, atol=1e-10)


@pytest.mark.parametrize("scenario", ["line", "obstacle_centered"])
def test_a_reach_limited_step_is_one_the_plant_does_without_saturating(scenario):
    # theta = theta1 + phi: a step that turns the base one way and theta the other needs
    # theta1 to move by the sum, which the bound on theta1 (not on theta) must catch
    rng = np.random.default_rng(11)
    m, s0 = make(scenario=scenario, exact_base=False)
    robot = load_robot("paper_mm")
    q = inputs(m, s0)
    limited = 0
    for _ in range(200):
        delta = list(rng.normal(scale=0.05, size=5))
        step = m.reach.limit(q, ONES, delta, heading(s0))
        limited += step != delta
        assert m.reach.within(q, ONES, heading(s0), *(x * (1 - 1e-9) for x in step))
        q_next = Inputs(*(q[k] * (1.0 + step[k]) for k in range(5)))
        u = m.control.command(s0, q, q_next, q)  # measured = previous reference: feed-forward only
        # within the rate limits (up to rounding: a limited step sits on one of them)
        assert np.all(np.abs(u) <= robot.limits.u_upper * (1.0 + 1e-9))
    assert limited > 100  # the steps drawn are mostly beyond reach: the bound was exercised


# --- the domain guard ---------------------------------------------------------------
@pytest.mark.parametrize("theta", [0.0, -0.3, math.pi, 3.5, DOMAIN_MARGIN / 2])
def test_domain_guard_fires_outside_0_pi(theta):
    with pytest.raises(OutOfDomain, match="theta = theta1"):
        check_domain(Inputs(theta, 1.0, -1.0, 1.0, 1.0), "test")
    with pytest.raises(OutOfDomain, match="theta2"):
        check_domain(Inputs(1.0, theta, -1.0, 1.0, 1.0), "test")
    check_domain(Inputs(1.0, 1.0, -1.0, 1.0, 1.0), "test")  # inside: no error


def _paper_robot_with_upper_arm(l2: float) -> Robot:
    """A private copy of paper_mm (the shared model stays as it is) whose upper arm, the
    theta2 -> theta3 offset, is `l2` [m] long."""
    robot = Robot(ROBOTS["paper_mm"])
    placement = robot.model.jointPlacements[4]
    placement.translation = np.array([l2, 0.0, 0.0])
    robot.model.jointPlacements[4] = placement
    robot.data = robot.model.createData()
    return robot


def test_geometry_is_read_from_the_model_and_checked_at_reset(monkeypatch):
    g = paper_geometry(load_robot("paper_mm"))
    assert (g.d, g.l1, g.l2, g.l3) == (0.3, 0.6, 0.5, 0.5)
    # read, not assumed: a longer upper arm in the model is the network's l2, and reset
    # on that robot passes its own check (the network equals Pinocchio at the start)
    sc = load_scenario("line")
    long_arm = _paper_robot_with_upper_arm(0.55)
    s0 = initial_state(sc, long_arm)
    m = LmNet(LmNetSettings())
    m.reset(long_arm, sc.task(), s0.copy())
    assert m.geometry.l2 == 0.55
    np.testing.assert_allclose(
        outputs(m.net, inputs(m, s0), ONES), long_arm.ee_position(s0), atol=1e-12
    )
    # checked at reset: a geometry that disagrees with the model (here the paper's
    # printed l2 = 0.5 on the 0.55 m robot) is refused before the first step
    import mmbench.methods.lm_net.method as lm_method

    monkeypatch.setattr(lm_method, "paper_geometry", lambda robot: g)
    with pytest.raises(OutOfDomain, match="differs from the robot's end-effector position"):
        LmNet(LmNetSettings()).reset(long_arm, sc.task(), s0.copy())


@pytest.mark.parametrize("method", ["lm_net", "lm_net_paper"])
def test_on_tiago_the_row_says_out_of_domain(method):
    row = run(method, load_scenario("line"), robot_name="tiago").row
    assert row["status"] == "error"
    assert "out of domain" in row["message"] and "paper's robot" in row["message"]


def test_a_start_state_outside_the_domain_is_an_error_row():
    row = run("lm_net", load_scenario("line_reversed")).row
    assert row["status"] == "error"
    assert "out of domain" in row["message"] and "(0, pi)" in row["message"]


# --- the rules end to end --------------------------------------------------------------
def test_lm_net_tracks_the_line_and_lm_net_paper_diverges():
    # bounds 1.25 x the values measured on 2026-12-15 (RMS 0.278 mm, final 0.026 mm):
    # two iterations per step instead of five track 8 x worse and must not pass
    good = run("lm_net", load_scenario("line")).row
    assert good["status"] == "ok"
    assert good["rms_error_m"] < 3.5e-4 and good["final_error_m"] < 3.3e-5
    bad = run("lm_net_paper", load_scenario("line")).row
    assert bad["status"] == "diverged"
    assert bad["message"].startswith("step ") and "the learning rule raised E_p" in bad["message"]


def test_settings_are_validated():
    with pytest.raises(ValueError, match="rule"):
        LmNetSettings(rule="nope")
    with pytest.raises(ValueError, match="full"):
        LmNetSettings(rule="paper", full=True)
    with pytest.raises(ValueError, match="iterations"):
        LmNetSettings(iterations=0)


def test_local_frame_lifts_the_theta_domain_limit():
    """frame = "local" keeps theta = pi/2 inside the network: the reversed line, out of
    the world-frame domain from its first step, is tracked."""
    row = run("lm_net", load_scenario("line_reversed"), overrides={"frame": "local"}).row
    # 1.25 x the measured RMS 0.191 mm and final 0.055 mm
    assert row["status"] == "ok" and row["rms_error_m"] < 2.4e-4 and row["final_error_m"] < 7e-5


def test_reference_recursion_restarts_from_the_measurement_when_the_robot_is_far():
    from mmbench.methods.base import Observation

    m, s0 = make()
    assert m.step(Observation(0, 0.0, s0.copy())).info["reanchored"] == 0.0
    moved = s0.copy()
    moved[0] += 0.5  # the robot is 0.5 m from where the reference put it
    info = m.step(Observation(1, 0.01, moved)).info
    assert info["reanchored"] == 1.0
    # trained from the measured state (one reach-limited step from it), not from the
    # reference 0.5 m away
    p = np.array([info["x31"], info["x32"], info["x33"]])
    assert np.linalg.norm(p - load_robot("paper_mm").ee_position(moved)) < 0.05


def test_network_with_geometry_from_the_model_equals_pinocchio():
    rng = np.random.default_rng(8)
    m, s0 = make()
    robot = load_robot("paper_mm")
    for _ in range(30):
        s = s0 + rng.normal(scale=[1.0, 1.0, 0.3, 0.3, 0.3, 0.5])
        q = inputs(m, s)
        if not (0.1 < q.theta < 3.0 and 0.1 < q.theta2 < 3.0):
            continue
        np.testing.assert_allclose(outputs(m.net, q, ONES), robot.ee_position(s), atol=1e-12)


def test_obstacle_step_slides_on_the_detection_sphere_instead_of_entering_it():
    """A reference just behind a sphere: the free Gauss-Newton step would enter it (and
    be rejected for ever); the obstacle step stops on it and lowers E_p."""
    m, s0 = make(scenario="obstacle", reach_limit=False, v_around=0.0)
    q = inputs(m, s0)
    n = m.net.forward(q, ONES)
    x = np.array([n.x31, n.x32, n.x33])
    r_d, beta = 0.3, 5.0
    ahead = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
    side = np.array([-1.0, 1.0, 0.0]) / math.sqrt(2.0)
    # centre 1 mm beyond the sphere's reach, a little to the side; the reference behind it
    c = x + (r_d + 1e-3) * (0.995 * ahead - 0.0999 * side)
    r = tuple(x + 0.02 * ahead)
    near = (Sphere(*c, r_d, beta, math.exp(-beta * r_d)),)
    w = m.rule.proposal(q, ONES, n, r, near, heading(s0))
    x_new = outputs(m.net, q, w)
    assert np.linalg.norm(x_new - c) > r_d - 1e-4  # on the sphere, not in it
    alpha = m.settings.alpha
    assert cost(m.net.forward(q, w), r, near, alpha) < cost(n, r, near, alpha)  # improved
    # the free step goes in
    free = outputs(m.net, q, m.rule.proposal(q, ONES, n, r, (), heading(s0)))
    assert np.linalg.norm(free - c) < r_d - 1e-3


def test_local_frame_maps_the_network_and_obstacles_rigidly():
    """The local frame is a rigid motion: the network's output there, turned back, is the
    world-frame output, distances to obstacles are kept, and unit weights transfer back to
    the world-frame inputs."""
    from mmbench.methods.lm_net.frame import LocalFrame

    rng = np.random.default_rng(12)
    net = OperationNet(L1, L2, L3)
    for _ in range(20):
        q, _ = random_point(rng)
        frame = LocalFrame.at(q, 1.0)
        n_world = net.forward(q, ONES)
        n_back = frame.nodes_to_world(net.forward(frame.inputs(q), ONES))
        np.testing.assert_allclose(n_back[8:11], n_world[8:11], atol=1e-12)
        np.testing.assert_allclose(frame.inputs_to_world(frame.inputs(q)), q, atol=1e-12)
        o = Sphere(*rng.uniform(-3.0, 3.0, size=3), 0.3, 5.0, 0.0)
        (o_loc,) = frame.spheres((o,))
        x_loc = frame.point(tuple(n_world[8:11]))
        assert math.dist(x_loc, o_loc[:3]) == pytest.approx(math.dist(n_world[8:11], o[:3]))
