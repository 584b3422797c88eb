"""The plant: exact no-slip integration, saturation and clamping, each counted."""

import numpy as np

from mmbench.bench.plant import Plant, unicycle_arc
from mmbench.robots.model import load_robot


def rk4_unicycle(pose, v, omega, dt, n=2000):
    def f(p):
        return np.array([v * np.cos(p[2]), v * np.sin(p[2]), omega])

    p = np.array(pose, dtype=float)
    h = dt / n
    for _ in range(n):
        k1 = f(p)
        k2 = f(p + h / 2 * k1)
        k3 = f(p + h / 2 * k2)
        k4 = f(p + h * k3)
        p = p + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return p


def test_exact_arc_matches_fine_rk4():
    rng = np.random.default_rng(0)
    for _ in range(20):
        pose = rng.uniform(-1, 1, 3)
        v, omega, dt = rng.uniform(-1, 1), rng.uniform(-2, 2), rng.uniform(0.01, 0.5)
        np.testing.assert_allclose(
            unicycle_arc(*pose, v, omega, dt), rk4_unicycle(pose, v, omega, dt), atol=1e-9
        )
    # straight line (omega = 0) and a near-zero yaw rate are exact too
    np.testing.assert_allclose(
        unicycle_arc(0, 0, 0.3, 1.0, 0.0, 2.0), [2 * np.cos(0.3), 2 * np.sin(0.3), 0.3]
    )
    np.testing.assert_allclose(
        unicycle_arc(0, 0, 0, 1.0, 1e-12, 1.0), rk4_unicycle([0, 0, 0], 1.0, 1e-12, 1.0), atol=1e-9
    )


def test_base_never_slips_sideways():
    robot = load_robot("paper_mm")
    plant = Plant(robot.limits)
    rng = np.random.default_rng(1)
    s = robot.state([0, 0, 0.2], robot.home)
    for _ in range(500):
        u = rng.uniform(-3, 3, robot.nu)
        nxt = plant.step(s, u, 0.01).state
        # displacement seen in the mid-heading frame has no lateral component
        d = nxt[:2] - s[:2]
        mid = 0.5 * (s[2] + nxt[2])
        lateral = -np.sin(mid) * d[0] + np.cos(mid) * d[1]
        assert abs(lateral) < 1e-15
        s = nxt


def test_saturation_and_clamping_are_counted():
    robot = load_robot("paper_mm")
    plant = Plant(robot.limits)
    s = robot.state([0, 0, 0], robot.home)
    ok = plant.step(s, np.array([0.5, 0.5, 0.1, 0.1, 0.1]), 0.01)
    assert not ok.saturated and not ok.input_saturated.any()
    sat = plant.step(s, np.array([5.0, -9.0, 0.1, 3.0, 0.0]), 0.01)
    assert sat.input_saturated.tolist() == [True, True, False, True, False]
    np.testing.assert_allclose(sat.u_applied[:2], [1.0, -2.0])
    near = robot.state([0, 0, 0], [0.2, robot.limits.q_upper[1] - 1e-4, -0.9])
    clamp = plant.step(near, np.array([0, 0, 0, 1.0, 0]), 0.01)
    assert clamp.joint_clamped.tolist() == [False, True, False]
    assert clamp.state[4] == robot.limits.q_upper[1]
    assert clamp.saturated
